"""PID with reference feed-forward (``pid-ff``), and the same behind the Kalman filter (``pid-ff-kf``).

The textbook two-degree-of-freedom PID a control engineer builds for a vehicle with a
velocity sensor and a known reference (Astrom and Murray, *Feedback Systems*, 2008,
sec. 8.5 and 11.5 ; Fossen, *Handbook of Marine Craft Hydrodynamics and Motion
Control*, 2011, sec. 12.2 on PID with acceleration feed-forward). Depth, as a heave-force
deviation from the hover trim ``Z_0``:

.. math::  Z_k = \\underbrace{(m - Z_{\\dot w})\\, \\ddot z_{ref}(t_k + \\ell)
           + d(\\dot z_{ref}(t_k + \\ell))}_{\\text{feed-forward}}
           + K_p e_k + K_d (\\dot z_{ref,k} - \\dot z_k) + K_i I_k, \\qquad e_k = z_{ref,k} - z_k,

with ``d(w) = (Z_w + Z_{w|w|} |w|) w`` the nominal heave drag, the reference rate and
acceleration from central differences of the preview (so read one period ahead at the
least), ``\\ell`` a lead (s) covering the thrusters' lag and the actuation delay, and the derivative term on the **measured**
heave rate (``\\dot z`` from the body velocities and attitude, eq. 1), not on a
difference of the noisy depth. Anti-windup as :mod:`rov_gym.baselines.pid`: conditional
integration, the integral term alone kept below the heave force that saturates a
thruster. Pitch likewise, about the level set-point (its reference is zero, so no
feed-forward): ``M = K_p^\\theta (0 - \\theta) + K_d^\\theta (0 - q) + K_i^\\theta I^\\theta``,
limited to ``pitch_limit`` N per thruster with conditional integration.

``pid-ff-kf`` runs the same law on the estimate of
:class:`~rov_gym.baselines.estimator.HeavePitchEstimator` (Kalman filter on the MPC's
model, designed from the nominal sensor specification).

The gains are not chosen here: they are the tuning protocol's
(:mod:`rov_gym.baselines.tune`, stored in ``baselines/data/tuned.json``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.baselines.base import AgentStats, EnvConfig, ThrustAgent
from rov_gym.baselines.linearize import heave_allocation, pitch_allocation, trim_thrust
from rov_gym.baselines.pd import vertical_rate
from rov_gym.baselines.tuned import tuned_defaults


def _check_gain(name: str, v: float) -> float:
    if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
    return float(v)


class PitchPID:
    """Pitch PID about the level set-point, derivative on the measured pitch rate (N per thruster)."""

    def __init__(self, config: EnvConfig, kp: float, kd: float, ki: float, limit: float) -> None:
        self.kp, self.kd, self.ki = kp, kd, ki
        self.dt = config.control_period
        self._split = np.zeros(4)
        self._split[[2, 3]] = pitch_allocation(config.vehicle)
        self._moment_limit = float(limit) / float(np.max(np.abs(self._split)))
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def __call__(self, theta: float, q: float) -> np.ndarray:
        """Thrust increments (N) for the measured pitch ``theta`` (rad) and rate ``q`` (rad/s)."""
        e = -theta
        m = self.kp * e - self.kd * q + self.ki * (self.integral + e * self.dt)
        if abs(m) < self._moment_limit:
            self.integral += e * self.dt  # conditional integration
        else:
            m = math.copysign(self._moment_limit, m)
        return m * self._split


class PIDFFAgent(ThrustAgent):
    """Two-degree-of-freedom PID on depth and pitch with reference feed-forward (module docstring).

    Parameters
    ----------
    env:
        A PoseiBoT-Depth env (vehicle, control period, limits and preview read at construction).
    kp, kd, ki:
        Depth gains (N/m, N s/m, N/(m s)). Default: the tuning protocol's.
    lead:
        Seconds ahead of now at which the feed-forward reads the reference (>= 0).
    feedforward:
        Apply the model feed-forward (False: a PID with set-point-rate derivative only).
    pitch_kp, pitch_kd, pitch_ki:
        Pitch gains (N m/rad, N m s/rad, N m/(rad s)).
    pitch_limit:
        Largest thrust (N) the pitch loop adds to a thruster.
    """

    name = "pid-ff"

    def __init__(
        self,
        env: Any,
        kp: float | None = None,
        kd: float | None = None,
        ki: float | None = None,
        lead: float | None = None,
        feedforward: bool = True,
        pitch_kp: float | None = None,
        pitch_kd: float | None = None,
        pitch_ki: float | None = None,
        pitch_limit: float = 5.0,
    ) -> None:
        tuned = tuned_defaults(self.name)
        given = {"kp": kp, "kd": kd, "ki": ki, "lead": lead, "pitch_kp": pitch_kp,
                 "pitch_kd": pitch_kd, "pitch_ki": pitch_ki}  # fmt: skip
        g = {k: _check_gain(k, tuned[k] if v is None else v) for k, v in given.items()}
        self.config = cfg = EnvConfig.from_env(env)
        self.kp, self.kd, self.ki, self.lead = g["kp"], g["kd"], g["ki"], g["lead"]
        self.feedforward = bool(feedforward)
        p = cfg.vehicle
        self.heave_mass = p.mass - p.added_mass[2]
        self._drag = (p.linear_damping[2], p.quadratic_damping[2])
        self.trim = trim_thrust(p)
        self._heave = np.zeros(4)
        self._heave[[2, 3]] = heave_allocation(p)
        self.pitch = PitchPID(cfg, g["pitch_kp"], g["pitch_kd"], g["pitch_ki"], pitch_limit)
        saturating_force = cfg.thrust_limit / float(np.max(np.abs(self._heave)))
        self._integral_limit = saturating_force / self.ki if self.ki > 0.0 else math.inf
        dt = cfg.control_period
        self._lead_steps = self.lead / dt
        # preview points the feed-forward needs: the lead plus one for the central difference
        self._n_ref = int(math.ceil(self._lead_steps)) + 2
        self.integral = 0.0
        self.stats = AgentStats()
        self.last_info: dict[str, Any] = {}

    def reset(self) -> None:
        """Forget the depth and pitch integrals (episode start)."""
        self.integral = 0.0
        self.pitch.reset()

    def feedforward_force(self, ref: np.ndarray) -> float:
        """``(m - Z_wdot) z_ref'' + d(z_ref')`` (N) at ``lead`` seconds ahead, from the preview."""
        dt = self.config.control_period
        # central differences at the interior points (one period ahead at the least)
        rate = (ref[2:] - ref[:-2]) / (2.0 * dt)
        acc = (ref[2:] - 2.0 * ref[1:-1] + ref[:-2]) / (dt * dt)
        t = np.arange(1, ref.size - 1, dtype=float)
        v = float(np.interp(self._lead_steps, t, rate))
        a = float(np.interp(self._lead_steps, t, acc))
        lin, quad = self._drag
        return self.heave_mass * a + (lin + quad * abs(v)) * v

    def _measured(self, obs: np.ndarray) -> tuple[float, float, float, float]:
        """Depth, depth rate, pitch and pitch rate the law acts on."""
        return obs[O.DEPTH], vertical_rate(obs), obs[O.PITCH], obs[O.Q]

    def thrust(self, obs: np.ndarray) -> np.ndarray:
        """Commanded thrusts T1..T4 (N) before clipping, for one validated observation."""
        cfg = self.config
        z, zdot, theta, q = self._measured(obs)
        ref = cfg.reference(obs, self._n_ref)
        e = ref[0] - z
        rate_ref = (ref[1] - ref[0]) / cfg.control_period if ref.size > 1 else 0.0
        ff = self.feedforward_force(ref) if self.feedforward else 0.0
        pd = ff + self.kp * e + self.kd * (rate_ref - zdot)
        pitch = self.pitch(theta, q)
        candidate = self.integral + e * cfg.control_period
        candidate = max(-self._integral_limit, min(self._integral_limit, candidate))
        force = pd + self.ki * candidate
        thrust = self.trim + self._heave * force + pitch
        held = float(np.max(np.abs(thrust))) > cfg.thrust_limit and e * force > 0.0
        if held:  # conditional integration: hold while the error drives further into the limit
            force = pd + self.ki * self.integral
            thrust = self.trim + self._heave * force + pitch
        else:
            self.integral = candidate
        self.last_info = {"thrust_command": thrust, "fallback": None, "feedforward": ff,
                          "integral": self.integral, "integral_held": held}  # fmt: skip
        return thrust


class PIDFFKFAgent(PIDFFAgent):
    """:class:`PIDFFAgent` on the Kalman filter's estimate of depth, heave rate, pitch and pitch rate.

    Parameters
    ----------
    env:
        A PoseiBoT-Depth env.
    force_noise, moment_noise, depth_gate:
        The filter's tuning (:class:`~rov_gym.baselines.estimator.HeavePitchEstimator`);
        default: the tuning protocol's.
    **kwargs:
        Everything :class:`PIDFFAgent` takes.
    """

    name = "pid-ff-kf"

    def __init__(
        self,
        env: Any,
        force_noise: float | None = None,
        moment_noise: float | None = None,
        depth_gate: float = 4.0,
        **kwargs: Any,
    ) -> None:
        from rov_gym.baselines.estimator import (
            NOMINAL_SENSOR,
            HeavePitchEstimator,
            delay_steps_of,
        )

        super().__init__(env, **kwargs)
        tuned = tuned_defaults(self.name)
        self.estimator = HeavePitchEstimator(
            self.config,
            NOMINAL_SENSOR,
            kind="kf",
            delay_steps=delay_steps_of(env, self.config.control_period),
            force_noise=_check_gain(
                "force_noise", tuned["force_noise"] if force_noise is None else force_noise
            ),  # fmt: skip
            moment_noise=_check_gain(
                "moment_noise", tuned["moment_noise"] if moment_noise is None else moment_noise
            ),  # fmt: skip
            depth_gate=depth_gate,
        )

    def reset(self) -> None:
        """Forget the integrals and restart the filter."""
        super().reset()
        if getattr(self, "estimator", None) is not None:
            self.estimator.reset()

    def _measured(self, obs: np.ndarray) -> tuple[float, float, float, float]:
        est = self.estimator
        x = est.step(obs)
        z, th, w, q = (x[est.names.index(s)] for s in ("z", "theta", "w", "q"))
        filtered = est.filtered_observation(obs)
        return float(z), vertical_rate(filtered), float(th), float(q)

    def thrust(self, obs: np.ndarray) -> np.ndarray:
        thrust = super().thrust(obs)
        self.last_info.update(self.estimator.info())
        return thrust
