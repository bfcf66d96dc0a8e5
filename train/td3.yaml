# TD3 hyperparameters per environment, in the RL Baselines3 Zoo layout.
# rov-train steps 16 sub-envs of the batched env (rov_gym.sb3_vec) and makes 2 gradient
# steps every 16 env steps (update-to-data ratio 1/8), as for SAC (docs/training.md). The
# learner sees the task through the transforms of rov_gym.wrappers; Gaussian exploration
# noise of 0.1 is 2 N about the hover trim.
PoseiBoT-Depth-v0:
  n_timesteps: 800000
  policy: MlpPolicy
  n_envs: 16
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - rov_gym.wrappers.TrimActionWrapper: {scale: 20.0}
    - rov_gym.wrappers.RelativeObservationWrapper
    - rov_gym.wrappers.DiscountedTerminationWrapper: {gamma: 0.99}
  learning_rate: 3.0e-4
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 2
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[256, 256])"
