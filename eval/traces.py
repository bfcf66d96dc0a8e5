"""Per-step logs of leaderboard episodes (``rov-leaderboard --traces``), for identification.

Each episode becomes one ``.npz`` file of plain arrays (no pickled objects; read with
``numpy.load(path, allow_pickle=False)``) in ``<out>/traces/<scenario>/<agent>/``,
through :func:`rov_gym.rollout.write_episode_log`, the format ``rov-sysid`` reads.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from rov_gym.rollout import write_episode_log


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "agent"


def write_traces(board: Any, folder: Path) -> list[Path]:
    """Write every kept record of ``board`` (``run_leaderboard(..., keep_records=True)``)."""
    written = []
    scenarios = {sc.name: sc for sc in board.scenarios}
    for (agent, run, scenario, seed), record in sorted(
        board.records.items(), key=lambda kv: tuple(map(str, kv[0]))
    ):
        sub = Path(folder) / _safe(scenario) / _safe(agent)
        name = f"seed_{seed}.npz" if run == agent else f"{_safe(Path(run).name)}_seed_{seed}.npz"
        written.append(
            write_episode_log(
                sub / name,
                record,
                scenarios[scenario].env_kwargs,
                {"agent": agent, "run": run, "scenario": scenario},
            )
        )
    return written
