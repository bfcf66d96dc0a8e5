# SAC hyperparameters per environment, in the RL Baselines3 Zoo layout.
PoseiBoT-Depth-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  normalize: true
  learning_rate: 7.3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.98
  tau: 0.02
  train_freq: 8
  gradient_steps: 8
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-3)"
