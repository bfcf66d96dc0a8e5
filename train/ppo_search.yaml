# PPO search space for rov-sweep (docs/scale.md, "Search spaces"), modelled on the
# RL Baselines3 Zoo's sample_ppo_params, around train/ppo.yaml (64 sub-envs of the batched
# env). `start` (the shipped settings) is evaluated first.
PoseiBoT-Depth-v0:
  fixed:
    n_envs: 64
    normalize: "{'norm_obs': True, 'norm_reward': False}"
  space:
    # a number is a constant rate, lin_<x> decays linearly from x to zero
    learning_rate: {choice: [lin_1e-4, lin_3e-4, lin_1e-3, 1.0e-4, 3.0e-4]}
    n_steps: {choice: [128, 256, 512]}
    batch_size: {choice: [1024, 2048, 4096]}
    n_epochs: {choice: [3, 5, 10]}
    gamma: {choice: [0.98, 0.99, 0.995]}
    gae_lambda: {choice: [0.9, 0.95, 0.98]}
    clip_range: {choice: [0.1, 0.2, 0.3]}
    ent_coef: {choice: [0.0, 1.0e-4, 1.0e-3, 1.0e-2]}
    policy_kwargs.net_arch:
      choice:
        - {pi: [64, 64], vf: [64, 64]}
        - {pi: [128, 128], vf: [128, 128]}
        - {pi: [64, 64], vf: [256, 256]}
    policy_kwargs.log_std_init: {uniform: [-2.0, 0.0]}
    env_wrapper:
      choice:
        - null
        - [{TrimAction: {scale: 20.0}}]
        - [{TrimAction: {scale: 20.0}}, RelativeObservation]
        - [{TrimAction: {scale: 20.0}}, RelativeObservation, DiscountedTermination,
           {RewardScale: {scale: 10.0}}]
        - [{TrimAction: {scale: 30.0, from_env: true}}, RelativeObservation,
           {DiscountedTermination: {from_env: true}}, {RewardScale: {scale: 10.0}},
           {ThrustLagEstimate: {from_env: true}}, {ErrorIntegral: {from_env: true}},
           {HistoryWindow: {horizon: 4, size: 8}}]
  start:
    - learning_rate: lin_3e-4
      n_steps: 256
      batch_size: 2048
      n_epochs: 5
      gamma: 0.99
      gae_lambda: 0.95
      clip_range: 0.2
      ent_coef: 0.0
      policy_kwargs.net_arch: {pi: [64, 64], vf: [64, 64]}
      policy_kwargs.log_std_init: -1.4
      env_wrapper: [{TrimAction: {scale: 30.0, from_env: true}}, RelativeObservation,
                    {DiscountedTermination: {from_env: true}}, {RewardScale: {scale: 10.0}},
                    {ThrustLagEstimate: {from_env: true}}, {ErrorIntegral: {from_env: true}},
                    {HistoryWindow: {horizon: 4, size: 8}}]
