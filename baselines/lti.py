"""The one discrete linear time-invariant model of the classical agents.

The MPC (:mod:`rov_gym.baselines.condensed`), the state estimator
(:mod:`rov_gym.baselines.estimator`) and the offset-free MPC all use the linearizer's model
(:mod:`rov_gym.baselines.linearize`), ZOH-discretized for the control period:

.. math::

    x_{k+1} = A x_k + B u_k + G f_k, \\qquad y_k = C x_k \\quad (D = 0),

with ``f`` a force (heave, and pitch moment) held over the step. :class:`LTIModel` holds it
with its sample time, as python-control's ``StateSpace(A, B, C, D, dt)`` does, plus what the
agents need to read it: the state and output names, where the thruster-lag and disturbance
states sit, and how an input maps to the thrusts T1..T4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rov_gym.errors import ParameterError

#: Channels a model can describe.
CHANNELS = ("heave", "depth-pitch")


def _matrix(name: str, value: np.ndarray, rows: int | None, cols: int | None) -> np.ndarray:
    arr = np.array(value, dtype=float)  # a copy: the model never shares a caller's array
    if arr.ndim != 2:
        raise ParameterError(f"{name} must be a 2-D matrix, got shape {arr.shape}")
    if (rows is not None and arr.shape[0] != rows) or (cols is not None and arr.shape[1] != cols):
        want = f"({'*' if rows is None else rows}, {'*' if cols is None else cols})"
        raise ParameterError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite")
    arr.setflags(write=False)
    return arr


def _check_slice(name: str, s: slice, n: int) -> None:
    if not (isinstance(s, slice) and s.step is None and 0 <= s.start <= s.stop <= n):
        raise ParameterError(f"{name} must be a slice within the {n} states, got {s!r}")


@dataclass(frozen=True, eq=False)
class LTIModel:
    """A discrete LTI model ``x+ = A x + B u + G f``, ``y = C x``, sampled every ``dt`` s.

    Built by :func:`rov_gym.baselines.condensed.build_model` (the MPC's) and
    :func:`rov_gym.baselines.estimator.linear_model` (the filter's); every field is checked
    at construction (one-line :class:`~rov_gym.errors.ParameterError`) and the matrices are
    read-only copies.
    """

    a: np.ndarray
    """``A`` (n x n)."""
    b: np.ndarray
    """``B`` (n x n_u): the commanded inputs, deviations from the hover trim."""
    c: np.ndarray
    """``C`` (n_y x n): the outputs :attr:`output_names` (rows selecting states)."""
    dt: float
    """Sample time (s)."""
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]
    channel: str
    """``"heave"`` (state ``[z, w]``) or ``"depth-pitch"`` (``[z, theta, w, q]``)."""
    n_base: int
    """Size of the mechanical state (2 or 4); it comes first in ``x``."""
    lag: slice
    """Where the produced-input (thruster-lag) states sit (empty without lag)."""
    disturbance: slice = field(default_factory=lambda: slice(0, 0))
    """Where the constant input-disturbance states sit (empty without a disturbance model)."""
    g: np.ndarray | None = None
    """ZOH map of a held force (N) and moment (N m) into ``x``, or None."""
    allocation: np.ndarray | None = None
    """4 x n_u map from an input to the thrusts T1..T4 (N), or None."""

    def __post_init__(self) -> None:
        a = _matrix("A", self.a, None, None)
        n = a.shape[0]
        if a.shape != (n, n):
            raise ParameterError(f"A must be square, got shape {a.shape}")
        b = _matrix("B", self.b, n, None)
        c = _matrix("C", self.c, None, n)
        set_ = object.__setattr__
        set_(self, "a", a)
        set_(self, "b", b)
        set_(self, "c", c)
        if self.g is not None:
            set_(self, "g", _matrix("G", self.g, n, None))
        if self.allocation is not None:
            set_(self, "allocation", _matrix("allocation", self.allocation, 4, b.shape[1]))
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise ParameterError(f"dt must be a finite sample time > 0 s, got {self.dt!r}")
        if self.channel not in CHANNELS:
            raise ParameterError(f"channel must be one of {CHANNELS}, got {self.channel!r}")
        set_(self, "state_names", tuple(self.state_names))
        set_(self, "output_names", tuple(self.output_names))
        if len(self.state_names) != n:
            raise ParameterError(f"state_names must name the {n} states, got {self.state_names}")
        if len(self.output_names) != c.shape[0]:
            raise ParameterError(
                f"output_names must name the {c.shape[0]} outputs, got {self.output_names}"
            )
        if not (isinstance(self.n_base, int) and 1 <= self.n_base <= n):
            raise ParameterError(f"n_base must be an integer in [1, {n}], got {self.n_base!r}")
        _check_slice("lag", self.lag, n)
        _check_slice("disturbance", self.disturbance, n)

    @property
    def n(self) -> int:
        """Number of states."""
        return self.a.shape[0]

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return self.b.shape[1]

    @property
    def d(self) -> np.ndarray:
        """``D`` (zero: no input reaches an output within the step)."""
        return np.zeros((self.c.shape[0], self.nu))

    def replace(self, **changes: object) -> LTIModel:
        """A copy with some fields changed (validated again)."""
        from dataclasses import replace

        return replace(self, **changes)
