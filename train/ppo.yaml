# PPO hyperparameters per environment, in the RL Baselines3 Zoo layout: what
# `rov-train --algo ppo` trains with (the `ppo` family's settings without TaskObservation,
# for a run on one vehicle).
# rov-train steps 64 sub-envs of the batched env (rov_gym.sb3_vec): rollouts of 64 x 256
# steps, minibatches of 2048, 5 epochs, a learning rate decaying linearly to zero. The
# learner sees the task through the transforms of rov_gym.wrappers (docs/training.md,
# "Diagnosis"): thrust about the hover trim of the env it acts on (+-30 N; from_env: the
# physical action range, so that heavy-payload's 71.5 N trim is the action 0 and its
# 28.5 N left upwards within reach), errors and
# increments instead of absolute depths, the termination charge discounted as the learner
# discounts on the episode's own length, and the reward divided by 10 instead of
# normalized by running return statistics (which the early terminations inflate); then the
# memory that won the ablation on `current` (docs/training.md, "Memory"): the thrust its
# past commands are still producing, the error integral and a 4-step history window. They
# are named by their import paths, so that RL Zoo wraps its envs the same way. The
# leaderboard scores the agent on the unwrapped env. The shipped `ppo` family trains with
# train/ppo_mixture.yaml: these settings and TaskObservation, on a mixture with the heavy
# vehicle (rov-train --mix random-heavy:0.25; docs/training.md, "Mixtures").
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
