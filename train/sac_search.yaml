# SAC search space for rov-sweep (docs/scale.md, "Search spaces"), modelled on the
# RL Baselines3 Zoo's sample_sac_params. Every trial starts from train/sac.yaml, applies
# `fixed`, then the values the sampler draws from `space`; `start` is evaluated first
# (the shipped settings, so that the table shows where they stand at the sweep's budget).
PoseiBoT-Depth-v0:
  fixed:
    buffer_size: 300000
  space:
    # the entropy coefficient's starting value, tuned automatically from there
    ent_coef: {choice: [auto, auto_0.1, auto_0.01]}
    learning_rate: {loguniform: [1.0e-4, 3.0e-3]}
    batch_size: {choice: [64, 128, 256, 512]}
    gamma: {choice: [0.95, 0.98, 0.99, 0.995]}
    tau: {choice: [0.005, 0.01, 0.02, 0.05]}
    learning_starts: {choice: [1000, 5000, 10000]}
    # the update-to-data ratio: gradient steps per env step = gradient_steps / train_freq
    train_freq,gradient_steps: {choice: [[1, 1], [1, 2], [1, 4], [8, 8], [8, 4], [8, 2], [64, 64]]}
    policy_kwargs.net_arch: {choice: [[64, 64], [128, 128], [256, 256]]}
    # reward normalization is a suspect of docs/training.md: with and without it
    normalize: {choice: [true, {norm_obs: true, norm_reward: false}]}
    # the learner-side transforms of rov_gym.wrappers (null: the env's own action and
    # observation)
    env_wrapper:
      choice:
        - null
        - [{TrimAction: {scale: 20.0}}]
        - [{TrimAction: {scale: 20.0}}, RelativeObservation]
        - [{TrimAction: {scale: 20.0}}, RelativeObservation, DiscountedTermination]
        - [{TrimAction: {scale: 10.0, pitch_scale: 0.5}}, RelativeObservation, DiscountedTermination,
           {RewardScale: {scale: 10.0}}]
  start:
    - ent_coef: auto_0.01
      learning_rate: 3.0e-4
      batch_size: 256
      gamma: 0.99
      tau: 0.005
      learning_starts: 10000
      train_freq,gradient_steps: [1, 4]
      policy_kwargs.net_arch: [256, 256]
      normalize: {norm_obs: true, norm_reward: false}
      env_wrapper: [{TrimAction: {scale: 10.0, pitch_scale: 0.5}}, RelativeObservation, DiscountedTermination,
                    {RewardScale: {scale: 10.0}}]
