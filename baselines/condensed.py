"""The MPC's prediction model and its condensed QP (eqs. 6-10), built once per agent.

:func:`build_model` is the linearizer's model, ZOH-discretized with the thruster lag (an
:class:`~rov_gym.baselines.lti.LTIModel`);
:class:`CondensedMPC` turns the cost and constraints over the horizons into
``1/2 U' P U + q' U`` subject to ``G U <= h`` (see :mod:`rov_gym.baselines.mpc`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from rov_gym.baselines.base import EnvConfig
from rov_gym.baselines.linearize import (
    depth_pitch_model,
    discretize,
    heave_allocation,
    heave_model,
    with_thruster_lag,
)
from rov_gym.baselines.lti import LTIModel
from rov_gym.baselines.settings import MODELS
from rov_gym.vehicle import VehicleParams


def build_model(
    config: EnvConfig, model: str, damping: bool, lag: bool, w0: float = 0.0
) -> LTIModel:
    """The MPC's ZOH-discretized linear model for ``model`` (see the module docstring).

    Its outputs ``C`` select depth and depth rate (and pitch and pitch rate for
    ``"depth-pitch"``), the weighted outputs of eq. (7).

    With ``damping`` the drag is linearized about the heave speed ``w0`` (m/s): the
    Jacobian's slope ``Z_w + 2 Z_w|w| |w0|`` (without damping ``w0`` changes nothing).
    """
    return _build_model(config.vehicle, float(config.control_period), model, bool(damping),
                        bool(lag), float(w0))  # fmt: skip


# An MPC agent is built once per episode from the same few vehicles; the model is immutable
# (read-only matrices in a frozen dataclass), so one copy serves them all.
@lru_cache(maxsize=128)
def _build_model(p: VehicleParams, control_period: float, model: str, damping: bool, lag: bool,
                 w0: float) -> LTIModel:  # fmt: skip
    if model == "heave":
        a, b = heave_model(p, w0, damping=damping)  # states z, w; input Z
        alloc = np.zeros((4, 1))
        alloc[[2, 3], 0] = heave_allocation(p)
        out_rows, names = [0, 1], ("z", "w")
        states, lag_names = ["z", "w"], ["Z"]
    elif model == "depth-pitch":
        a, b = depth_pitch_model(p, w0, damping=damping)  # states z, theta, w, q; inputs T3, T4
        alloc = np.zeros((4, 2))
        alloc[2, 0] = alloc[3, 1] = 1.0
        out_rows, names = [0, 2, 1, 3], ("z", "w", "theta", "q")
        states, lag_names = ["z", "theta", "w", "q"], ["T3", "T4"]
    else:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    n = a.shape[0]
    tc = p.thruster_time_constant if lag else 0.0
    a, b = with_thruster_lag(a, b, tc)
    ad, bd = discretize(a, b, control_period)
    sel = np.zeros((len(out_rows), ad.shape[0]))
    sel[np.arange(len(out_rows)), out_rows] = 1.0
    return LTIModel(
        ad, bd, sel, control_period, tuple(states + lag_names if tc > 0 else states),
        names, model, n, slice(n, ad.shape[0]) if tc > 0 else slice(n, n), allocation=alloc,
    )  # fmt: skip


def _prediction(a: np.ndarray, b: np.ndarray, npp: int, nc: int) -> tuple[np.ndarray, ...]:
    """``Phi`` and ``Gamma`` of the prediction ``S = Phi s0 + Gamma U`` over ``npp`` steps,
    the inputs held after the ``nc``-th (move blocking)."""
    ns, nu = b.shape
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
    return phi, gamma


class CondensedMPC:
    """The condensed matrices of eqs. (6)-(10) for one model, horizon and weighting.

    Decision vector ``U = [u_0; ...; u_{N_C-1}]`` (input deviations from trim, N).
    """

    def __init__(
        self,
        model: LTIModel,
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
        a, b, c = model.a, model.b, model.c
        ns, nu = b.shape
        ny = c.shape[0]
        npp, nc = int(horizon), int(control_horizon)
        self.model, self.np, self.nc, self.nu, self.ny = model, npp, nc, nu, ny
        phi, gamma = _prediction(a, b, npp, nc)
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
        self._constraints(rate_limit, output_bounds)
        self.n_var = nc * nu

    def _constraints(
        self, rate_limit: float | None, output_bounds: dict[str, tuple[float, float]] | None
    ) -> None:
        """The inequality rows ``G U <= h_const + h_prev u_{-1} + h_state s0`` (eq. 10) of
        the move limit (N a step) and of the output bounds; ``g`` is ``None`` without them."""
        model, diff, e_prev = self.model, self.diff, self.e_prev
        ns, nu, ny, npp, nc = model.a.shape[0], self.nu, self.ny, self.np, self.nc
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
