"""The periodic evaluation of a training run: the leaderboard's figures of a policy on
held-out seeds, through the rollout layer (:func:`rov_gym.rollout.run_episode`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np


class _PredictAgent:
    """A ``predict(obs) -> action`` function in the agent shape the rollout layer runs."""

    def __init__(self, predict: Callable[[np.ndarray], np.ndarray],
                 reset: Callable[[], None] | None,
                 loop: Callable[[Any, Any], None] | None = None, env: Any = None) -> None:  # fmt: skip
        self._predict, self._reset, self._loop, self._env = predict, reset, loop, env

    def reset(self) -> None:  # called after the env's reset, before the episode's first step
        if self._reset is not None:
            self._reset()
        if self._loop is not None:
            from rov_gym.wrappers import episode_loops

            loops = episode_loops(self._env)
            if loops is not None:
                self._loop(loops[0][0], loops[1][0])

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:  # fmt: skip
        return self._predict(obs), state


#: The figures of an evaluation, averaged over its episodes (rov_gym.metrics' names).
EVAL_FIGURES = ("cost", "mse_z", "mse_pitch", "rms_t3", "rms_t4", "rms_trim", "return")


def evaluate(
    predict: Callable[[np.ndarray], np.ndarray],
    env_id: str,
    env_kwargs: Mapping[str, Any],
    seeds: Sequence[int],
    reset: Callable[[], None] | None = None,
    loop: Callable[[Any, Any], None] | None = None,
) -> dict:
    """Run one deterministic episode per seed and return the leaderboard's figures.

    Parameters
    ----------
    predict
        Maps one raw observation to one action.
    env_id, env_kwargs
        The environment to build with ``gym.make``.
    seeds
        One episode per seed (``env.reset(seed=s)``).
    reset
        Called at the start of every episode (an agent's ``reset``).
    loop
        Called at the start of every episode with its control period (s) and delay
        (periods), as the env drew them (a pipeline's ``set_loop``).

    Returns
    -------
    dict
        Each of :data:`EVAL_FIGURES` averaged over the episodes (the definitions of
        :mod:`rov_gym.metrics`: ``mse_z`` in m^2 of the true depth, ``cost`` the task cost
        the leaderboard ranks, ...), ``terminations`` (count) and ``episodes`` with the
        per-seed figures.
    """
    import rov_gym  # noqa: F401  (registers the env)
    from rov_gym.metrics import episode_metrics
    from rov_gym.rollout import run_episode

    env = gym.make(env_id, **dict(env_kwargs))
    agent = _PredictAgent(predict, reset, loop, env)
    try:
        episodes = [
            episode_metrics(run_episode(agent, env, int(s)), env.unwrapped.config).as_dict()
            for s in seeds
        ]
    finally:
        env.close()
    out = {k: float(np.mean([e[k] for e in episodes])) for k in EVAL_FIGURES}
    out["terminations"] = int(sum(e["terminated"] for e in episodes))
    out["episodes"] = episodes
    return out


def task_config(env_id: str, env_kwargs: Mapping[str, Any]) -> Any:
    """The validated configuration of the env ``env_id`` made with ``env_kwargs`` (what a
    ``from_env`` transform is built from), or ``None`` for an env without one."""
    import rov_gym  # noqa: F401  (registers the env)

    env = gym.make(env_id, **dict(env_kwargs))
    try:
        return getattr(env.unwrapped, "config", None)
    finally:
        env.close()


def predictor(model: Any, vec_normalize: Any | None, pipeline: Any = None) -> Callable:
    """``obs -> action`` of the model on the env's own observations, as the saved agent acts:
    the transforms, the observation normalization, the policy, the action transform."""

    def predict(obs: np.ndarray) -> np.ndarray:
        if pipeline:
            obs = pipeline.observation(obs)
        if vec_normalize is not None:
            obs = vec_normalize.normalize_obs(obs)
        action = model.predict(obs, deterministic=True)[0]
        return pipeline.action(action) if pipeline else action

    return predict


def baseline_figures(
    env_id: str, env_kwargs: Mapping[str, Any], seeds: Sequence[int],
    names: Sequence[str] = ("pd", "mpc"),
) -> dict[str, dict[str, float]]:  # fmt: skip
    """Each classical agent's mean ``cost`` and ``mse_z`` on ``seeds`` of the env a run
    trains on: the PD and MPC lines of its learning curve and the PD its best is held to.
    An agent that cannot be built here (no MPC solver) is left out."""
    from rov_gym.baselines import make_agent
    from rov_gym.metrics import episode_metrics
    from rov_gym.rollout import run_episode

    out = {}
    for name in names:
        env = gym.make(env_id, **dict(env_kwargs))
        try:
            agent = make_agent(name, env)
        except (ImportError, ValueError, TypeError):
            continue
        figs = [episode_metrics(run_episode(agent, env, int(s)), env.unwrapped.config)
                for s in seeds]  # fmt: skip
        out[name.upper()] = {"cost": float(np.mean([f.cost for f in figs])),
                             "mse_z": float(np.mean([f.mse_z for f in figs]))}  # fmt: skip
        env.close()
    return out
