"""The discrete LQ regulator with preview (``lqr-preview``): the MPC's problem without constraints.

Same prediction model (the linearizer's depth-and-pitch channel with the thruster lag,
exact ZOH), same filter and disturbance estimate, same preview of the reference, same
weights and horizon as :class:`~rov_gym.baselines.task_mpc.TaskCostMPCAgent`
(``mpc-task``: the offset-free MPC with the task cost as the stage cost, the textbook LQ
design), and no constraint: the condensed cost
``1/2 U^T P U + q^T U`` with ``q = H_s s_0 - H_ref r - H_p u_{-1}`` has the minimizer

.. math::  U^* = -P^{-1} q = -P^{-1} (H_s s_0 - H_{ref} r - H_p u_{-1}),

so the first move is a fixed linear law of the state, the preview and the last input:
``u_0 = -K_s s_0 + K_r r + K_u u_{-1}`` (the LQ tracking regulator with preview of
Tomizuka and Whitney, J. Dyn. Syst. Meas. Control 97, 1975; Anderson and Moore,
*Optimal Control: Linear Quadratic Methods*, 1990, sec. 4.4; in receding-horizon form,
Rawlings, Mayne and Diehl, *Model Predictive Control*, 2nd ed., sec. 1.3). ``P`` is
factored once at construction. The thrusters then clip what exceeds their limit: the
regulator does not know the limit, so where it binds (``aggressive-dive``) the comparison
with the constrained MPC is the worth of handling the constraints.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from rov_gym.baselines.base import EnvConfig
from rov_gym.baselines.task_mpc import TaskCostMPCAgent


class LQRPreviewAgent(TaskCostMPCAgent):
    """The unconstrained LQ regulator with preview on the MPC's model (module docstring).

    Parameters
    ----------
    config:
        Read as :class:`~rov_gym.baselines.task_mpc.TaskCostMPCAgent` reads it.
    **kwargs:
        Everything :class:`~rov_gym.baselines.task_mpc.TaskCostMPCAgent` takes except
        ``solver``, ``rate_limit`` and ``output_bounds`` (the regulator has no constraint).
    """

    name = "lqr-preview"

    def __init__(self, config: EnvConfig | Any, **kwargs: Any) -> None:
        for key in ("solver", "rate_limit", "output_bounds", "interface"):
            if kwargs.get(key) is not None and key in kwargs:
                raise TypeError(f"lqr-preview has no {key}: it is the unconstrained regulator")
            kwargs.pop(key, None)
        super().__init__(config, solver="clarabel", **kwargs)  # never called: no QP

    def _prepare_solver_data(self) -> None:
        self._factor = scipy.linalg.cho_factor(self.qp.p)

    def _solve(
        self, q: np.ndarray, h: np.ndarray | None, s0: np.ndarray, u_prev: np.ndarray
    ) -> tuple[np.ndarray | None, str]:
        """``U* = -P^{-1} q`` (one triangular solve with the factor computed once)."""
        plan = scipy.linalg.cho_solve(self._factor, -q, check_finite=False)
        if not np.all(np.isfinite(plan)):
            return None, "non-finite result"
        return plan, "solved"

    def gains(self) -> dict[str, np.ndarray]:
        """The first move's static gains: ``u_0 = -K_s s_0 + K_r r + K_u u_{-1}``.

        ``K_s`` acts on the model's state, ``K_r`` on the preview ``r`` (now and the next
        ``N_P + 1`` reference depths, after the delay shift), ``K_u`` on the last input.
        """
        qp = self.qp
        first = scipy.linalg.cho_solve(self._factor, np.eye(qp.n_var))[: qp.nu]
        return {"K_s": first @ qp.h_s, "K_r": first @ self._h_ref, "K_u": first @ qp.h_p}
