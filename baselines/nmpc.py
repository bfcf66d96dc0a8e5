"""Nonlinear MPC on the env's own plant equations (``nmpc``, ``nmpc-ekf``).

The prediction model is the full 6-DOF plant of the nominal vehicle, thruster lag and
actuation delay included: one control period is the kernel's RK4 step
(:func:`rov_gym.baselines.casadi_plant.period_function`, the same equations the env
integrates), with the estimated disturbance ``[Z_d, M_d]`` added as a heave force and a
pitch moment. The stage cost is the task cost itself (the leaderboard's, per step),

.. math::  c_k = w_z (z_k - z_{ref,k})^2 + w_\\theta \\theta_k^2 + w_T \\sum_i (g T_{i,k})^2
           + R \\,\\|u_k - u_{k-1}\\|^2,

with the small move weight ``R`` of eq. (9); no trim, no linearization point: the drag,
the restoring forces and the buoyancy are in the model.

Real time (Diehl, Bock and Schloeder, "A real-time iteration scheme for nonlinear
optimization in optimal feedback control", SIAM J. Control Optim. 43(5), 2005): each
step simulates the previous plan, shifted by one step, from the current estimate
through the plant, linearizes the plant along it (the exact Jacobians of the RK4 step,
from CasADi), and solves the one condensed QP of that linearization with the thrust
limits as box constraints (a Gauss-Newton step, exact for this cost); the plan carried
to the next step converges over the steps as an SQP would within one. The state comes
from the project's filter (:class:`~rov_gym.baselines.estimator.HeavePitchEstimator`:
depth, pitch, heave rate, pitch rate and the disturbance; ``nmpc`` its Kalman filter,
``nmpc-ekf`` the extended one, both with the disturbance states of the offset-free MPC);
roll, yaw, surge, sway and the other rates are the instruments' readings; the lagged
thrust and the commands still in the delay line are the agent's own bookkeeping of
what it sent.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from rov_gym import obs as obs_layout
from rov_gym.baselines.base import AgentStats, EnvConfig, ThrustAgent
from rov_gym.baselines.estimator import DISTURBANCE_PRIOR
from rov_gym.baselines.settings import AgentSettings
from rov_gym.baselines.tuned import tuned_defaults
from rov_gym.errors import ParameterError, check_int, check_range

_DEG = 180.0 / np.pi
#: How far inside the pool (m) the reference's continuation past the preview stays.
POOL_MARGIN = 0.25
#: The stage costs the MPC can use (NMPCSettings.stage_cost).
STAGE_COSTS = ("task", "tracking")
#: The pitch moment's prior (N m) per N of the heave force's: the estimator's default ratio.
_MOMENT_PRIOR = DISTURBANCE_PRIOR[1] / DISTURBANCE_PRIOR[0]
#: Rows of the 12-state (kernel order) the cost reads.
_Z, _THETA = 2, 4


@dataclass(frozen=True)
class NMPCSettings(AgentSettings):
    """The nonlinear MPC's settings (``nmpc``, ``nmpc-ekf``).

    ``horizon``: prediction steps after the delay line; ``move_weight``: ``R`` (1/N^2);
    ``iterations``: Gauss-Newton iterations per step (1: the real-time iteration);
    ``disturbance``: estimate the heave force and pitch moment the model misses
    (offset-free); ``force_noise`` (N), ``moment_noise`` (N m): the filter's process
    noise; ``disturbance_noise``: the disturbance's random walk per step (N);
    ``disturbance_prior``: the filter's initial standard deviation of the heave-force
    disturbance (N; the pitch moment's is a fifth of it, in N m): how large a force the
    model may miss at the start of an episode, before any measurement has told;
    ``extrapolate``: past the observation's preview, continue the reference at its last
    slope (a horizon longer than the preview), else hold its last value; ``stage_cost``:
    ``"task"`` (the task cost, ``sum T_i^2``) or ``"tracking"`` (``sum (T_i - T_ss,i)^2``
    about the steady thrust that follows the reference: for short horizons, where the
    task form's linear term trades a standing depth offset for thrust); ``constrained``:
    the thrust limits in the QP (else the plan ignores them and the thrusters clip its
    first move: the worth of handling the constraints); ``terminal_cost``: add the
    cost-to-go of the error the plan leaves at its last step, the Riccati solution of
    the task cost on the linear heave-pitch model with the thruster lag (a short horizon
    then plans as a long one would). ``None``: the tuning protocol's value
    (``baselines/data/tuned.json``).
    """

    _tuned = (
        "horizon",
        "force_noise",
        "disturbance",
        "disturbance_noise",
        "terminal_cost",
        "disturbance_prior",
    )

    horizon: int | None = None
    move_weight: float = 0.0
    iterations: int = 1
    disturbance: bool | None = None
    force_noise: float | None = None
    moment_noise: float = 0.5
    disturbance_noise: float | None = None
    disturbance_prior: float | None = None
    extrapolate: bool = True
    stage_cost: str = "task"
    constrained: bool = True
    terminal_cost: bool | None = None

    def __post_init__(self) -> None:
        if self.horizon is not None:
            check_int("horizon", self.horizon, low=1, high=200)
        check_int("iterations", self.iterations, low=1, high=20)
        for name in (
            "move_weight",
            "force_noise",
            "moment_noise",
            "disturbance_noise",
            "disturbance_prior",
        ):
            if getattr(self, name) is not None:
                check_range(name, getattr(self, name), low=0.0)
        if self.stage_cost not in STAGE_COSTS:
            raise ParameterError(
                f"stage_cost must be one of {STAGE_COSTS}, got {self.stage_cost!r}"
            )
        for name in ("disturbance", "extrapolate", "constrained", "terminal_cost"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, bool):
                raise ParameterError(f"{name} must be true or false, got {value!r}")

    def resolved(self, agent: str) -> NMPCSettings:
        """The settings with every ``None`` taken from ``agent``'s tuned entry."""
        if all(getattr(self, n) is not None for n in self._tuned):
            return self
        # the settings tuned before the protocol searched them: their fixed values then
        tuned = {"terminal_cost": False, "disturbance_prior": DISTURBANCE_PRIOR[0],
                 **tuned_defaults(agent)}  # fmt: skip
        return replace(self, **{n: tuned[n] if getattr(self, n) is None else getattr(self, n)
                                for n in self._tuned})  # fmt: skip


class NMPCAgent(ThrustAgent):
    """Real-time nonlinear MPC with the task cost (module docstring).

    Parameters
    ----------
    config:
        The task (an :class:`~rov_gym.baselines.base.EnvConfig` or an env): the nominal
        vehicle is the model; control period, delay, limits and cost weights are read.
    settings, **overrides:
        An :class:`NMPCSettings` and its fields.
    estimator:
        ``"kf"`` (``nmpc``) or ``"ekf"`` (``nmpc-ekf``).
    """

    name = "nmpc"
    settings_class = NMPCSettings

    def __init__(
        self,
        config: Any,
        settings: NMPCSettings | None = None,
        estimator: str = "kf",
        **overrides: Any,
    ) -> None:
        import qpsolvers

        from rov_gym.baselines.casadi_plant import casadi, period_function
        from rov_gym.baselines.estimator import NOMINAL_SENSOR, HeavePitchEstimator

        if estimator not in ("kf", "ekf"):
            raise ParameterError(f"estimator must be 'kf' or 'ekf', got {estimator!r}")
        self.name = "nmpc" if estimator == "kf" else "nmpc-ekf"
        #: The settings in use, every tuned value resolved.
        self.settings = st = self.build_settings(settings, overrides).resolved(self.name)
        self.config = cfg = EnvConfig.of(config)
        ca = casadi()
        n = st.horizon
        f = period_function(cfg.vehicle, cfg.control_period)
        x, t, u, d = (ca.SX.sym(s, k) for s, k in (("x", 12), ("T", 4), ("u", cfg.n_act), ("d", 6)))
        cmd = ca.SX.zeros(4)
        for j, a in enumerate(cfg.active):
            cmd[a] = u[j]
        xn, tn = f(x, t, cmd, d)
        xt = ca.vertcat(x, t)
        nxt = ca.vertcat(xn, tn)
        step = ca.Function("step", [xt, u, d], [nxt, ca.jacobian(nxt, xt), ca.jacobian(nxt, u)])
        self._step = step
        self._step_map = step.map(n)
        self.estimator = HeavePitchEstimator(
            cfg, NOMINAL_SENSOR, kind=estimator, damping=True, disturbance=st.disturbance,
            delay_steps=cfg.delay_steps, force_noise=st.force_noise,
            moment_noise=st.moment_noise,
            disturbance_noise=(st.disturbance_noise, 0.1 * st.disturbance_noise),
            disturbance_prior=(st.disturbance_prior, _MOMENT_PRIOR * st.disturbance_prior),
        )  # fmt: skip
        self._names = self.estimator.names
        self._gain = float(cfg.vehicle.thrust_gain)
        from rov_gym.baselines.linearize import heave_allocation, pitch_allocation, trim_thrust

        p = cfg.vehicle
        self._trim = trim_thrust(p)
        tc = p.thruster_time_constant  # the lag's decay over one period, for the bookkeeping
        self._decay = float(np.exp(-cfg.control_period / tc)) if tc > 0 else 0.0
        self._alloc = np.zeros(4)
        self._alloc[[2, 3]] = heave_allocation(p)
        self._pitch_alloc = np.zeros(4)
        self._pitch_alloc[[2, 3]] = pitch_allocation(p)
        self._heave_mass = p.mass - p.added_mass[2]
        self._drag = (p.linear_damping[2], p.quadratic_damping[2])
        self._weights = cfg.cost_weights
        self._terminal = self._terminal_weight(p, cfg) if st.terminal_cost else None
        # DAQP's active set is the quick one on this dense box QP; Clarabel (interior
        # point) takes over where it fails
        self._solvers = [s for s in ("daqp", "clarabel") if s in qpsolvers.available_solvers]
        self._qp = qpsolvers.solve_qp
        self.stats = AgentStats()
        self.last_info: dict[str, Any] = {}
        self.reset()

    def _terminal_weight(self, p: Any, cfg: Any) -> np.ndarray:
        """The cost-to-go ``P`` of the task cost past the horizon on the linear heave-pitch
        model with its thruster lag (state ``[z, theta, w, q, T3, T4]`` about the trim),
        from the discrete algebraic Riccati equation: the infinite-horizon LQ cost of the
        error the plan leaves at its last step."""
        from scipy.linalg import solve_discrete_are

        from rov_gym.baselines.linearize import depth_pitch_model, discretize, with_thruster_lag

        a, b = depth_pitch_model(p, damping=True)
        a, b = with_thruster_lag(a, b, p.thruster_time_constant)
        ad, bd = discretize(a, b, cfg.control_period)
        wz, wth, wt = cfg.cost_weights
        g = float(p.thrust_gain)
        q = np.zeros(ad.shape[0])
        q[:2] = [wz, wth * _DEG * _DEG]
        if ad.shape[0] > 4:
            q[4:] = wt * g * g
        r = np.eye(bd.shape[1]) * max(self.settings.move_weight, 1e-6)
        return solve_discrete_are(ad, bd, np.diag(q), r)

    def reset(self) -> None:
        """Start of an episode: no thrust, an empty delay line, no plan."""
        self.estimator.reset()
        self._thrust = np.zeros(4)
        self._queue: deque = deque([np.zeros(4)] * self.config.delay_steps)
        self._plan: np.ndarray | None = None
        self._last = np.zeros(self.config.n_act)

    # ---------------------------------------------------------------- estimation
    def _state(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The 12-state and the disturbance force (6) from the filter and the instruments."""
        est = self.estimator.step(obs)
        x = np.zeros(12)
        x[3] = obs[obs_layout.ROLL]
        x[5] = obs[obs_layout.YAW]
        x[6], x[7] = obs[obs_layout.U], obs[obs_layout.V]
        x[9], x[11] = obs[obs_layout.P], obs[obs_layout.R]
        for k, name in ((2, "z"), (4, "theta"), (8, "w"), (10, "q")):
            x[k] = est[self._names.index(name)]
        d = np.zeros(6)
        if self.settings.disturbance:
            d[2] = est[self._names.index("Z_d")]
            d[4] = est[self._names.index("M_d")]
        return x, d

    # ---------------------------------------------------------------- the QP
    def _plan_step(self, xt0: np.ndarray, d: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """One Gauss-Newton step of the horizon's problem about the current plan."""
        xs, a_all, b_all = self._linearized(xt0, d)
        h, grad = self._normal_equations(xs, a_all, b_all, ref, d)
        return self._step_from(h, grad)

    def _linearized(self, xt0: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, ...]:
        """The nominal trajectory (the plan simulated through the plant from ``xt0`` with
        the disturbance ``d``) and the plant's Jacobians along it, one per step."""
        n, m = self.settings.horizon, self.config.n_act
        plan = self._plan
        xs = np.empty((n + 1, 16))
        xs[0] = xt0
        for j in range(n):
            xs[j + 1] = np.asarray(self._step(xs[j], plan[j], d)[0]).reshape(-1)
        _, a_all, b_all = self._step_map(xs[:n].T, plan.T, np.tile(d, (n, 1)).T)
        a_all = np.asarray(a_all).reshape(16, n, 16).transpose(1, 0, 2)
        b_all = np.asarray(b_all).reshape(16, n, m).transpose(1, 0, 2)
        return xs, a_all, b_all

    def _normal_equations(
        self, xs: np.ndarray, a_all: np.ndarray, b_all: np.ndarray, ref: np.ndarray, d: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The Gauss-Newton Hessian and gradient of the cost in the plan's thrusts (N):
        the stage cost, the terminal cost-to-go (its target cancels the estimated
        disturbance ``d``) and the move weight."""
        st, cfg = self.settings, self.config
        n, m = st.horizon, cfg.n_act
        # outputs the cost reads: depth, pitch (deg), produced thrusts
        wz, wth, wt = self._weights
        g = self._gain
        rows = [_Z, _THETA, 12, 13, 14, 15]
        scale = np.array([1.0, _DEG, g, g, g, g])
        weight = np.array([wz, wth, wt, wt, wt, wt])
        steady = self._steady_thrust(ref) if st.stage_cost == "tracking" else np.zeros((n + 1, 4))
        h = np.zeros((n * m, n * m))
        grad = np.zeros(n * m)
        sens = np.zeros((16, n * m))  # d x_j / d plan, built forward
        for j in range(n):
            sens = a_all[j] @ sens
            sens[:, j * m : (j + 1) * m] += b_all[j]
            y = scale * xs[j + 1, rows]
            y[0] -= ref[j + 1]
            y[2:] -= steady[j + 1]
            jy = scale[:, None] * sens[rows]
            h += jy.T @ (weight[:, None] * jy)
            grad += jy.T @ (weight * y)
        if self._terminal is not None:  # the cost-to-go of the error left at the last step
            rows_t = [_Z, _THETA, 8, 10, 14, 15][: self._terminal.shape[0]]
            e = xs[n, rows_t] - self._terminal_target(ref, d)[: len(rows_t)]
            je = sens[rows_t]
            h += je.T @ self._terminal @ je
            grad += je.T @ (self._terminal @ e)
        # move weight on u_j - u_{j-1} (u_{-1}: the last command)
        if st.move_weight > 0.0:
            dmat = np.eye(n * m) - np.eye(n * m, k=-m)
            prev = np.zeros(n * m)
            prev[:m] = self._last
            r = self._plan.reshape(-1) @ dmat.T - prev
            h += st.move_weight * dmat.T @ dmat
            grad += st.move_weight * dmat.T @ r
        return 2.0 * h + 1e-9 * np.eye(n * m), 2.0 * grad

    def _step_from(self, h: np.ndarray, grad: np.ndarray) -> np.ndarray:
        """The plan after the step the QP of Hessian ``h`` and gradient ``grad`` gives,
        within the thrust limits when constrained; the plan unchanged when every solver
        fails."""
        st, cfg = self.settings, self.config
        n, m = st.horizon, cfg.n_act
        plan = self._plan
        lim = cfg.thrust_limit
        flat = plan.reshape(-1)
        clock = time.perf_counter()
        # in units of the thrust limit (the step in [-1 - u/lim, 1 - u/lim]): a QP whose
        # variables are all of order one, which the active-set solver needs
        hs, gs = h * lim * lim, grad * lim
        # a Levenberg-Marquardt term relative to the Hessian's scale keeps the QP well posed
        # where a long horizon's sensitivities span many orders of magnitude
        hs += (1e-7 * float(np.mean(np.diag(hs))) + 1e-12) * np.eye(hs.shape[0])
        lb, ub = -1.0 - flat / lim, 1.0 - flat / lim
        if not st.constrained:
            lb = ub = None
        step = None
        for solver in self._solvers:
            self.stats.solves += 1
            step = self._qp(hs, gs, lb=lb, ub=ub, solver=solver)
            if step is not None and np.all(np.isfinite(step)):
                break
            self.stats.failures += 1
            step = None
        self.last_info["qp_seconds"] = time.perf_counter() - clock
        if step is None:
            self.stats.fallbacks_shifted += 1
            return plan
        step = step * lim
        if not st.constrained:
            return (flat + step).reshape(n, m)
        return np.clip(flat + step, -lim, lim).reshape(n, m)

    def _terminal_target(self, ref: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Where the terminal cost wants the plan's last step, ``[z, theta, w, q, T3, T4]``
        (m, rad, m/s, rad/s, N): on the reference at its last slope, level, with the steady
        thrust that follows it and cancels the estimated disturbance ``d`` (heave force
        ``d[2]``, pitch moment ``d[4]``), so that the cost-to-go does not charge the thrust
        that holds the vehicle against it."""
        # the last point alone (its central differences read only the last two points)
        ss = self._steady_thrust(ref[-2:])[-1] - d[2] * self._alloc - d[4] * self._pitch_alloc
        rate = (ref[-1] - ref[-2]) / self.config.control_period
        return np.array([ref[-1], 0.0, rate, 0.0, ss[2], ss[3]])

    def _reference(self, obs: np.ndarray, n: int) -> np.ndarray:
        """The reference now and at the next ``n`` steps (m): the observation's preview,
        continued past its end at its last slope when ``extrapolate`` (else held) for as
        many steps as the preview is long, then held, and kept :data:`POOL_MARGIN` inside
        the pool (a dive ends in it)."""
        preview = self.config.reference(obs, self.config.preview_steps)
        if n + 1 <= preview.size:
            return preview[: n + 1].copy()
        slope = preview[-1] - preview[-2] if preview.size > 1 and self.settings.extrapolate else 0.0
        ahead = np.minimum(np.arange(1, n + 2 - preview.size), preview.size - 1)
        extra = preview[-1] + slope * ahead
        low = min(POOL_MARGIN, float(preview.min()))
        high = max(self.config.pool_depth - POOL_MARGIN, float(preview.max()))
        return np.concatenate([preview, np.clip(extra, low, high)])

    def _steady_thrust(self, ref: np.ndarray) -> np.ndarray:
        """The produced thrusts T1..T4 (N) that follow ``ref`` in steady state, at each of
        its points: the hover trim plus the heave force ``(m - Z_wdot) z_ref'' + d(z_ref')``
        (central differences) split over T3 and T4 with no pitch moment."""
        dt = self.config.control_period
        padded = np.concatenate([ref[:1], ref, ref[-1:]])
        rate = (padded[2:] - padded[:-2]) / (2.0 * dt)
        acc = (padded[2:] - 2.0 * padded[1:-1] + padded[:-2]) / (dt * dt)
        lin, quad = self._drag
        force = self._heave_mass * acc + (lin + quad * np.abs(rate)) * rate
        return self._trim + np.outer(force, self._alloc)

    def thrust(self, obs: np.ndarray) -> np.ndarray:
        clock = time.perf_counter()
        cfg, st = self.config, self.settings
        x, d = self._state(obs)
        # what the thrusters will get over the delay line: the commands already sent
        xt = np.concatenate([x, self._thrust])
        for pending in self._queue:
            xt = np.asarray(self._step(xt, pending[list(cfg.active)], d)[0]).reshape(-1)
        delay = cfg.delay_steps
        ref = self._reference(obs, delay + st.horizon)[delay:]
        if self._plan is None:  # start from the hover trim
            self._plan = np.tile(self._trim[list(cfg.active)], (st.horizon, 1))
        else:
            self._plan = np.vstack([self._plan[1:], self._plan[-1:]])
        for _ in range(st.iterations):
            self._plan = self._plan_step(xt, d, ref)
        u = self._plan[0]
        command = np.zeros(4)
        command[list(cfg.active)] = u
        # bookkeeping: the command enters the delay line; the oldest reaches the thrusters
        self._queue.append(command)
        applied = self._queue.popleft()
        self._thrust = applied + (self._thrust - applied) * self._decay
        self._last = u.copy()
        self.stats.solve_times.append(time.perf_counter() - clock)
        return command


class NMPCEKFAgent(NMPCAgent):
    """:class:`NMPCAgent` behind the extended Kalman filter (``nmpc-ekf``)."""

    name = "nmpc-ekf"

    def __init__(self, config: Any, settings: NMPCSettings | None = None, **overrides: Any):
        super().__init__(config, settings, estimator="ekf", **overrides)
