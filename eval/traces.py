"""Per-step logs of leaderboard episodes (``rov-leaderboard --traces``), for identification.

Each episode becomes one ``.npz`` file of plain arrays (no pickled objects; read with
``numpy.load(path, allow_pickle=False)``) in ``<out>/traces/<scenario>/<agent>/``,
through :func:`rov_gym.rollout.write_episode_log`, the format ``rov-sysid`` reads.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rov_gym.eval.filenames import run_label, unique_names
from rov_gym.rollout import write_episode_log


def write_traces(board: Any, folder: Path) -> list[Path]:
    """Write every kept record of ``board`` (``run_leaderboard(..., keep_records=True)``).

    File names come from :func:`rov_gym.eval.filenames.unique_names`: distinct agents,
    a family's distinct runs and distinct scenarios never share a file."""
    written = []
    scenarios = {sc.name: sc for sc in board.scenarios}
    keys = sorted(board.records, key=lambda k: tuple(map(str, k)))
    scenario_dirs = unique_names(k[2] for k in keys)
    agent_dirs = unique_names(k[0] for k in keys)
    runs_of: dict[str, dict[str, str]] = {}
    for agent in agent_dirs:
        runs = sorted({k[1] for k in keys if k[0] == agent and k[1] != agent})
        labels = {r: run_label(r, agent) for r in runs}
        stems = unique_names(labels.values())
        if len(set(stems.values())) < len(runs):  # two runs with one label: their paths
            stems = unique_names(runs)
            labels = {r: r for r in runs}
        runs_of[agent] = {r: stems[labels[r]] for r in runs}
    for agent, run, scenario, seed in keys:
        record = board.records[(agent, run, scenario, seed)]
        sub = Path(folder) / scenario_dirs[scenario] / agent_dirs[agent]
        name = f"seed_{seed}.npz" if run == agent else f"{runs_of[agent][run]}_seed_{seed}.npz"
        written.append(
            write_episode_log(
                sub / name,
                record,
                scenarios[scenario].env_kwargs,
                {"agent": agent, "run": run, "scenario": scenario},
            )
        )
    return written
