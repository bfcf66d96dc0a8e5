"""Exceptions of rov-gym and the one set of checks every numeric parameter goes through.

Each exception subclasses a built-in one so that callers can catch either the
specific class or the built-in one (``except ValueError`` still works).

Every number a user can pass (env keyword arguments, the fields of the parameter
dataclasses, scenario options) is read by :func:`check_range` or :func:`check_int`:
a finite real number (``bool`` and ``str`` are refused, so ``True`` or ``"60"`` never pass
as numbers) inside a range whose bounds
keep the memory and time a run needs finite. The message names the parameter, the
value received and the range allowed, with its unit. Where the memory a value asks for
depends on other values too (a batch of sub-envs, a replay buffer), :func:`check_memory`
compares the estimate with what this machine (or the process's address-space limit)
has, and refuses it with the estimate in the message before anything is allocated.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import gymnasium as gym
import numpy as np


def one_line(text: str) -> str:
    """``text`` with every run of whitespace (newlines of an array's repr) made one space."""
    return " ".join(str(text).split())


class ParameterError(ValueError):
    """A model, sensor, task or environment parameter is outside its allowed range.

    The message is always one line (:func:`one_line`), whatever values it quotes.
    """

    def __init__(self, *args: Any) -> None:
        super().__init__(*(one_line(a) if isinstance(a, str) else a for a in args))


class UnknownParameterError(ParameterError, TypeError):
    """An unknown field of a parameter group, or a group that is not a mapping.

    Both a ``ParameterError`` (``ValueError``) and, as Python reports unexpected keyword
    arguments, a ``TypeError``: either ``except`` catches it.
    """


class ResetNeeded(gym.error.ResetNeeded, RuntimeError):
    """``step()`` was called on an episode that has ended; call ``reset()`` first."""


def check_path_name(raw: str, label: str, error: type[Exception], why_utf8: str = "") -> str:
    """``raw``, the name of a folder a user gives (``label``, the option that gave it), as
    it is, if it can be written into JSON and a marker file: not blank, valid UTF-8 (the
    message says ``why_utf8``), no NUL byte; else ``error`` with a one-line message."""
    if not raw.strip():
        raise error(f"{label} must not be empty; give a folder")
    try:
        raw.encode("utf-8")
    except UnicodeEncodeError:
        raise error(
            f"{label} {ascii(raw)}: the name is not valid UTF-8{why_utf8}; choose a name that is"
        ) from None
    if "\0" in raw:
        raise error(f"{label} {ascii(raw)}: a file name cannot hold a NUL byte")
    return raw


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _interval(low: float | None, high: float | None, lo_inc: bool, hi_inc: bool) -> str:
    lo_b = "[" if lo_inc else "("
    hi_b = "]" if hi_inc else ")"
    return f"{lo_b}{'-inf' if low is None else low}, {'inf' if high is None else high}{hi_b}"


def check_range(
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    unit: str = "",
) -> float:
    """Return ``value`` as a float, or raise :class:`ParameterError` naming ``name``.

    ``value`` must be a finite real number (an ``int``, ``float`` or numpy number; not a
    ``bool`` or a string) inside the interval given.
    """
    suffix = f" {unit}" if unit else ""
    interval = _interval(low, high, low_inclusive, high_inclusive)
    if not _is_real(value):
        raise ParameterError(
            f"{name} must be a number in {interval}{suffix}, got {_short(value)} ({type(value).__name__})"
        )
    v = float(value)
    bad = v != v  # NaN
    if low is not None:
        bad |= v < low if low_inclusive else v <= low
    if high is not None:
        bad |= v > high if high_inclusive else v >= high
    bad |= math.isinf(v)  # no parameter may be infinite
    if bad:
        raise ParameterError(f"{name} must lie in {interval}{suffix}, got {_short(value)}")
    return v


def check_int(name: str, value: Any, *, low: int, high: int, unit: str = "") -> int:
    """Return ``value`` as an int in ``[low, high]``, or raise :class:`ParameterError`.

    Only integers are accepted (``int`` or numpy integers; not ``bool``, floats or strings).
    """
    suffix = f" {unit}" if unit else ""
    if not isinstance(value, (int, np.integer)) or isinstance(value, (bool, np.bool_)):
        raise ParameterError(
            f"{name} must be an integer in [{low}, {high}]{suffix}, got {_short(value)} "
            f"({type(value).__name__})"
        )
    if not low <= int(value) <= high:
        raise ParameterError(f"{name} must lie in [{low}, {high}]{suffix}, got {_short(value)}")
    return int(value)


def check_array(
    name: str,
    value: Any,
    shape: tuple[int, ...],
    *,
    low: float | None = None,
    high: float | None = None,
    unit: str = "",
) -> np.ndarray:
    """``value`` as a float array of ``shape`` with finite entries in ``[low, high]``.

    Entries must be real numbers (no strings or bools, which numpy would convert).
    """
    suffix = f" {unit}" if unit else ""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as e:
        raise ParameterError(
            f"{name} must be an array of shape {shape}, got {_short(value)}"
        ) from e
    if raw.dtype.kind not in "iuf":
        raise ParameterError(
            f"{name} must hold numbers (shape {shape}), got {_short(value)} (dtype {raw.dtype})"
        )
    arr = raw.astype(float)
    if arr.shape != shape:
        raise ParameterError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {_short(value)}")
    if (low is not None and np.any(arr < low)) or (high is not None and np.any(arr > high)):
        raise ParameterError(
            f"{name} entries must lie in {_interval(low, high, True, True)}{suffix}, got {_short(value)}"
        )
    return arr


#: The largest seed ``reset(seed=...)`` takes (numpy's SeedSequence takes any non-negative
#: int; this keeps seeds JSON-safe). The command lines take fewer: ``rov_gym.cli_args``.
MAX_RESET_SEED = 2**63 - 1


def check_keys(
    what: str, values: Any, allowed: Any, *, error: type[ParameterError] | None = None
) -> Mapping:
    """``values`` if it is a mapping whose keys all lie in ``allowed``, else a one-line error.

    The one check of unknown keys: the message names the group (``what``), the unknown
    keys and the allowed ones, in the order ``allowed`` gives them. ``error`` is the
    class raised (default :class:`UnknownParameterError`, both a ``ValueError`` and a
    ``TypeError``).
    """
    cls = UnknownParameterError if error is None else error
    allowed = list(allowed)
    if not isinstance(values, Mapping):
        raise cls(f"{what} must be a mapping with keys from {allowed}, got {_short(values)}")
    unknown = sorted((k for k in values if k not in allowed), key=str)
    if unknown:
        raise cls(f"{what} has unknown keys {unknown}; allowed: {allowed}")
    return values


def check_seed(name: str, value: Any, *, high: int = MAX_RESET_SEED) -> int | None:
    """``None`` or an integer seed in ``[0, high]``; anything else is a :class:`ParameterError`
    (a bool, a float such as 1.5, a string, a negative number)."""
    if value is None:
        return None
    return check_int(name, value, low=0, high=high)


def check_actions(name: str, value: Any, shape: tuple[int, ...], action_mode: str) -> np.ndarray:
    """``value`` as a float array of ``shape`` (the env's actions), or a :class:`ParameterError`.

    Real numbers only: strings, bools, complex numbers (whose imaginary part numpy would
    drop), objects and ragged lists are refused in one line naming the shape and the
    thrusters of ``action_mode``. Finiteness is the kernel's check (it changes nothing then).
    """
    thrusters = "[T3, T4]" if action_mode == "vertical" else "[T1, T2, T3, T4]"
    what = f"{name} must be real numbers of shape {shape} ({action_mode!r} mode: {thrusters})"
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{what}, got a ragged or non-numeric {type(value).__name__}"
        ) from None
    if arr.dtype.kind not in "iuf":
        raise ParameterError(f"{what}, got dtype {arr.dtype} ({_short(value)})")
    if arr.shape != shape:
        raise ParameterError(f"{what}, got shape {arr.shape}")
    return arr


def _short(value: Any, limit: int = 80) -> str:
    text = one_line(repr(value))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def params_from_mapping(cls: type, values: Any, what: str) -> Any:
    """An instance of the parameter dataclass ``cls`` from ``None`` (the defaults), an
    instance (returned as is) or a mapping of field overrides; unknown keys are a
    ``TypeError`` naming them and the known ones (``what`` names the group)."""
    if values is None:
        return cls()
    if isinstance(values, cls):
        return values
    if not isinstance(values, Mapping):
        raise UnknownParameterError(
            f"{what} parameters must be a mapping or {cls.__name__}, got {values!r}"
        )
    check_keys(what, values, sorted(f.name for f in fields(cls) if f.init))
    return cls(**dict(values))


# ------------------------------------------------------------------------- memory
def memory_limit() -> int:
    """The bytes a process here may hold: the machine's physical memory, or the process's
    address-space limit (``RLIMIT_AS``) when that is lower."""
    import os

    limit = 1 << 62
    try:
        limit = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):  # pragma: no cover - not POSIX
        pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY and 0 < soft < limit:
            limit = soft
    except (ImportError, OSError, ValueError):  # pragma: no cover - not POSIX
        pass
    return int(limit)


def format_bytes(n: float) -> str:
    """``n`` bytes as ``"1.5 GiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024.0 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024.0
    return f"{n:.3g} PiB"  # pragma: no cover


def check_memory(name: str, value: Any, nbytes: float, per_unit: float | None = None,
                 what: str = "") -> None:  # fmt: skip
    """Raise :class:`ParameterError` if ``nbytes`` (what ``name = value`` needs) cannot fit
    in :func:`memory_limit`; ``per_unit`` (bytes per unit of ``value``) lets the message
    say the largest value that fits."""
    limit = memory_limit()
    if nbytes <= limit:
        return
    largest = ""
    if per_unit:
        largest = f"; here {name} must lie in [1, {max(0, int(limit // per_unit))}] or so"
    raise ParameterError(
        f"{name} = {value!r} needs about {format_bytes(nbytes)}{' for ' + what if what else ''}, "
        f"more than this machine allows a process ({format_bytes(limit)}){largest}"
    )


def check_frameskip(frameskip: Any) -> None:
    """Accept ``frameskip=1`` (one action per control period, Gymnasium's Atari meaning);
    refuse any other value with the ``TypeError`` TorchRL reads as "the env does not skip
    frames" (it then repeats actions in its own wrapper)."""
    if isinstance(frameskip, (int, np.integer)) and not isinstance(frameskip, (bool, np.bool_)):
        if int(frameskip) == 1:
            return
    raise UnknownParameterError(
        f"PoseiBoT-Depth-v0 got an unexpected keyword argument 'frameskip' value {frameskip!r}: "
        "only frameskip=1 (one action per control period) is accepted; hold actions longer "
        "with control_period or your library's frame-skip wrapper"
    )
