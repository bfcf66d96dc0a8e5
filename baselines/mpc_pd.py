"""MPC+PD: the combined scheme of the paper's Fig. 3 and Sec. V.

How they are combined. The thrust command is the sum

.. math::  T = T_0 + A_Z\\,\\Delta Z_{MPC} + A_Z\\,\\Delta Z_{PD} + A_M\\, M_{PI},

where ``T_0`` is the hover trim, ``Delta Z_MPC`` the first move of the MPC's plan
(:class:`~rov_gym.baselines.mpc.MPCAgent`: linearized model, reference preview, thrust
limits), ``Delta Z_PD = K_p e + K_d de/dt`` a depth PD on the measured error,
``M_PI`` the paper's separate PI pitch loop, and ``A_Z``, ``A_M`` the splits of a
heave force and a pitch moment over T3 and T4 (no cross-coupling).

Why this way. The MPC sees the reference ahead (20 steps, 2 s) and supplies the
force the manoeuvre needs before an error appears; it is the anticipating,
constraint-aware part. Its model is the paper's: no damping, nominal buoyancy,
so it is blind to the drag of the cruise and to any buoyancy or thruster
mismatch. The PD is the model-free part: it acts on the measured error whatever
its cause, as the paper's PD does, but because the MPC already supplies the
manoeuvre's force it only has to correct the residual, and it runs with gains
below the stand-alone PD's (``pd_gains``), which passes less sensor noise to the
thrusters. The PD is added after the optimisation (the paper places its PI
loop outside the MPC in the same way) rather than inside the MPC's model, so
that each part can be switched off for an ablation (``make_agent("mpc")`` is
this agent without the PD). The MPC keeps ``thrust_margin`` newtons of each
thruster free for the loops added after it; the sum is clipped to the limits,
and ``stats["clipped"]`` counts any step where that bit.
"""

from __future__ import annotations

from typing import Any

from rov_gym.baselines.base import EnvConfig
from rov_gym.baselines.mpc import MPCAgent
from rov_gym.baselines.pd import DEFAULT_KD, DEFAULT_KP

#: Share of the stand-alone PD's gains that the PD inside MPC+PD uses (fixed before any
#: MPC+PD run was scored, so that the paper protocol's MPC+PD row stays a prediction).
PD_GAIN_SHARE = 0.25
#: Depth PD gains (N/m, N s/m) of the PD inside MPC+PD.
DEFAULT_MPC_PD_GAINS = (PD_GAIN_SHARE * DEFAULT_KP, PD_GAIN_SHARE * DEFAULT_KD)


class MPCPDAgent(MPCAgent):
    """MPC plus a depth PD plus the PI pitch loop (see the module docstring).

    Parameters
    ----------
    config:
        The task, as the MPC reads it.
    pd_gains:
        ``(kp, kd)`` of the added depth PD (N/m, N s/m).
    **kwargs:
        Everything :class:`~rov_gym.baselines.mpc.MPCAgent` takes.
    """

    name = "mpc-pd"

    def __init__(
        self,
        config: EnvConfig | Any,
        pd_gains: tuple[float, float] = DEFAULT_MPC_PD_GAINS,
        thrust_margin: float = 15.0,
        **kwargs: Any,
    ) -> None:
        super().__init__(config, pd_gains=tuple(pd_gains), thrust_margin=thrust_margin, **kwargs)
