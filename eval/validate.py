"""The checks of values that :func:`rov_gym.eval.request.make_request` applies for
``rov-leaderboard`` and :func:`rov_gym.eval.run` alike: seeds, counts, flags and names
given as Python values, scenario names, and what a run reads (the command line's text
is parsed by :mod:`rov_gym.cli_args` first).
"""

from __future__ import annotations

import numbers
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.cli_args import MAX_RAY_WORKERS, MAX_SEED, MAX_SEEDS, UsageError, max_local_workers
from rov_gym.cli_args import names as cli_names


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


#: What a scenario's name may hold: it becomes a folder and file name (plots, traces,
#: videos), part of a URL and an HTML attribute of the report, and a Markdown cell.
SCENARIO_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")


def check_scenario_name(name: Any, what: str = "scenario") -> str:
    """``name`` if it is a safe scenario name (:data:`SCENARIO_NAME`), else a one-line
    :class:`~rov_gym.cli_args.UsageError`."""
    if not isinstance(name, str) or not SCENARIO_NAME.fullmatch(name):
        raise UsageError(
            f"{what} name {ascii(name)[:80]} is not allowed: a scenario's name is 1 to 64 "
            "letters, digits, '.', '_' or '-', starting with a letter or digit (it names "
            "files and appears in the report)"
        )
    return name


def check_seeds(seeds: Any, option: str = "seeds") -> list[int]:
    """Seeds given as Python values, checked as ``--seeds`` is: a list (or tuple, range,
    array) of integers (``bool``, floats and strings refused), each in
    ``[0, MAX_SEED]``, distinct, at least one and at most ``MAX_SEEDS``."""
    if isinstance(seeds, (str, bytes)) or not isinstance(seeds, Iterable):
        raise UsageError(f"{option} must be a list of integers (e.g. [0, 1, 2]), got {show(seeds)}")
    items = list(seeds)
    if not items:
        raise UsageError(f"{option} must hold at least one seed")
    if len(items) > MAX_SEEDS:
        raise UsageError(f"{option}: more than {MAX_SEEDS} seeds")
    out = []
    for s in items:
        if isinstance(s, (bool, np.bool_)) or not isinstance(s, numbers.Integral):
            raise UsageError(f"{option} must hold integers only, got {show(s)} in {show(items)}")
        if not 0 <= int(s) <= MAX_SEED:
            raise UsageError(
                f"{option}: seeds must lie in [0, {MAX_SEED}] (2**32 - 1), got {int(s)}"
            )
        out.append(int(s))
    if len(set(out)) != len(out):
        raise UsageError(f"{option} must be distinct, got {show(out)}")
    return out


def check_count(value: Any, option: str, high: int) -> int:
    """A positive integer in ``[1, high]`` given as a Python value (no bool, float, str)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise UsageError(f"{option} must be an integer in [1, {high}], got {show(value)}")
    if not 1 <= int(value) <= high:
        raise UsageError(f"{option} must be an integer in [1, {high}], got {int(value)}")
    return int(value)


def check_workers(workers: Any, backend: str = "local", option: str = "workers") -> int:
    """``workers`` checked as ``--workers`` is (:func:`rov_gym.cli_args.worker_count`)."""
    if backend not in ("local", "ray"):
        raise UsageError(f"backend must be 'local' or 'ray', got {show(backend)}")
    high = MAX_RAY_WORKERS if backend == "ray" else max_local_workers()
    return check_count(workers, option, high)


def check_flag(value: Any, option: str) -> bool:
    """A ``True``/``False`` argument (``"no"`` or ``0`` would read as something else)."""
    if not isinstance(value, (bool, np.bool_)):
        raise UsageError(f"{option} must be True or False, got {show(value)}")
    return bool(value)


def names_of(values: Any, option: str) -> list | None:
    """Agent or scenario arguments of the Python API: ``None``, one comma-separated string
    (as on the command line), or an iterable of names and objects, none of them empty."""
    if values is None:
        return None
    if isinstance(values, str):
        return cli_names(values, option)
    if isinstance(values, bytes) or not isinstance(values, Iterable):
        raise UsageError(f"{option} must be a list of names, got {show(values)}")
    items = list(values)
    if not items:
        raise UsageError(f"{option} needs at least one name")
    out: list = []
    for v in items:
        out += cli_names(v, option) if isinstance(v, str) else [v]
    return out


def show(value: Any) -> str:
    """``value``'s repr, cut to 80 characters for a one-line message."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
