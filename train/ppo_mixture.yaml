# PPO hyperparameters of the `ppo` family (rov-train --config train/ppo_mixture.yaml
# --scenario random-dive with dives of 7-45 s --mix random-heavy:0.25; docs/training.md,
# "The shipped families", "Mixtures"): train/ppo.yaml's settings and transforms (its
# comments say why each), and last TaskObservation, what the task asks of the vehicle (its
# trim and the thrust weight), since a quarter of the sub-envs drive the heavy vehicle.
# TaskObservation belongs with a mixture: on one vehicle its entries are constant, and the
# observation normalization makes them meaningless on another.
PoseiBoT-Depth-v0:
  n_timesteps: 5000000
  policy: MlpPolicy
  n_envs: 64
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - rov_gym.wrappers.TrimActionWrapper: {scale: 30.0, from_env: true}
    - rov_gym.wrappers.RelativeObservationWrapper
    - rov_gym.wrappers.DiscountedTerminationWrapper: {from_env: true}
    - rov_gym.wrappers.RewardScaleWrapper: {scale: 10.0}
    - rov_gym.wrappers.ThrustLagEstimateWrapper: {from_env: true}
    - rov_gym.wrappers.ErrorIntegralWrapper: {from_env: true}
    - rov_gym.wrappers.HistoryWindowWrapper: {horizon: 4, size: 8}
    - rov_gym.wrappers.TaskObservationWrapper
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.4, ortho_init=True)"
