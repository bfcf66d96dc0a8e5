# TD3 hyperparameters per environment, in the RL Baselines3 Zoo layout.
# rov-train steps 16 sub-envs of the batched env (rov_gym.sb3_vec) and makes 4 gradient
# steps every 16 env steps (update-to-data ratio 1/4): on a 2-core CPU a gradient step
# costs about 5 ms, the env step about 2 us, so data is cheap and updates are not
# (docs/training.md). The learner sees the task through the transforms of
# rov_gym.wrappers (docs/training.md, "Diagnosis"): the two actions are the common
# (heave) thrust, 10 N per unit about the hover trim, and the differential (pitch)
# thrust, 0.5 N per unit, since a deterministic actor's errors in the differential
# otherwise rock the vehicle by several degrees; errors and increments instead of absolute
# depths; the termination charge discounted as the learner discounts; rewards divided by
# 10. Observations are normalized, rewards are not (a replay buffer would keep rewards
# scaled by a running statistic that has since moved).
PoseiBoT-Depth-v0:
  n_timesteps: 200000
  policy: MlpPolicy
  n_envs: 16
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - rov_gym.wrappers.TrimActionWrapper: {scale: 10.0, pitch_scale: 0.5}
    - rov_gym.wrappers.RelativeObservationWrapper
    - rov_gym.wrappers.DiscountedTerminationWrapper
    - rov_gym.wrappers.RewardScaleWrapper: {scale: 10.0}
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
