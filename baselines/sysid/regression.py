"""The regressor form of the heave, pitch and thrust equations and its least-squares fit.

The equations, their integration over a control period and what each parameter needs are
described in the package docstring (:mod:`rov_gym.baselines.sysid`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rov_gym.baselines.identified import SysIdError
from rov_gym.baselines.sysid.logs import Trace
from rov_gym.vehicle import VehicleParams

#: Excitation threshold: smallest / largest singular value of the regressor with each column
#: weighed by its coefficient's nominal size (:func:`least_squares`).
RANK_TOL = 1e-6

#: Parameters of each equation, in column order: (name, what, unit).
HEAVE_PARAMS = (
    ("Z_wdot", "heave added mass (SNAME sign, <= 0)", "kg"),
    ("Z_w", "linear heave damping", "N s/m"),
    ("Z_w|w|", "quadratic heave damping", "N s^2/m^2"),
    ("B_minus_W", "buoyancy minus weight", "N"),
)
PITCH_PARAMS = (
    ("M_qdot", "pitch added inertia (SNAME sign, <= 0)", "kg m^2"),
    ("M_q", "linear pitch damping", "N m s"),
    ("M_q|q|", "quadratic pitch damping", "N m s^2"),
    ("K_theta", "metacentric (pitch restoring) stiffness -z_B B = BG B", "N m/rad"),
    ("x_B_B", "pitch moment of a longitudinal buoyancy offset x_B B", "N m"),
)
THRUST_PARAMS = (("thrust_gain", "produced / commanded thrust", "1"),)


def _trapz(f: np.ndarray, dt: float) -> np.ndarray:
    return 0.5 * dt * (f[:-1] + f[1:])


def thrust_integral(tr: Trace) -> np.ndarray:
    """``(n, 4)``: the integral over each step of the produced thrust (N s), as the env's RK4
    sees it (composite Simpson per substep of the exact lag, rebuilt from the produced
    thrust at both ends of the step)."""
    dt, tc, ns = tr.control_period, tr.time_constant, max(1, tr.substeps)
    t0, t1 = tr.thrust[:-1], tr.thrust[1:]
    if tc <= 0.0:
        return dt * t1
    e = math.exp(-dt / tc)
    target = (t1 - e * t0) / (1.0 - e)  # g * command
    h = dt / ns
    total = np.zeros_like(t0)
    for i in range(ns):
        a, m, b = (math.exp(-t / tc) for t in (i * h, (i + 0.5) * h, (i + 1) * h))
        total += h / 6.0 * (6.0 * target + (t0 - target) * (a + 4.0 * m + b))
    return total


@dataclass
class Regression:
    """The stacked rows of one equation, ``y = X a + error``.

    For heave and pitch the equation is solved for the velocity increment (the equation
    error is then the unmodelled force over the step, independent of the regressors): the
    coefficients ``a`` are the inverse of the mass (or inertia) and the other parameters
    divided by it; :func:`fossen_parameters` maps them back.
    """

    names: tuple
    """The physical parameters the coefficients determine, in column order."""
    x: np.ndarray
    y: np.ndarray
    known_mass: float
    """Rigid-body mass or inertia ``m`` (``a_0 = 1 / (m - added)``); 0 for the thrust gain."""
    typical: np.ndarray
    """Nominal magnitude of each coefficient: the excitation test weighs the columns by it."""


def _heave_rows(tr: Trace, tint: np.ndarray, added: tuple) -> tuple[np.ndarray, np.ndarray]:
    """One log's rows of the heave regression (:func:`regressors`): the columns and the
    heave velocity increments (m/s); ``tint`` is :func:`thrust_integral`, ``added`` the
    added mass (``-X_udot .. -N_rdot``) of the cross terms."""
    v, dt, s = tr.vehicle, tr.control_period, tr.states
    phi, theta = s[:, 3], s[:, 4]
    u, vv, w, p, q, _ = (s[:, i] for i in range(6, 12))
    m = v.mass
    xa0, ya0 = added[0], added[1]
    cc = np.cos(theta) * np.cos(phi)
    cross_h = q * (m + xa0) * u - p * (m + ya0) * vv
    x = np.column_stack([
        tint @ v.thrust_map[2] + _trapz(cross_h, dt), -_trapz(w, dt), -_trapz(np.abs(w) * w, dt),
        -_trapz(cc, dt),
    ])  # fmt: skip
    return x, np.diff(w)


def _pitch_rows(tr: Trace, tint: np.ndarray, added: tuple) -> tuple[np.ndarray, np.ndarray]:
    """One log's rows of the pitch regression (:func:`regressors`): the columns and the
    pitch rate increments (rad/s); ``tint`` and ``added`` as :func:`_heave_rows` has them."""
    v, dt, s = tr.vehicle, tr.control_period, tr.states
    phi, theta = s[:, 3], s[:, 4]
    u, _, w, p, q, r = (s[:, i] for i in range(6, 12))
    xa0, _, za0, ka0, ma0, na0 = added
    cc = np.cos(theta) * np.cos(phi)
    jmat = np.asarray(v.inertia, float) + np.diag([ka0, ma0, na0])
    nu2 = np.column_stack([p, q, r])
    h1, h3 = nu2 @ jmat[0], nu2 @ jmat[2]
    cross_p = r * h1 - p * h3 + (xa0 - za0) * w * u
    moment = (tint @ v.thrust_map[4] - jmat[1, 0] * np.diff(p) - jmat[1, 2] * np.diff(r)
              - _trapz(cross_p, dt))  # fmt: skip
    x = np.column_stack([
        moment, -_trapz(q, dt), -_trapz(np.abs(q) * q, dt), -_trapz(np.sin(theta), dt),
        _trapz(cc, dt),
    ])  # fmt: skip
    return x, np.diff(q)


def _thrust_rows(tr: Trace) -> list[tuple[np.ndarray, np.ndarray]]:
    """One log's rows of the thrust-gain regression, T3 then T4: the lagged commands (N)
    and the produced thrust's part that follows them (N), the steps with a command."""
    cmd = tr.commands()
    tc = tr.time_constant
    e = math.exp(-tr.control_period / tc) if tc > 0.0 else 0.0
    out = []
    for j in (2, 3):
        keep = np.abs(cmd[:, j]) > 1e-9
        out.append((((1.0 - e) * cmd[:, j])[keep, None],
                    (tr.thrust[1:, j] - e * tr.thrust[:-1, j])[keep]))  # fmt: skip
    return out


def regressors(traces: Sequence[Trace], added_factor: float = 1.0) -> dict[str, Regression]:
    """The heave, pitch and thrust regressions of the logs (module docstring).

    Heave: ``Δw = a_0 (∫Z_T + ∫C_h) - a_1 ∫w - a_2 ∫|w|w - a_3 ∫cos(theta)cos(phi)`` with
    ``a_0 = 1 / (m - Z_wdot)``, ``a_j = a_0 [Z_w, Z_w|w|, B - W]``; ``C_h`` the Coriolis terms.
    Pitch: ``Δq = b_0 ∫M' - b_1 ∫q - b_2 ∫|q|q - b_3 ∫sin(theta) + b_4 ∫cos(theta)cos(phi)``
    with ``b_0 = 1 / (I_y - M_qdot)``, ``b_j = b_0 [M_q, M_q|q|, -z_B B, x_B B]``, and ``M'``
    the thrust moment less the known inertial cross terms. The small Coriolis and Munk
    terms use the nominal added mass times ``added_factor``.
    """
    heave, pitch, thrust = [], [], []
    masses = set()
    for tr in traces:
        masses.add((tr.vehicle.mass, float(tr.vehicle.inertia[1][1])))
        tint = thrust_integral(tr)
        added = tuple(-a * added_factor for a in tr.vehicle.added_mass)
        heave.append(_heave_rows(tr, tint, added))
        pitch.append(_pitch_rows(tr, tint, added))
        thrust.extend(_thrust_rows(tr))
    if len(masses) > 1:
        raise SysIdError("the logs were made with vehicles of different mass or inertia")
    m, iy = masses.pop()
    nom = nominal_parameters(traces[0].vehicle)
    mh, mp = m - nom["Z_wdot"], iy - nom["M_qdot"]
    heave_typ = np.array([1.0, nom["Z_w"], nom["Z_w|w|"], abs(nom["B_minus_W"])]) / mh
    pitch_typ = np.array([1.0, nom["M_q"], nom["M_q|q|"], nom["K_theta"],
                          0.05 * nom["K_theta"]]) / mp  # fmt: skip
    return {
        "heave": Regression(tuple(n for n, _, _ in HEAVE_PARAMS), *_stacked(heave, 4), m,
                            heave_typ),
        "pitch": Regression(tuple(n for n, _, _ in PITCH_PARAMS), *_stacked(pitch, 5), iy,
                            pitch_typ),
        "thrust": Regression(("thrust_gain",), *_stacked(thrust, 1), 0.0, np.ones(1)),
    }  # fmt: skip


def _stacked(rows: list[tuple[np.ndarray, np.ndarray]], columns: int) -> tuple[np.ndarray, ...]:
    """The logs' rows ``(x, y)`` of one regression stacked into ``X`` and ``y`` (empty with
    ``columns`` columns when there is none)."""
    if not rows:
        return np.zeros((0, columns)), np.zeros(0)
    return np.vstack([x for x, _ in rows]), np.concatenate([y for _, y in rows])


#: What each parameter needs to be identifiable (for the rank-deficiency message).
NEEDS = {
    "Z_wdot": "heave accelerations (a changing heave force)",
    "Z_w": "a range of heave speeds",
    "Z_w|w|": "a range of heave speeds",
    "B_minus_W": "heave motion against which the constant force is told apart",
    "M_qdot": "pitch accelerations (a changing differential T3/T4 force)",
    "M_q": "a range of pitch rates",
    "M_q|q|": "a range of pitch rates",
    "K_theta": "pitch angles away from level",
    "x_B_B": "pitch motion against which the constant moment is told apart",
    "thrust_gain": "non-zero thrust commands",
}


@dataclass
class Fit:
    """Least-squares estimate of one equation, with its standard errors and residuals."""

    names: tuple
    theta: np.ndarray
    cov: np.ndarray
    residual_rms: float
    r2: float
    rows: int
    condition: float

    @property
    def se(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.cov), 0.0))


def least_squares(reg: Regression, equation: str) -> Fit:
    """``theta = argmin ||y - X theta||``, ``cov = s^2 (X^T X)^-1``; refuse a rank-deficient X.

    Excitation test: each column weighed by its coefficient's nominal magnitude
    (``reg.typical``) is what that term contributes to the equation; when the smallest
    singular value of that matrix is below :data:`RANK_TOL` times its largest, some
    combination of terms is not excited (a zero column, or columns that move together).

    Raises
    ------
    SysIdError
        For a rank-deficient regressor: the message names the parameters in the null
        space and what they need.
    """
    x, y = reg.x, reg.y
    npar = x.shape[1]
    if x.shape[0] <= npar:
        raise SysIdError(
            f"too little data for the {equation} equation: {x.shape[0]} rows for {npar} "
            f"parameters ({', '.join(reg.names)})"
        )
    _, sv, vt = np.linalg.svd(x * reg.typical, full_matrices=False)
    if not sv[-1] >= RANK_TOL * sv[0]:
        weak = set()
        for i in np.flatnonzero(~(sv >= RANK_TOL * sv[0])):
            weak |= {reg.names[j] for j in np.flatnonzero(np.abs(vt[i]) > 0.2)}
        raise SysIdError(_deficient(equation, [n for n in reg.names if n in weak]))
    scale = np.linalg.norm(x, axis=0)
    xs = x / scale
    sv = np.linalg.svd(xs, compute_uv=False)
    theta_s, *_ = np.linalg.lstsq(xs, y, rcond=None)
    theta = theta_s / scale
    res = y - x @ theta
    dof = x.shape[0] - npar
    s2 = float(res @ res) / dof
    inv = np.linalg.inv(xs.T @ xs)
    cov = s2 * inv / np.outer(scale, scale)
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(res @ res) / ss if ss > 0.0 else 1.0
    return Fit(reg.names, theta, cov, math.sqrt(float(res @ res) / x.shape[0]), r2,
               x.shape[0], float(sv[0] / sv[-1]))  # fmt: skip


def fossen_parameters(fit: Fit, reg: Regression) -> Fit:
    """The physical parameters of a heave or pitch fit (``a`` to Fossen's form), by the delta
    method for their covariance; the thrust fit is returned as it is.

    ``a_0 = 1 / (m - X)`` gives the added term ``X = m - 1 / a_0``; ``a_j = a_0 p_j`` gives
    ``p_j = a_j / a_0``. The residual (a velocity increment) is scaled by ``1 / a_0`` to the
    force impulse it stands for.
    """
    if reg.known_mass == 0.0:
        return fit
    a = fit.theta
    a0 = a[0]
    if not a0 > 0.0:
        raise SysIdError(
            f"the fitted inverse mass of the {reg.names[0][:1]} equation is {a0:.3g} (not "
            "positive): the logs do not determine the heave or pitch dynamics"
        )
    values = np.concatenate([[reg.known_mass - 1.0 / a0], a[1:] / a0])
    jac = np.zeros((a.size, a.size))
    jac[0, 0] = 1.0 / a0**2
    jac[1:, 0] = -a[1:] / a0**2
    jac[1:, 1:] = np.eye(a.size - 1) / a0
    return Fit(fit.names, values, jac @ fit.cov @ jac.T, fit.residual_rms / a0, fit.r2,
               fit.rows, fit.condition)  # fmt: skip


def _deficient(equation: str, names: Sequence[str]) -> str:
    needs = "; ".join(f"{n} needs {NEEDS[n]}" for n in names)
    return (
        f"too little excitation: the {equation} regressor is rank-deficient in "
        f"{', '.join(names)} ({needs}); log excited episodes (--excitation prbs or chirp)"
    )


def nominal_parameters(v: VehicleParams) -> dict[str, float]:
    """The nominal values of every identified parameter, in the regressor's signs."""
    return {
        "Z_wdot": v.added_mass[2],
        "Z_w": v.linear_damping[2],
        "Z_w|w|": v.quadratic_damping[2],
        "B_minus_W": v.buoyancy - v.weight,
        "M_qdot": v.added_mass[4],
        "M_q": v.linear_damping[4],
        "M_q|q|": v.quadratic_damping[4],
        "K_theta": -v.center_of_buoyancy[2] * v.buoyancy,
        "x_B_B": v.center_of_buoyancy[0] * v.buoyancy,
        "thrust_gain": v.thrust_gain,
    }
