"""The MPC whose stage cost is the task cost (``mpc-task``).

The leaderboard scores every agent by the env's task cost, per step

.. math::  c_k = w_z (z_k - z_{ref,k})^2 + w_\\theta \\theta_k^2 + w_T \\sum_i T_{i,k}^2

(``depth_weight``, ``pitch_weight`` per deg^2, ``thrust_weight`` of the env's
configuration: the task's specification, which an agent may read). This agent is the
offset-free MPC of :mod:`rov_gym.baselines.offset_free` (the constrained MPC of
:mod:`rov_gym.baselines.mpc` behind the Kalman filter with the input-disturbance states
and the target calculator) on the pitch-aware model (state
``[z, theta, w, q]``, inputs T3 and T4, so the pitch is in its cost and no separate PI
loop runs), with weights that make eqs. (7)-(8) that cost over the horizon:
``Q_z = 2 w_z``, ``Q_theta = 2 w_theta (180/pi)^2``, ``N = 2 w_T`` on the thrusts'
deviation from the hover trim ``T_0`` (``r_u = 0``). The task's ``T^2`` differs from
``(T - T_0)^2`` by ``2 T_0 (T - T_0)`` plus a constant: a term that holding depth cannot
avoid and that a finite horizon without it would trade for a standing depth offset (it
would let a heavy vehicle sink to save thrust within its 2 s), so the tracking form about
the steady state is the stage cost (Rawlings, Mayne and Diehl, sec. 1.5). The control horizon
equal to the prediction horizon (every predicted input is paid for), and a small move
weight ``R`` (eq. 9), the one setting the tuning protocol chooses (with the horizon).
The thrust box is the actuators' own limit (no margin: no loop is added after the
MPC), so where the limits bind the plan rides on them and the commands are never clipped.

The disturbance model is what makes the task weights work: the prediction model has no
heave drag, and without an estimate of the force it misses the plan trails the dive by a
standing error (the plain constrained MPC with these weights cost 0.1934 on ``paper``,
seeds 0-9, against 0.1715 offset-free; ``damping=True``, the drag linearized through zero
speed, costs 0.1779; docs/baselines.md).
"""

from __future__ import annotations

import math
from typing import Any

import qpsolvers

from rov_gym.baselines.base import EnvConfig
from rov_gym.baselines.offset_free import OffsetFreeMPCAgent
from rov_gym.baselines.tuned import tuned_defaults

#: Settings the task cost fixes; passing them is refused (they would not be the task cost).
FIXED = ("depth_weight", "pitch_weight", "input_weight", "rate_weight_output",
         "pitch_rate_weight", "input_reference", "model", "control_horizon", "pd_gains")  # fmt: skip


def task_weights(config: EnvConfig | Any) -> dict[str, float]:
    """The MPC weights equal to the task cost of ``config`` (or of an env; module docstring)."""
    depth, pitch, thrust = EnvConfig.of(config).cost_weights
    deg = 180.0 / math.pi
    return {
        "depth_weight": 2.0 * depth,
        "pitch_weight": 2.0 * pitch * deg * deg,
        "input_weight": 2.0 * thrust,
        "rate_weight_output": 0.0,
        "pitch_rate_weight": 0.0,
    }


def task_mpc_settings(
    config: EnvConfig | Any,
    horizon: int | None = None,
    move_weight: float | None = None,
    thrust_margin: float = 0.0,
    solver: str | None = None,
) -> dict[str, Any]:
    """The MPC settings of the task cost (module docstring): the pitch-aware model, the
    tracking form about the trim, ``N_P = N_C``, the task's weights; ``None``: the tuning
    protocol's horizon and move weight, DAQP where installed. Given to
    :class:`~rov_gym.baselines.mpc.MPCAgent` they make the plain constrained MPC of the
    task cost (the one ``lqr-preview`` equals where no limit binds)."""
    tuned = tuned_defaults("mpc-task")
    horizon = int(tuned["horizon"] if horizon is None else horizon)
    move_weight = float(tuned["move_weight"] if move_weight is None else move_weight)
    if solver is None:  # the 40-variable dense QP: DAQP's active set is the quick one
        solver = "daqp" if "daqp" in qpsolvers.available_solvers else "clarabel"
    return {"solver": solver, "horizon": horizon, "control_horizon": horizon,
            "move_weight": move_weight, "thrust_margin": thrust_margin, "model": "depth-pitch",
            "input_reference": "trim", **task_weights(config)}  # fmt: skip


class TaskCostMPCAgent(OffsetFreeMPCAgent):
    """The offset-free MPC with the task cost as its stage cost (module docstring).

    Parameters
    ----------
    config:
        Its task weights, vehicle and limits are read at construction (an EnvConfig or env).
    horizon:
        ``N_P = N_C`` (steps); default: the tuning protocol's.
    move_weight:
        ``R`` of eq. (9) (1/N^2); default: the tuning protocol's.
    thrust_margin:
        Newtons kept under the limit (default 0).
    solver:
        The QP solver; default DAQP where installed (the ``solvers`` extra), else Clarabel.
    **kwargs:
        The rest of :class:`~rov_gym.baselines.offset_free.OffsetFreeMPCAgent`'s
        arguments (the filter's noises, damping, thruster_lag, rate_limit, ...).
    """

    name = "mpc-task"

    def __init__(
        self,
        config: EnvConfig | Any,
        horizon: int | None = None,
        move_weight: float | None = None,
        thrust_margin: float = 0.0,
        solver: str | None = None,
        **kwargs: Any,
    ) -> None:
        fixed = sorted(set(kwargs) & set(FIXED))
        if fixed:
            raise TypeError(f"{self.name} takes its cost from the task; drop {', '.join(fixed)}")
        settings = task_mpc_settings(config, horizon, move_weight, thrust_margin, solver)
        super().__init__(config, None, **settings, **kwargs)
