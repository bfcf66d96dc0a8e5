"""How a learner sees the task: documented transforms of actions, observations and rewards.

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

The transforms (docs/training.md has the ablations that chose them):

:class:`TrimAction`
    The policy's action ``a`` in [-1, 1] asks for ``T_trim + scale * a`` newtons on each
    active thruster, about the hover trim (:func:`rov_gym.dynamics.hover_trim`, 2.15 N per
    vertical thruster) instead of ``100 a`` about zero: the 1-5 N that tracking needs are
    a usable part of the action box, and exploration noise of 0.1 is 2 N, not 10 N. The
    observation's last-action entries are mapped back into the policy's own units.
:class:`RelativeObservation`
    The observation as errors and increments: the depth error ``z_hat - z_ref``, roll and
    pitch, the heave velocity ``w`` and the rates ``p, q``, the last action, and the
    preview as increments ``z_ref(k + i) - z_ref(k)``. What the task's dynamics depend
    on: the same policy then serves any dive depth, and the surge, sway and yaw
    readings, which a current moves, are left out.
:class:`DiscountedTermination`
    Leaving the pool costs the env ``depth_weight * 1 m^2`` for each remaining step (up to
    about 60,000 in one step), which dwarfs a tracking step's cost and dominates any reward
    normalization. This charges the same per-step amount discounted as the learner
    discounts it, ``depth_weight * (1 - gamma^r) / (1 - gamma)`` for ``r`` remaining
    steps (at most ``100 / (1 - gamma)``): leaving still never pays.
:class:`RewardScale`
    The reward divided by a constant (instead of a running normalization).
:class:`ActionRate`
    A training-only charge on how fast the thrust commands move,
    ``weight * sum_i (T_i(k) - T_i(k-1))^2`` (newtons): deterministic off-policy actors
    otherwise learn a high-gain, chattering law whose thruster-to-thruster differences
    rock the vehicle in pitch (docs/training.md). The env's own cost only charges thrust
    size, ``thrust_weight * T^2``; with ``weight = thrust_weight`` a step change costs what
    the same thrust would.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.config import MAX_STEPS, episode_steps
from rov_gym.errors import (
    ParameterError,
    check_actions,
    check_array,
    check_int,
    check_keys,
    check_range,
)
from rov_gym.memory_transforms import (
    ErrorIntegral,
    HistoryWindow,
    LoopObservation,
    TaskObservation,
    ThrustLagEstimate,
    check_memory_order,
)
from rov_gym.transform import Transform, active_trim

#: Bound of every entry of a transformed observation whose layout or scale changed.
OBSERVATION_BOUND = 1e4
#: Largest thrust limit (N) a transform takes: the env's own bound (VehicleParams).
MAX_LIMIT = 1e150
#: Largest reward weight a transform takes: the env's own bound on its weights.
MAX_WEIGHT = 1e6
#: Largest magnitude a transform may add to one step's reward, so that it stays finite.
MAX_CHARGE = 1e300
#: Numbers of action entries (active thrusters) a PoseiBoT-Depth task has.
N_ACT_CHOICES = (2, 4)


def _n_act(owner: str, n_act: Any, config: Any) -> int:
    """``n_act`` checked (2 or 4) and, with an env ``config``, equal to the env's."""
    n = check_int(f"{owner} n_act", n_act, low=min(N_ACT_CHOICES), high=max(N_ACT_CHOICES))
    if n not in N_ACT_CHOICES:
        raise ParameterError(f"{owner} n_act must be one of {list(N_ACT_CHOICES)}, got {n_act!r}")
    if config is not None and n != config.n_act:
        raise ParameterError(
            f"{owner} n_act = {n} does not match the env it wraps, which has {config.n_act} "
            f"action entries ({config.action_mode!r} mode)"
        )
    return n


def _flag(label: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{label} must be true or false, got {value!r}")
    return bool(value)


def _limit(owner: str, limit: Any) -> float:
    return check_range(f"{owner} limit", limit, low=0.0, low_inclusive=False, high=MAX_LIMIT,
                       unit="N")  # fmt: skip


class TrimAction(Transform):
    """Actions about the hover trim, ``scale`` newtons per unit (module docstring).

    With ``pitch_scale`` the two actions of the default task are modes rather than
    thrusters, as a controller's allocation would have them: ``a[0]`` the common (heave)
    thrust, ``scale`` newtons per unit on both, ``a[1]`` the differential (pitch) thrust,
    ``+pitch_scale`` newtons per unit on T3 and ``-pitch_scale`` on T4,
    ``T = T_trim + scale * a[0] +- pitch_scale * a[1]``. A small ``pitch_scale`` keeps an
    actor's errors and its exploration noise from rocking the vehicle in pitch.

    Parameters
    ----------
    scale:
        Newtons asked per unit of action (default 20 N); with ``pitch_scale``, per unit of
        the common mode.
    pitch_scale:
        Newtons of differential thrust per unit of ``a[1]`` (two active thrusters only);
        ``None`` (default): one action per thruster.
    trim, limit:
        The trim thrusts of the active thrusters (N) and the env's thrust limit (N); taken
        from ``config`` (the env's :class:`~rov_gym.config.TaskConfig`) when given.
    from_env:
        False (default): ``trim`` and ``limit``, once recorded, are used as recorded (the
        training env's nominal trim, 2.14 N: an agent then asks for ``2.14 +- scale`` N on
        every task). True: the physical action range. The offset and the limit are always
        those of the env the transform is built for, its nominal model with its payload,
        as the classical agents take their hover trim (:func:`rov_gym.dynamics.hover_trim`),
        and a loaded agent is rebuilt for each env it is scored on
        (:meth:`rov_gym.train.agent_io.LearnedAgent.for_env`): on ``heavy-payload`` the
        action 0 asks for the 71.5 N upwards (-71.5 N) that hold the vehicle, and the box
        spans ``trim +- scale`` N, clipped to the env's ``+-limit``. The recorded numbers are
        then those of the training env, for reference only.
    """

    name = "TrimAction"

    def __init__(self, scale: float = 20.0, trim: Sequence[float] | None = None,
                 limit: float | None = None, pitch_scale: float | None = None,
                 from_env: bool = False, config: Any = None) -> None:  # fmt: skip
        self.scale = check_range("TrimAction scale", scale, low=0.0, low_inclusive=False,
                                 high=1e4, unit="N")  # fmt: skip
        if pitch_scale is not None:
            pitch_scale = check_range("TrimAction pitch_scale", pitch_scale, low=0.0,
                                      low_inclusive=False, high=1e4, unit="N")  # fmt: skip
        self.from_env = _flag("TrimAction from_env", from_env)
        if config is not None and self.from_env:
            if trim is not None and limit is not None:  # recorded: checked as data, unused
                self._checked(trim, _limit("TrimAction", limit), config)
            trim, limit = active_trim(config), float(config.vehicle.thrust_limit)
        elif config is not None:
            trim = active_trim(config) if trim is None else trim
            limit = float(config.vehicle.thrust_limit) if limit is None else limit
        if trim is None or limit is None:
            raise ParameterError(
                "TrimAction needs trim and limit, or an env config to take them from"
            )
        self.limit = _limit("TrimAction", limit)
        self.trim = self._checked(trim, self.limit, config)
        self.pitch_scale = pitch_scale
        if self.pitch_scale is not None and self.trim.size != 2:
            raise ParameterError("TrimAction pitch_scale needs two active thrusters (T3, T4)")

    @staticmethod
    def _checked(trim: Any, limit: float, config: Any) -> np.ndarray:
        """``trim`` as an array, one thrust (N) per active thruster within ``+-limit``."""
        size = len(trim) if isinstance(trim, (list, tuple, np.ndarray)) else -1
        if size not in N_ACT_CHOICES or (config is not None and size != config.n_act):
            want = "2 or 4" if config is None else str(config.n_act)
            raise ParameterError(
                f"TrimAction trim must hold one thrust (N) per active thruster of the env it "
                f"wraps ({want} numbers), got {trim!r}"
            )
        return check_array("TrimAction trim", trim, (size,), low=-limit, high=limit,
                           unit="N (within +-limit)")  # fmt: skip

    def kwargs(self) -> dict:
        out = {"scale": self.scale, "trim": self.trim.tolist(), "limit": self.limit}
        if self.pitch_scale is not None:
            out["pitch_scale"] = self.pitch_scale
        if self.from_env:
            out["from_env"] = True
        return out

    def action(self, action: np.ndarray) -> np.ndarray:
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        if self.pitch_scale is None:
            thrust = self.trim + self.scale * a
        else:
            common, diff = self.scale * a[..., :1], self.pitch_scale * a[..., 1:2]
            thrust = self.trim + np.concatenate([common + diff, common - diff], axis=-1)
        return np.clip(thrust / self.limit, -1.0, 1.0).astype(np.float32)

    def observation(self, obs: np.ndarray) -> np.ndarray:
        out = np.array(obs, dtype=np.float32, copy=True)
        n = self.trim.size
        about = out[..., O.last_action(n)].astype(np.float64) * self.limit - self.trim
        if self.pitch_scale is None:
            out[..., O.last_action(n)] = about / self.scale
        else:
            common = (about[..., 0] + about[..., 1]) / (2.0 * self.scale)
            diff = (about[..., 0] - about[..., 1]) / (2.0 * self.pitch_scale)
            out[..., O.last_action(n)] = np.stack([common, diff], axis=-1)
        return out


class RelativeObservation(Transform):
    """The observation as errors and increments (module docstring); ``n_act`` action entries."""

    name = "RelativeObservation"

    def __init__(self, n_act: int | None = None, config: Any = None) -> None:
        n_act = config.n_act if n_act is None and config is not None else n_act
        if n_act is None:
            raise ParameterError("RelativeObservation needs n_act (2 or 4), or an env config")
        self.n_act = _n_act("RelativeObservation", n_act, config)

    def kwargs(self) -> dict:
        return {"n_act": self.n_act}

    def observation_size(self, size: int) -> int:
        preview = size - O.N_INSTRUMENTS - self.n_act  # reference now and the preview
        return 6 + self.n_act + (preview - 1)

    def observation(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        ref = obs[..., O.preview(self.n_act)]
        parts = [
            obs[..., O.DEPTH : O.DEPTH + 1] - ref[..., :1],
            obs[..., O.ROLL : O.PITCH + 1],
            obs[..., O.W : O.W + 1],
            obs[..., O.P : O.Q + 1],
            obs[..., O.last_action(self.n_act)],
            ref[..., 1:] - ref[..., :1],
        ]
        return np.concatenate(parts, axis=-1).astype(np.float32)


class DiscountedTermination(Transform):
    """The termination charge discounted as the learner discounts (module docstring).

    The env charges ``depth_weight`` for each of the episode's *own* remaining steps,
    ``n - k`` after leaving at step ``k`` of an episode of ``n`` steps. With ``from_env``
    the transform knows each episode's ``n``: ``round(episode_duration / dt)`` for the
    episode's control period ``dt``, which :meth:`set_loop` gives it at each episode start
    (read before the episode's first step: the autoreset of a finished episode draws the
    next one's period in the same step); without it every episode is taken to have
    ``n_steps`` steps, which a randomized control period breaks (leaving the pool at step
    50 of a 240-step episode would be charged for 550 remaining steps and the correction
    would pay 26,000 for it), so that combination is refused.

    Parameters
    ----------
    gamma:
        The learner's discount per step (``rov-train`` sets it to the algorithm's).
    depth_weight, n_steps:
        The env's depth weight (per m^2) and its (nominal) episode length; from the config.
    episode_duration:
        The episode's duration (s); from the config.
    from_env:
        Each episode's own length (above); the recorded numbers are then the training
        env's, and a loaded agent takes the scoring env's.
    """

    name = "DiscountedTermination"

    def __init__(self, gamma: float = 0.99, depth_weight: float | None = None,
                 n_steps: int | None = None, episode_duration: float | None = None,
                 from_env: bool = False, config: Any = None) -> None:  # fmt: skip
        gamma = check_range("DiscountedTermination gamma", gamma, low=0.0, high=1.0,
                            low_inclusive=False, high_inclusive=False)  # fmt: skip
        self.from_env = _flag("DiscountedTermination from_env", from_env)
        if config is not None:
            loop = getattr(config, "randomize_loop", None) or {}
            if "control_period" in loop and not self.from_env:
                # the env charges depth_weight for each of the episode's own remaining steps,
                # fewer at a longer period: the correction below would pay the difference
                raise ValueError(
                    "DiscountedTermination assumes every episode has n_steps steps, which "
                    "randomize_loop['control_period'] breaks (it would reward leaving the "
                    "pool in the longer-period episodes); give it from_env: true (each "
                    "episode's own length), randomize only actuation_delay, or train without "
                    "DiscountedTermination"
                )
            if self.from_env:
                depth_weight, n_steps = config.depth_weight, config.n_steps
                episode_duration = config.episode_duration
            depth_weight = config.depth_weight if depth_weight is None else depth_weight
            n_steps = config.n_steps if n_steps is None else n_steps
            if episode_duration is None:
                episode_duration = config.episode_duration
        if depth_weight is None or n_steps is None:
            raise ParameterError(
                "DiscountedTermination needs depth_weight and n_steps, or a config"
            )
        if self.from_env and episode_duration is None:
            raise ParameterError("DiscountedTermination from_env needs episode_duration (s)")
        self.gamma = gamma
        # the env's own bounds: the charge, depth_weight * n_steps, stays finite
        self.depth_weight = check_range("DiscountedTermination depth_weight", depth_weight,
                                        low=0.0, high=MAX_WEIGHT, unit="m^-2")  # fmt: skip
        self.n_steps = check_int("DiscountedTermination n_steps", n_steps, low=1, high=MAX_STEPS)
        self.episode_duration = None
        if episode_duration is not None:
            self.episode_duration = check_range(
                "DiscountedTermination episode_duration", episode_duration, low=0.0,
                low_inclusive=False, high=1e7, unit="s",
            )  # fmt: skip
        #: each episode's own step count (from set_loop), or None: n_steps
        self._episode_steps: np.ndarray | None = None

    def kwargs(self) -> dict:
        out = {"gamma": self.gamma, "depth_weight": self.depth_weight, "n_steps": self.n_steps}
        if self.from_env:
            out |= {"episode_duration": self.episode_duration, "from_env": True}
        return out

    def set_loop(self, control_period: Any, delay_steps: Any) -> None:
        if not self.from_env:
            return
        dt = np.asarray(control_period, dtype=np.float64)
        steps = [episode_steps(self.episode_duration, float(x)) for x in dt.reshape(-1)]
        self._episode_steps = np.asarray(steps, dtype=np.int64).reshape(dt.shape)

    def reward(self, reward: np.ndarray, terminated: np.ndarray, step: np.ndarray) -> np.ndarray:
        r = np.array(reward, dtype=np.float64, copy=True)
        term = np.asarray(terminated, dtype=bool)
        if term.any():
            n = self.n_steps if self._episode_steps is None else self._episode_steps
            remaining = np.maximum(n - np.asarray(step, dtype=np.int64), 0)
            charged = self.depth_weight * remaining
            discounted = self.depth_weight * (1.0 - self.gamma**remaining) / (1.0 - self.gamma)
            r = np.where(term, r + charged - discounted, r)
        return r


class RewardScale(Transform):
    """The reward divided by ``scale``."""

    name = "RewardScale"

    def __init__(self, scale: float = 1.0, config: Any = None) -> None:
        # a reward of the env is at most about 1e12 in size (weights <= 1e6): divided by at
        # least 1e-6 it stays finite
        self.scale = check_range("RewardScale scale", scale, low=1e-6, high=1e12)

    def kwargs(self) -> dict:
        return {"scale": self.scale}

    def reward(self, reward: np.ndarray, terminated: np.ndarray, step: np.ndarray) -> np.ndarray:
        return np.asarray(reward, dtype=np.float64) / self.scale


class ActionRate(Transform):
    """A charge of ``weight`` per squared newton of step-to-step thrust change.

    Remembers the last action of the observations it sees (the env's own, so it must come
    first in a list of wrappers) and charges the next action against it. Stateful, per
    batch: one instance follows one env or one ``VecEnv`` (after an autoreset the reset
    observation's last action is the reference, as it is for the env).

    Parameters
    ----------
    weight:
        Reward charged per N^2 of change, summed over the active thrusters (default 0.01,
        the env's ``thrust_weight``).
    n_act, limit:
        The number of active thrusters and the thrust limit (N); taken from ``config``.
    """

    name = "ActionRate"

    def __init__(self, weight: float = 0.01, n_act: int | None = None,
                 limit: float | None = None, config: Any = None) -> None:  # fmt: skip
        weight = check_range("ActionRate weight", weight, low=0.0, high=MAX_WEIGHT,
                             unit="per N^2")  # fmt: skip
        if config is not None:
            n_act = config.n_act if n_act is None else n_act
            limit = float(config.vehicle.thrust_limit) if limit is None else limit
        if n_act is None or limit is None:
            raise ParameterError("ActionRate needs n_act (2 or 4) and limit, or an env config")
        self.weight, self.n_act = weight, _n_act("ActionRate", n_act, config)
        self.limit = _limit("ActionRate", limit)
        worst = self.weight * self.n_act * (2.0 * self.limit) ** 2  # every command end to end
        if worst > MAX_CHARGE:
            raise ParameterError(
                f"ActionRate weight * n_act * (2 limit)^2 = {worst:.3g} must be at most "
                f"{MAX_CHARGE:g}, so that the charge stays finite (weight {weight!r}, "
                f"limit {limit!r} N)"
            )
        self._last: np.ndarray | None = None
        self._charge: np.ndarray | None = None

    def kwargs(self) -> dict:
        return {"weight": self.weight, "n_act": self.n_act, "limit": self.limit}

    def observation(self, obs: np.ndarray) -> np.ndarray:
        self._last = np.array(obs[..., O.last_action(self.n_act)], dtype=np.float64)
        return obs

    def action(self, action: np.ndarray) -> np.ndarray:
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        if self._last is not None and self._last.shape == a.shape:
            self._charge = self.weight * np.sum(((a - self._last) * self.limit) ** 2, axis=-1)
        else:
            self._charge = None
        return action

    def reward(self, reward: np.ndarray, terminated: np.ndarray, step: np.ndarray) -> np.ndarray:
        r = np.asarray(reward, dtype=np.float64)
        if self._charge is None:
            return r
        charge, self._charge = self._charge, None
        return r - charge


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
