"""The paper's baseline: PD on depth, with its separate PI pitch loop added to T3 and T4.

Depth law (deviation form about the hover trim ``tau0``, the paper's ``u = tau - tau0``):

.. math::  Z = Z_0 + K_p\\, e_k + K_d\\, \\dot e_k, \\qquad e_k = z_{ref,k} - \\hat z_k,

where ``Z_0`` is the heave force that cancels the nominal net buoyancy and
``\\dot e_k`` is, by default, the backward difference ``(e_k - e_{k-1}) / dt`` of
the measured error (a PD on the depth sensor, as a PD without a velocity sensor is
built; ``derivative="velocity"`` uses the reference rate from the preview and the
measured heave rate instead). The heave force is split over T3 and T4 so that it
makes no pitch moment (:func:`~rov_gym.baselines.linearize.heave_allocation`).

Pitch (paper, Sec. V): "A PI controller was implemented to eliminate a small
inclination in the Pitch ... its output was added to the thruster forces T3 and
T4." Here ``M = K_p^\\theta (0 - \\hat\\theta) + K_i^\\theta \\int (0 - \\hat\\theta) dt``,
split over T3 and T4 with no heave force, its output limited to ``pitch_limit``
N per thruster with conditional integration (no wind-up).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.baselines.base import AgentStats, EnvConfig, ThrustAgent, starts_episode
from rov_gym.baselines.linearize import heave_allocation, pitch_allocation, trim_thrust
from rov_gym.baselines.settings import (  # noqa: F401  (re-exported: the PD's defaults)
    DEFAULT_KD,
    DEFAULT_KP,
    DEFAULT_PITCH_KI,
    DEFAULT_PITCH_KP,
    DERIVATIVES,
    PDSettings,
)


def vertical_rate(obs: np.ndarray) -> float:
    """Earth-frame depth rate (m/s) from the observed attitude and body velocities (eq. 1)."""
    phi, theta = obs[O.ROLL], obs[O.PITCH]
    return -math.sin(theta) * obs[O.U] + math.cos(theta) * (
        math.sin(phi) * obs[O.V] + math.cos(phi) * obs[O.W]
    )


class PitchPI:
    """The paper's PI pitch loop, as thrust increments for T1..T4 (N)."""

    def __init__(
        self, config: EnvConfig, kp: float, ki: float, limit: float, setpoint: float = 0.0
    ) -> None:
        self.kp, self.ki, self.limit, self.setpoint = float(kp), float(ki), float(limit), setpoint
        self.dt = config.control_period
        self._split = np.zeros(4)
        self._split[[2, 3]] = pitch_allocation(config.vehicle)
        self._moment_limit = self.limit / float(np.max(np.abs(self._split)))
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def __call__(self, theta: float) -> np.ndarray:
        """Thrust increments (N) for the measured pitch ``theta`` (rad)."""
        e = self.setpoint - theta
        m = self.kp * e + self.ki * (self.integral + e * self.dt)
        if abs(m) < self._moment_limit:
            self.integral += e * self.dt  # integrate only while unsaturated (anti-wind-up)
        else:
            m = math.copysign(self._moment_limit, m)
        return m * self._split


class DepthPD:
    """The depth PD as a heave-force deviation from trim (N), with its per-episode memory."""

    def __init__(self, config: EnvConfig, kp: float, kd: float, derivative: str) -> None:
        if derivative not in DERIVATIVES:
            raise ValueError(f"derivative must be one of {DERIVATIVES}, got {derivative!r}")
        for name, v in (("kp", kp), ("kd", kd)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        self.kp, self.kd, self.derivative = float(kp), float(kd), derivative
        self.config = config
        self.dt = config.control_period
        self._previous_error: float | None = None

    def reset(self) -> None:
        self._previous_error = None

    def __call__(self, obs: np.ndarray, ref: np.ndarray) -> float:
        """Heave force deviation (N) for observation ``obs`` and reference ``ref`` (now, next...)."""
        e = ref[0] - obs[O.DEPTH]
        if self.derivative == "difference":
            de = 0.0 if self._previous_error is None else (e - self._previous_error) / self.dt
        else:
            de = (
                (ref[1] - ref[0]) / self.dt - vertical_rate(obs)
                if ref.size > 1
                else -vertical_rate(obs)
            )
        self._previous_error = e
        return self.kp * e + self.kd * de


class PDAgent(ThrustAgent):
    """PD depth control plus the PI pitch loop (the paper's baseline controller).

    Parameters
    ----------
    config:
        The task configuration or an env; its vehicle, control period, action mode and
        thrust limit are read at construction.
    settings:
        A :class:`~rov_gym.baselines.settings.PDSettings` (default: its defaults).
    **overrides:
        Its fields, replaced over ``settings``: ``kp``, ``kd`` (depth gains, N/m, N s/m;
        defaults: the paper-protocol calibration), ``derivative`` (``"difference"``, the
        backward difference of the measured error, or ``"velocity"``), ``pitch_kp``,
        ``pitch_ki`` (pitch PI gains, N m/rad, N m/(rad s); 0 and 0 switch the loop off) and
        ``pitch_limit`` (largest thrust, N, the pitch loop adds to a thruster).
    """

    name = "pd"
    settings_class: type[PDSettings] = PDSettings

    def __init__(self, config: Any, settings: PDSettings | None = None, **overrides: Any) -> None:
        self.config = EnvConfig.of(config)
        #: The settings in use (validated).
        self.settings = st = self.build_settings(settings, overrides)
        self.pd = DepthPD(self.config, st.kp, st.kd, st.derivative)
        self.pitch = PitchPI(self.config, st.pitch_kp, st.pitch_ki, st.pitch_limit)
        self.trim = trim_thrust(self.config.vehicle)
        self._heave = np.zeros(4)
        self._heave[[2, 3]] = heave_allocation(self.config.vehicle)
        self.stats = AgentStats()
        self.last_info: dict[str, Any] = {}

    def reset(self) -> None:
        """Forget the derivative's previous error and the pitch integral (episode start)."""
        self.pd.reset()
        self.pitch.reset()

    def thrust(self, obs: np.ndarray) -> np.ndarray:
        """Commanded thrusts T1..T4 (N) before clipping, for one validated observation."""
        ref = self.config.reference(obs, 1)
        thrust = self.trim + self._heave * self.pd(obs, ref) + self.pitch(obs[O.PITCH])
        self.last_info = {"thrust_command": thrust, "fallback": None}
        return thrust

    def batched(self, n: int) -> BatchedPD:
        """This controller for ``n`` episodes at once (:class:`BatchedPD`), memory cleared."""
        return BatchedPD(self, n)


class BatchedPD:
    """:class:`PDAgent` on ``n`` episodes at once: its per-episode memory as arrays.

    Row ``i`` of :meth:`predict_batch` is, bit for bit, the action a :class:`PDAgent`
    with the same gains gives episode ``i`` one observation at a time: every element
    goes through the scalar code's floating-point operations in the scalar code's
    order (float64 elementwise ``+ - * /``, ``abs``, ``copysign``, ``sin``, ``cos`` and
    ``clip`` give the IEEE results of the Python-float code; ``tests/test_rollout.py``
    checks it over whole episodes). The memory is the derivative's previous error and
    whether there is one, and the pitch integral, one entry per episode. The agent's
    ``stats`` and ``last_info`` are not updated; :attr:`last_thrust` holds the commands.

    Parameters
    ----------
    agent:
        The controller whose gains, allocation and trim are used (not changed).
    n:
        Number of episodes (rows of the observation batch), >= 1.
    """

    def __init__(self, agent: PDAgent, n: int) -> None:
        if int(n) < 1:
            raise ValueError(f"n must be >= 1, got {n!r}")
        self.n = int(n)
        self.config = agent.config
        pd, pitch = agent.pd, agent.pitch
        self.kp, self.kd, self.derivative, self.dt = pd.kp, pd.kd, pd.derivative, pd.dt
        self.pitch_kp, self.pitch_ki, self.pitch_dt = pitch.kp, pitch.ki, pitch.dt
        self.setpoint = pitch.setpoint
        self._moment_limit = pitch._moment_limit
        self._pitch_split = pitch._split.copy()
        self._trim = np.asarray(agent.trim, dtype=float).copy()
        self._heave = agent._heave.copy()
        self._active = list(self.config.active)
        self._ref = O.reference_now(self.config.n_act)  # column of the reference now
        self._next = self._ref + (1 if self.config.preview_steps >= 1 else 0)
        self._previous_error = np.zeros(self.n)
        self._has_previous = np.zeros(self.n, dtype=bool)
        self.integral = np.zeros(self.n)
        #: ``(n, 4)`` commanded thrusts (N) of the last :meth:`predict_batch`, before clipping
        #: (row ``i`` is ``PDAgent.last_info["thrust_command"]`` of episode ``i``).
        self.last_thrust = np.zeros((self.n, 4))

    def reset(self, mask: Any = None) -> None:
        """Clear the memory of the episodes where ``mask`` is True (default: all)."""
        m = slice(None) if mask is None else np.asarray(mask, dtype=bool).reshape(self.n)
        self._previous_error[m] = 0.0
        self._has_previous[m] = False
        self.integral[m] = 0.0

    def predict_batch(self, observations: np.ndarray, episode_start: Any = None) -> np.ndarray:
        """Actions for one observation per episode.

        Parameters
        ----------
        observations:
            ``(n, n_obs)`` array, row ``i`` episode ``i``'s observation.
        episode_start:
            ``(n,)`` booleans, True where an episode starts (its memory is cleared
            first, as :meth:`PDAgent.predict` does with ``episode_start``); a single
            bool applies to all; None: no episode starts.

        Returns
        -------
        ``(n, n_act)`` float32 normalized actions.

        Raises
        ------
        ValueError
            For a wrong shape or a non-finite observation.
        """
        obs = np.asarray(observations, dtype=np.float64)
        shape = (self.n, self.config.n_obs)
        if obs.shape != shape:
            raise ValueError(f"observations must have shape {shape}, got {obs.shape}")
        if not np.all(np.isfinite(obs)):
            raise ValueError("observations must be finite")
        if episode_start is not None:
            start = np.asarray(episode_start, dtype=bool)
            if start.ndim == 0:
                if starts_episode(start):
                    self.reset()
            else:
                self.reset(start)
        # DepthPD.__call__, elementwise
        r0, r1 = obs[:, self._ref], obs[:, self._next]
        e = r0 - obs[:, O.DEPTH]
        if self.derivative == "difference":
            de = np.where(self._has_previous, (e - self._previous_error) / self.dt, 0.0)
        else:
            phi, theta = obs[:, O.ROLL], obs[:, O.PITCH]
            rate = -np.sin(theta) * obs[:, O.U] + np.cos(theta) * (
                np.sin(phi) * obs[:, O.V] + np.cos(phi) * obs[:, O.W]
            )
            de = (r1 - r0) / self.dt - rate
        self._previous_error = e
        self._has_previous[:] = True
        heave = self.kp * e + self.kd * de
        # PitchPI.__call__, elementwise
        ep = self.setpoint - obs[:, O.PITCH]
        step = ep * self.pitch_dt
        m = self.pitch_kp * ep + self.pitch_ki * (self.integral + step)
        free = np.abs(m) < self._moment_limit
        self.integral = np.where(free, self.integral + step, self.integral)
        m = np.where(free, m, np.copysign(self._moment_limit, m))
        # PDAgent.thrust and EnvConfig.action
        thrust = self._trim + self._heave * heave[:, None] + m[:, None] * self._pitch_split
        self.last_thrust = thrust
        a = np.clip(thrust[:, self._active] / self.config.thrust_limit, -1.0, 1.0)
        return a.astype(np.float32)
