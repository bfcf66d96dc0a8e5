"""The envs a training run steps: the batched env (or ``DummyVecEnv`` for another env id),
or a mixture of scenarios (:mod:`rov_gym.train.mixture`), with episode statistics, the
learner's transforms and each sub-env's own seed (:func:`seed_subenvs`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym

from rov_gym.train.evaluation import task_config


def make_vec_env(config: Any, n_envs: int) -> Any:
    """The training envs: the batched env for PoseiBoT-Depth-v0, ``DummyVecEnv`` otherwise,
    sub-env ``i`` seeded by :func:`rov_gym.train.seeding.subenv_seeds`; episode statistics
    by ``VecMonitor``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    import rov_gym  # noqa: F401
    from rov_gym.sb3_vec import PoseiBoTSB3VecEnv
    from rov_gym.train.seeding import subenv_seeds

    if config.mixture:
        from rov_gym.train.mixture import MixtureVecEnv, RewardWeight, split_envs

        counts = split_envs(n_envs, [c.share for c in config.mixture])
        kwargs_list = [kwargs for _, kwargs in config.components()]
        parts = []
        for kwargs, count, weight in zip(kwargs_list, counts, config.reward_weights()):
            part = VecMonitor(PoseiBoTSB3VecEnv(count, full_info=False, **kwargs))
            if config.wrappers:
                from rov_gym.wrappers import vec_wrapped

                part = vec_wrapped(part, config.wrappers, task_config(config.env_id, kwargs))
            parts.append(RewardWeight(part, weight))
        vec = MixtureVecEnv(parts)
    else:
        if config.env_id == rov_gym.ENV_ID:
            vec = PoseiBoTSB3VecEnv(n_envs, full_info=False, **config.env_kwargs)
        else:
            vec = DummyVecEnv([lambda: gym.make(config.env_id, **config.env_kwargs)] * n_envs)
        vec = VecMonitor(vec)
        if config.wrappers:
            from rov_gym.wrappers import vec_wrapped

            vec = vec_wrapped(vec, config.wrappers, config.task_config())
    seed_subenvs(vec, subenv_seeds(config.seed, n_envs))
    return vec


def seed_subenvs(vec: Any, seeds: Sequence[int]) -> None:
    """Give the training envs under ``vec`` their seeds for the next reset: one
    SeedSequence child per sub-env of the batched env (each component of a mixture takes
    the next ones, in order); ``DummyVecEnv`` takes one seed (sub-env ``i`` gets
    ``seeds[0] + i``, a 64-bit root unrelated to any other run's).

    :func:`build` calls it again once the model exists: stable-baselines3 seeds the env
    with ``seed + i`` when it builds a model (``set_random_seed``), which would put the
    sub-envs of run ``k + 1`` on the streams of run ``k``'s, shifted by one, and on the
    leaderboard's seeds."""
    from rov_gym.sb3_vec import PoseiBoTSB3VecEnv
    from rov_gym.train.mixture import MixtureVecEnv

    while not isinstance(vec, (PoseiBoTSB3VecEnv, MixtureVecEnv)) and hasattr(vec, "venv"):
        vec = vec.venv
    if isinstance(vec, MixtureVecEnv):
        start = 0
        for part in vec.venvs:
            seed_subenvs(part, seeds[start : start + part.num_envs])
            start += part.num_envs
    elif isinstance(vec, PoseiBoTSB3VecEnv):
        vec.seed(list(seeds))
    else:
        vec.seed(int(seeds[0]))


def constant_task_observation(config: Any) -> str | None:
    """A warning when the transforms hold ``TaskObservation`` and every env of the run has
    the same trim and thrust weight: the entries are then constant in training, and the
    observation normalization makes them meaningless on another vehicle; else ``None``."""
    if not any(s.get("name") == "TaskObservation" for s in config.wrappers):
        return None
    from rov_gym.memory_transforms import TaskObservation

    seen = {tuple(TaskObservation(config=task_config(config.env_id, kwargs)).kwargs().values())
            for _, kwargs in config.components()}  # fmt: skip
    if len(seen) > 1:
        return None
    return ("TaskObservation appends the vehicle's trim and the thrust weight, which are the "
            "same in every env of this run: normalized, they will mean nothing on another "
            "vehicle; mix in another one (--mix random-heavy:0.25) or leave TaskObservation "
            "out")  # fmt: skip
