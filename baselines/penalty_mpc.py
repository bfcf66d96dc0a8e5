"""MPC with the constraints adjoined to the cost as quadratic penalties (eqs. 11-13).

.. math::

    J_C = J + \\sum_{j=1}^{M} \\mathbf{B}_j \\quad (12), \\qquad
    \\mathbf{B}_j = \\sum_{i} B(l_j, p_j, t_j, z_j(k+i)) \\quad (13), \\qquad
    B(l, p, t, z) = p \\left(\\frac{z - t}{l}\\right)^2 \\quad (11)

For every constraint of eq. (10) with an allowed interval ``[lo, hi]`` (thrust
limits, rate limits, two-sided output bounds) the quadratic-type penalty is
centred at ``t = (lo + hi) / 2`` with ``l = (hi - lo) / 2``: it is worth ``p`` at
either limit and grows quadratically beyond. Every term is quadratic in ``U``
with a constant Hessian, so ``J_C`` has one constant Hessian: it is factored once
(Cholesky) at construction and each step is one triangular solve of fixed cost,
the deterministic execution time that the paper's Sec. III asks for. The price
is that the limits are no longer guaranteed: a plan that exceeds a thrust limit
is clipped by the actuator (and the env), and ``stats["clipped"]`` and
``stats["max_violation"]`` record how often and by how much.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg

from rov_gym.baselines.base import EnvConfig
from rov_gym.baselines.mpc import MPCAgent


class PenaltyMPCAgent(MPCAgent):
    """The MPC of :class:`~rov_gym.baselines.mpc.MPCAgent` with penalties instead of hard constraints.

    Parameters
    ----------
    config:
        An :class:`~rov_gym.baselines.base.EnvConfig` (or an env).
    penalty_weight:
        ``p`` of eq. (11), the penalty at a limit (the same scale as the cost ``J``).
    **kwargs:
        Everything :class:`~rov_gym.baselines.mpc.MPCAgent` takes except ``solver``.
    """

    name = "penalty-mpc"

    def __init__(
        self, config: EnvConfig | Any, penalty_weight: float = 1.0e3, **kwargs: Any
    ) -> None:
        if "solver" in kwargs:
            raise TypeError("penalty-mpc has no QP solver to choose: each step is a linear solve")
        if not (math.isfinite(penalty_weight) and penalty_weight >= 0.0):
            raise ValueError(f"penalty_weight must be a finite number >= 0, got {penalty_weight!r}")
        self.penalty_weight = float(penalty_weight)
        super().__init__(config, **kwargs)

    def _prepare_solver_data(self) -> None:
        qp, p = self.qp, self.penalty_weight
        hess = qp.p.copy()
        # each penalty p ((F U + f0 - t) / l)^2 adds 2 p / l^2 F'F to the Hessian of 1/2 U'PU
        # and 2 p / l^2 F'(f0 - t) to the linear term
        centre = 0.5 * (qp.lb + qp.ub)
        half = 0.5 * (qp.ub - qp.lb)
        w = 2.0 * p / half**2
        hess += np.diag(w)
        self._box = (w, centre)
        if qp.rate_limit is not None:
            wr = 2.0 * p / qp.rate_limit**2
            hess += wr * qp.diff.T @ qp.diff
            self._rate = wr * qp.diff.T @ qp.e_prev  # q term: -wr D' E u_prev
        else:
            self._rate = None
        self._outputs = []
        for f_u, f_s, lo, hi in qp.output_bounds:
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise ValueError(
                    "penalty-mpc needs two-sided finite output bounds (a quadratic penalty is "
                    f"centred between them), got ({lo}, {hi})"
                )
            wo = 2.0 * p / (0.5 * (hi - lo)) ** 2
            hess += wo * f_u.T @ f_u
            self._outputs.append(
                (wo * f_u.T @ f_s, wo * f_u.T @ np.full(f_u.shape[0], 0.5 * (lo + hi)))
            )
        self._factor = scipy.linalg.cho_factor(0.5 * (hess + hess.T))  # once: J_C's Hessian

    def _solve(
        self, q: np.ndarray, h: np.ndarray | None, s0: np.ndarray, u_prev: np.ndarray
    ) -> tuple[np.ndarray | None, str]:
        """One solve with the Cholesky factor of J_C's Hessian (no iterations, fixed cost)."""
        w, centre = self._box
        q = q - w * centre
        if self._rate is not None:
            q = q - self._rate @ u_prev
        for a_s, c in self._outputs:
            q = q + a_s @ s0 - c
        plan = scipy.linalg.cho_solve(self._factor, -q, check_finite=False)
        if not np.all(np.isfinite(plan)):
            return None, "non-finite result"
        return plan, "solved"
