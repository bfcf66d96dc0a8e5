"""The model linearizer of the paper's Fig. 3: Jacobians of the nonlinear model, ZOH discretization.

The plant of :mod:`rov_gym.dynamics` (eqs. 1-5) is linearized about an operating
point by central differences of :func:`rov_gym.dynamics.state_derivative`, then
arranged in the paper's state

.. math::  \\mathbf{x} = [u - u_0,\\; w - w_0,\\; x - x_0,\\; z - z_0]^T,
           \\qquad \\dot{\\mathbf{x}} = A_r \\mathbf{x} + B_r \\mathbf{u},
           \\qquad \\mathbf{u} = \\Delta\\tau = \\tau - \\tau_0

(appendix), or in a depth-and-pitch state ``[z, theta, w, q]`` with the vertical
thrusters as inputs for a pitch-aware controller, and discretized for the control
period with a zero-order hold.

With the paper's simplifications (damping neglected, Coriolis terms vanishing at
the hover point, restoring forces independent of z) the appendix's structure
follows: ``A_r = [[0, 0], [J_r, 0]]`` with ``J_r = I`` and ``B_r = [M_r^-1; 0]``,
``M_r = diag(m - X_udot, m - Z_wdot) = diag(113.0572, 136.5692)``, hence
``B_r = [[0.0088, 0], [0, 0.0073], [0, 0], [0, 0]]`` as printed. The printed
``A_r`` carries ``+0.0088`` and ``+0.0073`` on its diagonal: that is
``-M_r^-1 D_r`` with ``D_r = -I``, a negative (energy-producing) damping of
1 N s/m. A dissipative damping ``D_r = d I`` gives ``-d / M_r`` there instead,
and the paper's own assumption (damping neglected) gives 0; we read the printed
sign as a slip (docs/baselines.md).

Along the task's trajectory (``u0 = 0``, level attitude, heave at the reference
rate) the Jacobian of the damping-free model restricted to these states does not
depend on the operating point, so one linearization serves the whole episode.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from rov_gym.dynamics import hover_trim, state_derivative
from rov_gym.vehicle import VehicleParams

#: Indices in the 12-state ``[x y z phi theta psi u v w p q r]``.
STATE_INDEX = {
    "x": 0,
    "y": 1,
    "z": 2,
    "phi": 3,
    "theta": 4,
    "psi": 5,
    "u": 6,
    "v": 7,
    "w": 8,
    "p": 9,
    "q": 10,
    "r": 11,
}
#: The paper's state order (appendix).
PAPER_STATES = ("u", "w", "x", "z")
#: The paper's inputs: surge force X and heave force Z (rows 0 and 2 of tau).
PAPER_INPUTS = (0, 2)
#: The depth-and-pitch state of the pitch-aware controller.
DEPTH_PITCH_STATES = ("z", "theta", "w", "q")
#: The vertical thrusters T3, T4 (indices into T1..T4).
VERTICAL_THRUSTERS = (2, 3)


def without_damping(params: VehicleParams) -> VehicleParams:
    """The same vehicle with linear and quadratic damping set to zero (the paper's model)."""
    return params.replace(linear_damping=(0.0,) * 6, quadratic_damping=(0.0,) * 6)


def jacobians(
    params: VehicleParams,
    state0: np.ndarray,
    tau0: np.ndarray,
    *,
    damping: bool = False,
    eps: float = 1e-6,
) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time Jacobians ``A = df/ds`` (12x12) and ``B = df/dtau`` (12x6) of eqs. (1), (3).

    Parameters
    ----------
    params:
        The vehicle.
    state0, tau0:
        Operating point: 12-state and generalized force (N, N m).
    damping:
        Keep the plant's damping (True) or neglect it as the paper does (False).
    eps:
        Central-difference step (relative to ``max(1, |value|)``).
    """
    p = params if damping else without_damping(params)
    s0 = np.asarray(state0, dtype=float)
    t0 = np.asarray(tau0, dtype=float)
    if s0.shape != (12,) or t0.shape != (6,):
        raise ValueError(f"state0 must have shape (12,) and tau0 (6,), got {s0.shape}, {t0.shape}")
    a = np.empty((12, 12))
    b = np.empty((12, 6))
    for i in range(12):
        h = eps * max(1.0, abs(s0[i]))
        d = np.zeros(12)
        d[i] = h
        a[:, i] = (state_derivative(p, s0 + d, t0) - state_derivative(p, s0 - d, t0)) / (2 * h)
    for i in range(6):
        h = eps * max(1.0, abs(t0[i]))
        d = np.zeros(6)
        d[i] = h
        b[:, i] = (state_derivative(p, s0, t0 + d) - state_derivative(p, s0, t0 - d)) / (2 * h)
    return a, b


def trim_thrust(
    params: VehicleParams, thrusters: tuple[int, ...] = VERTICAL_THRUSTERS
) -> np.ndarray:
    """Thrusts T1..T4 (N) that hold the level vehicle at rest: :func:`rov_gym.dynamics.hover_trim`."""
    return hover_trim(params, thrusters)


def heave_allocation(params: VehicleParams) -> np.ndarray:
    """Split ``[a3, a4]`` of a heave force over T3, T4 with no pitch moment (a3 + a4 = 1).

    From the heave and pitch rows of the thrust map L (appendix):
    ``a3 + a4 = 1`` and ``L[4, 2] a3 + L[4, 3] a4 = 0``.
    """
    lmap = params.thrust_map
    return np.linalg.solve(np.array([[1.0, 1.0], [lmap[4, 2], lmap[4, 3]]]), np.array([1.0, 0.0]))


def pitch_allocation(params: VehicleParams) -> np.ndarray:
    """Split ``[b3, b4]`` of a pitch moment (N m) over T3, T4 with no heave force."""
    lmap = params.thrust_map
    return np.linalg.solve(np.array([[1.0, 1.0], [lmap[4, 2], lmap[4, 3]]]), np.array([0.0, 1.0]))


def operating_point(params: VehicleParams, w0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Level pose, heave velocity ``w0`` (m/s), and the trim generalized force tau0."""
    s0 = np.zeros(12)
    s0[2] = 1.0  # the depth enters no derivative; any value in the pool
    s0[8] = w0
    return s0, params.thrust_map @ trim_thrust(params)


def paper_model(
    params: VehicleParams, w0: float = 0.0, *, damping: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """The appendix's ``(A_r, B_r)``: state ``[u-u0, w-w0, x-x0, z-z0]``, input ``[X, Z] - tau0``.

    With ``damping=False`` (the paper's assumption) ``A_r = [[0, 0], [I, 0]]`` and
    ``B_r = [M_r^-1; 0]``; with ``damping=True`` the plant's linear damping and the
    slope of its quadratic damping at ``w0`` appear as ``-M_r^-1 D_r``.
    """
    s0, tau0 = operating_point(params, w0)
    a, b = jacobians(params, s0, tau0, damping=damping)
    idx = [STATE_INDEX[s] for s in PAPER_STATES]
    return a[np.ix_(idx, idx)], b[np.ix_(idx, list(PAPER_INPUTS))]


def depth_pitch_model(
    params: VehicleParams, w0: float = 0.0, *, damping: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` for state ``[z, theta, w, q]`` and input ``[T3, T4] - trim`` (N).

    The pitch rows keep the restoring moment of the metacentric height (the pitch
    stiffness ``B * BG``, the buoyancy times the metacentric height); heave and pitch are
    coupled only through the inputs.
    """
    s0, tau0 = operating_point(params, w0)
    a, b = jacobians(params, s0, tau0, damping=damping)
    idx = [STATE_INDEX[s] for s in DEPTH_PITCH_STATES]
    b_thr = b @ params.thrust_map[:, list(VERTICAL_THRUSTERS)]
    return a[np.ix_(idx, idx)], b_thr[idx]


def heave_model(
    params: VehicleParams, w0: float = 0.0, *, damping: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` for state ``[z, w]`` and input the heave force ``Z - Z0`` (N): the paper's
    depth channel (rows/columns z, w of :func:`paper_model`)."""
    a, b = paper_model(params, w0, damping=damping)
    idx = [3, 1]  # z, w in the paper's order u, w, x, z
    return a[np.ix_(idx, idx)], b[idx][:, [1]]


def with_thruster_lag(
    a: np.ndarray, b: np.ndarray, time_constant: float
) -> tuple[np.ndarray, np.ndarray]:
    """Augment ``(A, B)`` with first-order lags ``dT/dt = (T_cmd - T) / t_T`` on every input.

    The new state is ``[s; T]`` (the produced inputs) and the new input the commanded
    one; ``time_constant = 0`` returns the model unchanged.
    """
    if time_constant <= 0.0:
        return a, b
    n, m = b.shape
    aa = np.zeros((n + m, n + m))
    aa[:n, :n] = a
    aa[:n, n:] = b
    aa[n:, n:] = -np.eye(m) / time_constant
    bb = np.zeros((n + m, m))
    bb[n:, :] = np.eye(m) / time_constant
    return aa, bb


def discretize(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretization: ``A_d = e^{A dt}``, ``B_d = int_0^dt e^{A s} ds B``.

    Computed exactly from the exponential of the block matrix ``[[A, B], [0, 0]] dt``.
    """
    if dt <= 0.0:
        raise ValueError(f"dt must be > 0 s, got {dt}")
    n, m = b.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = a
    blk[:n, n:] = b
    e = scipy.linalg.expm(blk * dt)
    return e[:n, :n], e[:n, n:]
