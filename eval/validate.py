"""Checks shared by ``rov-leaderboard`` and :func:`rov_gym.eval.run`: what a run reads.

The command line and the Python API check the same things the same way before any
episode; this module holds the checks that concern the agents and scenarios as objects
(the command line's text is parsed by :mod:`rov_gym.cli_args`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any


def agent_inputs(specs: Sequence[Any]) -> list[Path]:
    """The files and folders the agents read: agent directories, a family's folder and its
    members, their ``final/`` agents, a user controller's ``file.py``. An output folder
    must not be one of them or hold one (replacing it would delete the agent)."""
    found: list[Path] = []
    for spec in specs:
        paths = [spec.path, *getattr(spec, "members", ()), *getattr(spec, "finals", ())]
        target = getattr(spec, "target", None)
        if isinstance(target, str) and ".py:" in target:
            paths.append(target.rsplit(":", 1)[0])
        found += [Path(p) for p in paths if p]
    return found
