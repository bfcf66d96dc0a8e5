"""Command-line arguments every rov-gym command reads the same way, and how errors end.

- :func:`parse_seeds`: one syntax for a set of seeds everywhere (``rov-leaderboard
  --seeds``, ``rov-train --seeds``): ``7`` is seed 7, ``0-4`` seeds 0 to 4 inclusive,
  ``3,7,11`` those seeds; ranges and single seeds combine (``0-2,9``). A *count* of
  episodes is always a separate option (``--episodes N``: seeds 0 to N - 1).
- :class:`UsageError` and :func:`exit_usage`: a user error is one line on stderr and exit
  status 2, never a traceback.
"""

from __future__ import annotations

import os
import sys

#: Exit statuses of the command lines.
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
#: The largest seed accepted (numpy's SeedSequence takes any non-negative int; this keeps
#: seed lists printable and JSON-safe).
MAX_SEED = 2**63 - 1
#: At most this many seeds in one list.
MAX_SEEDS = 100_000

SEED_FORMS = "a seed (7), an inclusive range (0-4) or a comma list (3,7,11 or 0-2,9)"


class UsageError(ValueError):
    """A bad command-line value; the message says what was wrong and what is allowed."""


def parse_seeds(text: str, option: str = "--seeds") -> list[int]:
    """The seeds of ``text`` in the order given (see the module docstring).

    Raises
    ------
    UsageError
        Naming the accepted forms, for anything else, negative or repeated seeds, an
        empty or backwards range, or more than :data:`MAX_SEEDS` seeds.
    """
    s = str(text).strip()
    seeds: list[int] = []
    try:
        if not s:
            raise ValueError
        for part in s.split(","):
            part = part.strip()
            if not part:
                raise ValueError
            if "-" in part[1:]:
                lo_text, hi_text = part.split("-", 1) if not part.startswith("-") else ("", "")
                lo, hi = int(lo_text), int(hi_text)
                if hi < lo:
                    raise UsageError(f"{option} {text!r}: the range {part} runs backwards")
                if hi - lo + 1 > MAX_SEEDS:
                    raise UsageError(f"{option} {text!r}: more than {MAX_SEEDS} seeds")
                seeds += list(range(lo, hi + 1))
            else:
                seeds.append(int(part))
    except UsageError:
        raise
    except ValueError:
        raise UsageError(f"{option} {text!r} is not valid; use {SEED_FORMS}") from None
    if min(seeds) < 0 or max(seeds) > MAX_SEED:
        raise UsageError(f"{option} {text!r}: seeds must lie in [0, 2**63 - 1]")
    if len(seeds) > MAX_SEEDS:
        raise UsageError(f"{option} {text!r}: more than {MAX_SEEDS} seeds")
    if len(set(seeds)) != len(seeds):
        raise UsageError(f"{option} {text!r}: seeds must be distinct")
    return seeds


def bounded_int(text: str, option: str, low: int, high: int) -> int:
    """An integer in ``[low, high]`` from the command line, or a :class:`UsageError`
    giving the range (``"1e3"``, ``"2.5"`` and ``"true"`` are not integers)."""
    try:
        value = int(str(text).strip())
    except (TypeError, ValueError):
        raise UsageError(f"{option} must be an integer in [{low}, {high}], got {text!r}") from None
    if not low <= value <= high:
        raise UsageError(f"{option} must be an integer in [{low}, {high}], got {value}")
    return value


def positive_int(text: str, option: str, high: int = 10**9) -> int:
    """An integer in ``[1, high]`` from the command line, or a :class:`UsageError`."""
    return bounded_int(text, option, 1, high)


#: Ray CPUs a command may ask for (a cluster's, not this machine's).
MAX_RAY_WORKERS = 4096


def max_local_workers() -> int:
    """The most worker processes a command starts on this machine: 4 per CPU (each
    process holds its own interpreter, numba and, for learned agents, torch)."""
    return 4 * max(1, os.cpu_count() or 1)


def worker_count(text: str, option: str = "--workers", backend: str = "local") -> int:
    """``--workers``: processes on this machine (at most :func:`max_local_workers`) or,
    with ``backend="ray"``, Ray CPUs (at most :data:`MAX_RAY_WORKERS`)."""
    high = MAX_RAY_WORKERS if backend == "ray" else max_local_workers()
    try:
        return bounded_int(text, option, 1, high)
    except UsageError as e:
        if backend == "ray":
            raise
        raise UsageError(f"{e} (4 processes per CPU of this machine)") from None


def exit_usage(prog: str, message: str) -> int:
    """Print ``prog: error: message`` on stderr and return :data:`EXIT_USAGE`."""
    print(f"{prog}: error: {message}", file=sys.stderr)
    return EXIT_USAGE
