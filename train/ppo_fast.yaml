# The fast PPO preset for bench/time_to_solution.py: the shipped settings of train/ppo.yaml
# (the same transforms, network, discount, clipping) with the rollout spread over more
# sub-envs and fewer, larger minibatches, so that an iteration of 16,384 env steps costs
# less of the learner's time (docs/speed.md, "Time to solution").
PoseiBoT-Depth-v0:
  n_timesteps: 10000000
  policy: MlpPolicy
  n_envs: 128
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - rov_gym.wrappers.TrimActionWrapper: {scale: 20.0}
    - rov_gym.wrappers.RelativeObservationWrapper
    - rov_gym.wrappers.DiscountedTerminationWrapper: {gamma: 0.99}
    - rov_gym.wrappers.RewardScaleWrapper: {scale: 10.0}
  n_steps: 128
  batch_size: 4096
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.0, ortho_init=True)"
