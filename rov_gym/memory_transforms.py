"""Memory transforms: what the MPC knows and a one-observation policy does not.

The thrust the past commands are still producing (:class:`ThrustLagEstimate`), the
accumulated tracking error (:class:`ErrorIntegral`) and a window of past observations
(:class:`HistoryWindow`). They are named in ``env_wrapper`` like every transform of
:mod:`rov_gym.wrappers`, which registers them and re-exports them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.transform import Transform, active_trim, per_episode


# What the MPC knows and a one-observation policy does not: the thrust its past commands
# are still producing, and (for offset-free MPC) the accumulated tracking error. These
# transforms append such entries to the observation. They remember across steps, so a
# pipeline that holds one is reset at every episode start (Pipeline.reset; Wrapped,
# vec_wrapped and the loaded agents do it), and they come after every transform that
# changes the observation's layout (they append to what those produce).
def _positive(label: str, value: Any, high: float, unit: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not (math.isfinite(value) and 0.0 < value <= high)
    ):
        raise ValueError(f"{label} must be a finite number in (0, {high:g}] {unit}, got {value!r}")
    return float(value)


def _non_negative(label: str, value: Any, high: float, unit: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not (math.isfinite(value) and 0.0 <= value <= high)
    ):
        raise ValueError(f"{label} must be a finite number in [0, {high:g}] {unit}, got {value!r}")
    return float(value)


def _flag(label: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{label} must be true or false, got {value!r}")
    return bool(value)


def _lag_decay(dt: float, time_constant: float) -> float:
    """The first-order lag's decay over one period ``dt`` (s): ``exp(-dt / t_T)``."""
    return math.exp(-dt / time_constant) if time_constant > 0 else 0.0


def _per_episode(values: np.ndarray | None, default: float, state: np.ndarray) -> Any:
    """Each episode's value of a batch (``values``, from ``set_loop``) where it fits the
    state's batch, else the recorded ``default``."""
    if values is None:
        return default
    batch = state.shape[:-1]
    if values.shape[:-1] == batch:
        return values
    if values.size == 1:
        return float(values.reshape(-1)[0])
    return default


def _active_count(label: str, n_act: Any) -> int:
    if isinstance(n_act, bool) or n_act not in (2, 4):
        raise ValueError(f"{label} needs n_act 2 or 4 (or an env config), got {n_act!r}")
    return int(n_act)


class MemoryTransform(Transform):
    """A transform that appends entries computed from the episode so far.

    Subclasses define :attr:`n_extra` (entries appended), :meth:`_initial` (the state at
    an episode start, for a batch shape) and :meth:`_advance` (the next state and the
    appended entries from the state, the env's own observation ``raw`` and the observation
    as the transforms before this one made it, ``obs``). The state has one row per
    episode of a batch (a single episode: no batch axis).
    """

    #: Read by :class:`Pipeline`: the transform appends to ``obs`` and reads ``raw`` too.
    appends = True
    n_extra = 0
    #: Dimensions of one episode's state.
    _state_ndim = 1

    def __init__(self) -> None:
        self._state: np.ndarray | None = None

    def observation_size(self, size: int) -> int:
        return size + self.n_extra

    def _initial(self, batch: tuple) -> np.ndarray:
        raise NotImplementedError

    def _advance(self, state: np.ndarray, raw: np.ndarray, obs: np.ndarray) -> tuple:
        raise NotImplementedError

    def _current(self, raw: np.ndarray) -> np.ndarray:
        batch = raw.shape[:-1]
        if self._state is None or self._state.shape[: len(batch)] != batch:
            self._state = self._initial(batch)  # a new batch shape: new episodes
        return self._state

    def reset(self, mask: Any = None) -> None:
        """Episode start for all episodes (``mask`` None) or those where ``mask`` is True."""
        if mask is None or self._state is None or self._state.ndim == self._state_ndim:
            self._state = None
            return
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != self._state.shape[:1]:
            self._state = None
            return
        self._state[mask] = self._initial((int(mask.sum()),))

    def _prepare(self, obs: np.ndarray) -> None:
        """Called with each observation before the state is used (sizes known late)."""

    def append(self, raw: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """``obs`` with this step's entries appended; the state moves one step."""
        raw = np.asarray(raw, dtype=np.float64)
        self._prepare(obs)
        self._state, extra = self._advance(self._current(raw), raw, obs)
        return np.concatenate([np.asarray(obs, np.float32), extra.astype(np.float32)], axis=-1)

    def peek(self, raw: np.ndarray, obs: np.ndarray, index: int) -> np.ndarray:
        """``append`` for episode ``index`` of the batch alone, without moving the state
        (a finished episode's last observation, before its row is reset)."""
        raw = np.asarray(raw, dtype=np.float64)
        self._prepare(obs)
        if self._state is not None and self._state.ndim > self._state_ndim:
            state = self._state[index]
        else:
            state = self._initial(())
        _, extra = self._advance(state.copy(), raw, obs)
        return np.concatenate([np.asarray(obs, np.float32), extra.astype(np.float32)], axis=-1)


class ThrustLagEstimate(MemoryTransform):
    """The thrust each active thruster is producing, as the MPC estimates it.

    The env's thrusters follow their commands with a first-order lag of time constant
    ``t_T`` (:attr:`rov_gym.vehicle.VehicleParams.thruster_time_constant`, 0.1 s), which
    the observation does not show. The MPC (:mod:`rov_gym.baselines.mpc`) rebuilds the
    produced thrust from its past commands with the exact discrete lag over one control
    period ``dt``,

    ``T_hat(k) = d T_hat(k-1) + (1 - d) u(k-1)``,  ``d = exp(-dt / t_T)``,

    from ``T_hat = 0`` at the episode start (the env starts with zero thrust), ``u(k-1)``
    the previous command the observation carries (N). This appends
    ``(T_hat - T_trim) / scale`` for each active thruster (newtons about the hover trim per
    ``scale`` newtons), the same estimate the MPC's model starts from.

    Parameters
    ----------
    scale:
        Newtons per unit of the appended entries (default 10 N).
    decay:
        ``d`` above, in [0, 1); from the env config's control period and time constant.
    trim, limit:
        The active thrusters' trim (N) and the thrust limit (N); from the config.
    time_constant:
        The thrusters' ``t_T`` (s); from the config (recorded with ``from_env``).
    from_env:
        False (default): the recorded numbers as recorded. True: the trim, limit and time
        constant of the env the transform is built for (its nominal model and payload,
        as ``TrimAction(from_env=True)``), and ``d`` from each episode's own control period
        (:meth:`set_loop`), not the nominal one.
    """

    name = "ThrustLagEstimate"

    def __init__(self, scale: float = 10.0, decay: float | None = None,
                 trim: Sequence[float] | None = None, limit: float | None = None,
                 time_constant: float | None = None, from_env: bool = False,
                 config: Any = None) -> None:  # fmt: skip
        super().__init__()
        self.scale = _positive("ThrustLagEstimate scale", scale, 1e4, "N")
        self.from_env = _flag("ThrustLagEstimate from_env", from_env)
        if config is not None and self.from_env:
            decay = trim = limit = None
            time_constant = float(config.vehicle.thruster_time_constant)
        if config is not None:
            tc, dt = config.vehicle.thruster_time_constant, config.control_period
            decay = _lag_decay(dt, tc) if decay is None else decay
            trim = active_trim(config) if trim is None else trim
            limit = float(config.vehicle.thrust_limit) if limit is None else limit
        if decay is None or trim is None or limit is None:
            raise ValueError("ThrustLagEstimate needs decay, trim and limit, or an env config")
        if isinstance(decay, bool) or not isinstance(decay, (int, float)) or not 0 <= decay < 1:
            raise ValueError(f"ThrustLagEstimate decay must be a number in [0, 1), got {decay!r}")
        trim_arr = np.asarray(trim, dtype=np.float64)
        if trim_arr.shape not in ((2,), (4,)) or not np.isfinite(trim_arr).all():
            raise ValueError(
                f"ThrustLagEstimate trim must be 2 or 4 finite thrusts (N), got {trim!r}"
            )
        self.decay, self.trim = float(decay), trim_arr
        self.limit = _positive("ThrustLagEstimate limit", limit, 1e6, "N")
        self.time_constant = None
        if time_constant is not None:
            self.time_constant = _non_negative("ThrustLagEstimate time_constant",
                                               time_constant, 1e3, "s")  # fmt: skip
        if self.from_env and self.time_constant is None:
            raise ValueError("ThrustLagEstimate from_env needs time_constant (s) or a config")
        self.n_extra = self.trim.size
        #: each episode's decay (from set_loop), or None: decay
        self._decays: np.ndarray | None = None

    def kwargs(self) -> dict:
        out = {"scale": self.scale, "decay": self.decay, "trim": self.trim.tolist(),
               "limit": self.limit}  # fmt: skip
        if self.from_env:
            out |= {"time_constant": self.time_constant, "from_env": True}
        return out

    def set_loop(self, control_period: Any, delay_steps: Any) -> None:
        if self.from_env:
            decays = per_episode(control_period, lambda dt: _lag_decay(dt, self.time_constant))
            self._decays = decays.reshape(decays.shape + (1,))

    def _initial(self, batch: tuple) -> np.ndarray:
        return np.zeros(batch + (self.trim.size,))

    def _advance(self, state: np.ndarray, raw: np.ndarray, obs: np.ndarray) -> tuple:
        command = raw[..., O.last_action(self.trim.size)] * self.limit
        d = _per_episode(self._decays, self.decay, state)
        new = d * state + (1.0 - d) * command
        return new, (new - self.trim) / self.scale


class ErrorIntegral(MemoryTransform):
    """The integral of the depth error over the episode, as an integral controller keeps it.

    ``I(k) = clip(I(k-1) + dt (z_hat(k) - z_ref(k)), -bound, bound)`` from ``I = 0`` at the
    episode start, with the depth estimate ``z_hat`` and the reference ``z_ref`` of the
    observation (m) and the control period ``dt`` (s); ``I / scale`` is appended (m s per
    ``scale`` m s). With it a policy can learn what the PID's integral and offset-free MPC's
    disturbance estimate do: cancel a constant offset (a buoyancy error, a vertical
    current) that a memoryless law leaves as a steady error. The clip is an anti-windup.

    Parameters
    ----------
    bound:
        Clip of the integral (m s), default 5 m s (a 1 m error held for 5 s).
    scale:
        Units of the appended entry (m s), default 1 m s.
    dt, n_act:
        The control period (s) and the number of actions; from the config.
    from_env:
        False (default): ``dt`` as recorded. True: ``dt`` is each episode's own control
        period (:meth:`set_loop`; the env's nominal one until an episode says otherwise).
    """

    name = "ErrorIntegral"
    n_extra = 1

    def __init__(self, bound: float = 5.0, scale: float = 1.0, dt: float | None = None,
                 n_act: int | None = None, from_env: bool = False,
                 config: Any = None) -> None:  # fmt: skip
        super().__init__()
        self.bound = _positive("ErrorIntegral bound", bound, 1e6, "m s")
        self.scale = _positive("ErrorIntegral scale", scale, 1e6, "m s")
        self.from_env = _flag("ErrorIntegral from_env", from_env)
        self._dts: np.ndarray | None = None
        if config is not None:
            dt = config.control_period if dt is None or self.from_env else dt
            n_act = config.n_act if n_act is None else n_act
        if dt is None:
            raise ValueError("ErrorIntegral needs dt (the control period, s) or an env config")
        self.dt = _positive("ErrorIntegral dt", dt, 3600.0, "s")
        self.n_act = _active_count("ErrorIntegral", n_act)

    def kwargs(self) -> dict:
        out = {"bound": self.bound, "scale": self.scale, "dt": self.dt, "n_act": self.n_act}
        if self.from_env:
            out["from_env"] = True
        return out

    def set_loop(self, control_period: Any, delay_steps: Any) -> None:
        if self.from_env:
            dt = np.asarray(control_period, dtype=np.float64)
            self._dts = dt.reshape(dt.shape + (1,)).copy()

    def _initial(self, batch: tuple) -> np.ndarray:
        return np.zeros(batch + (1,))

    def _advance(self, state: np.ndarray, raw: np.ndarray, obs: np.ndarray) -> tuple:
        error = raw[..., O.DEPTH : O.DEPTH + 1] - raw[..., O.reference_now(self.n_act)][..., None]
        dt = _per_episode(self._dts, self.dt, state)
        new = np.clip(state + dt * error, -self.bound, self.bound)
        return new, new / self.scale


class ConditionObservation(MemoryTransform):
    """Entries that state the episode's conditions, appended (the loop, the task): they
    depend on no step of the episode, so there is nothing to remember or forget.
    Subclasses define :meth:`_entries` (the entries for a batch shape, or one episode of
    it)."""

    #: conditions of the env a loaded agent acts on: it is rebuilt for each env
    from_env = True

    def reset(self, mask: Any = None) -> None:
        """Nothing to forget: the entries are the episode's conditions."""

    def _initial(self, batch: tuple) -> np.ndarray:
        return np.zeros(batch + (0,))

    def _entries(self, batch: tuple, index: int | None = None) -> np.ndarray:
        raise NotImplementedError

    def append(self, raw: np.ndarray, obs: np.ndarray) -> np.ndarray:
        extra = self._entries(np.shape(raw)[:-1])
        return np.concatenate([np.asarray(obs, np.float32), extra.astype(np.float32)], axis=-1)

    def peek(self, raw: np.ndarray, obs: np.ndarray, index: int) -> np.ndarray:
        extra = self._entries(np.shape(raw)[:-1], index)
        return np.concatenate([np.asarray(obs, np.float32), extra.astype(np.float32)], axis=-1)


class LoopObservation(ConditionObservation):
    """The episode's control loop, appended: its period ``dt`` (s) and actuation delay
    (s, whole periods), as ``dt / period_scale`` and ``delay / delay_scale``.

    With the loop drawn per episode (the env's ``randomize_loop``) a policy that does not
    see it cannot tell a 10 Hz loop from a 4 Hz one and must be one law for both; with it
    the policy can be a law per loop. Each episode's loop comes from :meth:`set_loop`
    (the wrappers read it from the env at every reset, before the first step); a loaded
    agent scored on a fixed loop takes the scoring env's ``control_period`` and
    ``actuation_delay`` (what a classical agent is built with).

    Parameters
    ----------
    period_scale, delay_scale:
        Seconds per unit of the appended entries (default 0.1 s each).
    control_period, delay:
        The env's nominal period and delay (s); from the config (the env this is built for).
    """

    name = "LoopObservation"
    n_extra = 2

    def __init__(self, period_scale: float = 0.1, delay_scale: float = 0.1,
                 control_period: float | None = None, delay: float | None = None,
                 config: Any = None) -> None:  # fmt: skip
        super().__init__()
        self.period_scale = _positive("LoopObservation period_scale", period_scale, 1e3, "s")
        self.delay_scale = _positive("LoopObservation delay_scale", delay_scale, 1e3, "s")
        if config is not None:
            control_period = float(config.control_period)
            delay = float(config.delay_steps) * float(config.control_period)
        if control_period is None or delay is None:
            raise ValueError("LoopObservation needs control_period and delay (s), or a config")
        self.control_period = _positive("LoopObservation control_period", control_period,
                                        3600.0, "s")  # fmt: skip
        self.delay = _non_negative("LoopObservation delay", delay, 3600.0, "s")
        self._loop: np.ndarray | None = None  # (..., 2): period and delay (s) per episode

    def kwargs(self) -> dict:
        return {"period_scale": self.period_scale, "delay_scale": self.delay_scale,
                "control_period": self.control_period, "delay": self.delay}  # fmt: skip

    def set_loop(self, control_period: Any, delay_steps: Any) -> None:
        dt = np.asarray(control_period, dtype=np.float64)
        delay = np.broadcast_to(np.asarray(delay_steps, dtype=np.float64), dt.shape) * dt
        self._loop = np.stack([dt, delay], axis=-1)

    def _entries(self, batch: tuple, index: int | None = None) -> np.ndarray:
        loop = np.array([self.control_period, self.delay])
        if self._loop is not None:
            held = self._loop if index is None or self._loop.ndim == 1 else self._loop[index]
            if held.shape[:-1] == batch or held.ndim == 1:
                loop = held
        loop = np.broadcast_to(loop, batch + (2,))
        return loop / np.array([self.period_scale, self.delay_scale])


class TaskObservation(ConditionObservation):
    """What the task asks of this vehicle, appended: the hover trim of its active
    thrusters as a fraction of the thrust limit (mean over them; negative upwards, as the
    thrusts) and ``log10(thrust_weight / 0.01)`` (0 for the default weighting, -1 for the
    heavy vehicle's tenth).

    A learner trained on a mixture of vehicles (``rov-train --mix``) cannot otherwise tell
    the 2 N trim of the standard vehicle from the 71 N of the heavy one behind
    ``TrimAction(from_env=True)``, nor which thrust weight its reward carries; the
    classical agents are built with both (the nominal model with its payload, and
    ``mpc-task`` the task weights). Use it only where both vary in training: observation
    normalization turns an entry that was constant in training into a large number
    elsewhere.

    Parameters
    ----------
    trim_fraction, thrust_weight:
        The vehicle's trim fraction and the task's thrust weight (1/N^2); from the config
        (the env this is built for: a loaded agent is rebuilt for each env it acts on).
    """

    name = "TaskObservation"
    n_extra = 2

    def __init__(self, trim_fraction: float | None = None, thrust_weight: float | None = None,
                 config: Any = None) -> None:  # fmt: skip
        super().__init__()
        if config is not None:
            trim_fraction = float(np.mean(active_trim(config))) / float(
                config.vehicle.thrust_limit)  # fmt: skip
            thrust_weight = float(config.thrust_weight)
        if trim_fraction is None or thrust_weight is None:
            raise ValueError("TaskObservation needs trim_fraction and thrust_weight, or a config")
        if not np.isfinite(trim_fraction) or abs(float(trim_fraction)) > 1.0:
            raise ValueError(f"TaskObservation trim_fraction must lie in [-1, 1], got "
                             f"{trim_fraction!r}")  # fmt: skip
        self.trim_fraction = float(trim_fraction)
        self.thrust_weight = _positive("TaskObservation thrust_weight", thrust_weight, 1e6,
                                       "per N^2")  # fmt: skip

    def kwargs(self) -> dict:
        return {"trim_fraction": self.trim_fraction, "thrust_weight": self.thrust_weight}

    def _entries(self, batch: tuple, index: int | None = None) -> np.ndarray:
        task = np.array([self.trim_fraction, np.log10(self.thrust_weight / 0.01)])
        return np.broadcast_to(task, batch + (2,))


class HistoryWindow(MemoryTransform):
    """The previous ``horizon`` observations, appended (RL Zoo's ``HistoryWrapper`` shape).

    RL Zoo's ``HistoryWrapper(env, horizon)`` makes the observation the last ``horizon``
    observations and actions, zeros before the episode start. Here the observation
    already carries the previous action, and the current frame is already there, so this
    appends the ``horizon`` frames before it, oldest first: the first ``size`` entries of
    the observation as the transforms before this one made it (``None``: all of them;
    after ``RelativeObservation``, ``size = 6 + n_act`` keeps the errors, attitude, rates
    and previous actions and leaves out the preview, whose past is the reference's).
    Zeros stand for the frames before the episode start.

    Parameters
    ----------
    horizon:
        Frames kept, 1-64 (default 4: 0.4 s at 10 Hz).
    size:
        Entries of each frame (from the front), at least 1; ``None``: the whole observation.
    """

    name = "HistoryWindow"
    _state_ndim = 2

    def __init__(self, horizon: int = 4, size: int | None = None, config: Any = None) -> None:
        super().__init__()
        if isinstance(horizon, bool) or not isinstance(horizon, int) or not 1 <= horizon <= 64:
            raise ValueError(
                f"HistoryWindow horizon must be an integer in [1, 64], got {horizon!r}"
            )
        if size is not None and (isinstance(size, bool) or not isinstance(size, int)
                                 or not 1 <= size <= 4096):  # fmt: skip
            raise ValueError(
                f"HistoryWindow size must be None or an integer in [1, 4096], got {size!r}"
            )
        self.horizon, self.size = horizon, size
        self._frame: int | None = size

    def kwargs(self) -> dict:
        return {"horizon": self.horizon, "size": self.size}

    def observation_size(self, size: int) -> int:
        if self.size is not None and self.size > size:
            raise ValueError(f"HistoryWindow size {self.size} exceeds the observation's {size}")
        self._frame = size if self.size is None else self.size
        self.n_extra = self.horizon * self._frame
        return size + self.n_extra

    def _prepare(self, obs: np.ndarray) -> None:
        if self._frame is None:
            self.observation_size(np.shape(obs)[-1])

    def _initial(self, batch: tuple) -> np.ndarray:
        if self._frame is None:
            raise ValueError("HistoryWindow with size None needs the observation size first")
        return np.zeros(batch + (self.horizon, self._frame))

    def _advance(self, state: np.ndarray, raw: np.ndarray, obs: np.ndarray) -> tuple:
        frame = np.asarray(obs, dtype=np.float64)[..., : self._frame]
        if frame.shape[-1] != self._frame:
            raise ValueError(f"HistoryWindow expected frames of {self._frame}, got {frame.shape}")
        extra = state.reshape(state.shape[:-2] + (-1,))
        new = np.concatenate([state[..., 1:, :], frame[..., None, :]], axis=-2)
        return new, extra


def check_memory_order(transforms: Sequence[Transform]) -> None:
    """Memory transforms append entries: no transform of ``transforms`` (a pipeline's, in
    order) that reads the env's layout (``TrimAction``, ``RelativeObservation``,
    ``ActionRate``) may come after one."""
    seen = None
    for t in transforms:
        if getattr(t, "keeps_layout", False):  # reads the env's observation, appends nothing
            continue
        if getattr(t, "appends", False):
            seen = seen or t.name
        elif seen and t.name in ("TrimAction", "RelativeObservation", "ActionRate"):
            raise ValueError(f"{t.name} must come before {seen} in the wrappers (memory last)")
