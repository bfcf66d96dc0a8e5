"""Command-line arguments every rov-gym command reads the same way, and how errors end.

The one argument-parsing module of the command lines (``rov-leaderboard``, ``rov-train``,
``rov-sweep``, ``rov-sysid``, ``rov-reproduce``):

- :func:`parse_seeds`: one syntax for a set of seeds everywhere (``rov-leaderboard
  --seeds``, ``rov-train --seeds``): ``7`` is seed 7, ``0-4`` seeds 0 to 4 inclusive,
  ``3,7,11`` those seeds; ranges and single seeds combine (``0-2,9``). A *count* of
  episodes is always a separate option (``--episodes N``: seeds 0 to N - 1). One seed
  range, ``[0, 2**32 - 1]`` (:data:`MAX_SEED`, what numpy's legacy seeding, which
  stable-baselines3 and Ray Tune use, accepts), for every command; :func:`parse_seed`
  reads one.
- :func:`bounded_int` and :func:`bounded_float`: the one bounded-number reader, and
  :func:`integer` / :func:`number`, the same as argparse types.
- :func:`names`: comma- or space-separated names, an empty one refused (``""``, ``","``,
  ``"default,,"``); :func:`nonempty` and :func:`output_path` for single values.
- :class:`Parser`: ``argparse.ArgumentParser`` whose errors are one line in the same
  format as every other refusal.
- :class:`UsageError` and :func:`exit_usage`: a user error is one line on stderr,
  ``PROG: error: OPTION must ..., got ...``, and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from rov_gym.errors import check_path_name, one_line

#: Exit statuses of the command lines.
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
#: The largest seed a command line accepts: numpy's legacy ``np.random.seed`` (which
#: stable-baselines3's ``set_random_seed`` and Ray Tune call) takes ``[0, 2**32 - 1]``.
MAX_SEED = 2**32 - 1
#: At most this many seeds in one list.
MAX_SEEDS = 100_000

SEED_FORMS = "a seed (7), an inclusive range (0-4) or a comma list (3,7,11 or 0-2,9)"


class UsageError(ValueError):
    """A bad command-line value; the message says what was wrong and what is allowed."""

    def __init__(self, *args: Any) -> None:  # always one line, whatever it quotes
        super().__init__(*(one_line(a) if isinstance(a, str) else a for a in args))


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
        raise UsageError(f"{option} {text!r}: seeds must lie in [0, {MAX_SEED}] (2**32 - 1)")
    if len(seeds) > MAX_SEEDS:
        raise UsageError(f"{option} {text!r}: more than {MAX_SEEDS} seeds")
    if len(set(seeds)) != len(seeds):
        raise UsageError(f"{option} {text!r}: seeds must be distinct")
    return seeds


def parse_seed(text: str, option: str = "--seed") -> int:
    """One seed in ``[0, MAX_SEED]`` (the same range as :func:`parse_seeds`)."""
    return bounded_int(text, option, 0, MAX_SEED)


def bounded_int(text: str, option: str, low: int, high: int) -> int:
    """An integer in ``[low, high]`` from the command line, or a :class:`UsageError`
    giving the range (``"1e3"``, ``"2.5"``, ``""`` and ``"true"`` are not integers)."""
    raw = str(text).strip()
    if not re.fullmatch(r"[+-]?\d{1,40}", raw):
        raise UsageError(f"{option} must be an integer in [{low}, {high}], got {text!r}")
    value = int(raw)
    if not low <= value <= high:
        raise UsageError(f"{option} must be an integer in [{low}, {high}], got {value}")
    return value


def bounded_float(text: str, option: str, low: float, high: float, *,
                  low_inclusive: bool = True, high_inclusive: bool = True) -> float:  # fmt: skip
    """A finite number in the interval given, or a :class:`UsageError` giving it."""
    interval = f"{'[' if low_inclusive else '('}{low:g}, {high:g}{']' if high_inclusive else ')'}"
    try:
        value = float(str(text).strip())
    except ValueError:
        raise UsageError(f"{option} must be a number in {interval}, got {text!r}") from None
    inside = (low <= value if low_inclusive else low < value) and (
        value <= high if high_inclusive else value < high
    )
    if not (math.isfinite(value) and inside):
        raise UsageError(f"{option} must be a number in {interval}, got {text!r}")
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


def printable(message: Any) -> str:
    """``message`` on one line, with what UTF-8 cannot encode (a file name's undecodable
    bytes, as ``\udcff``) escaped, so that printing it never fails."""
    return one_line(message).encode("utf-8", "backslashreplace").decode("utf-8")


def exit_usage(prog: str, message: str) -> int:
    """Print ``prog: error: message`` on stderr, on one line, and return :data:`EXIT_USAGE`."""
    print(f"{prog}: error: {printable(message)}", file=sys.stderr)
    return EXIT_USAGE


# ------------------------------------------------------------------------ names, paths
def names(values: Sequence[str] | str | None, option: str) -> list[str] | None:
    """The names of comma- or space-separated ``values`` (``None`` when the option was not
    given); an empty name (``""``, ``","``, ``"a,,b"``) is a :class:`UsageError`."""
    if values is None:
        return None
    out: list[str] = []
    for value in [values] if isinstance(values, str) else values:
        parts = [p.strip() for p in str(value).split(",")]
        if not all(parts):
            raise UsageError(
                f"{option} {value!r} holds an empty name; give NAME[,NAME...] (or leave "
                f"{option} out for the default)"
            )
        out += parts
    if not out:
        raise UsageError(f"{option} needs at least one name")
    return out


def nonempty(text: str | None, option: str) -> str | None:
    """``text`` stripped (``None`` stays ``None``), or a :class:`UsageError` if it is empty."""
    if text is None:
        return None
    if not str(text).strip():
        raise UsageError(f"{option} must not be empty")
    return str(text).strip()


def output_path(text: str | os.PathLike | None, option: str = "--out") -> str | None:
    """An output location as given, checked as text: not empty, and a valid file name
    (UTF-8, no NUL), so that it can be written into JSON and a marker file before work.
    Whether it can be written is :func:`rov_gym.outputs.check_output_dir`'s check."""
    if text is None:
        return None
    raw = os.fspath(text)
    if isinstance(raw, bytes):
        raw = os.fsdecode(raw)
    return check_path_name(raw, option, UsageError)


# ---------------------------------------------------------------------- argparse glue
def integer(low: int, high: int) -> Any:
    """An argparse type: an integer in ``[low, high]`` (:func:`bounded_int`)."""

    def parse(text: str) -> int:
        try:
            return bounded_int(text, "", low, high)
        except UsageError as e:
            raise argparse.ArgumentTypeError(str(e).strip()) from None

    parse.__name__ = f"integer in [{low}, {high}]"
    return parse


def number(low: float, high: float, **inclusive: bool) -> Any:
    """An argparse type: a finite number in ``[low, high]`` (:func:`bounded_float`)."""

    def parse(text: str) -> float:
        try:
            return bounded_float(text, "", low, high, **inclusive)
        except UsageError as e:
            raise argparse.ArgumentTypeError(str(e).strip()) from None

    parse.__name__ = f"number in [{low}, {high}]"
    return parse


class Parser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line, ``PROG: error: OPTION must
    ..., got ...``, with exit status 2: the format of every other refusal
    (:func:`exit_usage`), with no usage block.

    ``raises``: an exception class that :meth:`error` raises with the message instead of
    exiting (for a ``main`` that returns its status rather than calling ``sys.exit``).
    """

    def __init__(self, *args: Any, raises: type[Exception] | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.raises = raises

    def error(self, message: str) -> NoReturn:
        # argparse says "argument --x/-x: must be ..."; the option's own name reads better
        m = re.match(r"argument ([^:/ ]+)(?:/[^:]+)?: (.*)", message, re.DOTALL)
        if m:
            message = f"{m.group(1)} {m.group(2)}"
        if self.raises is not None:
            raise self.raises(printable(message))
        self.exit(EXIT_USAGE, f"{self.prog}: error: {printable(message)} (see --help)\n")
