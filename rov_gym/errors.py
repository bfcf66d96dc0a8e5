"""Exceptions of rov-gym.

Each subclasses a built-in exception so that callers can catch either the
specific class or the built-in one (``except ValueError`` still works).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any


class ParameterError(ValueError):
    """A model, sensor, task or environment parameter is outside its allowed range."""


def check_range(
    name: str,
    value: float,
    *,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    unit: str = "",
) -> float:
    """Return ``value`` as a float, or raise :class:`ParameterError` naming ``name``.

    The message states the value received and the allowed interval, so that a
    user who passed a bad keyword to ``gym.make`` sees which one and what to use.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    lo_b = "[" if low_inclusive else "("
    hi_b = "]" if high_inclusive else ")"
    interval = f"{lo_b}{'-inf' if low is None else low}, {'inf' if high is None else high}{hi_b}"
    suffix = f" {unit}" if unit else ""
    bad = v != v  # NaN
    if low is not None:
        bad |= v < low if low_inclusive else v <= low
    if high is not None:
        bad |= v > high if high_inclusive else v >= high
    if bad:
        raise ParameterError(f"{name} must lie in {interval}{suffix}, got {value!r}")
    return v


def params_from_mapping(cls: type, values: Any, what: str) -> Any:
    """An instance of the parameter dataclass ``cls`` from ``None`` (the defaults), an
    instance (returned as is) or a mapping of field overrides; unknown keys are a
    ``TypeError`` naming them and the known ones (``what`` names the group)."""
    if values is None:
        return cls()
    if isinstance(values, cls):
        return values
    if not isinstance(values, Mapping):
        raise TypeError(f"{what} parameters must be a mapping or {cls.__name__}, got {values!r}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise TypeError(f"unrecognized {what} parameters: {unknown}; known: {sorted(known)}")
    return cls(**dict(values))
