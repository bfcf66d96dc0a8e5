"""The true state of the simulation, as a public read-only value.

:class:`SimState` is what ``env.sim_state`` returns (and, with a leading sub-env axis
on every field, ``envs.sim_state`` of the batched env). Rendering, training tools and
analysis read it instead of the env's private fields; agents must not: they act on
observations only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Why an episode terminated, by the code ``info["termination_reason"]`` gives (0: it did
#: not; 1: the CG reached the surface; 2: the pool's floor; 3: the state became non-finite).
TERMINATION_REASONS = ("", "surfaced", "hit the floor", "non-finite state")


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class SimState:
    """The vehicle, its thrusters and the water at one control step (read-only arrays).

    Attributes
    ----------
    state : ndarray (12,)
        ``[x y z phi theta psi u v w p q r]``: earth-frame position (m, z down) and
        Euler angles (rad), body-frame velocities (m/s) and rates (rad/s).
    thrust : ndarray (4,)
        Thrust T1..T4 the thrusters produce (N): the lagged command times the plant's
        thrust gain.
    command : ndarray (4,)
        Thrust T1..T4 last commanded by the agent (N): its clipped action times the
        thrust limit (before any actuation delay).
    current : ndarray (3,)
        Earth-frame water current now ``[V_N, V_E, V_D]`` (m/s).
    step : int
        Control steps since the reset.
    time : float
        ``step * control_period`` (s).

    In the batched env every field has a leading axis of length ``num_envs``;
    :meth:`index` picks one sub-env.
    """

    state: np.ndarray
    thrust: np.ndarray
    command: np.ndarray
    current: np.ndarray
    step: int | np.ndarray
    time: float | np.ndarray

    def __post_init__(self) -> None:
        for name in ("state", "thrust", "command", "current"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        if np.ndim(self.step):
            step = np.array(self.step, dtype=np.int64)
            step.setflags(write=False)
            object.__setattr__(self, "step", step)
            object.__setattr__(self, "time", _frozen(self.time))
        else:
            object.__setattr__(self, "step", int(self.step))
            object.__setattr__(self, "time", float(self.time))

    @property
    def depth(self) -> float | np.ndarray:
        """True CG depth z (m)."""
        return self.state[..., 2]

    @property
    def pitch(self) -> float | np.ndarray:
        """True pitch theta (rad)."""
        return self.state[..., 4]

    def index(self, i: int) -> SimState:
        """Sub-env ``i``'s state, from a batched one."""
        if not np.ndim(self.step):
            raise TypeError("index() picks a sub-env of a batched SimState; this one is single")
        return SimState(
            self.state[i], self.thrust[i], self.command[i], self.current[i],
            int(self.step[i]), float(self.time[i]),
        )  # fmt: skip
