"""The env's plant on CasADi symbols: the kernel's own equations, for optimisers.

:func:`symbolic_rk4` runs :func:`rov_gym.kernel_plant.rk4` (and its ``derivative``,
eqs. 1-5) on CasADi expressions: the same Python source, with ``math`` bound to
CasADi's ``cos`` and ``sin``, so an optimiser's model is the env's term by term (the
oracle bound of :mod:`rov_gym.baselines.optimal` replays to the env's cost to ~1e-12).
:func:`period_function` wraps one control period, thruster lag included, as a CasADi
function of the state, the lagged thrust, the held command and an added force, as the
nonlinear MPC of :mod:`rov_gym.baselines.nmpc` predicts with it.

CasADi (with IPOPT) is the ``optimal`` extra: ``pip install "rov-gym[optimal]"``.
"""

from __future__ import annotations

import types
from typing import Any

from rov_gym import kernel, kernel_plant
from rov_gym.kernel_plant import rk4_constants

#: The 12-state's names, in the kernel's order (earth-frame position and Euler angles,
#: body velocities and rates).
STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


def casadi() -> Any:
    """The ``casadi`` module, or a one-line error naming the extra that installs it."""
    try:
        import casadi as ca
    except ImportError:  # pragma: no cover - the extra is installed in the tests
        raise ImportError(
            "this needs CasADi: pip install 'rov-gym[optimal]' (or pip install casadi)"
        ) from None
    return ca


def symbolic_rk4() -> Any:
    """:func:`rov_gym.kernel_plant.rk4` as a plain Python function on CasADi symbols
    (same arguments: plant row, 12-tuple state, command force, lag force, cfg, current).

    Every compiled function of :mod:`rov_gym.kernel_plant` is rebuilt from its Python
    source in one namespace where ``math`` is CasADi's, so that ``rk4``, ``derivative``
    and the helpers they call all act on the symbols."""
    ca = casadi()
    namespace = dict(vars(kernel_plant))
    namespace["math"] = types.SimpleNamespace(cos=ca.cos, sin=ca.sin)
    for name, value in vars(kernel_plant).items():
        src = getattr(value, "py_func", None)
        if src is not None and src.__module__ == kernel_plant.__name__:
            namespace[name] = types.FunctionType(src.__code__, namespace, src.__name__)
    return namespace["rk4"]


def transition(c: Any, cfg: Any, decay: float, x: Any, t: Any, cmd: Any, current=(0.0, 0.0, 0.0),
               d: Any = None) -> tuple[Any, Any]:  # fmt: skip
    """The kernel's ``transition`` on CasADi expressions: one RK4 period of the plant row
    ``c`` (with ``cfg``'s step and lag decays, :func:`symbolic_rk4`) from the 12-state
    ``x`` and the lagged thrust ``t`` under the held command ``cmd``, the earth-frame
    ``current`` (m/s, numbers) and an optional generalized force ``d`` added to
    ``tau = g L cmd``; the lag ``T+ = cmd + (T - cmd) decay``. Returns ``(x+, T+)``."""
    ca = casadi()
    gl = ca.DM(c[kernel.P_GL : kernel.P_GL + 24].reshape(6, 4))
    tc = ca.mtimes(gl, cmd) if d is None else ca.mtimes(gl, cmd) + d
    dt = ca.mtimes(gl, t - cmd)
    cn, ce, cd = (float(v) for v in current)
    new = symbolic_rk4()(c, tuple(x[i] for i in range(12)), tuple(tc[i] for i in range(6)),
                         tuple(dt[i] for i in range(6)), cfg, cn, ce, cd)  # fmt: skip
    return ca.vertcat(*new), cmd + (t - cmd) * decay


def period_function(vehicle: Any, control_period: float, current=(0.0, 0.0, 0.0)) -> Any:
    """One control period as ``F(x[12], T[4], cmd[4], d[6]) -> (x+, T+)``, a CasADi function.

    ``T`` is the lagged thrust of T1..T4 (N, before the thrust gain), ``cmd`` the command
    held over the period, ``d`` a generalized force (N, N m) added to the thrusters'
    ``tau = g L T`` over the period (an estimated disturbance); the earth-frame
    ``current`` (m/s) is constant. Exactly the kernel's ``transition``.
    """
    ca = casadi()
    c, cfg, decay = rk4_constants(vehicle, control_period)
    x = ca.SX.sym("x", 12)
    t = ca.SX.sym("T", 4)
    cmd = ca.SX.sym("cmd", 4)
    d = ca.SX.sym("d", 6)
    x_next, t_next = transition(c, cfg, decay, x, t, cmd, current, d)
    return ca.Function("period", [x, t, cmd, d], [x_next, t_next],
                       ["x", "T", "cmd", "d"], ["x_next", "T_next"])  # fmt: skip
