"""Constrained linear MPC of the paper's Sec. III, condensed once into a QP solved through qpsolvers.

Cost (eqs. 6-9), over the prediction horizon ``N_P`` and the control horizon ``N_C``:

.. math::

    J = \\underbrace{\\tfrac12 \\sum_{i=1}^{N_P} \\|\\hat y(k+i|k) - r_y(k+i|k)\\|_Q^2}_{J_y\\ (7)}
      + \\underbrace{\\tfrac12 \\sum_{i=0}^{N_C-1} \\|u(k+i|k) - r_u(k+i|k)\\|_N^2}_{J_u\\ (8)}
      + \\underbrace{\\tfrac12 \\sum_{i=0}^{N_C-1} \\|\\Delta u(k+i|k)\\|_R^2}_{J_{\\Delta u}\\ (9)}

subject to the linear constraints of eq. (10) on ``Delta U``, ``U`` and ``Y``: the
thrust limits always, rate limits and output (depth) bounds when given. The input
is held after the control horizon (``u(k+i) = u(k+N_C-1)`` for ``i >= N_C``).

The prediction model is the linearizer's (:mod:`rov_gym.baselines.linearize`), ZOH-discretized
for the control period, with the thrusters' first-order lag as extra states (the
agent tracks the produced thrust from its own past commands, which the observation
carries). ``model="heave"`` is the paper's depth channel ``[z, w]`` with the heave
force as input, split over T3 and T4 without pitch moment, the pitch being held by
the paper's separate PI loop; ``model="depth-pitch"`` is the pitch-aware variant
with state ``[z, theta, w, q]`` and T3, T4 as inputs. The output reference comes
from the observation's preview; finite differences of the preview give the
reference rate and, through the model's mass, the input reference ``r_u`` (the
force that accelerates the vehicle along the reference).

Condensing: with ``S = Phi s_0 + Gamma U`` the cost is ``1/2 U' P U + q' U`` with
a constant ``P`` and ``q = H_s s_0 - H_y R_y - H_r R_u - H_p u_{-1}``; every matrix
is built once at construction. Each step only forms ``q`` and the right-hand sides
and calls the solver: Clarabel by default, or any solver qpsolvers has installed,
with ``P`` and ``G`` as ``scipy.sparse.csc_matrix`` for the sparse ones and dense
arrays for the dense ones, and the previous plan shifted by one step as the warm
start where the solver takes one.

Fallback. A solve that fails, or whose result is not finite or violates a
constraint by more than the tolerance, is never raised: the agent applies the
previous successful plan shifted by one step (while one is left), otherwise the PD
baseline on the same observation, clipped to the limits. ``agent.last_info``
(``{"status", "fallback", "solve_time", ...}``) says what happened at the last step
and ``agent.stats`` counts it.
"""

from __future__ import annotations

import math
import time
import warnings
from collections import deque
from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse as sp

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.baselines.base import AgentStats, EnvConfig, ThrustAgent
from rov_gym.baselines.condensed import (  # noqa: F401  (re-exported: the MPC's names)
    MODELS,
    CondensedMPC,
    build_model,
)
from rov_gym.baselines.linearize import heave_allocation, trim_thrust
from rov_gym.baselines.pd import (
    DepthPD,
    PDAgent,
    PitchPI,
    vertical_rate,
)
from rov_gym.baselines.settings import (  # noqa: F401  (re-exported: the MPC's choices)
    INPUT_REFERENCES,
    INTERFACES,
    MPCSettings,
    own_keywords,
)
from rov_gym.errors import ParameterError

#: qpsolvers backends that use an initial guess (their qpsolvers interface documents warm starts).
WARM_START_SOLVERS = frozenset(
    {"cvxopt", "daqp", "highs", "hpipm", "kvxopt", "mosek", "osqp", "proxqp", "pyqpmad",
     "qpalm", "qpoases", "qpswift", "scs", "sip"}
)  # fmt: skip


def available_solvers() -> list[str]:
    """The QP solvers qpsolvers can use here."""
    return list(qpsolvers.available_solvers)


class MPCAgent(ThrustAgent):
    """Hard-constrained MPC (eqs. 6-10) solved by a QP each step; optionally plus PD.

    Parameters
    ----------
    config:
        The task (:class:`~rov_gym.baselines.base.EnvConfig` or an env): vehicle, control
        period, limits, preview and actuation delay are read at construction.
    settings:
        A :class:`~rov_gym.baselines.settings.MPCSettings` (default: its defaults).
    **overrides:
        Fields of :class:`~rov_gym.baselines.settings.MPCSettings` replaced over ``settings``
        (an unknown one is a one-line error listing the allowed ones); they are:
    solver:
        Any name in ``qpsolvers.available_solvers`` (default ``"clarabel"``).
    horizon, control_horizon:
        ``N_P`` and ``N_C`` in control steps.
    depth_weight, rate_weight_output:
        ``Q`` on depth (N^2/m^2 scale, 1/m^2) and on depth rate (1/(m/s)^2); the depth
        weight's default is the tuning protocol's (``baselines/data/tuned.json``).
    pitch_weight, pitch_rate_weight:
        ``Q`` on pitch and pitch rate (``model="depth-pitch"`` only).
    input_weight:
        ``N``: weight on the input's distance from its reference (eq. 8), 1/N^2.
    move_weight:
        ``R``: weight on input moves (eq. 9), 1/N^2; default: the tuning protocol's.
    model:
        ``"heave"`` (paper) or ``"depth-pitch"``.
    damping:
        Include the plant's damping in the prediction model (the paper neglects it),
        linearized about ``linearization_speed``.
    linearization_speed:
        Heave speed (m/s) the damping is linearized about; default (None): the speed of the
        configured dive's cruise (its linear segment), where the drag matters.
    thruster_lag:
        Model the first-order thruster lag.
    rate_limit:
        Largest move of an input per step (N), or None.
    output_bounds:
        ``{"z": (lo, hi)}`` hard bounds on predicted outputs, or None.
    thrust_margin:
        Newtons kept free under the thrust limit for the pitch loop (and the PD).
    pd_gains:
        ``(kp, kd)`` of a PD added to the MPC's output (:mod:`rov_gym.baselines.mpc_pd`), or None.
    pitch_kp, pitch_ki, pitch_limit:
        The paper's PI pitch loop (used with ``model="heave"``).
    solver_options:
        Keyword options passed to the solver through qpsolvers.
    input_reference:
        ``r_u`` of eq. (8): ``"feedforward"`` (the force that accelerates the vehicle along
        the reference, default) or ``"trim"`` (``r_u = 0``: eq. (8) weighs the thrust's
        deviation from the hover trim).
    interface:
        ``"qpsolvers"`` (default) or ``"direct"``: DAQP's own ``daqp.solve`` on the same
        dense QP, skipping qpsolvers' per-call conversions (``solver="daqp"`` only).
    """

    name = "mpc"
    settings_class: type[MPCSettings] = MPCSettings

    def __init__(
        self, config: EnvConfig | Any, settings: MPCSettings | None = None, **overrides: Any
    ) -> None:
        #: The settings in use (validated; the tuning protocol's weights unless given).
        self.settings = st = self.build_settings(settings, overrides)
        self.config = cfg = EnvConfig.of(config)
        #: The cost weights in use (the tuning protocol's unless given).
        self.weights = st.weights
        if st.thrust_margin >= cfg.thrust_limit:
            raise ParameterError(
                f"thrust_margin must be below the thrust limit {cfg.thrust_limit} N, "
                f"got {st.thrust_margin}"
            )
        self.interface, self.input_reference = st.interface, st.input_reference
        self.solver = st.solver
        self.solver_options = dict(st.solver_options or {})
        self.model_name = model = st.model
        linearization_speed = st.linearization_speed
        if linearization_speed is None:
            linearization_speed = cfg.cruise_speed
        self.linearization_speed = float(linearization_speed) if st.damping else 0.0
        self.model = build_model(cfg, model, st.damping, st.thruster_lag,
                                 self.linearization_speed)  # fmt: skip
        #: The heave mass ``m - Z_wdot`` (kg) that turns the reference's acceleration into r_u.
        self.heave_mass = cfg.vehicle.mass - cfg.vehicle.added_mass[2]
        # the actuation delay (control periods from an action to the thrusters): a property
        # of the controller's own loop, known by design; the plan starts after the queue
        self.delay_steps = cfg.delay_steps
        self.trim = trim_thrust(cfg.vehicle)
        self.qp = self._condensed_qp(st, cfg.thrust_limit - st.thrust_margin)
        self.tolerance = 1e-5  # constraint check of a solution, relative to the bounds
        self._prepare_solver_data()
        self.pd = (
            None
            if st.pd_gains is None
            else DepthPD(cfg, st.pd_gains[0], st.pd_gains[1], st.pd_derivative)
        )
        self.pitch = (
            PitchPI(cfg, st.pitch_kp, st.pitch_ki, st.pitch_limit) if model == "heave" else None
        )
        self._fallback_pd = PDAgent(
            cfg, pitch_kp=st.pitch_kp, pitch_ki=st.pitch_ki, pitch_limit=st.pitch_limit
        )
        self._thrust_maps()
        self._reference_maps()
        self._decay = (
            math.exp(-cfg.control_period / cfg.vehicle.thruster_time_constant)
            if cfg.vehicle.thruster_time_constant > 0.0
            else 0.0
        )
        self.stats = AgentStats()
        self.last_info: dict[str, Any] = {}
        self.reset()

    # ----------------------------------------------------------------- set-up
    def _condensed_qp(self, st: MPCSettings, top: float) -> CondensedMPC:
        """The condensed QP of the settings ``st``, its input box from the thrust limits:
        ``T = trim + alloc u`` within ``+-top`` (N, the limit less the margin)."""
        alloc = self.model.allocation
        nu = alloc.shape[1]
        lower, upper = np.full(nu, -np.inf), np.full(nu, np.inf)
        for r in range(4):
            nz = np.flatnonzero(alloc[r])
            if nz.size == 0:
                continue
            j, c = int(nz[0]), alloc[r, nz[0]]
            lo, hi = sorted(((-top - self.trim[r]) / c, (top - self.trim[r]) / c))
            lower[j], upper[j] = max(lower[j], lo), min(upper[j], hi)
        weights = (
            [st.depth_weight, st.rate_weight_output]
            if st.model == "heave"
            else [st.depth_weight, st.rate_weight_output, st.pitch_weight, st.pitch_rate_weight]
        )
        return CondensedMPC(
            self.model,
            st.horizon,
            st.control_horizon,
            np.asarray(weights, float),
            st.input_weight,
            st.move_weight,
            lower,
            upper,
            st.rate_limit,
            st.output_bounds,
        )

    def _thrust_maps(self) -> None:
        """The maps between the thrusts T1..T4 and the model's input, and the input
        reference's split of a heave force."""
        vehicle = self.config.vehicle
        self._pinv_alloc = np.linalg.pinv(self.model.allocation)
        # thrusts T1..T4 -> the model's input: the heave row of the thrust map for the heave
        # model (the heave force T3 and T4 make, whatever the pitch loop added to them), the
        # vertical thrusters themselves for the depth-pitch model
        self._thrust_to_input = (
            vehicle.thrust_map[[2], :].copy() if self.model_name == "heave" else self._pinv_alloc
        )
        self._heave_split = np.zeros(4)
        self._heave_split[[2, 3]] = heave_allocation(vehicle)
        # the input reference r_u: a heave force as the model's inputs
        self._input_split = self._pinv_alloc @ self._heave_split

    def _prepare_solver_data(self) -> None:
        qp = self.qp
        self._sparse = self.solver in qpsolvers.sparse_solvers and self.interface != "direct"
        self._warm = self.solver in WARM_START_SOLVERS
        self._tol = self.tolerance * (1.0 + float(np.max(np.abs(qp.ub), initial=1.0)))
        if self.interface == "direct":
            from ctypes import c_int

            m = 0 if qp.g is None else qp.g.shape[0]
            self._daqp_a = np.zeros((0, qp.n_var)) if qp.g is None else np.ascontiguousarray(qp.g)
            self._daqp_upper = qp.ub.copy()
            self._daqp_lower = np.concatenate([qp.lb, np.full(m, -1e30)])
            self._daqp_sense = np.zeros(qp.n_var + m, dtype=c_int)
        if self._sparse:
            # the box as rows of G once, so that qpsolvers stacks nothing per step
            eye = sp.identity(qp.n_var, format="csc")
            rows = ([] if qp.g is None else [sp.csc_matrix(qp.g)]) + [eye, -eye]
            self._p = sp.csc_matrix(qp.p)
            self._g = sp.vstack(rows, format="csc")
            self._h_box = np.concatenate([qp.ub, -qp.lb])
        else:
            self._p, self._g = qp.p, qp.g

    def reset(self) -> None:
        """Start of an episode: forget the plan, the thrust estimate and the loops' memory."""
        self._plan: np.ndarray | None = None
        self._plan_age = 0
        self._u_last: np.ndarray | None = None
        self._produced = np.zeros(4)  # the env starts with zero thrust
        # commands sent but not yet at the thrusters (the env's delay queue starts with zeros)
        self._in_flight: deque = deque([np.zeros(4)] * self.delay_steps)
        if self.pd is not None:
            self.pd.reset()
        if self.pitch is not None:
            self.pitch.reset()
        self._fallback_pd.reset()

    # ------------------------------------------------------------------ steps
    def _state(self, obs: np.ndarray) -> np.ndarray:
        """The model's state from the observation and the tracked produced thrust."""
        z, zdot = obs[O.DEPTH], vertical_rate(obs)
        lag = self._thrust_to_input @ (self._produced - self.trim)
        if self.model_name == "heave":
            base = [z, zdot]
        else:
            base = [z, obs[O.PITCH], zdot, obs[O.Q]]
        return np.concatenate([base, lag[: self.model.lag.stop - self.model.lag.start]])

    def references(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``R_y`` (outputs over N_P) and ``R_u`` (inputs over N_C) from the preview.

        The reference rate and acceleration are central differences of the preview
        (one-sided at its ends), and ``r_u`` is the heave force ``(m - Z_wdot) z_ref''``
        that accelerates the vehicle along the reference, as the model's inputs.
        """
        d = self.delay_steps  # shifted by the actuation delay, as the step's cost is
        ref = self.config.reference(obs, self.qp.np + 1 + d)[d:]
        return self._ref_to_y @ ref, self._ref_to_u @ ref

    def _reference_maps(self) -> None:
        """Linear maps from the preview (N_P + 2 values) to R_y and R_u, built once."""
        qp, dt = self.qp, self.config.control_period
        n = qp.np + 2
        grad = np.gradient(np.eye(n), dt, axis=0)  # rate = grad @ ref, as np.gradient does
        to_y = np.zeros((qp.np, qp.ny, n))
        to_y[:, 0, :] = np.eye(n)[1 : qp.np + 1]
        to_y[:, 1, :] = grad[1 : qp.np + 1]
        heave = self.heave_mass * (grad @ grad)[: qp.nc]
        self._ref_to_y = to_y.reshape(qp.np * qp.ny, n)
        self._ref_to_u = np.einsum("in,j->ijn", heave, self._input_split).reshape(-1, n)
        offset = np.zeros(qp.nu)
        if self.input_reference == "trim":
            # r_u = 0: eq. (8) weighs the thrust's deviation from the hover trim
            self._ref_to_u = np.zeros_like(self._ref_to_u)
        # the condensed cost's linear term then needs one product with the preview
        self._h_ref = qp.h_y @ self._ref_to_y + qp.h_r @ self._ref_to_u
        self._q_const = -qp.h_r @ np.tile(offset, qp.nc)

    def _solve(
        self, q: np.ndarray, h: np.ndarray | None, s0: np.ndarray, u_prev: np.ndarray
    ) -> tuple[np.ndarray | None, str]:
        """Solve the step's QP for state ``s0`` and last input ``u_prev``: (plan or None, status)."""
        qp = self.qp
        init = None
        if self._warm and self._plan is not None:
            init = np.concatenate([self._plan[qp.nu :], self._plan[-qp.nu :]])
        if self.interface == "direct":
            problem = None
        elif self._sparse:
            h_all = self._h_box if h is None else np.concatenate([h, self._h_box])
            problem = qpsolvers.Problem(self._p, q, self._g, h_all)
        else:
            problem = qpsolvers.Problem(self._p, q, self._g, h, lb=qp.lb, ub=qp.ub)
        try:
            if self.interface == "direct":
                x, found = self._solve_daqp_direct(q, h, init)
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    sol = qpsolvers.solve_problem(
                        problem, self.solver, initvals=init, **self.solver_options
                    )
                x, found = sol.x, sol.found
        except Exception as exc:  # a solver's own failure must not end the episode
            return None, f"error: {type(exc).__name__}: {exc}"
        if not found or x is None:
            return None, "not solved"
        x = np.asarray(x, dtype=float)
        if x.shape != (qp.n_var,) or not np.all(np.isfinite(x)):
            return None, "non-finite result"
        tol = self._tol
        viol = max(float(np.max(qp.lb - x)), float(np.max(x - qp.ub)))
        if h is not None:
            viol = max(viol, float(np.max(qp.g @ x - h)))
        if viol > tol:
            return None, f"constraint violated by {viol:.3g}"
        return x, "solved"

    def _solve_daqp_direct(
        self, q: np.ndarray, h: np.ndarray | None, init: np.ndarray | None
    ) -> tuple[np.ndarray, bool]:
        """DAQP's own interface on the dense condensed QP (bounds first, then the rows of G)."""
        import daqp

        upper = self._daqp_upper if h is None else np.concatenate([self.qp.ub, h])
        x, _, flag, _ = daqp.solve(
            self.qp.p, q, self._daqp_a, upper, self._daqp_lower, self._daqp_sense,
            primal_start=init, **self.solver_options,
        )  # fmt: skip
        return x, flag > 0

    def _through_delay(self, s0: np.ndarray) -> np.ndarray:
        """``s0`` propagated through the commands in flight: the state when this step's
        command reaches the thrusters, ``s_d = A^d s_0 + sum_i A^{d-1-i} B u_i``."""
        if not self.delay_steps:
            return s0
        n = self.model.a.shape[0]
        s = s0.copy()
        for command in self._in_flight:
            s[:n] = self.model.a @ s[:n] + self.model.b @ (
                self._thrust_to_input @ (command - self.trim)
            )
        return s

    def _planned_input(self, plan: np.ndarray | None) -> tuple[np.ndarray | None, str | None]:
        """This step's input from the step's ``plan`` (``None``: the solve failed) and its
        fallback: ``None``, ``"shifted"`` (the last plan one step on) or ``"pd"`` (no input:
        the PD acts)."""
        qp = self.qp
        if plan is not None:
            self._plan, self._plan_age = plan, 0
            return plan[: qp.nu], None
        self.stats.failures += 1
        if self._plan is not None and self._plan_age + 1 < qp.nc:
            self._plan_age += 1
            self.stats.fallbacks_shifted += 1
            return self._plan[self._plan_age * qp.nu : (self._plan_age + 1) * qp.nu], "shifted"
        self._plan = None
        self.stats.fallbacks_pd += 1
        return None, "pd"

    def _command(self, obs: np.ndarray, u: np.ndarray | None, fallback: str | None) -> np.ndarray:
        """Commanded thrusts T1..T4 (N): the MPC's input ``u`` with the PD and the pitch
        loop added, or the fallback PD's; the fallback's memory kept current either way."""
        if fallback == "pd":
            self._u_last = None
            return self._fallback_pd.thrust(obs)
        qp = self.qp
        # the input as the actuators can apply it (a penalty plan may ask for more)
        self._u_last = np.clip(u, qp.lb[: qp.nu], qp.ub[: qp.nu])
        thrust = self.trim + self.model.allocation @ u
        if self.pd is not None:
            ref = self.config.reference(obs, 1)
            thrust = thrust + self._heave_split * self.pd(obs, ref)
        if self.pitch is not None:
            thrust = thrust + self.pitch(obs[O.PITCH])
        self._fallback_pd.thrust(obs)  # keep the fallback's derivative memory current
        return thrust

    def thrust(self, obs: np.ndarray) -> np.ndarray:
        """Commanded thrusts T1..T4 (N) before clipping, for one validated observation."""
        cfg, qp = self.config, self.qp
        applied = cfg.previous_command(obs)
        if self.delay_steps:
            self._in_flight.append(applied)
            applied = self._in_flight.popleft()
        # the produced thrust after the last command (the env's first-order lag, exactly)
        self._produced = self._decay * self._produced + (1.0 - self._decay) * applied
        t0 = time.perf_counter()
        s0 = self._through_delay(self._state(obs))
        # Delta u (eq. 9) is the move of the MPC's own input: the loops added after it
        # (PD, PI) are not the MPC's moves; the observed previous command is used only when
        # the MPC has no previous input of its own (episode start, after a PD fallback)
        if self._u_last is None:
            u_prev = self._thrust_to_input @ (cfg.previous_command(obs) - self.trim)
        else:
            u_prev = self._u_last
        # q = H_s s0 - H_y R_y - H_r R_u - H_p u_prev with R_y, R_u linear in the preview
        # with a delay of d steps the plan's first move acts from step k + d: the preview shifted
        d = self.delay_steps
        q = qp.h_s @ s0 - self._h_ref @ cfg.reference(obs, qp.np + 1 + d)[d:] - qp.h_p @ u_prev
        q = q + self._q_const
        h = qp.rhs(s0, u_prev)
        plan, status = self._solve(q, h, s0, u_prev)
        elapsed = time.perf_counter() - t0
        self.stats.solves += 1
        self.stats.solve_times.append(elapsed)
        u, fallback = self._planned_input(plan)
        thrust = self._command(obs, u, fallback)
        self.last_info = {
            "status": status,
            "fallback": fallback,
            "solve_time": elapsed,
            "plan": None if self._plan is None else self._plan.copy(),
            "thrust_command": thrust,
        }
        return thrust
