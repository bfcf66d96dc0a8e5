# SAC: the best hyperparameters rov-sweep found (docs/training.md, "Sweeps"), not the
# shipped settings (train/sac.yaml). Sweep: 8 trials of 40,000 steps from
# train/sac_search.yaml, TPE seed 0, ASHA; trial 842ad024 (the best of 8): task cost 3.29
# on the held-out seeds 900-904 at 35,000 steps, 3.26 on the leaderboard's paper seeds
# 0-9, against 17.0 for the shipped settings at the same budget and 2.60 for the shipped
# agent (300,000 steps). Only tried up to 40,000 steps: n_timesteps is that budget.
#   rov-train --algo sac --config train/sac_best.yaml --timesteps 300000 --out runs/sac
PoseiBoT-Depth-v0:
  n_timesteps: 40000
  policy: MlpPolicy
  # the shipped transforms and normalization (train/<algo>.yaml) in place of the sweep's:
  # the sweep ran before them, and reward normalization with the raw termination charge is
  # the set-up docs/training.md's diagnosis found harmful
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: 0.0015509674838381003
  buffer_size: 300000
  batch_size: 128
  learning_starts: 5000
  gamma: 0.99
  tau: 0.02
  train_freq: 64
  gradient_steps: 64
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]
  env_wrapper:
  - TrimAction: {scale: 10.0, pitch_scale: 0.5}
  - RelativeObservation
  - DiscountedTermination  # discounts with gamma above
  - RewardScale: {scale: 10.0}
