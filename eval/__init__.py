"""The rov-gym leaderboard: classical and learned agents scored on seeded, versioned scenarios.

``rov-leaderboard`` (or ``python -m rov_gym.eval``) is the command line; in Python::

    from rov_gym.eval import get_scenario, resolve_agents, run_leaderboard

    board = run_leaderboard(resolve_agents(["pd", "mpc-pd"]), [get_scenario("paper")], range(5))

Submodules: :mod:`rov_gym.eval.scenarios` (the named env configurations),
:mod:`rov_gym.eval.metrics` (per-episode metrics and 95 % intervals), :mod:`rov_gym.eval.runner`
(episodes in one or several processes), :mod:`rov_gym.eval.report` (tables, files, plots)
and :mod:`rov_gym.eval.cli`.
"""

from __future__ import annotations

from rov_gym.eval.scenarios import SCENARIOS, SUITES, Scenario, get_scenario

__all__ = [
    "SCENARIOS",
    "SUITES",
    "Scenario",
    "get_scenario",
    "resolve_agents",
    "run_leaderboard",
]


def __getattr__(name: str):  # the runner is imported on first use only
    if name in ("resolve_agents", "run_leaderboard"):
        from rov_gym.eval import runner

        return getattr(runner, name)
    raise AttributeError(f"module 'eval' has no attribute {name!r}")
