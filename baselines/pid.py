"""PID: the paper's PD on depth with integral action and anti-windup, the fair classical baseline.

Depth law, about the hover trim as :mod:`rov_gym.baselines.pd`:

.. math::  Z = Z_0 + K_p e_k + K_d \\dot e_k + K_i I_k, \\qquad
           I_k = I_{k-1} + e_k\\, \\Delta t \\ \\text{(conditionally)}, \\qquad e_k = z_{ref,k} - \\hat z_k.

The PD has no integral action, so a buoyancy or thrust-gain error leaves it a standing
offset (``mismatch``, seeds 0-9: the vehicle 0.26 m shallower than the reference over the
final hold, 0.30 m on average over the episode). The integral removes it (Astrom and Hagglund,
*Advanced PID Control*, 2006, sec. 3.5). Anti-windup by conditional integration
(Astrom and Hagglund, sec. 3.5, "conditional integration"): the integral only moves
while the command it produces is inside the thrust limits, or when the error would
move the command back inside; the integral term alone is also kept below the heave
force that saturates a thruster. The pitch loop is the PD agent's PI loop (:class:`~rov_gym.baselines.pd.PitchPI`),
which has its own anti-windup.

Gains. ``K_p``, ``K_d`` are the PD's (the paper-protocol calibration). ``K_i`` places
the integral's zero at a third of the PD loop's natural frequency
``omega_n = sqrt(K_p / (m - Z_wdot)) = 0.39 rad/s``: ``K_i = K_p omega_n / 3 = 2.7 N/(m s)``,
a textbook choice fixed before any episode was scored; the loop is stable for
``K_i < K_p K_d / (m - Z_wdot) = 16`` (Routh on ``m s^3 + K_d s^2 + K_p s + K_i``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rov_gym import obs as O  # noqa: N812  (the observation layout)
from rov_gym.baselines.pd import DEFAULT_KD, DEFAULT_KP, PDAgent

#: Integral gain (N/(m s)): ``K_p omega_n / 3`` with ``omega_n = sqrt(K_p / 136.57 kg)``.
DEFAULT_KI = round(DEFAULT_KP * math.sqrt(DEFAULT_KP / 136.5692) / 3.0, 2)


class PIDAgent(PDAgent):
    """PD depth control with integral action and anti-windup, plus the PI pitch loop.

    Parameters
    ----------
    env:
        A PoseiBoT-Depth env.
    ki:
        Integral gain (N/(m s)), >= 0; 0 gives the PD exactly.
    kp, kd, derivative, pitch_kp, pitch_ki, pitch_limit:
        As :class:`~rov_gym.baselines.pd.PDAgent`.
    """

    name = "pid"

    def __init__(
        self,
        env: Any,
        ki: float = DEFAULT_KI,
        kp: float = DEFAULT_KP,
        kd: float = DEFAULT_KD,
        derivative: str = "difference",
        **kwargs: Any,
    ) -> None:
        if not (math.isfinite(ki) and ki >= 0.0):
            raise ValueError(f"ki must be a finite number >= 0, got {ki!r}")
        super().__init__(env, kp=kp, kd=kd, derivative=derivative, **kwargs)
        self.ki = float(ki)
        self.integral = 0.0
        # the integral term alone may reach at most the heave force that saturates a thruster
        saturating_force = self.config.thrust_limit / float(np.max(np.abs(self._heave)))
        self._integral_limit = saturating_force / self.ki if self.ki > 0.0 else math.inf

    def reset(self) -> None:
        """Forget the derivative's previous error, the depth integral and the pitch integral."""
        super().reset()
        self.integral = 0.0

    def thrust(self, obs: np.ndarray) -> np.ndarray:
        """Commanded thrusts T1..T4 (N) before clipping, for one validated observation."""
        ref = self.config.reference(obs, 1)
        e = ref[0] - obs[O.DEPTH]
        pd = self.pd(obs, ref)
        pitch = self.pitch(obs[O.PITCH])
        candidate = self.integral + e * self.config.control_period
        candidate = max(-self._integral_limit, min(self._integral_limit, candidate))
        force = pd + self.ki * candidate
        thrust = self.trim + self._heave * force + pitch
        saturated = float(np.max(np.abs(thrust))) > self.config.thrust_limit
        if saturated and e * force > 0.0:
            # conditional integration: hold the integral while the error drives the
            # command further into the limit
            force = pd + self.ki * self.integral
            thrust = self.trim + self._heave * force + pitch
            held = True
        else:
            self.integral = candidate
            held = False
        self.last_info = {
            "thrust_command": thrust,
            "fallback": None,
            "integral": self.integral,
            "integral_held": held,
        }
        return thrust

    #: No batched form (the PD's :class:`~rov_gym.baselines.pd.BatchedPD` has no integral):
    #: batched runners then act episode by episode, as with the MPCs.
    batched = None
