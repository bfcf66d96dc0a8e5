"""The classical agents' tuned settings, read from ``baselines/data/tuned.json`` (data, not code).

The file is written by the tuning protocol (``python -m rov_gym.baselines.tune --out DIR
--write-defaults``, :mod:`rov_gym.baselines.tune`) and holds, per agent, the settings the
protocol chose and the cost it measured on its tuning episodes. The agents take their
defaults from it; a keyword argument overrides any of them.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Any

#: Where the tuned settings live.
TUNED_FILE = Path(__file__).resolve().parent / "data" / "tuned.json"


@lru_cache(maxsize=1)
def _load() -> dict[str, Any]:
    data = json.loads(TUNED_FILE.read_text())
    if not isinstance(data, dict) or not isinstance(data.get("agents"), dict):
        raise ValueError(f"{TUNED_FILE} must hold an object with an 'agents' object")
    return data


def tuned_defaults(agent: str) -> dict[str, Any]:
    """The tuned settings of ``agent`` (a copy), or a clear error if the file has none."""
    agents = _load()["agents"]
    if agent not in agents:
        raise KeyError(f"{TUNED_FILE.name} has no settings for {agent!r}; it has {sorted(agents)}")
    return dict(agents[agent]["settings"])
