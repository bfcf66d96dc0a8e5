"""How a learner sees the task: the transforms applied to one env, a VecEnv or an agent.

The leaderboard scores every agent on the unwrapped env, by its task cost: these wrappers
change only what a *learner* sees during training. Each one is a small transform of plain
numbers (its parameters are JSON, :meth:`Transform.spec`), used three ways:

- as a Gymnasium wrapper of one env (:class:`Wrapped`; ``TrimAction(env, scale=20)``),
  for RL Zoo (``env_wrapper`` in a hyperparameter file) and any Gymnasium client;
- on a stable-baselines3 ``VecEnv`` of many envs at once (:class:`VecWrapped`), which is
  how ``rov-train`` trains on the batched env;
- inside a trained agent (:class:`Pipeline`): an agent directory records its wrappers in
  ``wrappers.json`` and :func:`rov_gym.train.agent_io.load_agent` rebuilds them from that
  JSON alone (:func:`from_specs`, names looked up in :data:`TRANSFORMS`, no code read), so
  that the agent acts on the env's own observations and returns the env's own actions.

The transforms themselves live in :mod:`rov_gym.learner_transforms` (actions, observations,
rewards: :class:`TrimAction`, :class:`RelativeObservation`, :class:`DiscountedTermination`,
:class:`RewardScale`, :class:`ActionRate`) and :mod:`rov_gym.memory_transforms` (those that
remember across steps); they are importable from here too, with a Gymnasium wrapper alias
each (``TrimActionWrapper(env, scale=20)``, RL Zoo's ``rov_gym.wrappers.TrimActionWrapper``).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from rov_gym.errors import ParameterError, check_actions, check_keys
from rov_gym.learner_transforms import (
    OBSERVATION_BOUND,
    ActionRate,
    DiscountedTermination,
    RelativeObservation,
    RewardScale,
    TrimAction,
)
from rov_gym.memory_transforms import (
    ErrorIntegral,
    HistoryWindow,
    LoopObservation,
    TaskObservation,
    ThrustLagEstimate,
    check_memory_order,
)
from rov_gym.transform import Transform

#: Every transform a hyperparameter file or an agent directory may name.
TRANSFORMS = {
    cls.name: cls
    for cls in (TrimAction, RelativeObservation, DiscountedTermination, RewardScale, ActionRate)
}


def from_specs(specs: Sequence[Mapping[str, Any]] | None, config: Any = None) -> Pipeline:
    """The pipeline of ``specs`` (``[{"name": ..., "kwargs": {...}}, ...]`` or RL Zoo's
    ``[{"rov_gym.wrappers.Name": {...}}, ...]``); ``config`` fills the parameters a spec
    leaves out. Unknown names and keywords raise ``ValueError`` naming what is allowed."""
    if specs is not None and (
        isinstance(specs, (str, bytes, Mapping)) or not isinstance(specs, Sequence)
    ):
        raise ParameterError(f"wrappers must be a list of wrapper specs, got {specs!r}")
    out = []
    for raw in specs or ():
        if not isinstance(raw, Mapping):
            raise ParameterError(f"a wrapper must be a mapping, got {raw!r}")
        if "name" in raw:
            check_keys("a wrapper spec", raw, ("name", "kwargs"), error=ParameterError)
            name, kwargs = raw["name"], raw.get("kwargs")
        elif len(raw) == 1:
            ((name, kwargs),) = raw.items()
        else:
            raise ParameterError(
                f"a wrapper is {{'name': ..., 'kwargs': ...}} or {{name: kwargs}}, got {raw!r}"
            )
        if not isinstance(name, str):
            raise ParameterError(f"a wrapper's name must be a string, got {name!r}")
        short = name.rpartition(".")[2]
        if short not in TRANSFORMS or (name != short and not name.startswith("rov_gym.wrappers.")):
            raise ParameterError(
                f"unknown wrapper {name!r}; known: {sorted(TRANSFORMS)} (rov_gym.wrappers)"
            )
        cls = TRANSFORMS[short]
        allowed = [p for p in inspect.signature(cls).parameters if p != "config"]
        kwargs = check_keys(f"wrapper {short} kwargs", {} if kwargs is None else kwargs,
                            allowed, error=ParameterError)  # fmt: skip
        out.append(cls(**dict(kwargs), config=config))
    pipeline = Pipeline(out)
    _check_order(pipeline)
    return pipeline


class Pipeline:
    """Transforms applied in order to observations and rewards, in reverse to actions."""

    def __init__(self, transforms: Sequence[Transform] = ()) -> None:
        self.transforms = list(transforms)

    def __bool__(self) -> bool:
        return bool(self.transforms)

    def specs(self) -> list[dict]:
        return [t.spec() for t in self.transforms]

    def observation_size(self, size: int) -> int:
        for t in self.transforms:
            size = t.observation_size(size)
        return size

    def observation(self, obs: np.ndarray) -> np.ndarray:
        # action transforms map the observation's last action first, then the layout changes;
        # memory transforms append to that what they compute from the env's own observation
        raw = obs
        for t in self.transforms:
            obs = t.append(raw, obs) if getattr(t, "appends", False) else t.observation(obs)
        return obs

    def terminal_observation(self, obs: np.ndarray, index: int) -> np.ndarray:
        """The last observation of episode ``index`` of a batch, before its memory is reset."""
        raw = obs
        for t in self.transforms:
            obs = t.peek(raw, obs, index) if getattr(t, "appends", False) else t.observation(obs)
        return obs

    def reset(self, mask: Any = None) -> None:
        """Episode start (all episodes, or those of the bool ``mask``): memory is cleared."""
        for t in self.transforms:
            if getattr(t, "appends", False):
                t.reset(mask)

    def set_loop(self, control_period: Any, delay_steps: Any) -> None:
        """The loop of the episodes now starting (:meth:`Transform.set_loop`): their control
        period (s) and delay (periods), one number, or one per episode of a batch."""
        for t in self.transforms:
            t.set_loop(control_period, delay_steps)

    def follows_env(self) -> bool:
        """Whether a transform takes its numbers from the env it acts on (``from_env``, or
        one that always does), so that a loaded agent is rebuilt for each env."""
        return any(getattr(t, "from_env", False) for t in self.transforms)

    def action(self, action: np.ndarray) -> np.ndarray:
        for t in reversed(self.transforms):
            action = t.action(action)
        return action

    def reward(self, reward: np.ndarray, terminated: np.ndarray, step: np.ndarray) -> np.ndarray:
        for t in self.transforms:
            reward = t.reward(reward, terminated, step)
        return reward

    def observation_space(self, space: gym.spaces.Box) -> gym.spaces.Box:
        """The Box the transformed observations lie in: the env's when the layout stays,
        else a loose finite box (differences of bounded entries; finite so that it goes
        into an agent's JSON metadata)."""
        if not self.transforms:
            return space
        n = self.observation_size(space.shape[-1])
        maps = any(isinstance(t, TrimAction) or getattr(t, "keeps_layout", False)
                   for t in self.transforms)  # fmt: skip
        if n == space.shape[-1] and not maps:  # the last-action entries as the env has them
            return space
        bound = OBSERVATION_BOUND
        return gym.spaces.Box(-bound, bound, (n,), np.float32)


def _check_order(pipeline: Pipeline) -> None:
    # TrimAction maps the observation's last-action entries, which RelativeObservation moves:
    # it must come first
    names = [t.name for t in pipeline.transforms]
    check_memory_order(pipeline.transforms)
    # ActionRate reads the env's own last action and sees the env's own action: first
    if "ActionRate" in names and names.index("ActionRate") != 0:
        raise ParameterError("ActionRate must come first in the wrappers")
    # a transform that acts on the env's own observation and returns the env's own action
    # (ResidualAction) comes first, or right after ActionRate; it replaces TrimAction
    first = [i for i, t in enumerate(pipeline.transforms) if getattr(t, "keeps_layout", False)]
    if first:
        if "TrimAction" in names:
            raise ParameterError(
                f"{names[first[0]]} and TrimAction both map the policy's action: use one"
            )
        if len(first) > 1 or first[0] != (1 if names[0] == "ActionRate" else 0):
            raise ParameterError(
                f"{names[first[0]]} must come first in the wrappers (after ActionRate only)"
            )
    if "TrimAction" in names and "RelativeObservation" in names:
        if names.index("TrimAction") > names.index("RelativeObservation"):
            raise ParameterError("TrimAction must come before RelativeObservation in the wrappers")


def _config_of(env: Any) -> Any:
    from rov_gym.config import TaskConfig

    config = getattr(getattr(env, "unwrapped", None), "config", None)
    if not isinstance(config, TaskConfig):
        raise ParameterError(
            f"rov_gym.wrappers wrap PoseiBoT-Depth-v0 envs only, got {type(env).__name__}"
        )
    return config


class Wrapped(gym.Wrapper):
    """One PoseiBoT-Depth env as a learner sees it through ``specs`` (Gymnasium wrapper)."""

    def __init__(self, env: gym.Env, specs: Sequence[Mapping[str, Any]]) -> None:
        super().__init__(env)
        self.pipeline = from_specs(specs, _config_of(env))
        self.observation_space = self.pipeline.observation_space(env.observation_space)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict]:
        obs, info = self.env.reset(**kwargs)
        self.pipeline.reset()
        loop = episode_loops(self.env)
        if loop is not None:  # the episode's own loop, drawn by this reset
            self.pipeline.set_loop(loop[0][0], loop[1][0])
        return self.pipeline.observation(obs), info

    def step(self, action: Any) -> tuple:
        config = self.env.unwrapped.config
        action = check_actions("action", action, self.action_space.shape, config.action_mode)
        obs, reward, terminated, truncated, info = self.env.step(self.pipeline.action(action))
        r = self.pipeline.reward(np.asarray(reward), np.asarray(terminated), info["step"])
        return self.pipeline.observation(obs), float(r), terminated, truncated, info


def episode_loops(env: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """The control period (s) and delay (periods) of each (sub-)env's current episode, as
    the env drew them at its last reset (``randomize_loop``), read from a PoseiBoT-Depth env,
    its batched env, or an SB3 ``VecEnv`` over it (wrapped or not); None for another env.
    Copies: a later reset does not change them."""
    seen = 0
    while env is not None and seen < 32:
        sim = getattr(env, "_sim", None)
        if sim is not None and hasattr(sim, "dt") and hasattr(sim, "delay_steps"):
            return np.array(sim.dt, dtype=np.float64), np.array(sim.delay_steps, np.int64)
        inner = getattr(env, "venv", None) or getattr(env, "env", None)
        if inner is None:
            inner = getattr(env, "unwrapped", None)
            inner = None if inner is env else inner
        env, seen = inner, seen + 1
    return None


# Why generated: the RL Zoo's YAML names a wrapper by its import path and calls it as
# ``Wrapper(env, **kwargs)`` (``rov_gym.wrappers.TrimActionWrapper: {scale: 30.0}``); one
# function per transform gives each such a name without a class per transform.
def _single(name: str):
    def make(env: gym.Env, **kwargs: Any) -> Wrapped:
        return Wrapped(env, [{"name": name, "kwargs": kwargs}])

    make.__name__ = name
    make.__doc__ = (
        f"``{name}`` (:class:`{name}`) as a Gymnasium wrapper: ``{name}Wrapper(env, **kwargs)``."
    )
    return make


TrimActionWrapper = _single("TrimAction")
RelativeObservationWrapper = _single("RelativeObservation")
DiscountedTerminationWrapper = _single("DiscountedTermination")
RewardScaleWrapper = _single("RewardScale")
ActionRateWrapper = _single("ActionRate")


def vec_wrapped(venv: Any, specs: Sequence[Mapping[str, Any]], config: Any) -> Any:
    """A stable-baselines3 ``VecEnv`` of PoseiBoT-Depth envs as a learner sees it."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    pipeline = from_specs(specs, config)

    # defined here because its base is stable-baselines3's, which rov_gym imports only
    # when a learner asks for a VecEnv (the env itself needs no SB3)
    class VecWrapped(VecEnvWrapper):
        """The transforms of ``specs`` on every sub-env at once (terminal observations too)."""

        def __init__(self) -> None:
            super().__init__(
                venv, observation_space=pipeline.observation_space(venv.observation_space)
            )
            self.pipeline = pipeline

        def reset(self) -> np.ndarray:
            obs = self.venv.reset()
            pipeline.reset()
            self._set_loop()
            return pipeline.observation(obs)

        def _set_loop(self) -> None:
            loop = episode_loops(self.venv)
            if loop is not None:
                pipeline.set_loop(*loop)

        def step_async(self, actions: np.ndarray) -> None:
            self.venv.step_async(pipeline.action(actions))

        def step_wait(self) -> tuple:
            obs, reward, done, infos = self.venv.step_wait()
            terminated = np.array([bool(d) and not i.get("TimeLimit.truncated", False)
                                   for d, i in zip(done, infos)])  # fmt: skip
            step = np.array([int(i["step"]) if "step" in i else 0 for i in infos])
            reward = pipeline.reward(reward, terminated, step).astype(np.float32)
            for i in np.flatnonzero(done):
                term = infos[i].get("terminal_observation")
                if term is not None:
                    infos[i]["terminal_observation"] = pipeline.terminal_observation(term, i)
            if np.any(done):
                pipeline.reset(np.asarray(done, dtype=bool))  # the reset sub-envs' memory
                # the new episodes' loops, after the finished ones were charged and peeked
                self._set_loop()
            return pipeline.observation(obs), reward, done, infos

    return VecWrapped()


def with_gamma(specs: Sequence[Any], gamma: float) -> list:
    """``specs`` with ``DiscountedTermination``'s ``gamma`` set to the learner's ``gamma``.

    The transform's charge ``depth_weight * (1 - gamma^r) / (1 - gamma)`` is what the
    learner's own discounting makes of the env's charge only when both use the same
    ``gamma``; a spec that names another value raises ``ValueError`` saying both. Other
    specs (and the forms of :func:`from_specs`: ``{"name", "kwargs"}``, ``{Name: kwargs}``,
    or a bare name) are returned as they are.
    """
    out = []
    for raw in specs:
        if isinstance(raw, str):
            name, kwargs, form = raw, {}, "bare"
        elif isinstance(raw, Mapping) and "name" in raw:
            name, kwargs, form = raw["name"], dict(raw.get("kwargs") or {}), "named"
        elif isinstance(raw, Mapping) and len(raw) == 1:
            ((name, kwargs),) = raw.items()
            kwargs, form = dict(kwargs or {}), "zoo"
        else:
            out.append(raw)
            continue
        if str(name).rpartition(".")[2] != "DiscountedTermination":
            out.append(raw)
            continue
        given = kwargs.get("gamma")
        if given is not None and not math.isclose(float(given), float(gamma), rel_tol=1e-12):
            raise ValueError(
                f"DiscountedTermination gamma {given} differs from the algorithm's gamma "
                f"{gamma}: leave it out (it follows gamma) or make them equal"
            )
        kwargs["gamma"] = float(gamma)
        out.append({"name": name, "kwargs": kwargs} if form != "zoo" else {name: kwargs})
    return out


#: The transforms that remember across steps.
MEMORY_TRANSFORMS = (ThrustLagEstimate, ErrorIntegral, HistoryWindow, LoopObservation,
                     TaskObservation)  # fmt: skip
TRANSFORMS.update({cls.name: cls for cls in MEMORY_TRANSFORMS})
ThrustLagEstimateWrapper = _single("ThrustLagEstimate")
ErrorIntegralWrapper = _single("ErrorIntegral")
HistoryWindowWrapper = _single("HistoryWindow")
LoopObservationWrapper = _single("LoopObservation")
TaskObservationWrapper = _single("TaskObservation")
