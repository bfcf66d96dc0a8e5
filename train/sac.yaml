# SAC hyperparameters per environment, in the RL Baselines3 Zoo layout.
# rov-train steps 16 sub-envs of the batched env (rov_gym.sb3_vec) and makes 4 gradient
# steps every 16 env steps (update-to-data ratio 1/4): on a 2-core CPU an SAC gradient
# step costs about 6 ms, the env step about 2 us, so data is cheap and updates are not
# (docs/training.md). The learner sees the task through the transforms of
# rov_gym.wrappers as TD3 does (docs/training.md, "Diagnosis"): common (heave) thrust
# 10 N per unit and differential (pitch) thrust 0.5 N per unit about the hover trim,
# errors and increments, the discounted termination charge, rewards divided by 10.
# Observations are normalized, rewards are not (a replay buffer would keep rewards scaled
# by a running statistic that has since moved). The entropy coefficient is tuned
# automatically from 0.01 rather than SB3's 1.0: the scaled rewards are 0.01-0.1 per step,
# which an entropy bonus starting at 1 drowns early in training (docs/training.md).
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
  ent_coef: auto_0.01
  policy_kwargs: "dict(net_arch=[256, 256])"
