"""State estimation for the classical agents: a Kalman filter (or an EKF) on heave and pitch.

The agents of :mod:`rov_gym.baselines` act on the raw observation: the fused depth of four
noisy pressure sensors, the AHRS pitch, the body velocities and rates. This module
estimates the state of the MPC's own linear prediction model from them.

Model
-----
The depth-and-pitch channel of :func:`~rov_gym.baselines.linearize.depth_pitch_model`
(state ``[z, theta, w, q]``, inputs T3, T4 about the hover trim), with the thrusters'
first-order lag as two more states (:func:`~rov_gym.baselines.linearize.with_thruster_lag`)
and, optionally, a constant input disturbance ``d = [Z_d, M_d]`` (a heave force in N and a
pitch moment in N m, see :mod:`rov_gym.baselines.offset_free`), discretized with an exact
zero-order hold for the control period:

.. math::

    x_{k+1} = A x_k + B u_k + G w_k, \\qquad d_{k+1} = d_k + v_k, \\qquad
    y_k = C x_k + e_k,

with ``x = [z, theta, w, q, T_3, T_4 (, Z_d, M_d)]``, ``u`` the commanded T3, T4 about trim
(the previous action, which the observation carries, delayed by the env's
``actuation_delay``), ``G`` the zero-order-hold map of a force and moment held over the
step, ``w`` white force noise (the forces the model misses: drag, mismatch), ``v`` the
disturbance's random walk and ``y = [z_fused, theta_AHRS, w, q]``.

Noise covariances from the sensor model (read from ``env.unwrapped.config.sensor`` at
construction, never from the state): the AHRS pitch, the body velocity and the rate have
Gaussian noise of the configured standard deviations; the fused depth is the mean of the
two middle of four readings, whose standard deviation is ``0.546 sigma`` for Gaussian
readings of standard deviation ``sigma``, plus the converter's quantisation and the
faults (:func:`fused_depth_std` computes it by a fixed-seed Monte Carlo of the sensor
model). Faults make the fused depth heavy-tailed: two corrupted readings out of four pass
the median, so the depth update is gated (a normalized innovation beyond ``depth_gate``
standard deviations is rejected and counted).

Filter
------
The discrete Kalman filter (Kalman 1960; Simon, *Optimal State Estimation*, 2006,
ch. 5), time-varying, with the measurements processed one at a time (they are
independent, ``R`` is diagonal):

.. math::

    \\hat x^-_k = A \\hat x_{k-1} + B u_{k-1}, \\qquad P^-_k = A P_{k-1} A^T + Q,

    s = c_i P^- c_i^T + r_i, \\quad K = P^- c_i^T / s, \\quad
    \\hat x = \\hat x^- + K (y_i - c_i \\hat x^-), \\quad P = P^- - s K K^T

(the Joseph form ``(I - K c) P (I - K c)^T + K r K^T`` reduces to this for the optimal
gain; ``P`` is symmetrized after the updates). ``kind="ekf"`` is the extended Kalman filter on the nominal nonlinear
heave and pitch equations (linear and quadratic damping, the restoring moment
``z_B B sin(theta)``): the nonlinear forces at the current estimate are held over the step
and enter through ``G``, and the Jacobian of that map propagates ``P``
(:class:`ExtendedKalmanFilter`). docs/baselines.md reports which of the two pays.
"""

from __future__ import annotations

import math
from collections import deque
from functools import lru_cache
from typing import Any

import numpy as np

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.baselines.base import EnvConfig
from rov_gym.baselines.innovations import InnovationMonitor
from rov_gym.baselines.linearize import (
    VERTICAL_THRUSTERS,
    depth_pitch_model,
    discretize,
    heave_model,
    trim_thrust,
    with_thruster_lag,
)
from rov_gym.baselines.lti import CHANNELS, LTIModel
from rov_gym.sensors import SensorParams
from rov_gym.vehicle import VehicleParams

#: Estimator kinds.
KINDS = ("kf", "ekf")
#: What the estimator measures, and where the observation holds it.
MEASUREMENTS = ("depth", "pitch", "w", "q")
MEASUREMENT_INDEX = (O.DEPTH, O.PITCH, O.W, O.Q)
#: Standard deviation of the mean of the two middle of four standard normals.
MIDDLE_TWO_OF_FOUR_STD = 0.5463
#: The instruments' nominal specification (the sensor model's defaults: 2 cm per pressure
#: sensor, no faults, the AHRS and DVL/IMU noise of the datasheet values in
#: :mod:`rov_gym.sensors`): what a filter is designed from when it is not told a scenario's
#: true noise and fault rates (reading those is an oracle).
NOMINAL_SENSOR = SensorParams()


def fused_depth_std(sensor: SensorParams, samples: int = 40000, seed: int = 0) -> float:
    """Standard deviation (m) of the fused depth's error for the sensor model ``sensor``.

    A fixed-seed Monte Carlo of :mod:`rov_gym.sensors` at a level attitude: four readings
    with Gaussian noise ``depth_noise_std``, quantised to ``depth_resolution``, each
    corrupted with probability ``corrupt_rate`` into a uniform value over the range
    (a dropped reading keeps an earlier reading, which has the same error law while the
    vehicle moves little in a period, so dropouts leave the marginal law unchanged); the
    fused value is the mean of the two middle readings. The samples with two or more
    corrupted readings are left out: they are the gross outliers the filter's gate rejects.
    Without faults and quantisation this is ``0.546 * depth_noise_std``.

    Parameters
    ----------
    sensor:
        The sensor model (the env's ``config.sensor``).
    samples, seed:
        Size and seed of the Monte Carlo (deterministic for a given pair).
    """
    return _fused_depth_std(
        float(sensor.depth_noise_std), float(sensor.depth_resolution), float(sensor.max_depth),
        float(sensor.corrupt_rate), int(samples), int(seed),
    )  # fmt: skip


# A fixed-seed Monte Carlo gives the same number for the same sensor every time; every
# filtered agent is built once per episode, so the 40,000 samples are drawn once per sensor.
@lru_cache(maxsize=256)
def _fused_depth_std(sd: float, res: float, top: float, corrupt_rate: float, samples: int,
                     seed: int) -> float:  # fmt: skip
    if sd == 0.0 and corrupt_rate == 0.0:
        return math.sqrt(res * res / 12.0)
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.3 * top, 0.7 * top, (samples, 1))
    d = z + sd * rng.standard_normal((samples, 4))
    d = np.clip(d, 0.0, top)
    if res > 0.0:
        d = np.floor(d / res + 0.5) * res
    bad = rng.random((samples, 4)) < corrupt_rate
    d = np.where(bad, rng.uniform(0.0, top, (samples, 4)), d)
    keep = bad.sum(axis=1) <= 1
    d.sort(axis=1)
    err = 0.5 * (d[:, 1] + d[:, 2]) - z[:, 0]
    return float(np.sqrt(np.mean(err[keep] ** 2)))


def measurement_std(sensor: SensorParams) -> np.ndarray:
    """Standard deviations of ``[depth, pitch, w, q]`` (m, rad, m/s, rad/s) from ``sensor``.

    Each is floored at a tiny positive value, so that a noise-free sensor still gives a
    positive definite ``R``.
    """
    std = np.array(
        [
            fused_depth_std(sensor),
            sensor.attitude_noise_std,
            sensor.velocity_noise_std,
            sensor.rate_noise_std,
        ]
    )
    return np.maximum(std, 1e-6)


def _channel(
    vehicle: VehicleParams, channel: str, w0: float, damping: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[list, list, list]]:
    """The continuous model ``A``, ``B`` of ``channel``, its force columns ``G_c`` and the
    names of its states, its lag states and its disturbance states."""
    if channel == "heave":
        a, b = heave_model(vehicle, w0, damping=damping)
        force = b.copy()  # the input is the heave force itself
        return a, b, force, (["z", "w"], ["Z"], ["Z_d"])
    if channel == "depth-pitch":
        a, b = depth_pitch_model(vehicle, w0, damping=damping)
        lmap = vehicle.thrust_map[np.ix_([2, 4], list(VERTICAL_THRUSTERS))]
        force = b @ np.linalg.inv(lmap)  # columns: heave force Z, pitch moment M
        return a, b, force, (["z", "theta", "w", "q"], ["T3", "T4"], ["Z_d", "M_d"])
    raise ValueError(f"channel must be one of {CHANNELS}, got {channel!r}")


def _with_disturbance(
    ad: np.ndarray, bd: np.ndarray, gd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The discrete model ``A``, ``B``, ``G`` augmented with a constant input disturbance
    entering through ``G``: ``[[A, G], [0, I]]``."""
    n, nu = bd.shape
    nf = gd.shape[1]
    a_aug = np.zeros((n + nf, n + nf))
    a_aug[:n, :n] = ad
    a_aug[:n, n:] = gd
    a_aug[n:, n:] = np.eye(nf)
    bd = np.vstack([bd, np.zeros((nf, nu))])
    gd = np.vstack([gd, np.zeros((nf, nf))])
    return a_aug, bd, gd


# Every filtered agent is built once per episode from the same few vehicles; the model is
# immutable (read-only matrices in a frozen dataclass), so one copy serves them all.
@lru_cache(maxsize=128)
def linear_model(
    vehicle: VehicleParams,
    control_period: float,
    channel: str = "depth-pitch",
    *,
    damping: bool = False,
    lag: bool = True,
    disturbance: bool = False,
    w0: float = 0.0,
) -> LTIModel:
    """The linearizer's model of ``channel``, with lag and optionally a constant input disturbance.

    Built from :func:`~rov_gym.baselines.linearize.heave_model` or
    :func:`~rov_gym.baselines.linearize.depth_pitch_model`, then
    :func:`~rov_gym.baselines.linearize.with_thruster_lag` and
    :func:`~rov_gym.baselines.linearize.discretize`, exactly as
    :func:`rov_gym.baselines.mpc.build_model` builds the MPC's (``A``, ``B`` are its matrices;
    tested). The disturbance ``d`` is a force (and moment) entering where the thrust does,
    constant over time: its columns of the continuous model are the force columns ``G_c``,
    and the augmented discrete model is ``[[A, G], [0, I]]``.

    Parameters
    ----------
    vehicle:
        The model's vehicle (nominal, or identified).
    control_period:
        Sampling period (s).
    channel:
        ``"heave"`` (state ``[z, w]``, input the heave force) or ``"depth-pitch"``
        (state ``[z, theta, w, q]``, inputs T3, T4).
    damping:
        Keep the vehicle's linear damping (the paper's model neglects it).
    lag:
        Model the thrusters' first-order lag as states.
    disturbance:
        Append the constant input disturbance states.
    w0:
        Heave speed (m/s) the damping is linearized about (with ``damping`` only).
    """
    a, b, force, (names, lag_names, dist_names) = _channel(vehicle, channel, w0, damping)
    n0, nu = b.shape
    tc = vehicle.thruster_time_constant if lag else 0.0
    aa, bb = with_thruster_lag(a, b, tc)
    n = aa.shape[0]
    if n > n0:
        names += lag_names
    force_aug = np.zeros((n, force.shape[1]))
    force_aug[:n0] = force
    ad, bj = discretize(aa, np.hstack([bb, force_aug]), control_period)
    bd, gd = bj[:, :nu], bj[:, nu:]
    if disturbance:
        ad, bd, gd = _with_disturbance(ad, bd, gd)
        names += dist_names
    # the lag states follow the mechanical ones, the disturbance states (if any) the lag's
    lag_slice, dist_slice = slice(n0, n), slice(n, n + gd.shape[1] if disturbance else n)
    c = np.zeros((n0, ad.shape[0]))
    c[np.arange(n0), np.arange(n0)] = 1.0  # outputs: the mechanical states
    return LTIModel(ad, bd, c, float(control_period), tuple(names), tuple(names[:n0]), channel,
                    n0, lag_slice, dist_slice, g=gd)  # fmt: skip


class KalmanFilter:
    """Discrete, time-varying Kalman filter with sequential scalar updates and gating.

    Parameters
    ----------
    a, b:
        ``x+ = A x + B u``.
    c:
        Measurement rows (``y = C x + e``).
    q:
        Process-noise covariance ``Q``.
    r:
        Measurement-noise variances (diagonal of ``R``).
    gate:
        Per measurement, the largest normalized innovation ``|nu| / sqrt(s)`` accepted
        (``inf``: no gate). A rejected measurement is skipped for this step.
    """

    def __init__(
        self,
        a: np.ndarray,
        b: np.ndarray,
        c: np.ndarray,
        q: np.ndarray,
        r: np.ndarray,
        gate: np.ndarray | None = None,
    ) -> None:
        self.a, self.b, self.c = np.asarray(a, float), np.asarray(b, float), np.asarray(c, float)
        self.q = np.asarray(q, float)
        self.r = np.asarray(r, float)
        n, m = self.a.shape[0], self.c.shape[0]
        if self.q.shape != (n, n) or self.r.shape != (m,) or self.b.shape[0] != n:
            raise ValueError(
                f"shapes do not agree: A {self.a.shape}, B {self.b.shape}, C {self.c.shape}, "
                f"Q {self.q.shape}, R {self.r.shape}"
            )
        if np.any(self.r <= 0.0) or not np.all(np.isfinite(self.r)):
            raise ValueError(f"measurement variances must be finite and > 0, got {self.r}")
        self.gate = np.full(m, np.inf) if gate is None else np.asarray(gate, float)
        self._eye = np.eye(n)
        self.x = np.zeros(n)
        self.p = np.eye(n)
        self.innovation = np.zeros(m)
        self.rejected = np.zeros(m, dtype=bool)

    def reset(self, x0: np.ndarray, p0: np.ndarray) -> None:
        """Start from estimate ``x0`` with covariance ``p0``."""
        self.x = np.array(x0, dtype=float)
        self.p = np.array(p0, dtype=float)

    def predict(self, u: np.ndarray) -> None:
        """Time update with the input ``u`` applied over the last period."""
        self.x = self.a @ self.x + self.b @ u
        self.p = self.a @ self.p @ self.a.T + self.q

    def update(self, y: np.ndarray) -> None:
        """Measurement update, one measurement at a time (``R`` diagonal), with the gates."""
        x, p = self.x, self.p
        for i in range(self.c.shape[0]):
            ci = self.c[i]
            pc = p @ ci
            s = float(ci @ pc) + self.r[i]
            nu = float(y[i] - ci @ x)
            self.innovation[i] = nu / math.sqrt(s)
            if abs(nu) > self.gate[i] * math.sqrt(s):
                self.rejected[i] = True
                continue
            self.rejected[i] = False
            k = pc / s
            x = x + k * nu
            # (I - K c) P (I - K c)^T + K r K^T, which for the optimal K equals P - s K K^T
            p = p - s * np.outer(k, k)
        self.x, self.p = x, 0.5 * (p + p.T)


class ExtendedKalmanFilter(KalmanFilter):
    """EKF: the linear model plus nonlinear forces ``f(x)`` held over the step.

    ``x+ = A x + B u + G f(x)``, ``P+ = F P F^T + Q`` with ``F = A + G df/dx``; the
    measurement model stays linear.

    Parameters
    ----------
    force:
        ``f(x) -> (f, df/dx)``: the forces (N, N m) the linear model leaves out, and their
        Jacobian.
    g:
        The zero-order-hold map of a held force into ``x``.
    **kwargs:
        As :class:`KalmanFilter`.
    """

    def __init__(self, *args: Any, force: Any, g: np.ndarray, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.force, self.g = force, np.asarray(g, float)

    def predict(self, u: np.ndarray) -> None:
        f, jac = self.force(self.x)
        fx = self.a + self.g @ jac
        self.x = self.a @ self.x + self.b @ u + self.g @ f
        self.p = fx @ self.p @ fx.T + self.q


def nonlinear_forces(vehicle: VehicleParams, model: LTIModel, damping_in_model: bool) -> Any:
    """``f(x) -> (f, df/dx)``: the nominal heave and pitch forces a linear model leaves out.

    Heave: ``-(Z_w w + Z_w|w| |w| w)`` (only the quadratic part when the linear model keeps
    the linear damping). Pitch: ``-(M_q q + M_q|q| |q| q)`` likewise, plus the restoring
    moment's nonlinearity ``z_B B (sin(theta) - theta)`` (Fossen 2011, eq. 4.15).
    """
    if model.channel != "depth-pitch":
        raise ValueError("the EKF is built on the depth-pitch channel")
    dl, dq = vehicle.linear_damping, vehicle.quadratic_damping
    lin_w = 0.0 if damping_in_model else dl[2]
    lin_q = 0.0 if damping_in_model else dl[4]
    quad_w, quad_q = dq[2], dq[4]
    zbb = vehicle.center_of_buoyancy[2] * vehicle.buoyancy  # z_B B (N m), < 0 when B above G
    iz, it, iw, iq = (model.state_names.index(s) for s in ("z", "theta", "w", "q"))
    del iz
    n = model.n
    f = np.zeros(2)
    jac = np.zeros((2, n))

    def force(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        th, w, q = x[it], x[iw], x[iq]
        f[0] = -(lin_w + quad_w * abs(w)) * w
        f[1] = -(lin_q + quad_q * abs(q)) * q + zbb * (math.sin(th) - th)
        jac[0, iw] = -(lin_w + 2.0 * quad_w * abs(w))
        jac[1, iq] = -(lin_q + 2.0 * quad_q * abs(q))
        jac[1, it] = zbb * (math.cos(th) - 1.0)
        return f, jac

    return force


def _check_estimator(
    kind: str,
    force_noise: float,
    moment_noise: float,
    disturbance_noise: tuple[float, float],
    disturbance_prior: tuple[float, float],
    depth_gate: float,
) -> None:
    """A one-line ``ValueError`` for an unknown kind, a negative or non-finite standard
    deviation, or a gate that is not above 0."""
    if kind not in KINDS:
        raise ValueError(f"estimator must be one of {KINDS}, got {kind!r}")
    for name, v in (
        ("force_noise", force_noise),
        ("moment_noise", moment_noise),
        ("disturbance_noise[0]", disturbance_noise[0]),
        ("disturbance_noise[1]", disturbance_noise[1]),
        ("disturbance_prior[0]", disturbance_prior[0]),
        ("disturbance_prior[1]", disturbance_prior[1]),
    ):
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
    if not (depth_gate > 0.0):
        raise ValueError(f"depth_gate must be > 0 (inf for no gate), got {depth_gate!r}")


def _process_noise(
    m: LTIModel, noise: tuple[float, float], disturbance_noise: tuple[float, float] | None
) -> np.ndarray:
    """``Q``: the force (N) and moment (N m) standard deviations ``noise`` held over a
    step through ``G``, a little on the lag states, the disturbance's random walk (N, N m a
    step; ``None``: no disturbance states)."""
    n_mech = m.lag.stop  # mechanical and lag states
    q = np.zeros((m.n, m.n))
    g = m.g[:n_mech]
    q[:n_mech, :n_mech] = g @ np.diag([noise[0] ** 2, noise[1] ** 2]) @ g.T
    q[m.lag, m.lag] += 1e-6 * np.eye(m.lag.stop - m.lag.start)
    if disturbance_noise is not None:
        q[m.disturbance, m.disturbance] = np.diag(np.square(disturbance_noise))
    q += 1e-12 * np.eye(m.n)
    return q


def _initial_covariance(
    m: LTIModel, std: np.ndarray, disturbance_prior: tuple[float, float] | None
) -> np.ndarray:
    """``P_0``: the measurement variances on the measured states, a little on the lag
    states, the disturbance's prior (N, N m; ``None``: no disturbance states)."""
    p0 = np.zeros((m.n, m.n))
    for row, name in enumerate(("z", "theta", "w", "q")):
        p0[m.state_names.index(name), m.state_names.index(name)] = std[row] ** 2
    p0[m.lag, m.lag] = 1e-6 * np.eye(m.lag.stop - m.lag.start)
    if disturbance_prior is not None:
        p0[m.disturbance, m.disturbance] = np.diag(np.square(disturbance_prior))
    return p0


#: The disturbance's default prior: initial standard deviations of ``[Z_d, M_d]`` (N, N m).
DISTURBANCE_PRIOR = (10.0, 2.0)


class HeavePitchEstimator:
    """The agents' state estimator: KF or EKF on the depth-pitch model with lag (module docstring).

    Parameters
    ----------
    config:
        What the agent read from the env (:class:`~rov_gym.baselines.base.EnvConfig`); its
        ``vehicle`` is the model.
    sensor:
        The sensor model, for the measurement noise.
    kind:
        ``"kf"`` (linear) or ``"ekf"`` (nonlinear damping and restoring moment).
    damping:
        Whether the linear model keeps the linear damping (the MPC's ``damping`` flag).
    disturbance:
        Estimate the constant input disturbance ``[Z_d, M_d]`` (offset-free MPC).
    delay_steps:
        Control periods from an action to the thrusters (``actuation_delay``).
    force_noise, moment_noise:
        Standard deviation of the force (N) and moment (N m) the model misses, as white
        noise held over a step: ``Q = G diag(force_noise^2, moment_noise^2) G^T``.
    disturbance_noise:
        Per-step standard deviations (N, N m) of the disturbance's random walk.
    disturbance_prior:
        Initial standard deviations (N, N m) of the disturbance.
    depth_gate:
        Normalized-innovation gate of the depth measurement (``inf``: none).
    calibrated:
        Subtract the sensor's configured ``depth_bias`` and ``pitch_bias`` from the
        measurements (an instrument whose calibration is known). Default False: a drifted
        calibration is unknown to the controller.
    """

    def __init__(
        self,
        config: EnvConfig,
        sensor: SensorParams,
        *,
        kind: str = "kf",
        damping: bool = False,
        disturbance: bool = False,
        delay_steps: int = 0,
        force_noise: float = 2.0,
        moment_noise: float = 0.5,
        disturbance_noise: tuple[float, float] = (0.3, 0.05),
        disturbance_prior: tuple[float, float] = DISTURBANCE_PRIOR,
        depth_gate: float = 4.0,
        calibrated: bool = False,
    ) -> None:
        _check_estimator(kind, force_noise, moment_noise, disturbance_noise, disturbance_prior,
                         depth_gate)  # fmt: skip
        self.config, self.kind = config, kind
        self.model = m = linear_model(
            config.vehicle, config.control_period, "depth-pitch", damping=damping,
            disturbance=disturbance,
        )  # fmt: skip
        self.names = m.state_names
        self.trim = trim_thrust(config.vehicle)
        self.delay_steps = int(delay_steps)
        self.std = measurement_std(sensor)
        self.offsets = np.zeros(4)
        if calibrated:
            self.offsets[0], self.offsets[1] = sensor.depth_bias, sensor.pitch_bias
        c = np.zeros((4, m.n))
        for row, name in enumerate(("z", "theta", "w", "q")):
            c[row, m.state_names.index(name)] = 1.0
        q = _process_noise(
            m, (force_noise, moment_noise), disturbance_noise if disturbance else None
        )
        gate = np.array([depth_gate, np.inf, np.inf, np.inf])
        args = (m.a, m.b, c, q, self.std**2)
        if kind == "kf":
            self.filter: KalmanFilter = KalmanFilter(*args, gate=gate)
        else:
            self.filter = ExtendedKalmanFilter(
                *args, gate=gate, force=nonlinear_forces(config.vehicle, m, damping), g=m.g
            )
        self._p0 = _initial_covariance(m, self.std, disturbance_prior if disturbance else None)
        self._c = c
        self.rejections = 0
        self.updates = 0
        self.monitor = InnovationMonitor(MEASUREMENTS)
        self.reset()

    def reset(self) -> None:
        """Start of an episode: the next :meth:`step` initialises from its measurement."""
        self._started = False
        # the env starts with zero thrust and an empty delay queue (zero commands)
        self._queue: deque = deque([-self.trim[2:4]] * self.delay_steps)
        self.last_input = -self.trim[2:4].copy()
        self.monitor.clear()

    def measurement(self, obs: np.ndarray) -> np.ndarray:
        """``[depth, pitch, w, q]`` from the observation (biases removed if calibrated)."""
        return obs[list(MEASUREMENT_INDEX)] - self.offsets

    def step(self, obs: np.ndarray) -> np.ndarray:
        """Fuse one observation: predict with the command the thrusters got, then update.

        Returns the estimate (a copy), in the order of :attr:`names`.
        """
        y = self.measurement(obs)
        kf = self.filter
        if not self._started:
            x0 = np.zeros(self.model.n)
            x0[[self.names.index(s) for s in ("z", "theta", "w", "q")]] = y
            x0[self.model.lag] = -self.trim[2:4]
            kf.reset(x0, self._p0)
            kf.innovation[:] = 0.0
            kf.rejected[:] = False
            self._started = True
        else:
            command = self.config.previous_command(obs)[2:4] - self.trim[2:4]
            if self.delay_steps:
                self._queue.append(command)
                command = self._queue.popleft()
            self.last_input = command
            kf.predict(command)
            kf.update(y)
            self.updates += 1
            self.rejections += int(kf.rejected[0])
            self.monitor.record(kf.innovation, ~kf.rejected)
        return kf.x.copy()

    def value(self, name: str) -> float:
        """The current estimate of the state ``name`` (one of :attr:`names`)."""
        return float(self.filter.x[self.names.index(name)])

    def filtered_observation(self, obs: np.ndarray) -> np.ndarray:
        """A copy of ``obs`` with depth, pitch, heave velocity and pitch rate estimated."""
        out = obs.copy()
        x = self.filter.x
        for index, name in zip(MEASUREMENT_INDEX, ("z", "theta", "w", "q")):
            out[index] = x[self.names.index(name)]
        return out

    def info(self) -> dict[str, Any]:
        """Estimate, covariance, last innovations and gate decisions, for ``last_info``."""
        kf = self.filter
        return {
            "estimate": dict(zip(self.names, kf.x.tolist())),
            "estimate_vector": kf.x.copy(),
            "covariance": kf.p.copy(),
            "state_names": self.names,
            "innovation": dict(zip(MEASUREMENTS, kf.innovation.tolist())),
            "depth_rejected": bool(kf.rejected[0]),
            "depth_rejections": self.rejections,
        }

    def innovation_statistics(self) -> dict[str, Any]:
        """This episode's innovation consistency per measurement: NIS, lag-1 autocorrelation
        and the Ljung-Box whiteness test (:mod:`rov_gym.baselines.innovations`)."""
        return self.monitor.statistics()
