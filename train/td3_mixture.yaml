# TD3 on the mixture with the heavy vehicle, in the RL Baselines3 Zoo layout: the shipped
# family `td3` (five runs, seeds 0-4), trained with rov-train --algo td3 --impl sbx --config
# train/td3_mixture.yaml --seeds 0-4 --scenario random-dive --env-kwargs '{"random_dive":
# {"duration": [7.0, 45.0]}}' --mix random-heavy:0.25 --timesteps 1500000 --eval-freq
# 100000 --eval-episodes 30 (the shipped runs: 1M steps, then rov-train --resume RUN
# --timesteps 1500000): train/sac_mixture.yaml's envs, transforms and update ratio,
# with Gaussian exploration noise of 0.1 per unit of action and target policy smoothing
# (noise 0.1 clipped at 0.3). gamma 0.98, a 5 s horizon at the 0.1 s period, is the one
# change that took the off-policy learners below PD in the one-change probes (0.99, a 10 s
# horizon, did not: docs/training.md, "SAC and TD3 on the mixture").
PoseiBoT-Depth-v0:
  n_timesteps: 1500000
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
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 4
  noise_type: normal
  noise_std: 0.1
  target_policy_noise: 0.1
  target_noise_clip: 0.3
  policy_kwargs: "dict(net_arch=[256, 256])"
