# TD3: the best hyperparameters rov-sweep found (docs/training.md, "Sweeps"), not the
# shipped settings (train/td3.yaml). Sweep: 8 trials of 40,000 steps from
# train/td3_search.yaml, TPE seed 0, ASHA; trial 50a899d7 (the best of 8): task cost 10.9
# on the held-out seeds 900-904 at 15,000 steps (19.2 at 40,000: the curve jumps),
# 10.7 on the leaderboard's paper seeds 0-9, against 30.4 for the shipped settings at
# 40,000 steps and 11.2 for the shipped agent (100,000 steps). Only tried up to 40,000
# steps: n_timesteps is that budget.
#   rov-train --algo td3 --config train/td3_best.yaml --timesteps 300000 --out runs/td3
PoseiBoT-Depth-v0:
  n_timesteps: 40000
  policy: MlpPolicy
  # the shipped transforms and normalization (train/<algo>.yaml) in place of the sweep's:
  # the sweep ran before them, and reward normalization with the raw termination charge is
  # the set-up docs/training.md's diagnosis found harmful
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: 0.00015901955822891894
  buffer_size: 300000
  batch_size: 64
  learning_starts: 1000
  gamma: 0.98
  tau: 0.05
  train_freq: 64
  gradient_steps: 64
  noise_type: normal
  noise_std: 0.06300196686503573
  policy_kwargs:
    net_arch: [128, 128]
  env_wrapper:
  - TrimAction: {scale: 10.0, pitch_scale: 0.5}
  - RelativeObservation
  - DiscountedTermination  # discounts with gamma above
  - RewardScale: {scale: 10.0}
