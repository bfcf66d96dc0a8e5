# PPO hyperparameters of the `ppo-randomized` family (rov-train --config
# train/ppo_randomized.yaml --scenario randomized-loop) and of `ppo-generalist` (the same
# with --scenario randomized-tuning, --timesteps 3000000); docs/training.md, "The shipped
# families": train/ppo.yaml's settings and transforms on a loop-randomized scenario,
# with the loop made a training condition done right: the termination charge discounted on
# each episode's own length, the thrust-lag estimate and the error integral on the
# episode's own control period (from_env), the episode's period and delay appended to the
# observation (LoopObservation), and the discount stated per second (0.904382 a second is
# gamma 0.99 at randomized-loop's 0.1 s, a 10 s horizon). The action range is the
# physical one of the env the agent acts on (TrimAction from_env). Both families train with
# a quarter of their sub-envs on the heavy vehicle (rov-train --mix random-heavy:0.25) and
# observe what the task asks of the vehicle (TaskObservation).
PoseiBoT-Depth-v0:
  n_timesteps: 5000000
  policy: MlpPolicy
  n_envs: 64
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - rov_gym.wrappers.TrimAction: {scale: 30.0, from_env: true}
    - rov_gym.wrappers.RelativeObservation
    - rov_gym.wrappers.DiscountedTermination: {from_env: true}
    - rov_gym.wrappers.RewardScale: {scale: 10.0}
    - rov_gym.wrappers.ThrustLagEstimate: {from_env: true}
    - rov_gym.wrappers.ErrorIntegral: {from_env: true}
    - rov_gym.wrappers.LoopObservation
    - rov_gym.wrappers.HistoryWindow: {horizon: 4, size: 8}
    - rov_gym.wrappers.TaskObservation
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma_per_second: 0.904382075
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.4, ortho_init=True)"
