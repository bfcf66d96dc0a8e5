"""The rov-gym leaderboard: classical and learned agents scored on seeded, versioned scenarios.

``rov-leaderboard`` (or ``python -m rov_gym.eval``) is the command line; in Python::

    from rov_gym.eval import resolve_agents, run_leaderboard
    from rov_gym.scenarios import get_scenario

    board = run_leaderboard(resolve_agents(["pd", "mpc-pd"]), [get_scenario("paper")], range(5))

The whole command, with its output-folder rules, is :func:`rov_gym.eval.run`
(:mod:`rov_gym.eval.api`); :func:`rov_gym.eval.register_agent` names your own controller
(:mod:`rov_gym.eval.names`, docs/controllers.md).

Submodules: :mod:`rov_gym.eval.specs` (the agents: names, folders, families),
:mod:`rov_gym.eval.runner` (episodes in one or several processes),
:mod:`rov_gym.eval.distributed` (the same on Ray), :mod:`rov_gym.eval.tables` (the terminal
and Markdown tables), :mod:`rov_gym.eval.report` (files, plots), :mod:`rov_gym.eval.html`
(the page) and :mod:`rov_gym.eval.cli`. The scenarios are data of the env package
(:mod:`rov_gym.scenarios`), the episode loop and the metrics are :mod:`rov_gym.rollout`
and :mod:`rov_gym.metrics`.
"""

from __future__ import annotations

__all__ = ["compare", "register_agent", "resolve_agents", "run", "run_leaderboard"]


def __getattr__(name: str):  # imported on first use only
    if name == "run":
        from rov_gym.eval.api import run

        return run
    if name == "compare":
        from rov_gym.eval.api import compare

        return compare
    if name == "register_agent":
        from rov_gym.eval.names import register_agent

        return register_agent
    if name == "resolve_agents":
        from rov_gym.eval.specs import resolve_agents

        return resolve_agents
    if name == "run_leaderboard":
        from rov_gym.eval.runner import run_leaderboard

        return run_leaderboard
    raise AttributeError(f"module 'rov_gym.eval' has no attribute {name!r}")
