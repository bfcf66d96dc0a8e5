"""What a learned agent was trained on, and which evaluation scenarios lie inside it.

A learned agent's ``metadata.json`` records the env kwargs it trained with. Those kwargs
define a *training distribution*: some conditions are fixed (the sensor, the control
period, the water), some are drawn per episode from a range (``randomize``: each plant
factor uniform in ``mismatch · [1 - h, 1 + h]``; ``random_dive``: the LSPB's parameters;
any option given as a ``[lo, hi]`` pair). An evaluation scenario lies *inside* it when
every one of its conditions is one the training could draw: each plant factor (or its
own randomization box) inside the training box, its dive inside the dive ranges (or the
same dive when the dives were not drawn), its control period and actuation delay inside
the ranges the training drew them from (``randomize_loop``) or equal to the fixed ones, an
episode no longer than the training episodes, and everything else equal. The verdict lists
this beside each learned agent, so that a learned win on a scenario that lies inside its
training distribution is not read as generalisation (``ppo-randomized``'s box has the
``mismatch`` plant factors as corners).

Both configurations are compared after :meth:`rov_gym.config.TaskConfig.from_kwargs`,
so the env's defaults fill in what neither names.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from rov_gym.config import TaskConfig

#: Relative tolerance of the comparisons (a box edge given as 1 + 0.3 is 1.3).
TOL = 1e-9
#: Fields compared by the plant, dive and loop rules, not one by one.
_RULED = {"mismatch", "randomize", "random_dive", "trajectory", "control_period",
          "actuation_delay", "randomize_loop"}  # fmt: skip
#: The loop's conditions, the option that draws them per episode (``randomize_loop``:
#: each uniform in its ``[lo, hi]``, the delay rounded to whole periods) and their units.
LOOP = {"control_period": "s", "actuation_delay": "s"}
#: Fields of a configuration derived from the others (never compared).
_DERIVED = {f.name for f in dataclasses.fields(TaskConfig) if not f.init}
#: Names used in the text, with the unit of the value.
_LABELS = {
    "added_mass": "added mass",
    "damping": "damping",
    "buoyancy": "buoyancy",
    "center_of_buoyancy": "metacentric height",
    "thrust_gain": "thrust gain",
    "start_depth": ("start depth", "m"),
    "end_depth": ("end depth", "m"),
    "start_time": ("start time", "s"),
    "duration": ("duration", "s"),
    "blend_fraction": ("blend fraction", ""),
}


def _le(a: float, b: float) -> bool:
    return a <= b + TOL * max(1.0, abs(a), abs(b))


def _inside(inner: tuple[float, float], outer: tuple[float, float]) -> bool:
    return _le(outer[0], inner[0]) and _le(inner[1], outer[1])


def _g(x: float) -> str:
    return f"{x:.4g}"


def plant_box(config: TaskConfig) -> dict[str, tuple[float, float]]:
    """Each plant factor's range over the episodes of ``config`` (a fixed one as ``(v, v)``).

    A factor is ``mismatch[key] · (1 + randomize[key] · d)``, ``d`` uniform in [-1, 1]
    (:mod:`rov_gym.simulation`), so its range is ``mismatch · [1 - h, 1 + h]``.
    """
    out = {}
    for key in sorted(set(config.mismatch) | set(config.randomize)):
        m = float(config.mismatch.get(key, 1.0))
        h = float(config.randomize.get(key, 0.0))
        out[key] = (m * (1.0 - h), m * (1.0 + h))
    return out


def dive_box(config: TaskConfig) -> dict[str, tuple[float, float]]:
    """The LSPB's parameter ranges over the episodes (the fixed dive as ``(v, v)``)."""
    if config.random_dive is not None:
        return {k: (float(v[0]), float(v[1])) for k, v in config.random_dive.items()}
    return {k: (v, v) for k, v in config.trajectory.dive_parameters().items()}


def loop_box(config: Any) -> dict[str, tuple[float, float]]:
    """The control period's and the actuation delay's ranges over the episodes (s): the
    ``randomize_loop`` ranges where the config draws them, else the fixed values."""
    drawn = getattr(config, "randomize_loop", None) or {}
    out = {}
    for key in LOOP:
        r = drawn.get(key)
        v = float(getattr(config, key))
        out[key] = (float(r[0]), float(r[1])) if r is not None else (v, v)
    return out


def loop_reasons(train: Any, evaluated: Any) -> list[str]:
    """Why the loop of ``evaluated`` is not one that ``train`` draws (empty when it is)."""
    tl, el = loop_box(train), loop_box(evaluated)
    return [f"{k} {_span(el[k], LOOP[k])} not in {_span(tl[k], LOOP[k])}"
            for k in LOOP if not _inside(el[k], tl[k])]  # fmt: skip


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def _flat(prefix: str, value: Any, out: dict) -> None:
    if isinstance(value, Mapping):
        for k, v in value.items():
            _flat(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out[prefix] = value


def _other_fields(config: TaskConfig) -> dict[str, Any]:
    out: dict = {}
    for f in dataclasses.fields(config):
        if f.name not in _RULED and f.name not in _DERIVED:
            _flat(f.name, _plain(getattr(config, f.name)), out)
    return out


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=TOL, abs_tol=TOL)
    return a == b


def _is_range(v: Any) -> bool:
    return (isinstance(v, (list, tuple)) and len(v) == 2
            and all(isinstance(x, (int, float)) for x in v))  # fmt: skip


def compare(train_kwargs: Mapping[str, Any], eval_kwargs: Mapping[str, Any]) -> list[str]:
    """Why the scenario of ``eval_kwargs`` lies outside the training distribution of
    ``train_kwargs``: one short reason per condition that differs; empty when inside."""
    t = TaskConfig.from_kwargs(**dict(train_kwargs))
    e = TaskConfig.from_kwargs(**dict(eval_kwargs))
    reasons = []
    tp, ep = plant_box(t), plant_box(e)
    for key in sorted(set(tp) | set(ep)):
        box, got = tp.get(key, (1.0, 1.0)), ep.get(key, (1.0, 1.0))
        if not _inside(got, box):
            reasons.append(f"{_LABELS.get(key, key)} x{_span(got)} not in x{_span(box)}")
    td, ed = dive_box(t), dive_box(e)
    for key in td:
        if not _inside(ed[key], td[key]):
            name, unit = _LABELS[key]
            reasons.append(f"dive {name} {_span(ed[key], unit)} not in {_span(td[key], unit)}")
    reasons += loop_reasons(t, e)
    to, eo = _other_fields(t), _other_fields(e)
    for key in sorted(set(to) | set(eo)):
        a, b = to.get(key), eo.get(key)
        if key == "episode_duration" and a is not None and b is not None and _le(b, a):
            continue  # a shorter episode is a prefix of the training episodes
        if _is_range(a) and isinstance(b, (int, float)) and not isinstance(b, bool):
            if not _inside((float(b), float(b)), (float(a[0]), float(a[1]))):
                reasons.append(f"{key} {_g(b)} not in [{_g(a[0])}, {_g(a[1])}]")
        elif not _same(a, b):
            reasons.append(f"{key} {_show(b)} (trained: {_show(a)})")
    return reasons


def _span(r: tuple[float, float], unit: str = "") -> str:
    u = f" {unit}" if unit else ""
    return f"{_g(r[0])}{u}" if _same(r[0], r[1]) else f"[{_g(r[0])}, {_g(r[1])}]{u}"


def _show(v: Any) -> str:
    if v is None:
        return "none"
    if isinstance(v, float):
        return _g(v)
    return str(v)


def describe(train_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """The training distribution of ``train_kwargs`` as data: ``plant`` (factor ranges),
    ``dive`` (the LSPB's parameter ranges) and ``randomized`` (the names of what is drawn
    per episode), and one line of ``text``."""
    t = TaskConfig.from_kwargs(**dict(train_kwargs))
    plant, dive = plant_box(t), dive_box(t)
    drawn = [k for k, r in plant.items() if not _same(r[0], r[1])]
    drawn_dive = [k for k, r in dive.items() if not _same(r[0], r[1])]
    ranges = [k for k, v in _other_fields(t).items() if _is_range(v)]
    loop = loop_box(t)
    drawn_loop = [k for k, r in loop.items() if not _same(r[0], r[1])]
    parts = []
    if drawn:
        parts.append("plant " + ", ".join(f"{_LABELS.get(k, k)} x{_span(plant[k])}"
                                          for k in drawn))  # fmt: skip
    fixed_plant = [k for k in plant if k not in drawn]
    if fixed_plant:
        parts.append("fixed plant " + ", ".join(f"{_LABELS.get(k, k)} x{_span(plant[k])}"
                                                for k in fixed_plant))  # fmt: skip
    if drawn_dive:
        parts.append("dives " + ", ".join(
            f"{_LABELS[k][0]} {_span(dive[k], _LABELS[k][1])}" for k in drawn_dive))  # fmt: skip
    else:
        parts.append("the fixed dive " + ", ".join(
            f"{_LABELS[k][0]} {_span(dive[k], _LABELS[k][1])}" for k in dive))  # fmt: skip
    parts.append("loop " + ", ".join(f"{k.replace('_', ' ')} {_span(loop[k], LOOP[k])}"
                                     for k in LOOP))  # fmt: skip
    for k in ranges:
        parts.append(f"{k} {_span(tuple(_other_fields(t)[k]))}")
    if not (drawn or drawn_dive or ranges or drawn_loop):
        parts.insert(0, "nothing drawn per episode")
    return {
        "plant": {k: list(v) for k, v in plant.items()},
        "dive": {k: list(v) for k, v in dive.items()},
        "loop": {k: list(v) for k, v in loop.items()},
        "randomized": drawn
        + [f"random_dive.{k}" for k in drawn_dive]
        + [f"randomize_loop.{k}" for k in drawn_loop]
        + ranges,
        "text": "; ".join(parts),
    }


def scenarios_inside(train_kwargs: Mapping[str, Any] | None, scenarios: Any,
                     mixture: Any = None) -> dict[str, Any]:  # fmt: skip
    """:func:`describe` of ``train_kwargs`` with ``inside`` (the names of the scenarios that
    lie inside the training distribution) and ``outside`` (name: reasons) for
    ``scenarios``; ``{"unknown": ...}`` when the kwargs were not recorded or are invalid.

    ``mixture``: the components a run trained on beside ``train_kwargs`` (``rov-train
    --mix``, each with its ``env_kwargs``); a scenario inside any of them is inside, and an
    outside one's reasons are those against ``train_kwargs``."""
    if train_kwargs is None:
        return {"unknown": "the agent's metadata records no env kwargs"}
    try:
        out = describe(train_kwargs)
    except (TypeError, ValueError) as e:
        return {"unknown": f"the recorded env kwargs are not valid here: {e}"}
    others = [c["env_kwargs"] for c in (mixture or ()) if isinstance(c, Mapping)
              and isinstance(c.get("env_kwargs"), Mapping)]  # fmt: skip
    if others:
        out["mixture"] = [dict(c) for c in mixture]
    out["inside"], out["outside"] = [], {}
    for sc in scenarios:
        reasons = compare(train_kwargs, sc.env_kwargs)
        if reasons and any(not _reasons_or_invalid(k, sc.env_kwargs) for k in others):
            reasons = []
        if reasons:
            out["outside"][sc.name] = reasons
        else:
            out["inside"].append(sc.name)
    return out


def _reasons_or_invalid(train_kwargs: Mapping[str, Any], eval_kwargs: Mapping[str, Any]) -> list:
    try:
        return compare(train_kwargs, eval_kwargs)
    except (TypeError, ValueError) as e:
        return [str(e)]
