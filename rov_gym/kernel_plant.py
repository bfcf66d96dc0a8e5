"""The equations of motion as the compiled kernel integrates them: eqs. (1)-(5), RK4.

:func:`derivative` is the time derivative of the 12-state written out in scalars (with
a water current), :func:`rk4` one control period of RK4 with the exact first-order
thruster lag. :mod:`rov_gym.dynamics` is the readable specification in matrix form;
``tests/test_kernel.py`` checks :func:`derivative` against it. The plant constants
``c`` are a row laid out as :data:`rov_gym.kernel_layout.PLANT`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from rov_gym.kernel_layout import (
    C_DECAYS,
    C_H,
    C_SUBSTEPS,
    P_DL,
    P_DQ,
    P_IM,
    P_J,
    P_M,
    P_R,
    P_WMB,
    P_XA,
    P_XBB,
    P_XZ,
    P_YA,
    P_YBB,
    P_YX,
    P_ZA,
    P_ZBB,
    P_ZY,
    n_cfg,
    plant_vector,
)


def rk4_constants(vehicle: Any, control_period: float, substeps: int = 1):
    """The plant row and the part of the task's ``cfg`` that :func:`rk4` reads (the substep,
    the number of substeps, the thruster lag's decay at each RK4 stage) for ``vehicle`` at
    ``control_period`` (s), and the lag's decay over one whole period: what a model of the
    plant outside the env (a test, an optimiser) integrates with."""
    c = plant_vector(vehicle)
    cfg = np.zeros(n_cfg(substeps))
    h = control_period / substeps
    tc = vehicle.thruster_time_constant
    cfg[C_H] = h
    cfg[C_SUBSTEPS] = substeps
    for i in range(substeps):
        for j, t in enumerate((i * h, (i + 0.5) * h, (i + 1) * h)):
            cfg[C_DECAYS + 3 * i + j] = math.exp(-t / tc) if tc > 0 else 0.0
    decay = math.exp(-control_period / tc) if tc > 0 else 0.0
    return c, cfg, decay


@njit(cache=True, error_model="numpy", inline="always")
def _rotation(phi, theta, psi):
    """``cos, sin`` of roll and pitch and the entries of ``R_zyx`` (body to earth, eq. 1)
    that :func:`derivative` reads: ``a11 a12 a13 a21 a22 a23 a32 a33`` (``a31`` is
    ``-sin(theta)``)."""
    cf = math.cos(phi)
    sf = math.sin(phi)
    ct = math.cos(theta)
    st = math.sin(theta)
    cp = math.cos(psi)
    sp = math.sin(psi)
    stcf = st * cf
    stsf = st * sf
    a11 = cp * ct
    a12 = cp * stsf - sp * cf
    a13 = sp * sf + cp * stcf
    a21 = sp * ct
    a22 = cp * cf + sp * stsf
    a23 = sp * stcf - cp * sf
    a32 = ct * sf
    a33 = ct * cf
    return cf, sf, ct, st, a11, a12, a13, a21, a22, a23, a32, a33


@njit(cache=True, error_model="numpy", inline="always")
def _forces(c, u, v, w, p, q, r, ur, vr, wr, t0, t1, t2, st, a32, a33):
    """Eq. (3), forces (N): ``tau - omega x k - D(nu_r) nu_r - g(eta)`` with the momentum
    ``k = M_RB nu_1 + M_A nu_1r``; ``st, a32, a33`` as :func:`_rotation` gives them."""
    m = c[P_M]
    k1 = m * u + c[P_XA] * ur
    k2 = m * v + c[P_YA] * vr
    k3 = m * w + c[P_ZA] * wr
    wmb = c[P_WMB]
    g1 = t0 - q * k3 + r * k2 - (c[P_DL + 0] + c[P_DQ + 0] * abs(ur)) * ur - wmb * st
    g2 = t1 - r * k1 + p * k3 - (c[P_DL + 1] + c[P_DQ + 1] * abs(vr)) * vr + wmb * a32
    g3 = t2 - p * k2 + q * k1 - (c[P_DL + 2] + c[P_DQ + 2] * abs(wr)) * wr + wmb * a33
    return g1, g2, g3


@njit(cache=True, error_model="numpy", inline="always")
def _moments(c, p, q, r, ur, vr, wr, t3, t4, t5, st, a32, a33):
    """Eq. (3), moments (N m): ``tau - omega x h - nu_1r x M_A nu_1r - D nu_2 - g(eta)``
    with ``h = (I_G + M_A,rot) nu_2``; ``st, a32, a33`` as :func:`_rotation` gives them."""
    h1 = c[P_J + 0] * p + c[P_J + 1] * q + c[P_J + 2] * r
    h2 = c[P_J + 3] * p + c[P_J + 4] * q + c[P_J + 5] * r
    h3 = c[P_J + 6] * p + c[P_J + 7] * q + c[P_J + 8] * r
    xbb = c[P_XBB]
    ybb = c[P_YBB]
    zbb = c[P_ZBB]
    f4 = t3 - q * h3 + r * h2 - c[P_ZY] * vr * wr - (c[P_DL + 3] + c[P_DQ + 3] * abs(p)) * p
    f5 = t4 - r * h1 + p * h3 - c[P_XZ] * wr * ur - (c[P_DL + 4] + c[P_DQ + 4] * abs(q)) * q
    f6 = t5 - p * h2 + q * h1 - c[P_YX] * ur * vr - (c[P_DL + 5] + c[P_DQ + 5] * abs(r)) * r
    f4 += zbb * a32 - ybb * a33
    f5 += zbb * st + xbb * a33
    f6 -= xbb * a32 + ybb * st
    return f4, f5, f6


@njit(cache=True, error_model="numpy", inline="always")
def derivative(c, phi, theta, psi, u, v, w, p, q, r, t0, t1, t2, t3, t4, t5, cn, ce, cd):
    """Time derivative of ``[x y z phi theta psi u v w p q r]`` (eqs. 1 and 3).

    .. math::

        \\dot\\eta = J(\\eta)\\,\\nu \\qquad (1)

        M_{RB}\\dot\\nu + M_A\\dot\\nu_r + C_{RB}(\\nu)\\nu + C_A(\\nu_r)\\nu_r
          + D(\\nu_r)\\nu_r + g(\\eta) = \\tau \\qquad (3)

    with ``nu_r = nu - nu_c`` and ``nu_c = [R^T v_c; 0]`` the earth-frame current
    ``v_c = (cn, ce, cd)`` in the body frame (Fossen 2011, sec. 10.3). The current is
    constant in the earth frame over the step, so in the body frame it turns with the
    vehicle: ``d(nu_c1)/dt = -omega x nu_c1 = nu_c1 x omega``, and
    ``M_A nu_r_dot = M_A nu_dot - M_A nu_c_dot`` puts ``+ M_A nu_c_dot`` on the right.
    ``c`` is a :func:`plant_vector`; ``t0..t5`` the generalized force ``tau`` (N, N m).
    ``M = M_RB + M_A`` (4) with the body origin at the CG; the Coriolis terms (5) are
    written out from Fossen's skew-symmetric forms, the added mass being diagonal.
    """
    cf, sf, ct, st, a11, a12, a13, a21, a22, a23, a32, a33 = _rotation(phi, theta, psi)
    qs = q * sf + r * cf
    ict = 1.0 / ct
    # nu_c1 = R^T v_c (still water: nu_r = nu, the same numbers without the work)
    still = cn == 0.0 and ce == 0.0 and cd == 0.0
    uc = vc = wc = 0.0
    if not still:
        uc = a11 * cn + a21 * ce - st * cd
        vc = a12 * cn + a22 * ce + a32 * cd
        wc = a13 * cn + a23 * ce + a33 * cd
    ur = u - uc
    vr = v - vc
    wr = w - wc
    g1, g2, g3 = _forces(c, u, v, w, p, q, r, ur, vr, wr, t0, t1, t2, st, a32, a33)
    if not still:  # + M_A nu_c_dot, nu_c_dot = nu_c1 x omega
        g1 += c[P_XA] * (vc * r - wc * q)
        g2 += c[P_YA] * (wc * p - uc * r)
        g3 += c[P_ZA] * (uc * q - vc * p)
    f4, f5, f6 = _moments(c, p, q, r, ur, vr, wr, t3, t4, t5, st, a32, a33)
    return (
        a11 * u + a12 * v + a13 * w,
        a21 * u + a22 * v + a23 * w,
        -st * u + a32 * v + a33 * w,
        p + qs * st * ict,
        q * cf - r * sf,
        qs * ict,
        g1 * c[P_IM + 0],
        g2 * c[P_IM + 1],
        g3 * c[P_IM + 2],
        c[P_R + 0] * f4 + c[P_R + 1] * f5 + c[P_R + 2] * f6,
        c[P_R + 3] * f4 + c[P_R + 4] * f5 + c[P_R + 5] * f6,
        c[P_R + 6] * f4 + c[P_R + 7] * f5 + c[P_R + 8] * f6,
    )


@njit(cache=True, error_model="numpy", inline="always")
def rk4(c, s, tc, dt, cfg, cn, ce, cd):
    """One control period of classical RK4 with the exact first-order thruster lag.

    ``s`` is a 12-tuple; while the command is held the produced thrust is
    ``T(t) = T_cmd + (T_0 - T_cmd) exp(-t / t_T)``, and ``tau = g L T`` is linear in
    it, so each RK4 stage uses the exact force ``tc + e dt`` at its own time, ``e``
    being ``exp(-t / t_T)`` at the stage (``cfg[C_DECAYS:]``: start, middle and end of
    each substep). Returns the new state as a 12-tuple.
    """
    h = cfg[C_H]
    hh = 0.5 * h
    h6 = h / 6.0
    x0, x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11 = s
    for sub in range(int(cfg[C_SUBSTEPS])):
        e0 = cfg[C_DECAYS + 3 * sub]
        e1 = cfg[C_DECAYS + 3 * sub + 1]
        e2 = cfg[C_DECAYS + 3 * sub + 2]
        ka = derivative(
            c, x3, x4, x5, x6, x7, x8, x9, x10, x11,
            tc[0] + e0 * dt[0], tc[1] + e0 * dt[1], tc[2] + e0 * dt[2],
            tc[3] + e0 * dt[3], tc[4] + e0 * dt[4], tc[5] + e0 * dt[5], cn, ce, cd,
        )  # fmt: skip
        b0 = tc[0] + e1 * dt[0]
        b1 = tc[1] + e1 * dt[1]
        b2 = tc[2] + e1 * dt[2]
        b3 = tc[3] + e1 * dt[3]
        b4 = tc[4] + e1 * dt[4]
        b5 = tc[5] + e1 * dt[5]
        kb = derivative(
            c, x3 + hh * ka[3], x4 + hh * ka[4], x5 + hh * ka[5], x6 + hh * ka[6],
            x7 + hh * ka[7], x8 + hh * ka[8], x9 + hh * ka[9], x10 + hh * ka[10],
            x11 + hh * ka[11], b0, b1, b2, b3, b4, b5, cn, ce, cd,
        )  # fmt: skip
        kc = derivative(
            c, x3 + hh * kb[3], x4 + hh * kb[4], x5 + hh * kb[5], x6 + hh * kb[6],
            x7 + hh * kb[7], x8 + hh * kb[8], x9 + hh * kb[9], x10 + hh * kb[10],
            x11 + hh * kb[11], b0, b1, b2, b3, b4, b5, cn, ce, cd,
        )  # fmt: skip
        kd = derivative(
            c, x3 + h * kc[3], x4 + h * kc[4], x5 + h * kc[5], x6 + h * kc[6],
            x7 + h * kc[7], x8 + h * kc[8], x9 + h * kc[9], x10 + h * kc[10],
            x11 + h * kc[11],
            tc[0] + e2 * dt[0], tc[1] + e2 * dt[1], tc[2] + e2 * dt[2],
            tc[3] + e2 * dt[3], tc[4] + e2 * dt[4], tc[5] + e2 * dt[5], cn, ce, cd,
        )  # fmt: skip
        x0 = x0 + h6 * (ka[0] + 2.0 * (kb[0] + kc[0]) + kd[0])
        x1 = x1 + h6 * (ka[1] + 2.0 * (kb[1] + kc[1]) + kd[1])
        x2 = x2 + h6 * (ka[2] + 2.0 * (kb[2] + kc[2]) + kd[2])
        x3 = x3 + h6 * (ka[3] + 2.0 * (kb[3] + kc[3]) + kd[3])
        x4 = x4 + h6 * (ka[4] + 2.0 * (kb[4] + kc[4]) + kd[4])
        x5 = x5 + h6 * (ka[5] + 2.0 * (kb[5] + kc[5]) + kd[5])
        x6 = x6 + h6 * (ka[6] + 2.0 * (kb[6] + kc[6]) + kd[6])
        x7 = x7 + h6 * (ka[7] + 2.0 * (kb[7] + kc[7]) + kd[7])
        x8 = x8 + h6 * (ka[8] + 2.0 * (kb[8] + kc[8]) + kd[8])
        x9 = x9 + h6 * (ka[9] + 2.0 * (kb[9] + kc[9]) + kd[9])
        x10 = x10 + h6 * (ka[10] + 2.0 * (kb[10] + kc[10]) + kd[10])
        x11 = x11 + h6 * (ka[11] + 2.0 * (kb[11] + kc[11]) + kd[11])
    return (x0, x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11)
