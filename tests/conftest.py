"""Fixtures and helpers the test files share.

``--all-scenarios`` widens every test that takes the ``scenario_kwargs`` fixture from
the nominal task to every leaderboard scenario (as gymnax's ``--all`` does); the
default run keeps to the nominal one.
"""

from __future__ import annotations

import functools
import importlib
import os
from types import ModuleType

import pytest

from rov_gym import kernel
from rov_gym.kernel_plant import rk4_constants
from rov_gym.vehicle import VehicleParams


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--all-scenarios",
        action="store_true",
        default=False,
        help="run the env tests that take scenario_kwargs on every leaderboard scenario",
    )


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "scenario_kwargs" in metafunc.fixturenames:
        from rov_gym.scenarios import SCENARIOS

        names = list(SCENARIOS) if metafunc.config.getoption("--all-scenarios") else ["paper"]
        metafunc.parametrize("scenario_kwargs", [SCENARIOS[n].env_kwargs for n in names], ids=names)


def require_client(module: str) -> ModuleType:
    """Import ``module``, a library of the ``clients`` (or ``rl``) extra: skipped where it is
    not installed, a failure in CI (``CI`` set, as ``.ci/run`` sets it), which installs
    every client so that a broken way in cannot pass as a skip."""
    try:
        return importlib.import_module(module)
    except ImportError as err:
        if os.environ.get("CI"):
            pytest.fail(
                f"CI must run the client recipes, but {module} cannot be imported ({err}); "
                ".ci/run installs the clients extra"
            )
        pytest.skip(f"needs {module} (pip install 'rov-gym[clients]')")


@functools.lru_cache(maxsize=64)
def _rk4_constants(params: VehicleParams, control_period: float, substeps: int):
    c, cfg, e = rk4_constants(params, control_period, substeps)
    gl = c[kernel.P_GL : kernel.P_GL + 24].reshape(6, 4).tolist()
    return c, cfg, gl, e


def rk4_period(
    params: VehicleParams,
    control_period: float,
    substeps: int,
    state,
    thrust0=(0.0, 0.0, 0.0, 0.0),
    command=(0.0, 0.0, 0.0, 0.0),
    current=(0.0, 0.0, 0.0),
) -> tuple[tuple, tuple]:
    """One control period of the kernel's RK4 with the thruster lag, outside any env.

    Returns the new 12-state and the lagged thrust at the end of the period (before the
    thrust gain), as :func:`rov_gym.kernel.step_one` computes them.
    """
    c, cfg, gl, e = _rk4_constants(params, float(control_period), int(substeps))
    cmd = [float(x) for x in command]
    d = [float(thrust0[j]) - cmd[j] for j in range(4)]
    tc = tuple(float(sum(gl[r][j] * cmd[j] for j in range(4))) for r in range(6))
    dt = tuple(float(sum(gl[r][j] * d[j] for j in range(4))) for r in range(6))
    new = kernel.rk4(c, tuple(float(x) for x in state), tc, dt, cfg, *map(float, current))
    thrust = tuple(float(cmd[j] + (thrust0[j] - cmd[j]) * e) for j in range(4))
    return new, thrust


@pytest.fixture
def nominal() -> VehicleParams:
    """The nominal PoseiBoT plant."""
    return VehicleParams()
