# TD3 search space on the mixture (rov-sweep --mix, docs/scale.md "Search spaces"). Every
# trial starts from train/td3_mixture.yaml (its transforms and TaskObservation), then the
# values the sampler draws. The 1M-step runs of those settings lost to PD on the heavy
# vehicle (docs/training.md, "SAC and TD3 on the mixture"); the space holds the suspects:
# the exploration noise on a 2-D action scaled to 30 N of heave thrust (0.1 a unit is 3 N),
# the target policy smoothing, the update-to-data ratio, the learning rate and the
# horizon. For example:
#   rov-sweep --algo td3 --trials 12 --timesteps 300000 --eval-freq 50000 --eval-episodes 10
#     --scenario random-dive --env-kwargs '{"random_dive": {"duration": [7.0, 45.0]}}'
#     --mix random-heavy:0.25 --search-space train/td3_mixture_search.yaml --out sweeps/td3-mix
PoseiBoT-Depth-v0:
  base: td3_mixture.yaml
  space:
    noise_std: {choice: [0.01, 0.03, 0.1]}
    target_policy_noise,target_noise_clip: {choice: [[0.03, 0.1], [0.1, 0.3], [0.2, 0.5]]}
    learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
    gamma: {choice: [0.98, 0.99, 0.995]}
    train_freq,gradient_steps: {choice: [[1, 4], [1, 8], [1, 16]]}
  start:
    - noise_std: 0.1
      target_policy_noise,target_noise_clip: [0.1, 0.3]
      learning_rate: 3.0e-4
      gamma: 0.99
      train_freq,gradient_steps: [1, 4]
