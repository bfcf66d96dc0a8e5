"""The rov-gym leaderboard: classical and learned agents scored on seeded, versioned scenarios.

``rov-leaderboard`` (or ``python -m eval``) is the command line; in Python::

    from eval import get_scenario, resolve_agents, run_leaderboard

    board = run_leaderboard(resolve_agents(["pd", "mpc-pd"]), [get_scenario("paper")], range(5))

Submodules: :mod:`eval.scenarios` (the named env configurations),
:mod:`eval.metrics` (per-episode metrics and 95 % intervals), :mod:`eval.runner`
(episodes in one or several processes), :mod:`eval.report` (tables, files, plots)
and :mod:`eval.cli`.
"""

from __future__ import annotations

from eval.scenarios import SCENARIOS, SUITES, Scenario, get_scenario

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
        from eval import runner

        return getattr(runner, name)
    raise AttributeError(f"module 'eval' has no attribute {name!r}")
