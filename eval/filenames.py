"""File names for agents, runs and scenarios that never collide (traces, videos).

A name is cleaned to letters, digits, ``.``, ``_`` and ``-``; where cleaning changed it,
or where two names of one folder clean up alike, a short hash of the original is added,
so that distinct names always give distinct files (``x y.py`` and ``x_y.py``, a family's
``seed_0/best`` and ``seed_1/best``).
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable

#: The longest cleaned part of a file name (the hash and a suffix come on top).
MAX_STEM = 80


def clean(name: str) -> str:
    """``name`` with every run of other characters made one ``_`` (never empty)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._")[:MAX_STEM] or "agent"


def _digest(name: str) -> str:
    return hashlib.sha256(name.encode("utf-8", "surrogateescape")).hexdigest()[:8]


def unique_names(names: Iterable[str]) -> dict[str, str]:
    """Each of ``names`` mapped to a file-name stem, distinct for distinct names: the name
    itself where it is already clean and no other name cleans up to it, else the cleaned
    name and ``-`` and 8 hex digits of the original's SHA-256."""
    names = list(dict.fromkeys(names))
    cleaned = {n: clean(n) for n in names}
    counts: dict[str, int] = {}
    for c in cleaned.values():
        counts[c] = counts.get(c, 0) + 1
    out = {}
    for n, c in cleaned.items():
        out[n] = c if c == n and counts[c] == 1 else f"{c}-{_digest(n)}"
    return out


def run_label(run: str, agent: str) -> str:
    """What tells a family's runs apart: the run folder's name, with its parent's when it
    is ``best``/``final`` (``F/seed_0/best`` -> ``seed_0/best``)."""
    parts = run.replace("\\", "/").rstrip("/").split("/")
    if len(parts) >= 2 and parts[-1] in ("best", "final"):
        return "/".join(parts[-2:])
    return parts[-1] or agent
