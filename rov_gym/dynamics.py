"""The 6-DOF nonlinear model of PoseiBoT in matrix form (paper eqs. 1-5).

.. math::

    \\dot\\eta = J(\\eta)\\,\\nu \\qquad (1)

    M\\dot\\nu + C(\\nu)\\nu + D(\\nu)\\nu + g(\\eta) = \\tau \\qquad (3)

with ``eta = [x y z phi theta psi]`` (earth frame, z down), ``nu = [u v w p q r]``
(body frame at the CG), ``M = M_RB + M_A`` (4) and ``C = C_RB + C_A`` (5) in
Fossen's skew-symmetric form. These are pure functions of a
:class:`~rov_gym.vehicle.VehicleParams`; they are the readable specification that
the linearizer, the tests and users call. :func:`rov_gym.kernel.derivative`, the
compiled step the envs run, writes the same equations out in scalars, and
``tests/test_kernel.py`` checks that both agree to 1e-11 relative.

Ocean currents enter through the relative velocity ``nu_r = nu - nu_c`` in Fossen's
full form (2011, sec. 10.3):

``M_RB nu_dot + M_A nu_r_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau``

with ``nu_c = [R(Theta)^T v_c; 0]`` for an earth-frame current ``v_c``. Over a control
period the env holds ``v_c`` constant in the earth frame; in the body frame it then
turns with the vehicle, ``d(nu_c1)/dt = -omega x nu_c1``, so ``M_A nu_r_dot`` is
``M_A nu_dot - M_A nu_c_dot`` with ``nu_c_dot = [nu_c1 x omega; 0]``, a term of up to
tens of newtons when the vehicle rotates in a current.
"""

from __future__ import annotations

import numpy as np

from rov_gym.vehicle import VehicleParams


def skew(a: np.ndarray) -> np.ndarray:
    """The skew-symmetric matrix S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """J_1(eta_2) = R_zyx(phi, theta, psi): body-frame vectors to the earth frame."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def angular_velocity_transform(phi: float, theta: float) -> np.ndarray:
    """J_2(eta_2) = T(Theta): body rates [p q r] to Euler-angle rates (singular at theta = +-90 deg)."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, tt = np.cos(theta), np.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def kinematics(eta: np.ndarray) -> np.ndarray:
    """J(eta) (eq. 2): the 6x6 block-diagonal map from nu to eta_dot."""
    j = np.zeros((6, 6))
    j[:3, :3] = rotation_matrix(eta[3], eta[4], eta[5])
    j[3:, 3:] = angular_velocity_transform(eta[3], eta[4])
    return j


def _skew_form(a: np.ndarray) -> np.ndarray:
    """[[0, -S(a1)], [-S(a1), -S(a2)]]: Fossen's skew-symmetric Coriolis form for a = M nu."""
    c = np.zeros((6, 6))
    s1 = skew(a[:3])
    c[:3, 3:] = -s1
    c[3:, :3] = -s1
    c[3:, 3:] = -skew(a[3:])
    return c


def rigid_body_coriolis(params: VehicleParams, nu: np.ndarray) -> np.ndarray:
    """C_RB(nu) = [[0, -m S(nu1)], [-m S(nu1), -S(I_G nu2)]] (origin at the CG)."""
    return _skew_form(params.rigid_body_mass @ np.asarray(nu, dtype=float))


def added_mass_coriolis(params: VehicleParams, nu: np.ndarray) -> np.ndarray:
    """C_A(nu) = [[0, -S(a1)], [-S(a1), -S(a2)]] with a = M_A nu."""
    return _skew_form(params.added_mass_matrix @ np.asarray(nu, dtype=float))


def coriolis_matrix(params: VehicleParams, nu: np.ndarray) -> np.ndarray:
    """C(nu) = C_RB(nu) + C_A(nu) (eq. 5), Fossen's skew-symmetric parameterisation.

    Both parts are skew-symmetric, so ``nu^T C(nu) nu = 0``: Coriolis and
    centripetal forces do no work.
    """
    return _skew_form(params.mass_matrix @ np.asarray(nu, dtype=float))


def damping_matrix(params: VehicleParams, nu: np.ndarray) -> np.ndarray:
    """D(nu) = diag(d_l) + diag(d_q |nu|): decoupled linear and quadratic damping."""
    nu = np.asarray(nu, dtype=float)
    return np.diag(
        np.asarray(params.linear_damping) + np.asarray(params.quadratic_damping) * np.abs(nu)
    )


def restoring_forces(params: VehicleParams, eta: np.ndarray) -> np.ndarray:
    """g(eta): gravity and buoyancy in the body frame (Fossen 2011, eq. 4.6), r_G = 0.

    The weight W acts at the CG (the origin) and the buoyancy B at r_B; both are
    vertical in the earth frame. g is the generalized force that appears on the
    left of eq. (3), i.e. minus the restoring force.
    """
    phi, theta = float(eta[3]), float(eta[4])
    w, b = params.weight, params.buoyancy
    xb, yb, zb = params.center_of_buoyancy
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    return np.array(
        [
            (w - b) * st,
            -(w - b) * ct * sf,
            -(w - b) * ct * cf,
            yb * b * ct * cf - zb * b * ct * sf,
            -zb * b * st - xb * b * ct * cf,
            xb * b * ct * sf + yb * b * st,
        ]
    )


def current_velocity_body(eta: np.ndarray, current: np.ndarray) -> np.ndarray:
    """nu_c: an earth-frame current ``[V_N, V_E, V_D]`` (m/s) expressed in the body frame."""
    r = rotation_matrix(eta[3], eta[4], eta[5])
    out = np.zeros(6)
    out[:3] = r.T @ np.asarray(current, dtype=float)
    return out


def current_acceleration_body(eta: np.ndarray, nu: np.ndarray, current: np.ndarray) -> np.ndarray:
    """d(nu_c)/dt of a current constant in the earth frame: ``[-omega x nu_c1; 0]``."""
    nu_c = current_velocity_body(eta, current)
    out = np.zeros(6)
    out[:3] = -skew(np.asarray(nu, dtype=float)[3:]) @ nu_c[:3]
    return out


def state_derivative(
    params: VehicleParams,
    state: np.ndarray,
    tau: np.ndarray,
    current: np.ndarray | None = None,
) -> np.ndarray:
    """d/dt [eta; nu] from eqs. (1) and (3), with an optional earth-frame current (m/s).

    ``M nu_dot = tau - C_RB(nu) nu - C_A(nu_r) nu_r - D(nu_r) nu_r - g(eta) + M_A nu_c_dot``
    (the full current form of the module docstring) and ``eta_dot = J(eta) nu``, where
    ``nu_r = nu - nu_c``.
    """
    state = np.asarray(state, dtype=float)
    eta, nu = state[:6], state[6:]
    nu_r = nu if current is None else nu - current_velocity_body(eta, current)
    forces = (
        np.asarray(tau, dtype=float)
        - rigid_body_coriolis(params, nu) @ nu
        - added_mass_coriolis(params, nu_r) @ nu_r
        - damping_matrix(params, nu_r) @ nu_r
        - restoring_forces(params, eta)
    )
    if current is not None:
        forces = forces + params.added_mass_matrix @ current_acceleration_body(eta, nu, current)
    return np.concatenate([kinematics(eta) @ nu, params.mass_matrix_inverse @ forces])


def kinetic_energy(params: VehicleParams, nu: np.ndarray) -> float:
    """1/2 nu^T M nu (J), rigid body plus added mass."""
    nu = np.asarray(nu, dtype=float)
    return 0.5 * float(nu @ params.mass_matrix @ nu)


def hover_trim(params: VehicleParams, thrusters: tuple[int, ...] = (2, 3)) -> np.ndarray:
    """Thrusts T1..T4 (N) that hold the level vehicle at rest: ``tau_0 = g(eta_0)`` (eq. 3 at rest).

    Only ``thrusters`` (default T3, T4) are used; they cancel the net buoyancy ``B - W``
    in heave and leave no pitch moment (least squares over the heave and pitch rows of
    the thrust map L). The paper's ``u = tau - tau0`` is the deviation from this trim.
    """
    g = restoring_forces(params, np.zeros(6))
    lmap = np.asarray(params.thrust_map)[:, list(thrusters)]
    rows = [2, 4]  # heave Z and pitch M
    sol = np.linalg.lstsq(lmap[rows], g[rows], rcond=None)[0]
    out = np.zeros(4)
    out[list(thrusters)] = sol
    return out
