# SAC search space on the mixture (rov-sweep --mix, docs/scale.md "Search spaces"). Every
# trial starts from train/sac_mixture.yaml (its transforms and TaskObservation), then the
# values the sampler draws. The 1M-step runs of those settings held depth 7-30x worse than
# PPO and lost to PD on four scenarios (docs/training.md, "SAC and TD3 on the mixture");
# the space holds the suspects: the exploration the entropy target keeps (a 2-D action
# scaled to 30 N of heave thrust: the default target -2 keeps about 3 N of noise), the
# update-to-data ratio, the learning rate, the horizon and the heave scale. For example:
#   rov-sweep --algo sac --trials 12 --timesteps 300000 --eval-freq 50000 --eval-episodes 10
#     --scenario random-dive --env-kwargs '{"random_dive": {"duration": [7.0, 45.0]}}'
#     --mix random-heavy:0.25 --search-space train/sac_mixture_search.yaml --out sweeps/sac-mix
PoseiBoT-Depth-v0:
  base: sac_mixture.yaml
  space:
    target_entropy: {choice: [auto, -4.0, -6.0, -8.0]}
    learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
    gamma: {choice: [0.98, 0.99, 0.995]}
    train_freq,gradient_steps: {choice: [[1, 4], [1, 8], [1, 16]]}
    batch_size: {choice: [256, 512]}
  start:
    - target_entropy: auto
      learning_rate: 3.0e-4
      gamma: 0.99
      train_freq,gradient_steps: [1, 4]
      batch_size: 256
