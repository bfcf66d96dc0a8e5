"""stable-baselines3 ``VecEnv`` over the batched PoseiBoT-Depth-v0 (:mod:`rov_gym.vector`).

SB3 algorithms take a ``VecEnv``; ``DummyVecEnv`` steps N single envs one by one.
:class:`PoseiBoTSB3VecEnv` instead steps the batched env, which returns the same
numbers (sub-env ``i`` seeded with ``seed + i``, as ``DummyVecEnv`` after
``env.seed(seed)``)::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from rov_gym.sb3_vec import PoseiBoTSB3VecEnv

    env = VecMonitor(PoseiBoTSB3VecEnv(64, sensor={"dropout_rate": 0.05}))
    PPO("MlpPolicy", env).learn(1_000_000)

SB3's conventions hold: a finished sub-env is reset within the same step, its
last observation is ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"]`` says whether the episode ran out of time
(rather than ended by leaving the pool), which SB3 uses to bootstrap values.
Needs ``rov-gym[rl]`` (stable-baselines3).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices
except ImportError as e:  # pragma: no cover - optional dependency
    raise ImportError("rov_gym.sb3_vec needs stable-baselines3: pip install 'rov-gym[rl]'") from e

from rov_gym.errors import ParameterError
from rov_gym.vector import PoseiBoTDepthVectorEnv


def _unbatch(info: dict[str, Any], i: int) -> dict[str, Any]:
    """Sub-env ``i``'s entries of a Gymnasium vector info (``info[key]`` where ``_key``)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_") or not info["_" + key][i]:
            continue
        if isinstance(value, dict):
            out[key] = _unbatch(value, i)
        else:
            out[key] = value[i]  # numpy scalars and arrays, as the single env's info holds
    return out


class PoseiBoTSB3VecEnv(VecEnv):
    """N PoseiBoT-Depth-v0 sub-envs for stable-baselines3, stepped as one batch.

    Parameters
    ----------
    num_envs:
        Number of sub-envs.
    full_info:
        If True (default), every step's ``infos[i]`` holds the single env's info
        (time, depth, depth_ref, pitch, state, thrust, action_clipped, ...). If
        False, only what SB3 needs (``terminal_observation``,
        ``TimeLimit.truncated``, and ``termination_reason`` when an episode ends):
        cheaper for large N.
    **kwargs:
        Every keyword argument of :class:`~rov_gym.env.PoseiBoTDepthEnv` (and
        ``parallel`` of :class:`~rov_gym.vector.PoseiBoTDepthVectorEnv`).
    """

    def __init__(self, num_envs: int = 1, *, full_info: bool = True, **kwargs: Any) -> None:
        if not isinstance(full_info, (bool, np.bool_)):
            raise ParameterError(f"full_info must be True or False, got {full_info!r}")
        if "autoreset_mode" in kwargs:
            raise ParameterError(
                "autoreset_mode is not an option of PoseiBoTSB3VecEnv: SB3 resets a finished "
                "sub-env within the same step"
            )
        # num_envs and every env argument are validated by the batched env
        self.venv = PoseiBoTDepthVectorEnv(num_envs, autoreset_mode="same_step", **kwargs)
        self.full_info = bool(full_info)
        super().__init__(
            num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        self._actions: np.ndarray | None = None

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        obs, info = self.venv.reset(seed=seeds)
        self.reset_infos = [_unbatch(info, i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def seed(self, seed: int | Sequence[int] | None = None) -> Sequence[int | None]:
        """SB3's ``VecEnv.seed`` (sub-env ``i`` gets ``seed + i`` at the next reset), or one
        seed per sub-env: a sequence of ``num_envs`` non-negative integers (what
        ``rov-train`` passes, from ``numpy.random.SeedSequence``)."""
        if isinstance(seed, (list, tuple, np.ndarray)):
            seeds = [int(s) for s in seed]
            if len(seeds) != self.num_envs or any(s < 0 for s in seeds):
                raise ParameterError(
                    f"seed must be an int or {self.num_envs} non-negative seeds, got {seed!r}"
                )
            self._seeds = seeds
            return list(seeds)
        return super().seed(seed)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        obs, reward, terminated, truncated, info = self.venv.step(actions)
        done = terminated | truncated
        time_limit = (truncated & ~terminated).tolist()
        if self.full_info:
            infos = [_unbatch(info, i) for i in range(self.num_envs)]
        else:
            infos = [{} for _ in range(self.num_envs)]
        for i, value in enumerate(time_limit):
            infos[i]["TimeLimit.truncated"] = value  # as DummyVecEnv, at every step
        if done.any():
            final_info = info["final_info"]
            for i in np.flatnonzero(done).tolist():
                if self.full_info:  # the step's own info, not the reset one
                    infos[i] = _unbatch(final_info, i) | {"TimeLimit.truncated": time_limit[i]}
                else:  # what the learner-side wrappers need of the last step
                    infos[i]["termination_reason"] = final_info["termination_reason"][i]
                    infos[i]["step"] = final_info["step"][i]
                infos[i]["terminal_observation"] = info["final_obs"][i]
                self.reset_infos[i] = _unbatch(info, i)
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return [None] * self.num_envs if frames is None else list(frames)

    # ----------------------------------------------- attributes (shared configuration)
    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices if isinstance(indices, Iterable) else [indices])

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The sub-envs share their configuration: the batched env's attribute, once per index."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"cannot set {attr_name!r} on the sub-envs of a batched env: they share one "
            "configuration; build a new PoseiBoTSB3VecEnv with the keyword argument instead"
        )

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        if method_name == "plant":
            return [self.venv.plant(i) for i in self._indices(indices)]
        if method_name == "render":
            frames = self.venv.call("render")
            return [frames[i] for i in self._indices(indices)]
        raise AttributeError(
            f"env_method({method_name!r}) is not available on the batched env; available: "
            "'plant', 'render'"
        )

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]
