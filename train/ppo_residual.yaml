# Residual PPO (rov_gym.train.residual): the env's action is pid-ff-kf's action plus a learned
# correction of at most 10 N per thruster. The base is built from the env each episode runs
# on (its hover trim, model, loop and delay); the policy sees the errors and increments, the
# thrust its past commands are still producing and the error integral on the episode's own
# control period, and the loop itself (LoopObservation). The termination charge is
# discounted on each episode's own length (from_env), the discount stated per second.
# Trained on randomized-loop with a quarter of the sub-envs on the heavy vehicle
# (--mix random-heavy:0.25) and what the task asks of the vehicle observed
# (TaskObservation; docs/training.md, "Residual RL", "Mixtures"); the leaderboard scores it
# on the unwrapped env like every agent.
PoseiBoT-Depth-v0:
  n_timesteps: 1250000
  policy: MlpPolicy
  n_envs: 64
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - rov_gym.wrappers.ResidualAction: {base: pid-ff-kf, bound: 10.0, pitch_bound: 0.5}
    - rov_gym.wrappers.RelativeObservation
    - rov_gym.wrappers.DiscountedTermination: {from_env: true}
    - rov_gym.wrappers.RewardScale: {scale: 10.0}
    - rov_gym.wrappers.ThrustLagEstimate: {from_env: true}
    - rov_gym.wrappers.ErrorIntegral: {from_env: true}
    - rov_gym.wrappers.LoopObservation
    - rov_gym.wrappers.TaskObservation
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  target_kl: 0.01
  gamma_per_second: 0.904382075
  gae_lambda: 0.95
  learning_rate: lin_1e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-2.5, ortho_init=True)"
