"""The transforms a learner trains through: actions, observations and rewards.

Each is a small transform of plain numbers (:class:`~rov_gym.transform.Transform`, its
parameters JSON); :mod:`rov_gym.wrappers` applies them (as a Gymnasium wrapper, on a
``VecEnv``, inside a trained agent) and :mod:`rov_gym.memory_transforms` holds the ones that
remember across steps. The leaderboard scores every agent on the unwrapped env, by its task
cost: these change only what a *learner* sees during training.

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

from collections.abc import Sequence
from typing import Any

import numpy as np

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.config import MAX_STEPS, episode_steps
from rov_gym.errors import ParameterError, check_array, check_int, check_range
from rov_gym.transform import Transform, active_trim, per_episode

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
        self._episode_steps = per_episode(
            control_period, lambda dt: episode_steps(self.episode_duration, dt), np.int64
        )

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
