"""The task's reference: a depth trajectory with linear segment and parabolic blends (LSPB).

The paper tracks an LSPB in z (Sec. V, Fig. 5) with roll, pitch and yaw held
at zero. An LSPB from ``z0`` to ``z1`` over ``[t0, t0 + T]`` accelerates at a
constant rate for ``t_b`` seconds, cruises at constant speed ``V``, and
decelerates symmetrically:

.. math::

    V = \\frac{z_1 - z_0}{T - t_b}, \\qquad a = \\frac{V}{t_b}

    z(\\tau) = \\begin{cases}
      z_0 + \\tfrac12 a \\tau^2 & 0 \\le \\tau \\le t_b \\\\
      z_0 + V(\\tau - \\tfrac{t_b}{2}) & t_b < \\tau \\le T - t_b \\\\
      z_1 - \\tfrac12 a (T - \\tau)^2 & T - t_b < \\tau \\le T
    \\end{cases}

with ``tau = t - t0``; the reference holds ``z0`` before and ``z1`` after. A
blend needs ``0 < t_b <= T / 2`` (at ``T / 2`` the profile has no linear
segment: bang-bang acceleration).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rov_gym.errors import check_range, params_from_mapping

#: Largest depth (m) and time (s) of an LSPB.
MAX_DEPTH = 1e3
MAX_TIME = 1e6
#: The shortest blend (s): the blend acceleration ``v / t_b`` stays finite above it.
MIN_BLEND = 1e-9


@dataclass(frozen=True)
class LSPB:
    """An LSPB depth profile (m, s). The default is the project's standard dive.

    Default maneuver: hold 0.5 m for 5 s, dive to 3.5 m in 40 s with 10 s blends
    (cruise 0.1 m/s, blend acceleration 0.01 m/s^2), hold until the episode ends.
    It stays 0.5 m clear of the surface and 1.5 m clear of the floor of the 5 m
    pool. Its linear segment runs from 15 s to 35 s, so the paper's zoom window of
    Fig. 6 (14 s to 34 s) holds the last second of the first blend and then 20 s less
    one of the linear segment. The paper gives no timing; this is our choice.
    """

    start_depth: float = 0.5
    """Depth z0 held before the maneuver (m)."""
    end_depth: float = 3.5
    """Depth z1 reached at the end (m)."""
    start_time: float = 5.0
    """Time t0 the maneuver starts (s)."""
    duration: float = 40.0
    """Duration T of the maneuver (s)."""
    blend_time: float = 10.0
    """Duration t_b of each parabolic blend (s), 0 < t_b <= T/2."""

    def __post_init__(self) -> None:
        # the bounds of random_dive (rov_gym.config): far beyond any pool or episode, and
        # small enough that the profile's arithmetic stays finite
        check_range("start_depth", self.start_depth, low=0.0, high=MAX_DEPTH, unit="m")
        check_range("end_depth", self.end_depth, low=0.0, high=MAX_DEPTH, unit="m")
        check_range("start_time", self.start_time, low=0.0, high=MAX_TIME, unit="s")
        duration = check_range(
            "duration", self.duration, low=2 * MIN_BLEND, high=MAX_TIME, unit="s"
        )
        # a blend shorter than MIN_BLEND makes the blend acceleration v / t_b overflow
        # (5e-324 s gave a NaN reference)
        check_range(
            "blend_time (at most duration/2, or no time is left to reach end_depth)",
            self.blend_time, low=MIN_BLEND, high=0.5 * duration, unit="s",
        )  # fmt: skip

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | LSPB | None) -> LSPB:
        """Build from a mapping of field overrides (unknown keys are an error)."""
        return params_from_mapping(cls, values, "trajectory")

    def dive_parameters(self) -> dict[str, float]:
        """This dive in the parameters of ``random_dive`` (:mod:`rov_gym.config`): start
        and end depth (m), start time and duration (s), and the blend fraction
        ``t_b / (T/2)`` in (0, 1]."""
        return {
            "start_depth": float(self.start_depth),
            "end_depth": float(self.end_depth),
            "start_time": float(self.start_time),
            "duration": float(self.duration),
            "blend_fraction": float(self.blend_time / (0.5 * self.duration)),
        }

    @property
    def end_time(self) -> float:
        """t0 + T (s)."""
        return self.start_time + self.duration

    @property
    def cruise_velocity(self) -> float:
        """V (m/s), signed."""
        return (self.end_depth - self.start_depth) / (self.duration - self.blend_time)

    def __call__(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference depth, depth rate and acceleration at time(s) ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        tb, big_t = self.blend_time, self.duration
        v = self.cruise_velocity
        a = v / tb
        tau = np.clip(t - self.start_time, 0.0, big_t)
        z = np.where(
            tau <= tb,
            self.start_depth + 0.5 * a * tau**2,
            np.where(
                tau <= big_t - tb,
                self.start_depth + v * (tau - 0.5 * tb),
                self.end_depth - 0.5 * a * (big_t - tau) ** 2,
            ),
        )
        inside = (t >= self.start_time) & (t <= self.end_time)
        zd = (
            np.where(tau <= tb, a * tau, np.where(tau <= big_t - tb, v, a * (big_t - tau))) * inside
        )
        zdd = np.where(tau < tb, a, np.where(tau <= big_t - tb, 0.0, -a)) * inside
        return z, zd, zdd
