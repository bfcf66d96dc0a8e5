# TD3 hyperparameters of the `td3` family, in the RL Baselines3 Zoo layout (rov-train
# --algo td3 --impl sbx --config train/td3_mixture.yaml --scenario random-dive with dives
# of 7-45 s --mix random-heavy:0.25, 1M steps; docs/training.md, "The shipped families",
# "Mixtures"): train/td3.yaml's settings and last TaskObservation, what the task asks of
# the vehicle (its trim and the thrust weight), since a quarter of the sub-envs drive the
# heavy vehicle. TaskObservation belongs with a mixture: on one vehicle its entries are
# constant, and the observation normalization makes them meaningless on another.
PoseiBoT-Depth-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 16
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - rov_gym.wrappers.TrimActionWrapper: {scale: 30.0, pitch_scale: 0.5, from_env: true}
    - rov_gym.wrappers.RelativeObservationWrapper
    - rov_gym.wrappers.DiscountedTerminationWrapper: {from_env: true}
    - rov_gym.wrappers.RewardScaleWrapper: {scale: 10.0}
    - rov_gym.wrappers.ThrustLagEstimateWrapper: {from_env: true}
    - rov_gym.wrappers.ErrorIntegralWrapper: {from_env: true}
    - rov_gym.wrappers.HistoryWindowWrapper: {horizon: 4, size: 8}
    - rov_gym.wrappers.TaskObservationWrapper
  learning_rate: 3.0e-4
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 4
  noise_type: normal
  noise_std: 0.1
  target_policy_noise: 0.1
  target_noise_clip: 0.3
  policy_kwargs: "dict(net_arch=[256, 256])"
