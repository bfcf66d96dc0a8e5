"""The base of every learner-side transform (:mod:`rov_gym.wrappers`,
:mod:`rov_gym.memory_transforms`): a pure map of observations, actions and rewards."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


class Transform:
    """A pure transform of observations, actions and rewards; identity by default.

    Subclasses set :attr:`name`, keep their parameters as plain numbers, and override
    what they change. Every method works on a batch (first axis: episodes) as on one.
    """

    name = "Transform"

    def spec(self) -> dict:
        """``{"name": ..., "kwargs": {...}}``: the JSON that rebuilds this transform."""
        return {"name": self.name, "kwargs": self.kwargs()}

    def kwargs(self) -> dict:
        return {}

    def observation_size(self, size: int) -> int:
        """Length of the transformed observation for an env observation of ``size``."""
        return size

    def observation(self, obs: np.ndarray) -> np.ndarray:
        return obs

    def action(self, action: np.ndarray) -> np.ndarray:
        """The env's action for the policy's ``action``."""
        return action

    def reward(self, reward: np.ndarray, terminated: np.ndarray, step: np.ndarray) -> np.ndarray:
        """The learner's reward from the env's (``step``: the step just completed)."""
        return reward

    def set_loop(self, control_period: Any, delay_steps: Any) -> None:
        """The control loop of the episodes now starting: their period (s) and actuation
        delay (whole periods), one number or one per episode of a batch.

        Called at every episode start, after the env drew the episode's loop (the env's
        ``randomize_loop``) and before the episode's first step, and only on a transform
        built ``from_env``; such a transform then uses the episode's own loop instead of the
        env's nominal one (a transform not built ``from_env`` ignores it). Identity here.
        """


def per_episode(
    control_period: Any, value: Callable[[float], Any], dtype: Any = np.float64
) -> np.ndarray:
    """``value(dt)`` of each episode's control period ``dt`` (s) as ``set_loop`` gets it
    (one number or one per episode of a batch), in an array of its shape."""
    dt = np.asarray(control_period, dtype=np.float64)
    return np.asarray([value(float(x)) for x in dt.reshape(-1)], dtype=dtype).reshape(dt.shape)


def active_trim(config: Any) -> np.ndarray:
    """The hover trim (N) of the thrusters ``config`` acts on (its ``active`` ones)."""
    from rov_gym.dynamics import hover_trim

    return hover_trim(config.vehicle)[list(config.active)]
