"""The ``optimal`` reference row: the oracle bound of each scenario and seed, and every
agent's excess cost over it.

The bound itself is :mod:`rov_gym.baselines.optimal` (a whole-episode optimal control
problem on the env's exact plant, knowing the future reference and the seed's
realisation; no causal controller can beat it). Here it is looked up for a leaderboard's
scenarios and seeds, in one of :data:`MODES`:

- ``shipped`` (the default): the bounds shipped in ``baselines/data/optimal.json`` for
  the same scenario arguments; seeds it lacks are ``not-shipped``;
- ``compute``: the shipped ones, and the missing seeds solved now
  (``bounds_for(..., compute=True)``; a seed whose solve fails is ``failed`` with its
  reason);
- ``off``: no bound, no excess.

An agent's **excess** on a seed is its task cost minus the bound's on the same seed
(``>= 0`` up to the solver's tolerance); a row's excess is the mean over the seeds with a
solved bound (a family: the IQM over its runs of their mean excess), with the same
interval as its cost (:mod:`rov_gym.stats`, the seeds resampled jointly). ``optimal`` is a
reference, never an agent: it is not ranked and never the best of a side of the verdict.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rov_gym.stats import bootstrap_mean_ci

#: ``--optimal`` values.
MODES = ("shipped", "compute", "off")
#: The reference row's name in every table.
NAME = "optimal"


def _record(scenario: Any, seed: int, status: str, reason: str) -> Any:
    from rov_gym.baselines.optimal import OptimalRecord

    return OptimalRecord(scenario=scenario.name, version=scenario.version, seed=int(seed),
                         status=status, reason=reason)  # fmt: skip


def lookup(scenario: Any, seeds: list[int], mode: str = "shipped") -> dict[int, Any]:
    """One ``OptimalRecord`` per seed of ``scenario`` in ``mode`` (module docstring); an
    empty dict for ``off``."""
    if mode not in MODES:
        raise ValueError(f"optimal mode {mode!r}: choose from {', '.join(MODES)}")
    if mode == "off":
        return {}
    from rov_gym.baselines.optimal import bounds_for  # needs no extra (CasADi only to solve)

    out = dict(bounds_for(scenario, list(seeds), compute=False))
    if mode == "compute":
        for seed in [s for s, r in out.items() if r.status == "not-shipped"]:
            try:
                out[seed] = bounds_for(scenario, [seed], compute=True)[seed]
            except Exception as e:  # one seed's failure is that seed's record, not the run's
                line = " ".join(str(e).split()) or type(e).__name__
                out[seed] = _record(scenario, seed, "failed", f"{type(e).__name__}: {line}")
    return out


def attach(board: Any, mode: str = "shipped") -> None:
    """Look up the bound of every scenario and seed of ``board`` (``board.optimal``)."""
    board.optimal_mode = mode
    board.optimal = {sc.name: lookup(sc, list(board.seeds), mode) for sc in board.scenarios}


def records(board: Any, scenario: str) -> dict[int, Any]:
    """The records of one scenario (looked up in ``shipped`` mode on first use by a board
    that was not given them); empty when the mode is ``off``."""
    if getattr(board, "optimal", None) is None:
        attach(board, getattr(board, "optimal_mode", None) or "shipped")
    if scenario not in board.optimal:
        sc = next(s for s in board.scenarios if s.name == scenario)
        board.optimal[scenario] = lookup(sc, list(board.seeds), board.optimal_mode)
    return board.optimal[scenario]


def mode(board: Any) -> str:
    """The board's ``--optimal`` mode."""
    return getattr(board, "optimal_mode", None) or "shipped"


def bound_costs(board: Any, scenario: str) -> dict[int, float]:
    """Seed -> the bound's task cost, for the seeds with a solved bound."""
    return {s: float(r.cost) for s, r in records(board, scenario).items()
            if r.status == "solved" and r.cost is not None}  # fmt: skip


def summary(board: Any, scenario: str) -> dict:
    """The reference row of one scenario: ``status`` (``solved``: every seed; ``partial``;
    ``failed``; ``not-shipped``; ``off``), ``cost`` and ``cost_ci95`` over the solved seeds
    (the mean over seeds, as an agent's), ``seeds_solved``, the shares of the cost's terms,
    ``text`` (what a table cell says) and per seed its record."""
    if mode(board) == "off":
        return {"status": "off", "cost": None, "cost_ci95": None, "seeds_solved": 0,
                "text": "not requested (--optimal off)", "seeds": {}}  # fmt: skip
    recs = records(board, scenario)
    solved = {s: r for s, r in recs.items() if r.status == "solved" and r.cost is not None}
    out: dict = {"seeds": {str(s): _as_dict(r) for s, r in sorted(recs.items())},
                 "seeds_solved": len(solved)}  # fmt: skip
    if solved:
        mean, ci = bootstrap_mean_ci([r.cost for _, r in sorted(solved.items())])
        out |= {"cost": mean, "cost_ci95": None if ci is None else list(ci)}
        for k in ("depth_share", "pitch_share", "thrust_share"):
            vals = [getattr(r, k, None) for r in solved.values()]
            out[k] = float(np.mean(vals)) if all(v is not None for v in vals) else None
    else:
        out |= {"cost": None, "cost_ci95": None}
    missing = {s: r for s, r in recs.items() if s not in solved}
    if not missing:
        out["status"], out["text"] = "solved", ""
        return out
    first = min(missing)
    why = missing[first].reason or missing[first].status
    failed = [s for s, r in missing.items() if r.status == "failed"]
    kind = "failed" if failed and len(failed) == len(missing) else "not-shipped"
    if kind == "failed":
        note = f"failed on seed {first}: {why}" if len(failed) == 1 else (
            f"failed on {len(failed)} seeds (seed {first}: {why})")  # fmt: skip
    else:
        note = "not shipped for these scenario arguments and seeds (--optimal compute solves it)"
    if solved:
        out["status"] = "partial"
        out["text"] = f"{len(solved)} of {len(recs)} seeds; {note}"
    else:
        out["status"], out["text"] = kind, note
    return out


def _as_dict(r: Any) -> dict:
    keys = ("status", "cost", "depth_share", "pitch_share", "thrust_share", "reason")
    return {k: getattr(r, k, None) for k in keys}


def excess_table(board: Any, seeds: list, table: np.ndarray, scenario: str):
    """A ``(runs, seeds)`` cost table as ``(seeds kept, excess table)`` on the seeds with a
    solved bound; None when there is none."""
    bounds = bound_costs(board, scenario)
    keep = [i for i, s in enumerate(seeds) if s in bounds]
    if not keep:
        return None
    b = np.asarray([bounds[seeds[i]] for i in keep])
    return [seeds[i] for i in keep], np.asarray(table, dtype=float)[:, keep] - b[None, :]
