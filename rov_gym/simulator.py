"""Fast fixed-step integration of the PoseiBoT model.

The equations are those of :mod:`rov_gym.dynamics` (eqs. 1-5, with currents
through the relative velocity), written out component by component so that a
step costs a few hundred float operations and no small-matrix numpy calls: at
this size the Python overhead of numpy, not arithmetic, dominates. The same
source serves one vehicle (Python floats, ``math.sin``) and a batch of vehicles
(numpy arrays, ``numpy.sin``): :func:`make_derivative` is given the ``sin`` and
``cos`` to use. ``tests/test_dynamics.py`` checks it against the matrix form.

The source is one template (:func:`_body`), generated per plant shape without the
terms that are exact zeros (forces no active thruster makes, zero coordinates of the
centre of buoyancy) and compiled once per shape: as a stage derivative
(:func:`make_stage_derivative`) and as a whole RK4 step, four stages and the update in
one function (:class:`Integrator`), which saves the calls and tuples between stages.

Time stepping (:class:`Integrator`): classical RK4 with ``substeps`` steps per
control period. The thruster lag ``dT/dt = (T_cmd - T) / t_T`` has the exact
solution ``T(t) = T_cmd + (T_0 - T_cmd) exp(-t / t_T)`` while the command is held,
and since ``tau = L T`` is linear in ``T`` the generalized force at every RK4
stage is evaluated exactly from it rather than integrated.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from types import CodeType

import numpy as np

from rov_gym.vehicle import VehicleParams

State = list  # 12 entries: x y z phi theta psi u v w p q r
Derivative = Callable[..., tuple]


def make_derivative(
    params: VehicleParams, sin: Callable = math.sin, cos: Callable = math.cos
) -> Derivative:
    """Return ``f(s, tau, cur) -> s_dot`` for the model of ``params``.

    ``s`` is a 12-sequence (floats or equal-shape arrays), ``tau`` a 6-sequence
    of generalized forces (N, N m) in the body frame, and ``cur`` an earth-frame
    current ``(V_N, V_E, V_D)`` in m/s or ``None`` for still water.
    """
    stage = make_stage_derivative(params, sin, cos, first=True)
    zero6 = (0.0,) * 6

    def derivative(s: Sequence, tau: Sequence, cur: Sequence | None) -> tuple:
        return stage(s, tau, zero6, 0.0, cur)

    return derivative


#: The constants the generated functions take as default arguments (plain floats:
#: local-variable lookups are the fastest in CPython; numpy scalars would be slow).
_CONSTANTS = (
    "sin", "cos", "abs", "m", "xa", "ya", "za", "zy", "xz", "yx",
    "j11", "j12", "j13", "j21", "j22", "j23", "j31", "j32", "j33",
    "r11", "r12", "r13", "r21", "r22", "r23", "r31", "r32", "r33",
    "im1", "im2", "im3", "dl1", "dl2", "dl3", "dl4", "dl5", "dl6",
    "dq1", "dq2", "dq3", "dq4", "dq5", "dq6", "wmb", "xbb", "ybb", "zbb",
)  # fmt: skip


def _body(forces: Sequence[bool], cob: Sequence[bool], out: Sequence[str]) -> str:
    """Eqs. (1), (3) and (5) written out: from ``phi theta psi u v w p q r`` (and ``tc``,
    ``dt``, ``e``, ``cur``) to the twelve derivatives, assigned to the names ``out``.

    ``forces[i]``: whether generalized force ``i`` can be non-zero (a row of L without
    an active thruster is exactly 0 N for ever); ``cob[i]``: whether coordinate ``i``
    of the centre of buoyancy is non-zero. Terms that are exact zeros are left out,
    which changes no sum (up to the sign of a zero result).
    """

    def tau(i: int) -> str:
        return f"(tc{i} + e * dt{i}) " if forces[i] else ""

    def lead(i: int, x: str, y: str) -> str:
        # tau_i - x + y; with tau_i = 0 the same number is y - x
        return f"{tau(i)}- {x} + {y}" if forces[i] else f"{y} - {x}"

    hx, hy, hz = cob
    f4 = lead(3, "q * h3", "r * h2") + " - zy * vr * wr - (dl4 + dq4 * abs(p)) * p"
    f4 += (" - ybb * a33" if hy else "") + (" + zbb * a32" if hz else "")
    f5 = lead(4, "r * h1", "p * h3") + " - xz * wr * ur - (dl5 + dq5 * abs(q)) * q"
    f5 += (" + zbb * st" if hz else "") + (" + xbb * a33" if hx else "")
    f6 = lead(5, "p * h2", "q * h1") + " - yx * ur * vr - (dl6 + dq6 * abs(r)) * r"
    f6 += (" - xbb * a32" if hx else "") + (" - ybb * st" if hy else "")
    g1 = lead(0, "q * k3", "r * k2") + " - (dl1 + dq1 * abs(ur)) * ur - wmb * st"
    g2 = lead(1, "r * k1", "p * k3") + " - (dl2 + dq2 * abs(vr)) * vr + wmb * a32"
    g3 = lead(2, "p * k2", "q * k1") + " - (dl3 + dq3 * abs(wr)) * wr + wmb * a33"
    derivatives = (
        "a11 * u + a12 * v + a13 * w",
        "a21 * u + a22 * v + a23 * w",
        "-st * u + a32 * v + a33 * w",
        "p + qs * st * ict",
        "q * cf - r * sf",
        "qs * ict",
        f"({g1}) * im1",
        f"({g2}) * im2",
        f"({g3}) * im3",
        "r11 * f4 + r12 * f5 + r13 * f6",
        "r21 * f4 + r22 * f5 + r23 * f6",
        "r31 * f4 + r32 * f5 + r33 * f6",
    )
    assigned = "".join(f"    {name} = {d}\n" for name, d in zip(out, derivatives, strict=True))
    return f"""    cf = cos(phi)
    sf = sin(phi)
    ct = cos(theta)
    st = sin(theta)
    cp = cos(psi)
    sp = sin(psi)
    # eq. (1): eta_dot = J(eta) nu, J_1 = R_zyx, J_2 = T(Theta)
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
    if cur is None:
        ur = u
        vr = v
        wr = w
    else:  # nu_c = R^T v_c: the earth-frame current in the body frame
        cn, ce, cd = cur
        ur = u - (a11 * cn + a21 * ce - st * cd)
        vr = v - (a12 * cn + a22 * ce + a32 * cd)
        wr = w - (a13 * cn + a23 * ce + a33 * cd)
    # C_RB(nu) nu + C_A(nu_r) nu_r, eq. (5), origin at the CG, diagonal M_A
    k1 = m * u + xa * ur
    k2 = m * v + ya * vr
    k3 = m * w + za * wr
    h1 = j11 * p + j12 * q + j13 * r
    h2 = j21 * p + j22 * q + j23 * r
    h3 = j31 * p + j32 * q + j33 * r
    # tau - C nu - D(nu_r) nu_r - g(eta), eq. (3)
    f4 = {f4}
    f5 = {f5}
    f6 = {f6}
{assigned}"""


_ANGLES_RATES = ("phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
_HEAD = """
def {name}(
    {args}, {defaults},
):
    tc0, tc1, tc2, tc3, tc4, tc5 = tc
    dt0, dt1, dt2, dt3, dt4, dt5 = dt
"""


def _head(name: str, args: str) -> str:
    defaults = ", ".join(f"{c}={c}" for c in _CONSTANTS)
    return _HEAD.format(name=name, args=args, defaults=defaults)


def _stage_source(first: bool, forces: Sequence[bool], cob: Sequence[bool]) -> str:
    """Source of one stage derivative (see :func:`_body`); ``first``: at ``s`` itself,
    else at ``s + h k``."""
    out = [f"ds{i}" for i in range(12)]
    src = _head("stage", "s, tc, dt, e, cur" if first else "s, k, h, tc, dt, e, cur")
    src += "    _, _, _, phi, theta, psi, u, v, w, p, q, r = s\n"
    if not first:
        src += "    _, _, _, kphi, ktheta, kpsi, ku, kv, kw, kp, kq, kr = k\n"
        src += "".join(f"    {x} += h * k{x}\n" for x in _ANGLES_RATES)
    src += _body(forces, cob, out)
    return src + f"    return ({', '.join(out)})\n"


def _rk4_source(forces: Sequence[bool], cob: Sequence[bool]) -> str:
    """Source of one RK4 step, its four stages and the update written out in one function.

    The same operations as four calls of :func:`make_stage_derivative`'s functions and
    the update ``s + h/6 (k1 + 2 (k2 + k3) + k4)``, in the same order, without the
    calls and the tuples between them (``tests/test_dynamics.py`` checks that).
    """
    src = _head("rk4", "s, tc, dt, e0, e1, e2, h, hh, h6, cur")
    src += "    " + ", ".join(f"s{i}" for i in range(12)) + " = s\n"
    state = {x: f"s{i + 3}" for i, x in enumerate(_ANGLES_RATES)}
    src += "".join(f"    {x} = {state[x]}\n" for x in _ANGLES_RATES) + "    e = e0\n"
    stages = ("ka", "kb", "kc", "kd")  # the four stages' derivatives (names unused above)
    for j, name in enumerate(stages):
        if j:  # the stage state s + h k of the previous stage's derivatives
            step = "h" if j == 3 else "hh"
            prev = stages[j - 1]
            src += "".join(
                f"    {x} = {state[x]} + {step} * {prev}{i + 3}\n"
                for i, x in enumerate(_ANGLES_RATES)
            )
            src += f"    e = {'e2' if j == 3 else 'e1'}\n"
        src += _body(forces, cob, [f"{name}{i}" for i in range(12)])
    update = ", ".join(f"s{i} + h6 * (ka{i} + 2.0 * (kb{i} + kc{i}) + kd{i})" for i in range(12))
    return src + f"    return ({update})\n"


@functools.cache
def _stage_code(first: bool, forces: tuple[bool, ...], cob: tuple[bool, ...]) -> CodeType:
    return compile(_stage_source(first, forces, cob), "<rov_gym stage derivative>", "exec")


@functools.cache
def _rk4_code(forces: tuple[bool, ...], cob: tuple[bool, ...]) -> CodeType:
    return compile(_rk4_source(forces, cob), "<rov_gym RK4 step>", "exec")


def _constants(params: VehicleParams, sin: Callable, cos: Callable) -> dict:
    """The plant's constants of the generated functions (:data:`_CONSTANTS`)."""
    m = float(params.mass)
    xa, ya, za, ka, ma, na = (-float(v) for v in params.added_mass)
    j_arr = np.asarray(params.inertia) + np.diag([ka, ma, na])
    j = j_arr.tolist()
    ri = np.linalg.inv(j_arr).tolist()
    constants = {f"j{i + 1}{k + 1}": j[i][k] for i in range(3) for k in range(3)}
    constants |= {f"r{i + 1}{k + 1}": ri[i][k] for i in range(3) for k in range(3)}
    constants |= {f"dl{i + 1}": float(d) for i, d in enumerate(params.linear_damping)}
    constants |= {f"dq{i + 1}": float(d) for i, d in enumerate(params.quadratic_damping)}
    bu = float(params.buoyancy)
    xbb, ybb, zbb = (c * bu for c in params.center_of_buoyancy)
    constants |= {
        "sin": sin, "cos": cos, "abs": abs, "m": m, "xa": xa, "ya": ya, "za": za,
        "zy": za - ya, "xz": xa - za, "yx": ya - xa,
        "im1": 1.0 / (m + xa), "im2": 1.0 / (m + ya), "im3": 1.0 / (m + za),
        "wmb": float(params.weight - params.buoyancy), "xbb": xbb, "ybb": ybb, "zbb": zbb,
    }  # fmt: skip
    return constants


def _shape(
    params: VehicleParams, active: Sequence[int] | None
) -> tuple[tuple[bool, ...], tuple[bool, ...]]:
    """Which generalized forces can be non-zero, which centre-of-buoyancy terms are."""
    if active is None:
        forces = (True,) * 6
    else:
        lmap = np.asarray(params.thrust_map)[:, list(active)]
        forces = tuple(bool(np.any(lmap[i] != 0.0)) for i in range(6))
    bu = float(params.buoyancy)
    return forces, tuple(c * bu != 0.0 for c in params.center_of_buoyancy)


def _generated(code: CodeType, name: str, constants: dict) -> Callable:
    namespace = dict(constants)
    exec(code, namespace)  # our own source, built by _body from fixed text
    return namespace[name]


def make_stage_derivative(
    params: VehicleParams,
    sin: Callable = math.sin,
    cos: Callable = math.cos,
    *,
    first: bool = False,
    active: Sequence[int] | None = None,
) -> Callable[..., tuple]:
    """Return ``g(s, k, h, tau_c, dtau, e, cur) = f(s + h k, tau_c + e dtau, cur)``.

    The RK4 stages evaluate the derivative at ``s + h k`` under the thrust of
    that instant; doing the combination inside one call saves the Python
    overhead of building the intermediate tuples. ``f`` is :func:`make_derivative`'s.
    With ``first=True`` the function is ``g(s, tau_c, dtau, e, cur) = f(s, tau_c +
    e dtau, cur)`` (the first stage, at ``s`` itself).

    The function is written out for this plant (:func:`_body`): with plain float
    constants bound as default arguments, and without the terms that are exact
    zeros: with ``active`` (indices into T1..T4 of the only thrusters in use, forces
    then being ``L T``) the generalized forces that none of them produces, and
    centre-of-buoyancy coordinates that are 0. ``None``: any of the six forces may
    be non-zero. The source is compiled once per such shape.
    """
    forces, cob = _shape(params, active)
    return _generated(_stage_code(first, forces, cob), "stage", _constants(params, sin, cos))


def _make_thrust_map(
    params: VehicleParams, active: Sequence[int] = (0, 1, 2, 3)
) -> Callable[[Sequence], tuple]:
    """Return ``T -> tau = g L T`` (N, N m) for four thrusts (N), ``g`` the thrust gain.

    The function is written out for this L: each row sums only its non-zero
    entries, left to right, with the coefficients as exact float literals
    (``repr`` round-trips a float). Zero entries would only add exact zeros, and
    at this size a generic loop costs more than the arithmetic. Thrusters not in
    ``active`` are taken as 0 N (their terms are left out too).
    """
    rows = []
    for row in (params.thrust_map * params.thrust_gain).tolist():
        terms = [f"{c!r} * t{j}" for j, c in enumerate(row) if c != 0.0 and j in active]
        rows.append(" + ".join(terms) if terms else "0.0")
    source = "def thrust_map(thrust):\n    t0, t1, t2, t3 = thrust\n"
    source += f"    return ({', '.join(rows)})\n"
    namespace: dict = {}
    exec(compile(source, "<rov_gym thrust map>", "exec"), namespace)  # floats only: see above
    return namespace["thrust_map"]


class Integrator:
    """RK4 over one control period with exact first-order thruster lag.

    Parameters
    ----------
    params:
        The plant.
    control_period:
        Time (s) the thrust command is held.
    substeps:
        RK4 steps per control period (the physics step is ``control_period / substeps``).
    sin, cos:
        Elementwise functions: ``math`` for one vehicle, ``numpy`` for a batch.
    active:
        Indices (0-3) of the thrusters that may be commanded; the others are taken
        as 0 N for ever (their command and thrust entries must be 0), which lets the
        stages leave out the forces that only they produce.
    """

    def __init__(
        self,
        params: VehicleParams,
        control_period: float,
        substeps: int,
        sin: Callable = math.sin,
        cos: Callable = math.cos,
        active: Sequence[int] = (0, 1, 2, 3),
    ) -> None:
        self.params = params
        self.control_period = float(control_period)
        self.substeps = int(substeps)
        self.h = self.control_period / self.substeps
        self._sin, self._cos = sin, cos
        self.active = tuple(int(i) for i in active)
        # one RK4 step (four stages and the update) as one generated function
        forces, cob = _shape(params, self.active)
        self._rk4 = _generated(_rk4_code(forces, cob), "rk4", _constants(params, sin, cos))
        tc = params.thruster_time_constant
        # exp(-t / t_T) at each RK4 stage time (start, half, end of each substep)
        times = [(i * self.h, (i + 0.5) * self.h, (i + 1) * self.h) for i in range(self.substeps)]
        self._decay = [
            tuple(math.exp(-t / tc) if tc > 0.0 else 0.0 for t in stage) for stage in times
        ]
        self._decay_end = math.exp(-self.control_period / tc) if tc > 0.0 else 0.0
        self.generalized_force = _make_thrust_map(params, self.active)

    def __reduce__(self) -> tuple:
        # the stages are generated functions: rebuild them from the parameters when unpickled
        args = (self.params, self.control_period, self.substeps, self._sin, self._cos, self.active)
        return (type(self), args)

    def thrust_after(self, thrust0: Sequence, command: Sequence) -> list:
        """Produced thrust at the end of the period, from ``thrust0`` under a held ``command``."""
        e = self._decay_end
        c0, c1, c2, c3 = command
        t0, t1, t2, t3 = thrust0
        return [c0 + (t0 - c0) * e, c1 + (t1 - c1) * e, c2 + (t2 - c2) * e, c3 + (t3 - c3) * e]

    def step(
        self,
        s: Sequence,
        thrust0: Sequence,
        command: Sequence,
        current: Sequence | None = None,
    ) -> tuple:
        """Advance the 12-state ``s`` by one control period; returns the new state.

        ``thrust0`` is the produced thrust at the start of the period and
        ``command`` the held command (N, four each); ``current`` an earth-frame
        current (m/s) or ``None``.
        """
        rk4 = self._rk4
        h = self.h
        hh = 0.5 * h
        h6 = h / 6.0
        tc = self.generalized_force(command)
        c0, c1, c2, c3 = command
        t0, t1, t2, t3 = thrust0
        dt = self.generalized_force((t0 - c0, t1 - c1, t2 - c2, t3 - c3))
        for e0, e1, e2 in self._decay:
            s = rk4(s, tc, dt, e0, e1, e2, h, hh, h6, current)
        return s
