# SAC hyperparameters per environment, in the RL Baselines3 Zoo layout: what
# `rov-train --algo sac` trains with, on one vehicle. The shipped `sac` family trains with
# train/sac_mixture.yaml (these settings and TaskObservation; rov-train --impl sbx
# --scenario random-dive with dives of 7-45 s --mix random-heavy:0.25, 1M steps;
# docs/training.md, "The shipped families", "Mixtures").
# rov-train steps 16 sub-envs of the batched env (rov_gym.sb3_vec) and makes 4 gradient
# steps every 16 env steps (update-to-data ratio 1/4): on a 2-core CPU an SAC gradient
# step costs milliseconds, the env step microseconds, so data is cheap and updates are not
# (docs/training.md). The learner sees the task through the transforms PPO's families
# train with (train/ppo.yaml): thrust about the hover trim of the env it acts on, common
# (heave) thrust 30 N per unit and differential (pitch) thrust 0.5 N per unit (the mode
# split SAC and TD3 need, docs/training.md, "SAC and TD3: the pitch"), errors and
# increments, the termination charge discounted on the episode's own length, rewards
# divided by 10, the thrust-lag estimate, the error integral, a 4-step history window. Observations are normalized, rewards are not (a replay
# buffer would keep rewards scaled by a running statistic that has since moved). The
# entropy coefficient is tuned automatically from 0.01 rather than SB3's 1.0: the scaled
# rewards are 0.01-0.1 per step, which an entropy bonus starting at 1 drowns early in
# training (docs/training.md).
PoseiBoT-Depth-v0:
  n_timesteps: 1000000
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
