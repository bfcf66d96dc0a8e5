"""The compiled step of PoseiBoT-Depth-v0: one definition for the single and the batched env.

Everything that happens in one control period of one vehicle is written here once, as
plain scalar Python compiled by numba: the thruster lag, the RK4 step of the equations
of motion (eqs. 1-5 with a water current), the reward terms and the termination test,
then the observation (current update, the four pressure sensors and their fusion, the
other instruments). :func:`advance` runs it over a batch of sub-envs with a loop;
:class:`rov_gym.env.PoseiBoTDepthEnv` calls it with one sub-env and
:class:`rov_gym.vector.PoseiBoTDepthVectorEnv` with N, so sub-env ``i`` of a batch and
a single env given the same random draws compute the same numbers, bit for bit.

:mod:`rov_gym.dynamics` is the readable specification in matrix form (``M``, ``C(nu)``,
``D(nu)``, ``g(eta)``, ``J(eta)``); ``tests/test_kernel.py`` checks :func:`derivative`
against it. The random draws are taken outside (numpy generators, in blocks of
:data:`BLOCK` steps, see :mod:`rov_gym.simulation`) and passed in.

Layout
------
Per sub-env arrays have the sub-env on the first axis: ``sim`` holds a row of
:data:`N_SIM` floats per sub-env (true state, lagged thrust, last action, sensor
memory, current; the ``S_*`` offsets), ``k`` its step, ``queue`` its delayed commands,
``normals`` and ``uniforms`` its block of draws, ``obs`` its observation and ``out``
its reward, flags and termination code (the ``O_*`` columns). The plant constants are
a row of :data:`N_PLANT` floats (:func:`plant_vector`), one row shared by all
sub-envs or one per sub-env (domain randomization); the reference likewise. The
task's constants are one float vector ``cfg`` indexed by the ``C_*`` names. Few
arguments keep the call cheap: numba unboxes each array argument on every call.
"""

from __future__ import annotations

import ctypes
import math
import os

# numba's threaded loop runs on OpenMP where it is available; a passive wait lets the
# worker threads sleep between steps instead of spinning, which on a machine shared with
# other processes (a leaderboard's workers, a training run) made the threaded step slower
# than the serial one. A value the user set is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
from llvmlite import ir  # noqa: E402
from numba import njit, prange, types  # noqa: E402
from numba.core.extending import intrinsic  # noqa: E402
from numba.np.random import _constants as _zig  # noqa: E402

from rov_gym.state import TERMINATION_REASONS  # noqa: E402
from rov_gym.vehicle import VehicleParams  # noqa: E402

#: Steps of random draws taken from a sub-env's generator at once.
BLOCK = 64
#: Standard normals per step: 4 pressure sensors, 3 attitude, 3 velocities, 3 rates.
N_NORMALS = 13
#: Standard normals per step with a Gauss-Markov current (3 more, one per component).
N_NORMALS_GM = 16
#: Uniforms per step with faulty pressure sensors: 4 fault decisions, 4 corrupt values.
N_UNIFORMS = 8
#: Termination reasons as :func:`advance` codes them and ``info["termination_reason"]``
#: gives them (index into this tuple; 0: none).
REASONS = TERMINATION_REASONS
_DEG = 180.0 / math.pi
_PI = math.pi
_TWO_PI = 2.0 * math.pi

# ---------------------------------------------------------------- random draws
# Each sub-env draws from its own numpy generator, through the bit generator's C
# interface (``bit_generator.ctypes``: a state pointer and its ``next_uint64`` and
# ``next_double`` functions), so that the draws run inside the compiled, threaded loop
# and still consume the generator exactly as numpy's own methods do: the standard
# normals are numpy's ziggurat (``random_standard_normal`` of numpy's
# ``distributions.c``, with its tables as numba ships them), the uniforms numpy's
# ``random``. ``tests/test_kernel.py`` checks both against numpy's methods.
G_STATE, G_NEXT_UINT64, G_NEXT_DOUBLE = 0, 1, 2
N_GEN = 3
_WI = np.asarray(_zig.wi_double, dtype=np.float64)
_KI = np.asarray(_zig.ki_double, dtype=np.uint64)
_FI = np.asarray(_zig.fi_double, dtype=np.float64)
_ZIG_R = float(_zig.ziggurat_nor_r)
_ZIG_INV_R = float(_zig.ziggurat_nor_inv_r)


def generator_row(rng: np.random.Generator) -> np.ndarray:
    """The C interface of ``rng``'s bit generator as the int64 row the kernel draws with.

    The row holds raw addresses: the generator must outlive every use of it (the
    simulation keeps a reference to each generator beside its row).
    """
    interface = rng.bit_generator.ctypes
    row = np.zeros(N_GEN, dtype=np.int64)
    row[G_STATE] = interface.state_address
    row[G_NEXT_UINT64] = ctypes.cast(interface.next_uint64, ctypes.c_void_p).value
    row[G_NEXT_DOUBLE] = ctypes.cast(interface.next_double, ctypes.c_void_p).value
    return row


@intrinsic
def _call_next_uint64(typingctx, function, state):
    """Call the C function at address ``function`` as ``uint64_t f(void *state)``."""
    sig = types.uint64(types.int64, types.int64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(64), [ir.IntType(8).as_pointer()])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(fn, [builder.inttoptr(args[1], ir.IntType(8).as_pointer())])

    return sig, codegen


@intrinsic
def _call_next_double(typingctx, function, state):
    """Call the C function at address ``function`` as ``double f(void *state)``."""
    sig = types.float64(types.int64, types.int64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.IntType(8).as_pointer()])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(fn, [builder.inttoptr(args[1], ir.IntType(8).as_pointer())])

    return sig, codegen


@njit(cache=True, error_model="numpy")
def next_double(g):
    """A uniform in [0, 1) from the generator row ``g`` (numpy's ``Generator.random``)."""
    return _call_next_double(g[G_NEXT_DOUBLE], g[G_STATE])


@njit(cache=True, error_model="numpy")
def standard_normal(g):
    """A standard normal from the generator row ``g``: numpy's ziggurat, step for step."""
    while True:
        r = _call_next_uint64(g[G_NEXT_UINT64], g[G_STATE])
        idx = r & np.uint64(0xFF)
        r >>= np.uint64(8)
        sign = r & np.uint64(1)
        rabs = (r >> np.uint64(1)) & np.uint64(0x000FFFFFFFFFFFFF)
        x = rabs * _WI[idx]
        if sign:
            x = -x
        if rabs < _KI[idx]:
            return x  # 99.3 % of the draws
        if idx == 0:
            while True:
                xx = -_ZIG_INV_R * math.log1p(-next_double(g))
                yy = -math.log1p(-next_double(g))
                if yy + yy > xx * xx:
                    if (rabs >> np.uint64(8)) & np.uint64(1):
                        return -(_ZIG_R + xx)
                    return _ZIG_R + xx
        elif (_FI[idx - 1] - _FI[idx]) * next_double(g) + _FI[idx] < math.exp(-0.5 * x * x):
            return x


@njit(cache=True, error_model="numpy")
def draw_block(g, normals, uniforms, faulty):
    """A block of draws in numpy's order: every standard normal of ``normals`` (a
    ``(BLOCK, n)`` array, row by row), then, for faulty sensors, every uniform of
    ``uniforms``; what ``rng.standard_normal(out=normals)`` and ``rng.random(out=uniforms)``
    give."""
    for r in range(normals.shape[0]):
        for j in range(normals.shape[1]):
            normals[r, j] = standard_normal(g)
    if faulty:
        for r in range(uniforms.shape[0]):
            for j in range(uniforms.shape[1]):
                uniforms[r, j] = next_double(g)


# ---------------------------------------------------------------- plant constants
P_M = 0  # mass m (kg)
P_XA, P_YA, P_ZA = 1, 2, 3  # -X_udot, -Y_vdot, -Z_wdot (kg): translational added mass
P_ZY, P_XZ, P_YX = 4, 5, 6  # za - ya, xa - za, ya - xa (the Munk-moment coefficients)
P_J = 7  # 9 entries, row-major: I_G + diag(-K_pdot, -M_qdot, -N_rdot) (kg m^2)
P_R = 16  # 9 entries, row-major: its inverse
P_IM = 25  # 3 entries: 1 / (m + xa), 1 / (m + ya), 1 / (m + za)
P_DL = 28  # 6 entries: linear damping magnitudes
P_DQ = 34  # 6 entries: quadratic damping magnitudes
P_WMB = 40  # W - B (N)
P_XBB, P_YBB, P_ZBB = 41, 42, 43  # x_B B, y_B B, z_B B (N m)
P_GL = 44  # 24 entries, row-major 6 x 4: thrust gain times the thrust map L
P_GAIN = 68  # thrust gain
N_PLANT = 69


def plant_vector(params: VehicleParams) -> np.ndarray:
    """The constants :func:`derivative` reads, for the plant ``params`` (a row of ``N_PLANT``)."""
    c = np.zeros(N_PLANT)
    m = float(params.mass)
    xa, ya, za, ka, ma, na = (-float(v) for v in params.added_mass)
    j = np.asarray(params.inertia, dtype=float) + np.diag([ka, ma, na])
    c[P_M] = m
    c[P_XA], c[P_YA], c[P_ZA] = xa, ya, za
    c[P_ZY], c[P_XZ], c[P_YX] = za - ya, xa - za, ya - xa
    c[P_J : P_J + 9] = j.reshape(-1)
    c[P_R : P_R + 9] = np.linalg.inv(j).reshape(-1)
    c[P_IM : P_IM + 3] = 1.0 / (m + xa), 1.0 / (m + ya), 1.0 / (m + za)
    c[P_DL : P_DL + 6] = params.linear_damping
    c[P_DQ : P_DQ + 6] = params.quadratic_damping
    bu = float(params.buoyancy)
    c[P_WMB] = float(params.weight) - bu
    c[P_XBB : P_XBB + 3] = [x * bu for x in params.center_of_buoyancy]
    c[P_GL : P_GL + 24] = (np.asarray(params.thrust_map) * params.thrust_gain).reshape(-1)
    c[P_GAIN] = float(params.thrust_gain)
    return c


# ---------------------------------------------------------------- per sub-env state
S_X = 0  # 12: x y z phi theta psi u v w p q r
S_THRUST = 12  # 4: lagged command T1..T4 (N), before the thrust gain
S_LAST = 16  # 4: last (clipped) action, the first n_act used
S_READINGS = 20  # 4: the pressure sensors' last readings (m)
S_GM = 24  # 3: Gauss-Markov part of the current (m/s)
S_CURRENT = 27  # 3: earth-frame current now (m/s)
N_SIM = 30

O_REWARD, O_TERMINATED, O_TRUNCATED, O_REASON, O_CLIPPED = 0, 1, 2, 3, 4
N_OUT = 5

# ---------------------------------------------------------------- task constants
C_H = 0  # physics step h = control_period / substeps (s)
C_DECAY_END = 1  # exp(-control_period / t_T): thruster lag over one period
C_LIMIT = 2  # thrust limit (N): action 1 asks for this
C_WZ, C_WTH, C_WT = 3, 4, 5  # reward weights: depth (1/m^2), pitch (1/deg^2), thrust (1/N^2)
C_POOL = 6  # pool depth (m)
C_PENALTY = 7  # cost charged per remaining step on termination
C_NONFINITE = 8  # cost of a step that made the state non-finite
C_GM_DECAY, C_GM_DRIVE = 9, 10  # Gauss-Markov current: exp(-dt / T), s sqrt(1 - decay^2)
C_VN, C_VE, C_VD = 11, 12, 13  # constant part of the earth-frame current (m/s)
C_SD, C_BIAS, C_RES, C_TOP = 14, 15, 16, 17  # pressure noise, bias, resolution, range (m)
C_DROP, C_BAD = 18, 19  # dropout rate, dropout + corrupt rate
C_SA, C_PB, C_SR, C_SV = 20, 21, 22, 23  # attitude noise, pitch bias, rate and velocity noise
C_OBS_Z_LO, C_OBS_Z_HI = 24, 25  # bounds of the depth observation (m)
C_OBS_V, C_OBS_R = 26, 27  # bounds of the velocity (m/s) and rate (rad/s) observations
# integers, held as floats (exact)
C_SUBSTEPS = 28  # RK4 steps per control period
C_NSTEPS = 29  # steps of an episode
C_PREVIEW = 30  # future reference points in the observation
C_DELAY = 31  # control periods from an action to the thrusters
C_NACT = 32  # action size
C_GM = 33  # 1: the current has a Gauss-Markov part (draws 13-15 drive it)
C_FAULTY = 34  # 1: pressure sensors drop or corrupt readings (uniform draws)
C_COMPENSATE = 35  # 1: pressure readings referred to the CG with the measured attitude
C_POSITIONS = 36  # 12: pressure sensor positions (m), row-major 4 x 3
C_ACTIVE = 48  # 4: indices of the thrusters the action commands (n_act used)
C_SPREAD_Z, C_SPREAD_ANG = 52, 53  # start pose spreads: depth (m), roll and pitch (rad)
C_GM_STD = 54  # Gauss-Markov current: standard deviation (m/s)
C_DECAYS = 55  # 3 per substep: exp(-t / t_T) at the start, middle and end of each substep


def n_cfg(substeps: int) -> int:
    """Length of ``cfg`` for ``substeps`` RK4 steps per control period."""
    return C_DECAYS + 3 * substeps


# ---------------------------------------------------------------- the equations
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
    cf = math.cos(phi)
    sf = math.sin(phi)
    ct = math.cos(theta)
    st = math.sin(theta)
    cp = math.cos(psi)
    sp = math.sin(psi)
    # eq. (1): J_1 = R_zyx (body to earth), J_2 = T(Theta)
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
    xa = c[P_XA]
    ya = c[P_YA]
    za = c[P_ZA]
    # momenta: k = M_RB nu_1 + M_A nu_1r, h = (I_G + M_A,rot) nu_2
    m = c[P_M]
    k1 = m * u + xa * ur
    k2 = m * v + ya * vr
    k3 = m * w + za * wr
    h1 = c[P_J + 0] * p + c[P_J + 1] * q + c[P_J + 2] * r
    h2 = c[P_J + 3] * p + c[P_J + 4] * q + c[P_J + 5] * r
    h3 = c[P_J + 6] * p + c[P_J + 7] * q + c[P_J + 8] * r
    # eq. (3), forces: tau - omega x k - D(nu_r) nu_r - g(eta) + M_A nu_c_dot
    wmb = c[P_WMB]
    g1 = t0 - q * k3 + r * k2 - (c[P_DL + 0] + c[P_DQ + 0] * abs(ur)) * ur - wmb * st
    g2 = t1 - r * k1 + p * k3 - (c[P_DL + 1] + c[P_DQ + 1] * abs(vr)) * vr + wmb * a32
    g3 = t2 - p * k2 + q * k1 - (c[P_DL + 2] + c[P_DQ + 2] * abs(wr)) * wr + wmb * a33
    if not still:  # + M_A nu_c_dot, nu_c_dot = nu_c1 x omega
        g1 += xa * (vc * r - wc * q)
        g2 += ya * (wc * p - uc * r)
        g3 += za * (uc * q - vc * p)
    # moments: tau - omega x h - nu_1r x M_A nu_1r - D nu_2 - g(eta)
    xbb = c[P_XBB]
    ybb = c[P_YBB]
    zbb = c[P_ZBB]
    f4 = t3 - q * h3 + r * h2 - c[P_ZY] * vr * wr - (c[P_DL + 3] + c[P_DQ + 3] * abs(p)) * p
    f5 = t4 - r * h1 + p * h3 - c[P_XZ] * wr * ur - (c[P_DL + 4] + c[P_DQ + 4] * abs(q)) * q
    f6 = t5 - p * h2 + q * h1 - c[P_YX] * ur * vr - (c[P_DL + 5] + c[P_DQ + 5] * abs(r)) * r
    f4 += zbb * a32 - ybb * a33
    f5 += zbb * st + xbb * a33
    f6 -= xbb * a32 + ybb * st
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


# ---------------------------------------------------------------- sensors
@njit(cache=True, error_model="numpy")
def quantise(value, resolution, top):
    """Saturate ``value`` to ``[0, top]`` and round it to a multiple of ``resolution`` (m)."""
    v = 0.0 if value < 0.0 else (top if value > top else value)
    if resolution > 0.0:
        v = math.floor(v / resolution + 0.5) * resolution
    return v


@njit(cache=True, error_model="numpy")
def median_of_four(d0, d1, d2, d3):
    """The mean of the two middle values of four: the paper's median filter with its
    intermediate outputs averaged (the larger of the two lows, the smaller of the highs)."""
    lo1, hi1 = (d0, d1) if d0 <= d1 else (d1, d0)
    lo2, hi2 = (d2, d3) if d2 <= d3 else (d3, d2)
    return 0.5 * ((lo1 if lo1 >= lo2 else lo2) + (hi1 if hi1 <= hi2 else hi2))


@njit(cache=True, error_model="numpy")
def _clip(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True, error_model="numpy")
def _wrap(a):
    # angles wrap to [-pi, pi) as an AHRS reports them (Python's floored %)
    return a if -_PI <= a < _PI else (a + _PI) % _TWO_PI - _PI


@njit(cache=True, error_model="numpy")
def observe(i, sim, k, normals, uniforms, gens, ref, cfg, obs):
    """Sub-env ``i``'s observation at its step ``k[i]`` into ``obs[i]``, from the row
    ``k % BLOCK`` of its draws (a new block is drawn from its generator ``gens[i]`` when
    that row is 0); advances the Gauss-Markov current first.

    Pressure sensor ``j`` at ``r_j`` reads the depth of its own position,
    ``d_j = z - x_j sin(theta) + y_j cos(theta) sin(phi) + z_j cos(theta) cos(phi)``,
    plus the bias and Gaussian noise, saturated to ``[0, max_depth]`` and quantised;
    a dropped reading keeps the sensor's last value, a corrupted one is uniform over
    the range. The fused depth removes each mounting offset ``z_j`` (or, with
    attitude compensation, ``[R(Theta_measured) r_j]_z``) and averages the two middle
    values of the four (:func:`median_of_four`). The other instruments add Gaussian
    noise (and the pitch bias); angles wrap to [-pi, pi), the rest saturates.
    """
    s = sim[i]
    row = k[i] % BLOCK
    if row == 0:
        draw_block(gens[i], normals[i], uniforms[i], cfg[C_FAULTY] == 1.0)
    n = normals[i, row]
    if cfg[C_GM] == 1.0:
        decay = cfg[C_GM_DECAY]
        drive = cfg[C_GM_DRIVE]
        for j in range(3):
            s[S_GM + j] = decay * s[S_GM + j] + drive * n[13 + j]
        s[S_CURRENT + 0] = cfg[C_VN] + s[S_GM + 0]
        s[S_CURRENT + 1] = cfg[C_VE] + s[S_GM + 1]
        s[S_CURRENT + 2] = cfg[C_VD] + s[S_GM + 2]
    z = s[S_X + 2]
    phi = s[S_X + 3]
    theta = s[S_X + 4]
    cf = math.cos(phi)
    sf = math.sin(phi)
    ct = math.cos(theta)
    st = math.sin(theta)
    a = -st
    b = ct * sf
    cc = ct * cf
    sa = cfg[C_SA]
    roll = phi + sa * n[4]
    pitch = theta + cfg[C_PB] + sa * n[5]
    sd = cfg[C_SD]
    bias = cfg[C_BIAS]
    res = cfg[C_RES]
    top = cfg[C_TOP]
    faulty = cfg[C_FAULTY] == 1.0
    compensate = cfg[C_COMPENSATE] == 1.0
    drop = cfg[C_DROP]
    bad = cfg[C_BAD]
    u8 = uniforms[i, row if faulty else 0]
    ma = mb = mc = 0.0
    if compensate:  # the offsets [R r_j]_z at the measured attitude
        ma = -math.sin(pitch)
        mb = math.cos(pitch) * math.sin(roll)
        mc = math.cos(pitch) * math.cos(roll)
    d0 = d1 = d2 = d3 = 0.0
    for j in range(4):
        px = cfg[C_POSITIONS + 3 * j]
        py = cfg[C_POSITIONS + 3 * j + 1]
        pz = cfg[C_POSITIONS + 3 * j + 2]
        v = quantise(z + a * px + b * py + cc * pz + bias + sd * n[j], res, top)
        if faulty:
            if u8[j] < drop:
                v = s[S_READINGS + j]
            elif u8[j] < bad:
                v = quantise(u8[4 + j] * top, res, top)
        s[S_READINGS + j] = v
        if compensate:
            v -= ma * px + mb * py + mc * pz
        else:
            v -= pz
        if j == 0:
            d0 = v
        elif j == 1:
            d1 = v
        elif j == 2:
            d2 = v
        else:
            d3 = v
    o = obs[i]
    o[0] = _clip(median_of_four(d0, d1, d2, d3), cfg[C_OBS_Z_LO], cfg[C_OBS_Z_HI])
    o[1] = _wrap(roll)
    o[2] = _wrap(pitch)
    o[3] = _wrap(s[S_X + 5] + sa * n[6])
    vmax = cfg[C_OBS_V]
    rmax = cfg[C_OBS_R]
    sv = cfg[C_SV]
    sr = cfg[C_SR]
    o[4] = _clip(s[S_X + 6] + sv * n[7], -vmax, vmax)
    o[5] = _clip(s[S_X + 7] + sv * n[8], -vmax, vmax)
    o[6] = _clip(s[S_X + 8] + sv * n[9], -vmax, vmax)
    o[7] = _clip(s[S_X + 9] + sr * n[10], -rmax, rmax)
    o[8] = _clip(s[S_X + 10] + sr * n[11], -rmax, rmax)
    o[9] = _clip(s[S_X + 11] + sr * n[12], -rmax, rmax)
    n_act = int(cfg[C_NACT])
    for j in range(n_act):
        o[10 + j] = s[S_LAST + j]
    rr = ref[i if ref.shape[0] > 1 else 0]
    kk = k[i]
    for j in range(int(cfg[C_PREVIEW]) + 1):
        o[10 + n_act + j] = rr[kk + j]


@njit(cache=True, error_model="numpy")
def reset_one(i, sim, k, normals, uniforms, gens, ref, cfg, obs):
    """Sub-env ``i`` just reset: fill each pressure sensor's memory with the noise-free
    reading of the starting pose, then :func:`observe`."""
    s = sim[i]
    cf = math.cos(s[S_X + 3])
    sf = math.sin(s[S_X + 3])
    ct = math.cos(s[S_X + 4])
    st = math.sin(s[S_X + 4])
    a = -st
    b = ct * sf
    cc = ct * cf
    for j in range(4):
        px = cfg[C_POSITIONS + 3 * j]
        py = cfg[C_POSITIONS + 3 * j + 1]
        pz = cfg[C_POSITIONS + 3 * j + 2]
        d = s[S_X + 2] + a * px + b * py + cc * pz
        s[S_READINGS + j] = quantise(d, cfg[C_RES], cfg[C_TOP])
    observe(i, sim, k, normals, uniforms, gens, ref, cfg, obs)


@njit(cache=True, error_model="numpy")
def fresh_reset(i, sim, k, queue, normals, uniforms, gens, ref, cfg, obs, out):
    """Sub-env ``i`` starts a new episode of the task's own dive and plant, drawing what
    :meth:`rov_gym.simulation.Simulation.reset` draws in that case, in its order: the
    three uniforms of the start pose (numpy's ``uniform(-1, 1)``: ``-1 + 2 next_double``),
    then, with a Gauss-Markov current, three standard normals for its start. Then
    :func:`reset_one`. (A randomized plant or dive is drawn by the Python reset.)"""
    g = gens[i]
    u0 = -1.0 + 2.0 * next_double(g)
    u1 = -1.0 + 2.0 * next_double(g)
    u2 = -1.0 + 2.0 * next_double(g)
    s = sim[i]
    for j in range(s.shape[0]):
        s[j] = 0.0
    s[S_X + 2] = ref[i if ref.shape[0] > 1 else 0, 0] + cfg[C_SPREAD_Z] * u0
    ang = cfg[C_SPREAD_ANG]
    s[S_X + 3] = ang * u1
    s[S_X + 4] = ang * u2
    s[S_CURRENT + 0] = cfg[C_VN]
    s[S_CURRENT + 1] = cfg[C_VE]
    s[S_CURRENT + 2] = cfg[C_VD]
    if cfg[C_GM] == 1.0:
        std = cfg[C_GM_STD]
        for j in range(3):
            s[S_GM + j] = std * standard_normal(g)
            s[S_CURRENT + j] += s[S_GM + j]
    k[i] = 0
    for r in range(queue.shape[1]):
        for j in range(queue.shape[2]):
            queue[i, r, j] = 0.0
    for j in range(out.shape[1]):
        out[i, j] = 0.0
    reset_one(i, sim, k, normals, uniforms, gens, ref, cfg, obs)


@njit(cache=True, error_model="numpy")
def fresh_resets(idx, sim, k, queue, normals, uniforms, gens, ref, cfg, obs, out):
    """:func:`fresh_reset` for the sub-envs ``idx``."""
    for i in idx:
        fresh_reset(i, sim, k, queue, normals, uniforms, gens, ref, cfg, obs, out)


@njit(cache=True, error_model="numpy")
def reset_observe(idx, sim, k, normals, uniforms, gens, ref, cfg, obs):
    """:func:`reset_one` for the sub-envs ``idx``."""
    for i in idx:
        reset_one(i, sim, k, normals, uniforms, gens, ref, cfg, obs)


@njit(cache=True, parallel=True, error_model="numpy")
def reset_observe_parallel(idx, sim, k, normals, uniforms, gens, ref, cfg, obs):
    """:func:`reset_observe` on numba's threads (the sub-envs ``idx`` are distinct)."""
    for j in prange(idx.shape[0]):
        reset_one(idx[j], sim, k, normals, uniforms, gens, ref, cfg, obs)


# ---------------------------------------------------------------- one step
@njit(cache=True, error_model="numpy")
def step_one(i, actions, sim, k, queue, normals, uniforms, gens, plant, ref, cfg, obs, out):
    """One control period of sub-env ``i``: action, physics, reward, termination, observation.

    The action is clipped to [-1, 1] (``out[i, O_CLIPPED]``) and becomes the command
    ``a * thrust_limit`` of the active thrusters, delayed by ``C_DELAY`` periods
    through ``queue``; the RK4 step (:func:`rk4`) and the lag move the state and the
    produced thrust. With the true depth error ``e``, pitch ``theta`` (deg) and the
    produced thrusts ``T = g T_lag`` at the end of the step, the reward is
    ``-(w_z e^2 + w_theta theta^2 + w_T sum T_i^2)``, and a termination (CG depth out
    of ``(0, pool_depth)``, or a non-finite state, which keeps the last finite one)
    charges ``C_PENALTY`` for every remaining step (``out[i, O_REASON]``: the index
    into :data:`REASONS`). A non-finite action changes nothing and sets
    ``out[i, O_REASON]`` to -1 (the env then raises).
    """
    n_act = int(cfg[C_NACT])
    for j in range(n_act):
        if not math.isfinite(actions[i, j]):  # refused: nothing changes
            out[i, O_REASON] = -1.0
            return
    c = plant[i if plant.shape[0] > 1 else 0]
    s = sim[i]
    limit = cfg[C_LIMIT]
    cmd0 = cmd1 = cmd2 = cmd3 = 0.0
    was_clipped = 0.0
    for j in range(n_act):
        v = actions[i, j]
        if v > 1.0:
            v = 1.0
            was_clipped = 1.0
        elif v < -1.0:
            v = -1.0
            was_clipped = 1.0
        s[S_LAST + j] = v
        t = v * limit
        a = int(cfg[C_ACTIVE + j])
        if a == 0:
            cmd0 = t
        elif a == 1:
            cmd1 = t
        elif a == 2:
            cmd2 = t
        else:
            cmd3 = t
    delay = int(cfg[C_DELAY])
    if delay > 0:  # the command of `delay` periods ago reaches the thrusters now
        q = queue[i, k[i] % delay]
        q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
        q[0], q[1], q[2], q[3] = cmd0, cmd1, cmd2, cmd3
        cmd0, cmd1, cmd2, cmd3 = q0, q1, q2, q3
    t0 = s[S_THRUST + 0]
    t1 = s[S_THRUST + 1]
    t2 = s[S_THRUST + 2]
    t3 = s[S_THRUST + 3]
    d0 = t0 - cmd0
    d1 = t1 - cmd1
    d2 = t2 - cmd2
    d3 = t3 - cmd3
    # tau_c = g L T_cmd and dtau = g L (T_0 - T_cmd), summed over the thrusters in order
    gl = P_GL
    tc = (
        c[gl + 0] * cmd0 + c[gl + 1] * cmd1 + c[gl + 2] * cmd2 + c[gl + 3] * cmd3,
        c[gl + 4] * cmd0 + c[gl + 5] * cmd1 + c[gl + 6] * cmd2 + c[gl + 7] * cmd3,
        c[gl + 8] * cmd0 + c[gl + 9] * cmd1 + c[gl + 10] * cmd2 + c[gl + 11] * cmd3,
        c[gl + 12] * cmd0 + c[gl + 13] * cmd1 + c[gl + 14] * cmd2 + c[gl + 15] * cmd3,
        c[gl + 16] * cmd0 + c[gl + 17] * cmd1 + c[gl + 18] * cmd2 + c[gl + 19] * cmd3,
        c[gl + 20] * cmd0 + c[gl + 21] * cmd1 + c[gl + 22] * cmd2 + c[gl + 23] * cmd3,
    )
    dt = (
        c[gl + 0] * d0 + c[gl + 1] * d1 + c[gl + 2] * d2 + c[gl + 3] * d3,
        c[gl + 4] * d0 + c[gl + 5] * d1 + c[gl + 6] * d2 + c[gl + 7] * d3,
        c[gl + 8] * d0 + c[gl + 9] * d1 + c[gl + 10] * d2 + c[gl + 11] * d3,
        c[gl + 12] * d0 + c[gl + 13] * d1 + c[gl + 14] * d2 + c[gl + 15] * d3,
        c[gl + 16] * d0 + c[gl + 17] * d1 + c[gl + 18] * d2 + c[gl + 19] * d3,
        c[gl + 20] * d0 + c[gl + 21] * d1 + c[gl + 22] * d2 + c[gl + 23] * d3,
    )
    x = (
        s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11],
    )  # fmt: skip
    new = rk4(c, x, tc, dt, cfg, s[S_CURRENT], s[S_CURRENT + 1], s[S_CURRENT + 2])
    e = cfg[C_DECAY_END]
    t0 = cmd0 + (t0 - cmd0) * e
    t1 = cmd1 + (t1 - cmd1) * e
    t2 = cmd2 + (t2 - cmd2) * e
    t3 = cmd3 + (t3 - cmd3) * e
    s[S_THRUST + 0] = t0
    s[S_THRUST + 1] = t1
    s[S_THRUST + 2] = t2
    s[S_THRUST + 3] = t3
    k[i] += 1
    kk = k[i]
    n_steps = int(cfg[C_NSTEPS])
    n0, n1, n2, n3, n4, n5, n6, n7, n8, n9, n10, n11 = new
    total = n0 + n1 + n2 + n3 + n4 + n5 + n6 + n7 + n8 + n9 + n10 + n11
    code = 0
    if not math.isfinite(total):  # keep the last finite state for the observation
        code = 3
        r = -cfg[C_NONFINITE]
    else:
        s[S_X + 0] = n0
        s[S_X + 1] = n1
        s[S_X + 2] = n2
        s[S_X + 3] = n3
        s[S_X + 4] = n4
        s[S_X + 5] = n5
        s[S_X + 6] = n6
        s[S_X + 7] = n7
        s[S_X + 8] = n8
        s[S_X + 9] = n9
        s[S_X + 10] = n10
        s[S_X + 11] = n11
        z = n2
        err = z - ref[i if ref.shape[0] > 1 else 0, kk]
        pitch_deg = n4 * _DEG
        g = c[P_GAIN]
        p0 = g * t0
        p1 = g * t1
        p2 = g * t2
        p3 = g * t3
        r = -(
            cfg[C_WZ] * err * err
            + cfg[C_WTH] * pitch_deg * pitch_deg
            + cfg[C_WT] * (p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3)
        )
        if z <= 0.0:
            code = 1
        elif z >= cfg[C_POOL]:
            code = 2
    if code != 0:
        r -= cfg[C_PENALTY] * (n_steps - kk)
    o = out[i]
    o[O_REWARD] = r
    o[O_TERMINATED] = 1.0 if code != 0 else 0.0
    o[O_TRUNCATED] = 1.0 if code == 0 and kk >= n_steps else 0.0
    o[O_REASON] = code
    o[O_CLIPPED] = was_clipped
    observe(i, sim, k, normals, uniforms, gens, ref, cfg, obs)


@njit(cache=True, error_model="numpy")
def advance(
    mask, fresh, actions, sim, k, queue, normals, uniforms, gens, plant, ref, cfg, obs, out
):
    """:func:`step_one` for every sub-env ``i`` with ``mask[i]``, one after another, and
    :func:`fresh_reset` for those with ``fresh[i]`` instead (a next-step autoreset in the
    same pass)."""
    for i in range(mask.shape[0]):
        if mask[i]:
            step_one(i, actions, sim, k, queue, normals, uniforms, gens, plant, ref, cfg, obs, out)
        elif fresh[i]:
            fresh_reset(i, sim, k, queue, normals, uniforms, gens, ref, cfg, obs, out)


@njit(cache=True, parallel=True, error_model="numpy")
def advance_parallel(
    mask, fresh, actions, sim, k, queue, normals, uniforms, gens, plant, ref, cfg, obs, out
):
    """:func:`advance` with the sub-envs shared among numba's threads (``prange``).

    Every sub-env reads and writes only its own rows, so the numbers do not depend
    on the threads or their number.
    """
    for j in prange(mask.shape[0]):
        i = np.int64(j)  # prange's index may be unsigned; the row arithmetic wants int64
        if mask[i]:
            step_one(i, actions, sim, k, queue, normals, uniforms, gens, plant, ref, cfg, obs, out)
        elif fresh[i]:
            fresh_reset(i, sim, k, queue, normals, uniforms, gens, ref, cfg, obs, out)
