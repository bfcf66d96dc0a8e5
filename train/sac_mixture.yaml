# SAC on the mixture with the heavy vehicle, in the RL Baselines3 Zoo layout: the shipped
# family `sac` (five runs, seeds 0-4), trained with rov-train --algo sac --impl sbx --config
# train/sac_mixture.yaml --seeds 0-4 --scenario random-dive --env-kwargs '{"random_dive":
# {"duration": [7.0, 45.0]}}' --mix random-heavy:0.25 --timesteps 1500000 --eval-freq
# 100000 --eval-episodes 30 (the shipped runs: 1M steps, then rov-train --resume RUN
# --timesteps 1500000). train/sac.yaml's envs, update ratio, buffer and entropy start
# (its comments say why each), with the transforms the PPO families train through
# (train/ppo_mixture.yaml): thrust about the hover trim of the env the agent acts on,
# common (heave) thrust 30 N and differential (pitch) thrust 0.5 N per unit, the
# termination charge on the episode's own length, the thrust-lag estimate, the error
# integral, a 4-step history window, and TaskObservation (the vehicle's trim and the
# thrust weight), which belongs with a mixture. gamma 0.98, a 5 s horizon at the 0.1 s
# period: with 0.99 (10 s) the same runs cost more than PD on four of the seven default
# scenarios (docs/training.md, "SAC and TD3 on the mixture").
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
  ent_coef: auto_0.01
  policy_kwargs: "dict(net_arch=[256, 256])"
