"""The oracle bound: whole-episode optimal control on the env's exact plant.

For one scenario and one seed, :func:`solve_bound` finds the action sequence that
minimises the episode's task cost (the leaderboard's ``task_cost``: the mean over the
episode's steps of ``w_z e_z^2 + w_theta theta^2 + w_T sum T_i^2``) on the env's own
nonlinear plant, knowing everything a causal controller cannot: the true initial state,
the whole future reference and the seed's realisation of everything that acts on the
plant (its plant factors, its water current). Sensor noise and faults never touch the
plant, so the bound ignores them. No controller that acts on observations can do
better on the same seed: its action sequence is one feasible point of this problem.

The bound is shipped for the default suite's seeds in ``baselines/data/optimal.json``
(:func:`shipped_bounds`); :func:`bounds_for` returns one record per seed, computing
those that are not shipped when asked to.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

#: Where the shipped bounds live, and the command that regenerates them.
DATA_PATH = Path(__file__).with_name("data") / "optimal.json"
REGENERATE = "python -m rov_gym.baselines.optimal --suite default"

#: ``OptimalRecord.status`` values: ``solved`` (a cost), ``failed`` (the solver did not
#: converge, ``reason`` says why), ``not-shipped`` (not in the data file and not computed).
STATUSES = ("solved", "failed", "not-shipped")


@dataclass(frozen=True)
class OptimalRecord:
    """The bound of one scenario and seed.

    ``cost`` is the task cost per step of the optimal plan replayed in the env (``None``
    unless ``status == "solved"``); ``depth_share``, ``pitch_share`` and
    ``thrust_share`` split it into its three terms; ``reason`` is a one-line explanation
    when there is no cost.
    """

    scenario: str
    version: int
    seed: int
    status: str
    cost: float | None = None
    depth_share: float | None = None
    pitch_share: float | None = None
    thrust_share: float | None = None
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def shipped_bounds(path: Path | str = DATA_PATH) -> dict[str, dict[str, Any]]:
    """The shipped data file as ``{scenario: {"version": v, "kwargs_hash": h, "seeds":
    {seed: record}}}``
    (seeds as ``int``, records as :class:`OptimalRecord`); empty when there is no file."""
    path = Path(path)
    if not path.exists():
        return {}
    data = json.loads(path.read_text())
    out: dict[str, dict[str, Any]] = {}
    for name, entry in data.get("scenarios", {}).items():
        version = int(entry["version"])
        kwargs_hash = str(entry["kwargs_hash"])
        seeds = {
            int(s): OptimalRecord(scenario=name, version=version, seed=int(s), **rec)
            for s, rec in entry["seeds"].items()
        }
        out[name] = {"version": version, "kwargs_hash": kwargs_hash, "seeds": seeds}
    return out


def bounds_for(scenario: Any, seeds: list[int], compute: bool = False) -> dict[int, OptimalRecord]:
    """One :class:`OptimalRecord` per seed of ``scenario`` (a
    :class:`rov_gym.scenarios.Scenario`): the shipped one where the data file has this
    scenario with the same arguments (its ``kwargs_hash``), else computed by :func:`solve_bound` when ``compute`` is
    true, else a ``not-shipped`` record whose reason says how to get it."""
    entry = shipped_bounds().get(scenario.name)
    out: dict[int, OptimalRecord] = {}
    for seed in seeds:
        seed = int(seed)
        shipped = entry is not None and entry["kwargs_hash"] == scenario.kwargs_hash
        if shipped and seed in entry["seeds"]:
            out[seed] = entry["seeds"][seed]
        elif compute:
            out[seed] = solve_bound(scenario, seed)
        else:
            out[seed] = OptimalRecord(
                scenario=scenario.name,
                version=scenario.version,
                seed=seed,
                status="not-shipped",
                reason="not shipped for these scenario arguments and this seed (--optimal compute solves it)",
            )
    return out
