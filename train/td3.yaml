# TD3 hyperparameters per environment, in the RL Baselines3 Zoo layout.
PoseiBoT-Depth-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  normalize: true
  learning_rate: 1.0e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.98
  tau: 0.005
  train_freq: 8
  gradient_steps: 8
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[128, 128])"
