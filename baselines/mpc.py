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
from dataclasses import dataclass
from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse as sp

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.baselines.base import AgentStats, EnvConfig, ThrustAgent
from rov_gym.baselines.linearize import (
    depth_pitch_model,
    discretize,
    heave_allocation,
    heave_model,
    trim_thrust,
    with_thruster_lag,
)
from rov_gym.baselines.pd import (
    DEFAULT_PITCH_KI,
    DEFAULT_PITCH_KP,
    DepthPD,
    PDAgent,
    PitchPI,
    vertical_rate,
)

MODELS = ("heave", "depth-pitch")
#: How the QP reaches the solver: through qpsolvers, or DAQP's own call (the fastest path).
INTERFACES = ("qpsolvers", "direct")
#: qpsolvers backends that use an initial guess (their qpsolvers interface documents warm starts).
WARM_START_SOLVERS = frozenset(
    {"cvxopt", "daqp", "highs", "hpipm", "kvxopt", "mosek", "osqp", "proxqp", "pyqpmad",
     "qpalm", "qpoases", "qpswift", "scs", "sip"}
)  # fmt: skip


def available_solvers() -> list[str]:
    """The QP solvers qpsolvers can use here."""
    return list(qpsolvers.available_solvers)


@dataclass
class PredictionModel:
    """A discrete LTI prediction model ``s+ = A s + B u`` with what the MPC needs to use it."""

    a: np.ndarray
    b: np.ndarray
    outputs: np.ndarray
    """Rows selecting the weighted outputs (depth and depth rate, pitch and pitch rate)."""
    output_names: tuple
    allocation: np.ndarray
    """4 x n_u map from the input deviation to thrusts T1..T4 (N)."""
    lag_states: slice
    """Where the produced-input states sit in ``s`` (empty without lag)."""
    depth_row: int
    rate_row: int
    heave_mass: float


def build_model(config: EnvConfig, model: str, damping: bool, lag: bool) -> PredictionModel:
    """The ZOH-discretized linear model for ``model`` (see the module docstring)."""
    p = config.vehicle
    if model == "heave":
        a, b = heave_model(p, damping=damping)  # states z, w; input Z
        alloc = np.zeros((4, 1))
        alloc[[2, 3], 0] = heave_allocation(p)
        out_rows, names = [0, 1], ("z", "w")
    elif model == "depth-pitch":
        a, b = depth_pitch_model(p, damping=damping)  # states z, theta, w, q; inputs T3, T4
        alloc = np.zeros((4, 2))
        alloc[2, 0] = alloc[3, 1] = 1.0
        out_rows, names = [0, 2, 1, 3], ("z", "w", "theta", "q")
    else:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    n = a.shape[0]
    tc = p.thruster_time_constant if lag else 0.0
    a, b = with_thruster_lag(a, b, tc)
    ad, bd = discretize(a, b, config.control_period)
    sel = np.zeros((len(out_rows), ad.shape[0]))
    sel[np.arange(len(out_rows)), out_rows] = 1.0
    m33 = p.mass - p.added_mass[2]
    return PredictionModel(
        ad, bd, sel, names, alloc, slice(n, ad.shape[0]) if tc > 0 else slice(n, n), 0, 1, m33
    )


class CondensedMPC:
    """The condensed matrices of eqs. (6)-(10) for one model, horizon and weighting.

    Decision vector ``U = [u_0; ...; u_{N_C-1}]`` (input deviations from trim, N).
    """

    def __init__(
        self,
        model: PredictionModel,
        horizon: int,
        control_horizon: int,
        output_weights: np.ndarray,
        input_weight: float,
        rate_weight: float,
        input_lower: np.ndarray,
        input_upper: np.ndarray,
        rate_limit: float | None,
        output_bounds: dict[str, tuple[float, float]] | None,
    ) -> None:
        if not (isinstance(horizon, (int, np.integer)) and horizon >= 1):
            raise ValueError(f"horizon (N_P) must be an integer >= 1, got {horizon!r}")
        if not (isinstance(control_horizon, (int, np.integer)) and 1 <= control_horizon <= horizon):
            raise ValueError(
                f"control_horizon (N_C) must be an integer in [1, N_P={horizon}], "
                f"got {control_horizon!r}"
            )
        a, b, c = model.a, model.b, model.outputs
        ns, nu = b.shape
        ny = c.shape[0]
        npp, nc = int(horizon), int(control_horizon)
        self.model, self.np, self.nc, self.nu, self.ny = model, npp, nc, nu, ny
        # prediction S = Phi s0 + Gamma U, inputs held after N_C (move blocking)
        phi = np.zeros((npp * ns, ns))
        gamma = np.zeros((npp * ns, nc * nu))
        ap = np.eye(ns)
        powers = [ap]
        for _ in range(npp):
            ap = a @ ap
            powers.append(ap)
        for i in range(npp):  # row block i predicts s_{i+1}
            phi[i * ns : (i + 1) * ns] = powers[i + 1]
            for j in range(i + 1):
                col = min(j, nc - 1)
                gamma[i * ns : (i + 1) * ns, col * nu : (col + 1) * nu] += powers[i - j] @ b
        cbar = np.kron(np.eye(npp), c)
        qbar = np.kron(np.eye(npp), np.diag(output_weights))
        self.phi_y, self.gamma_y = cbar @ phi, cbar @ gamma  # predicted outputs
        nbar = input_weight * np.eye(nc * nu)
        diff = np.eye(nc * nu) - np.eye(nc * nu, k=-nu)  # Delta U = D U - E u_{-1}
        e_prev = np.zeros((nc * nu, nu))
        e_prev[:nu] = np.eye(nu)
        rbar = rate_weight * np.eye(nc * nu)
        self.p = self.gamma_y.T @ qbar @ self.gamma_y + nbar + diff.T @ rbar @ diff
        self.p = 0.5 * (self.p + self.p.T)
        self.h_s = self.gamma_y.T @ qbar @ self.phi_y
        self.h_y = self.gamma_y.T @ qbar
        self.h_r = nbar
        self.h_p = diff.T @ rbar @ e_prev
        # constraints (eq. 10): box on U, rows for Delta U and Y
        self.lb = np.tile(np.asarray(input_lower, float), nc)
        self.ub = np.tile(np.asarray(input_upper, float), nc)
        self.diff, self.e_prev, self.rate_limit = diff, e_prev, rate_limit
        self.output_bounds: list[tuple[np.ndarray, np.ndarray, float, float]] = []
        g_rows, self._h_const, self._h_prev, self._h_state = [], [], [], []
        if rate_limit is not None:
            if not (rate_limit > 0.0 and math.isfinite(rate_limit)):
                raise ValueError(f"rate_limit must be a finite number > 0 N, got {rate_limit!r}")
            for sign in (1.0, -1.0):
                g_rows.append(sign * diff)
                self._h_const.append(np.full(nc * nu, rate_limit))
                self._h_prev.append(sign * e_prev)
                self._h_state.append(np.zeros((nc * nu, ns)))
        for name, (lo, hi) in (output_bounds or {}).items():
            if name not in model.output_names:
                raise ValueError(
                    f"output_bounds key {name!r} is not an output; known: {model.output_names}"
                )
            k = model.output_names.index(name)
            rows = slice(k, npp * ny, ny)
            self.output_bounds.append((self.gamma_y[rows], self.phi_y[rows], float(lo), float(hi)))
            for sign, bound in ((1.0, hi), (-1.0, -lo)):
                if math.isfinite(bound):
                    g_rows.append(sign * self.gamma_y[rows])
                    self._h_const.append(np.full(npp, float(bound)))
                    self._h_prev.append(np.zeros((npp, nu)))
                    self._h_state.append(-sign * self.phi_y[rows])
        if g_rows:
            self.g = np.vstack(g_rows)
            self.h_const = np.concatenate(self._h_const)
            self.h_prev = np.vstack(self._h_prev)
            self.h_state = np.vstack(self._h_state)
        else:
            self.g = None
        self.n_var = nc * nu

    def linear_term(
        self, s0: np.ndarray, ry: np.ndarray, ru: np.ndarray, u_prev: np.ndarray
    ) -> np.ndarray:
        """``q`` of the condensed cost for state ``s0``, references ``R_y``, ``R_u``, last input."""
        return self.h_s @ s0 - self.h_y @ ry - self.h_r @ ru - self.h_p @ u_prev

    def rhs(self, s0: np.ndarray, u_prev: np.ndarray) -> np.ndarray | None:
        """``h`` of ``G U <= h`` for the current state and last input (None without rows)."""
        if self.g is None:
            return None
        return self.h_const + self.h_prev @ u_prev + self.h_state @ s0

    def cost(self, u: np.ndarray, q: np.ndarray) -> float:
        """The condensed cost ``1/2 U' P U + q' U`` (constant terms left out)."""
        return float(0.5 * u @ self.p @ u + q @ u)


class MPCAgent(ThrustAgent):
    """Hard-constrained MPC (eqs. 6-10) solved by a QP each step; optionally plus PD.

    Parameters
    ----------
    env:
        A PoseiBoT-Depth env (vehicle, control period, limits, preview read at construction).
    solver:
        Any name in ``qpsolvers.available_solvers`` (default ``"clarabel"``).
    horizon, control_horizon:
        ``N_P`` and ``N_C`` in control steps.
    depth_weight, rate_weight_output:
        ``Q`` on depth (N^2/m^2 scale, 1/m^2) and on depth rate (1/(m/s)^2).
    pitch_weight, pitch_rate_weight:
        ``Q`` on pitch and pitch rate (``model="depth-pitch"`` only).
    input_weight:
        ``N``: weight on the input's distance from its reference (eq. 8), 1/N^2.
    move_weight:
        ``R``: weight on input moves (eq. 9), 1/N^2.
    model:
        ``"heave"`` (paper) or ``"depth-pitch"``.
    damping:
        Include the plant's linear damping in the prediction model (the paper neglects it).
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
    interface:
        ``"qpsolvers"`` (default) or ``"direct"``: DAQP's own ``daqp.solve`` on the same
        dense QP, skipping qpsolvers' per-call conversions (``solver="daqp"`` only).
    """

    name = "mpc"

    def __init__(
        self,
        env: Any,
        solver: str = "clarabel",
        horizon: int = 20,
        control_horizon: int = 5,
        depth_weight: float = 1.0e4,
        rate_weight_output: float = 0.0,
        pitch_weight: float = 1.0e3,
        pitch_rate_weight: float = 0.0,
        input_weight: float = 1.0e-3,
        move_weight: float = 1.0,
        model: str = "heave",
        damping: bool = False,
        thruster_lag: bool = True,
        rate_limit: float | None = None,
        output_bounds: dict[str, tuple[float, float]] | None = None,
        thrust_margin: float = 5.0,
        pd_gains: tuple[float, float] | None = None,
        pd_derivative: str = "difference",
        pitch_kp: float = DEFAULT_PITCH_KP,
        pitch_ki: float = DEFAULT_PITCH_KI,
        pitch_limit: float = 5.0,
        solver_options: dict[str, Any] | None = None,
        interface: str = "qpsolvers",
    ) -> None:
        self.config = cfg = EnvConfig.from_env(env)
        if interface not in INTERFACES:
            raise ValueError(f"interface must be one of {INTERFACES}, got {interface!r}")
        if interface == "direct" and solver != "daqp":
            raise ValueError(f"interface='direct' exists for solver 'daqp' only, got {solver!r}")
        self.interface = interface
        if solver not in qpsolvers.available_solvers:
            raise ValueError(
                f"solver {solver!r} is not installed for qpsolvers; available: "
                f"{sorted(qpsolvers.available_solvers)}"
            )
        for nm, v in (
            ("depth_weight", depth_weight),
            ("rate_weight_output", rate_weight_output),
            ("pitch_weight", pitch_weight),
            ("pitch_rate_weight", pitch_rate_weight),
            ("input_weight", input_weight),
            ("thrust_margin", thrust_margin),
        ):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{nm} must be a finite number >= 0, got {v!r}")
        if not (math.isfinite(move_weight) and move_weight > 0.0):
            raise ValueError(f"move_weight (R) must be a finite number > 0, got {move_weight!r}")
        if thrust_margin >= cfg.thrust_limit:
            raise ValueError(
                f"thrust_margin must be below the thrust limit {cfg.thrust_limit} N, got {thrust_margin}"
            )
        self.solver = solver
        self.solver_options = dict(solver_options or {})
        self.model_name = model
        self.model = build_model(cfg, model, damping, thruster_lag)
        self.trim = trim_thrust(cfg.vehicle)
        alloc = self.model.allocation
        # input box from the thrust limits: T = trim + alloc u within +-(limit - margin)
        top = cfg.thrust_limit - thrust_margin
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
            [depth_weight, rate_weight_output]
            if model == "heave"
            else [depth_weight, rate_weight_output, pitch_weight, pitch_rate_weight]
        )
        self.qp = CondensedMPC(
            self.model,
            horizon,
            control_horizon,
            np.asarray(weights, float),
            input_weight,
            move_weight,
            lower,
            upper,
            rate_limit,
            output_bounds,
        )
        self.tolerance = 1e-5  # constraint check of a solution, relative to the bounds
        self._prepare_solver_data()
        self.pd = (
            None if pd_gains is None else DepthPD(cfg, pd_gains[0], pd_gains[1], pd_derivative)
        )
        self.pitch = PitchPI(cfg, pitch_kp, pitch_ki, pitch_limit) if model == "heave" else None
        self._fallback_pd = PDAgent(
            env, pitch_kp=pitch_kp, pitch_ki=pitch_ki, pitch_limit=pitch_limit
        )
        self._pinv_alloc = np.linalg.pinv(alloc)
        self._heave_split = np.zeros(4)
        self._heave_split[[2, 3]] = heave_allocation(cfg.vehicle)
        # the input reference r_u: a heave force as the model's inputs
        self._input_split = self._pinv_alloc @ self._heave_split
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
        if self.pd is not None:
            self.pd.reset()
        if self.pitch is not None:
            self.pitch.reset()
        self._fallback_pd.reset()

    # ------------------------------------------------------------------ steps
    def _state(self, obs: np.ndarray) -> np.ndarray:
        """The model's state from the observation and the tracked produced thrust."""
        z, zdot = obs[O.DEPTH], vertical_rate(obs)
        lag = self._pinv_alloc @ (self._produced - self.trim)
        if self.model_name == "heave":
            base = [z, zdot]
        else:
            base = [z, obs[O.PITCH], zdot, obs[O.Q]]
        return np.concatenate(
            [base, lag[: self.model.lag_states.stop - self.model.lag_states.start]]
        )

    def references(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``R_y`` (outputs over N_P) and ``R_u`` (inputs over N_C) from the preview.

        The reference rate and acceleration are central differences of the preview
        (one-sided at its ends), and ``r_u`` is the heave force ``(m - Z_wdot) z_ref''``
        that accelerates the vehicle along the reference, as the model's inputs.
        """
        ref = self.config.reference(obs, self.qp.np + 1)
        return self._ref_to_y @ ref, self._ref_to_u @ ref

    def _reference_maps(self) -> None:
        """Linear maps from the preview (N_P + 2 values) to R_y and R_u, built once."""
        qp, dt = self.qp, self.config.control_period
        n = qp.np + 2
        grad = np.gradient(np.eye(n), dt, axis=0)  # rate = grad @ ref, as np.gradient does
        to_y = np.zeros((qp.np, qp.ny, n))
        to_y[:, 0, :] = np.eye(n)[1 : qp.np + 1]
        to_y[:, 1, :] = grad[1 : qp.np + 1]
        heave = self.model.heave_mass * (grad @ grad)[: qp.nc]
        self._ref_to_y = to_y.reshape(qp.np * qp.ny, n)
        self._ref_to_u = np.einsum("in,j->ijn", heave, self._input_split).reshape(-1, n)
        # the condensed cost's linear term then needs one product with the preview
        self._h_ref = qp.h_y @ self._ref_to_y + qp.h_r @ self._ref_to_u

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

    def thrust(self, obs: np.ndarray) -> np.ndarray:
        """Commanded thrusts T1..T4 (N) before clipping, for one validated observation."""
        cfg, qp = self.config, self.qp
        # the produced thrust after the last command (the env's first-order lag, exactly)
        self._produced = self._decay * self._produced + (1.0 - self._decay) * cfg.previous_command(
            obs
        )
        t0 = time.perf_counter()
        s0 = self._state(obs)
        # Delta u (eq. 9) is the move of the MPC's own input: the loops added after it
        # (PD, PI) are not the MPC's moves; the observed previous command is used only when
        # the MPC has no previous input of its own (episode start, after a PD fallback)
        if self._u_last is None:
            u_prev = self._pinv_alloc @ (cfg.previous_command(obs) - self.trim)
        else:
            u_prev = self._u_last
        # q = H_s s0 - H_y R_y - H_r R_u - H_p u_prev with R_y, R_u linear in the preview
        q = qp.h_s @ s0 - self._h_ref @ cfg.reference(obs, qp.np + 1) - qp.h_p @ u_prev
        h = qp.rhs(s0, u_prev)
        plan, status = self._solve(q, h, s0, u_prev)
        elapsed = time.perf_counter() - t0
        self.stats.solves += 1
        self.stats.solve_times.append(elapsed)
        fallback = None
        if plan is not None:
            self._plan, self._plan_age = plan, 0
            u = plan[: qp.nu]
        else:
            self.stats.failures += 1
            if self._plan is not None and self._plan_age + 1 < qp.nc:
                self._plan_age += 1
                u = self._plan[self._plan_age * qp.nu : (self._plan_age + 1) * qp.nu]
                fallback = "shifted"
                self.stats.fallbacks_shifted += 1
            else:
                self._plan = None
                fallback = "pd"
                self.stats.fallbacks_pd += 1
        if fallback == "pd":
            self._u_last = None
            thrust = self._fallback_pd.thrust(obs)
        else:
            # the input as the actuators can apply it (a penalty plan may ask for more)
            self._u_last = np.clip(u, qp.lb[: qp.nu], qp.ub[: qp.nu])
            thrust = self.trim + self.model.allocation @ u
            if self.pd is not None:
                ref = cfg.reference(obs, 1)
                thrust = thrust + self._heave_split * self.pd(obs, ref)
            if self.pitch is not None:
                thrust = thrust + self.pitch(obs[O.PITCH])
        if fallback != "pd":
            self._fallback_pd.thrust(obs)  # keep the fallback's derivative memory current
        self.last_info = {
            "status": status,
            "fallback": fallback,
            "solve_time": elapsed,
            "plan": None if self._plan is None else self._plan.copy(),
            "thrust_command": thrust,
        }
        return thrust
