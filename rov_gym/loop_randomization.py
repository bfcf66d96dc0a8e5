"""The control loop as a training condition: the control period and delay drawn per episode.

The paper's pool test runs the controller at 5 Hz with 0.2 s of actuation delay, while
every training episode of the first learned agents ran at 10 Hz without delay; a feedback
law tuned for one loop is too aggressive for a slower, delayed one (docs/training.md, "The
pool"). The env option ``randomize_loop`` draws both per episode from the episode's own
generator (``env.np_random``, so that a seed fixes them)::

    gym.make("PoseiBoT-Depth-v0", control_period=0.1,
             randomize_loop={"control_period": [0.1, 0.25], "actuation_delay": [0.0, 0.3]})

- ``control_period: [lo, hi]`` (s, ``1e-3 <= lo <= hi <= 10``): the episode's period
  ``dt ~ U(lo, hi)``. The env's own ``control_period`` must be ``lo``: the shortest period
  gives the longest episode, ``round(episode_duration / lo)`` steps, which sizes the
  episode's arrays and ``env.unwrapped.n_steps``; an episode at ``dt`` runs
  ``round(episode_duration / dt)`` steps (truncated after them), and the reference and its
  preview are sampled every ``dt``.
- ``actuation_delay: [lo, hi]`` (s, ``0 <= lo <= hi < episode_duration``): the episode's
  delay ``d ~ U(lo, hi)`` rounded to whole periods, ``round(d / dt)`` periods (the env's
  delay is a whole number of periods), at most :data:`rov_gym.config.MAX_DELAY_STEPS`.
  The env's own ``actuation_delay`` must then be 0 (the range replaces it).

The two uniforms are drawn after every other draw of the reset (plant factors, dive,
current), so that the option leaves the other draws of a seed as they were; without it
nothing is drawn and no figure moves. Everything the period sets (the thruster-lag and
Gauss-Markov decays, the RK4 step, the step count, the delay queue) follows the episode's
``dt``: the episode is the env built with ``control_period=dt`` and
``actuation_delay=round(d / dt) dt`` (:func:`episode_config`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from rov_gym.errors import ParameterError

#: The keys ``randomize_loop`` takes.
LOOP_KEYS = ("control_period", "actuation_delay")


def _pair(name: str, value: Any, low: float, high: float, unit: str) -> list[float]:
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):  # fmt: skip
        raise ParameterError(
            f"{name} must be a pair [low, high] of numbers ({unit}), got {value!r}"
        )
    lo, hi = float(value[0]), float(value[1])
    if not (math.isfinite(lo) and math.isfinite(hi) and low <= lo <= hi <= high):
        raise ParameterError(
            f"{name} must satisfy {low:g} <= low <= high <= {high:g} {unit}, got {value!r}"
        )
    return [lo, hi]


def check_randomize_loop(value: Mapping[str, Any] | None, control_period: float,
                         actuation_delay: float, episode_duration: float,
                         max_delay_steps: int) -> dict | None:  # fmt: skip
    """The validated ``randomize_loop`` option (module docstring), or None for none.

    Raises
    ------
    ParameterError
        Naming the key, the value and what is allowed.
    """
    if value is None or (isinstance(value, Mapping) and not value):
        return None
    if not isinstance(value, Mapping):
        raise ParameterError(
            f"randomize_loop must be a mapping with keys among {list(LOOP_KEYS)}, got {value!r}"
        )
    unknown = sorted(set(value) - set(LOOP_KEYS))
    if unknown:
        raise ParameterError(
            f"randomize_loop has unknown keys {unknown}; allowed: {list(LOOP_KEYS)}"
        )
    out: dict[str, list[float]] = {}
    lo_dt = control_period
    if "control_period" in value:
        lo_dt, hi_dt = _pair("randomize_loop['control_period']", value["control_period"],
                             1e-3, min(10.0, episode_duration), "s")  # fmt: skip
        if not math.isclose(lo_dt, control_period, rel_tol=1e-12):
            raise ParameterError(
                f"randomize_loop['control_period'] starts at {lo_dt:g} s but control_period is "
                f"{control_period:g} s: control_period must be the range's low end (the "
                "shortest period sizes the episode)"
            )
        out["control_period"] = [lo_dt, hi_dt]
    if "actuation_delay" in value:
        lo_d, hi_d = _pair("randomize_loop['actuation_delay']", value["actuation_delay"],
                           0.0, episode_duration, "s")  # fmt: skip
        if hi_d >= episode_duration:
            raise ParameterError(
                f"randomize_loop['actuation_delay'] must stay below episode_duration "
                f"({episode_duration:g} s), got {hi_d:g} s"
            )
        if actuation_delay != 0.0:
            raise ParameterError(
                "randomize_loop['actuation_delay'] replaces actuation_delay: give one of them "
                f"(actuation_delay is {actuation_delay:g} s)"
            )
        if round(hi_d / lo_dt) > max_delay_steps:
            raise ParameterError(
                f"randomize_loop['actuation_delay'] up to {hi_d:g} s is {round(hi_d / lo_dt)} "
                f"periods of {lo_dt:g} s, more than the {max_delay_steps} allowed"
            )
        out["actuation_delay"] = [lo_d, hi_d]
    return out


def max_delay_steps(config: Any) -> int:
    """The most delay periods an episode of ``config`` can have (the queue's length)."""
    spec = config.randomize_loop or {}
    if "actuation_delay" not in spec:
        return int(config.delay_steps)
    return int(round(spec["actuation_delay"][1] / config.control_period))


def draw(rng: np.random.Generator, config: Any) -> tuple[float, int]:
    """One episode's ``(control period (s), delay (periods))`` from ``rng``: two uniforms."""
    spec = config.randomize_loop
    u = rng.uniform(0.0, 1.0, 2)
    dt = config.control_period
    if "control_period" in spec:
        lo, hi = spec["control_period"]
        dt = lo + (hi - lo) * float(u[0])
    delay_steps = config.delay_steps
    if "actuation_delay" in spec:
        lo, hi = spec["actuation_delay"]
        delay_steps = int(round((lo + (hi - lo) * float(u[1])) / dt))
    return dt, delay_steps


def episode_config(config: Any, dt: float, delay_steps: int) -> Any:
    """``config`` with the episode's period and delay (its derived arrays recomputed)."""
    return dataclasses.replace(config, control_period=float(dt),
                               actuation_delay=delay_steps * float(dt), randomize_loop=None)  # fmt: skip
