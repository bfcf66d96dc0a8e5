"""Aggregates across scenarios, as rliable reports them: the IQM and the mean of a
normalized score, and the probability of improvement, each with a 95 % interval.

**The normalized score** of a training run on a scenario (a classical agent is one run)
is its excess over the oracle bound divided by ``pd``'s (the paper's PD controller) on
the same seeds,

.. math:: s = \\frac{\\bar c - \\bar c^*}{\\bar c_{pd} - \\bar c^*},

``\\bar c`` the run's mean task cost, ``\\bar c^*`` the bound's (``optimal``) and
``\\bar c_{pd}`` ``pd``'s, over the seeds with a solved bound: 0 is optimal, 1 is the
paper's PD, below 1 is better than it. Where the scenario has no bound the stated
normalization is the cost ratio ``\\bar c / \\bar c_{pd}`` (1 is PD, 0 a free ride that
no agent reaches); each scenario's ``normalization`` says which. Without ``pd`` on a
scenario it is left out of the aggregates (``left_out`` says so).

**Per agent**, over every (run, scenario) score it has: the IQM (rliable's, the mean of
the middle half) and the mean, and ``P(agent < best classical)``: the mean over the
scenarios both were scored on of the run-level probability of improvement
(:func:`rov_gym.stats.probability_of_improvement`, on the normalized scores: the same
order as the costs), against the classical agent of lowest IQM. Intervals: the
stratified bootstrap of rliable with the seeds shared. Within each scenario (a stratum),
each resample draws the seeds once for every agent (so pd, the bound and the agent are
resampled together) and each agent's runs; scenarios are never resampled.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rov_gym.stats import BOOTSTRAP_SEED, iqm, resampled_run_means

#: Bootstrap resamples of the aggregates.
RESAMPLES = 2000
#: The reference agent of the normalized score.
REFERENCE = "pd"
NORMALIZED = "(excess over optimal) / (pd's excess over optimal), same seeds: 0 optimal, 1 pd"
COST_RATIO = "task cost / pd's task cost (no bound for these seeds): 1 pd"


def _tables(board: Any, scenario: str) -> tuple[list, dict[str, np.ndarray]]:
    from rov_gym.eval.verdict import cost_table

    seeds, out = None, {}
    for s in board.ranked(scenario):
        sd, t = cost_table(board, s)
        seeds = sd if seeds is None else seeds
        if sd != seeds:
            continue  # scored on other seeds (a failed episode): not comparable here
        out[s.agent] = t
    return seeds or [], out


def scenario_scores(board: Any, scenario: str) -> dict | None:
    """One scenario's normalized scores: ``normalization`` (text), ``seeds`` (used),
    ``bound`` (per seed, or None), and ``tables`` (agent -> ``(runs, seeds)`` cost table on
    those seeds); None without ``pd`` (:data:`REFERENCE`)."""
    from rov_gym.eval.optimal_ref import bound_costs

    seeds, tables = _tables(board, scenario)
    if REFERENCE not in tables or tables[REFERENCE].shape[0] != 1:
        return None
    bounds = bound_costs(board, scenario)
    keep = [i for i, s in enumerate(seeds) if s in bounds]
    if keep:
        b = np.asarray([bounds[seeds[i]] for i in keep])
        return {"normalization": NORMALIZED, "seeds": [seeds[i] for i in keep], "bound": b,
                "tables": {a: t[:, keep] for a, t in tables.items()}}  # fmt: skip
    return {"normalization": COST_RATIO, "seeds": seeds, "bound": None, "tables": tables}


def _normalize(means: np.ndarray, pd: np.ndarray, bound: np.ndarray | None) -> np.ndarray:
    """``means`` (..., runs) over ``pd`` (..., 1), both means over the same seeds, and the
    bound's mean (...), or None."""
    with np.errstate(divide="ignore", invalid="ignore"):
        if bound is None:
            return means / pd
        return (means - bound[..., None]) / (pd - bound[..., None])


def normalized_scores(board: Any) -> dict[str, dict[str, np.ndarray]]:
    """agent -> scenario -> its runs' normalized scores (point estimates)."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for sc in board.scenarios:
        got = scenario_scores(board, sc.name)
        if got is None:
            continue
        b = None if got["bound"] is None else np.asarray(got["bound"].mean())
        pd = got["tables"][REFERENCE].mean(axis=1)
        for agent, t in got["tables"].items():
            out.setdefault(agent, {})[sc.name] = _normalize(t.mean(axis=1), pd, b)
    return out


def _ci(stats: np.ndarray) -> list | None:
    stats = stats[np.isfinite(stats)]
    if stats.size == 0:
        return None
    lo, hi = np.quantile(stats, [0.025, 0.975])
    return [float(lo), float(hi)]


def aggregates(board: Any, resamples: int = RESAMPLES) -> dict:
    """The JSON ``aggregates`` (module docstring): ``normalization`` per scenario,
    ``left_out``, ``against`` (the best classical agent by IQM) and per agent ``iqm``,
    ``mean``, ``poi`` with their ``*_ci95`` and ``scenarios`` (how many)."""
    from rov_gym.eval.verdict import side

    rng = np.random.default_rng(BOOTSTRAP_SEED)
    per: dict[str, dict] = {}
    points: dict[str, dict[str, np.ndarray]] = {}
    boots: dict[str, dict[str, np.ndarray]] = {}
    norms, left_out = {}, {}
    for sc in board.scenarios:
        got = scenario_scores(board, sc.name)
        if got is None:
            left_out[sc.name] = f"{REFERENCE} not scored on it"
            continue
        norms[sc.name] = got["normalization"]
        agents = list(got["tables"])
        tabs = [got["tables"][a] for a in agents]
        b = got["bound"]
        rm = resampled_run_means([*tabs, *([] if b is None else [b[None, :]])], resamples, rng)
        bb = None if b is None else rm[-1][:, 0]  # the bound's mean on the drawn seeds
        pd = rm[agents.index(REFERENCE)]
        pd_point = tabs[agents.index(REFERENCE)].mean(axis=1)
        for k, a in enumerate(agents):
            points.setdefault(a, {})[sc.name] = _normalize(
                tabs[k].mean(axis=1), pd_point, None if b is None else np.asarray(b.mean())
            )
            boots.setdefault(a, {})[sc.name] = _normalize(rm[k], pd, bb)
    for a, by_sc in points.items():
        pooled = np.concatenate(list(by_sc.values()))
        bpool = np.concatenate(list(boots[a].values()), axis=1)
        per[a] = {"scenarios": len(by_sc), "iqm": float(iqm(pooled)), "mean": float(pooled.mean()),
                  "iqm_ci95": _ci(iqm(bpool, axis=1)), "mean_ci95": _ci(bpool.mean(axis=1))}  # fmt: skip
    classical = [a for a in per if side(board, a) == "classical"]
    against = min(classical, key=lambda a: (per[a]["iqm"], a)) if classical else None
    for a in per:
        common = [n for n in points[a] if against is not None and n in points[against]]
        if against is None or a == against or not common:
            per[a] |= {"poi": None, "poi_ci95": None}
            continue
        point = np.mean([_wins(points[a][n], points[against][n]) for n in common])
        stats = np.mean([_wins(boots[a][n], boots[against][n]) for n in common], axis=0)
        per[a] |= {"poi": float(point), "poi_ci95": _ci(stats)}
    return {"normalization": norms, "left_out": left_out, "against": against,
            "reference": REFERENCE, "resamples": resamples, "agents": per}  # fmt: skip


def _wins(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    a, b = x[..., :, None], y[..., None, :]
    return ((a < b) + 0.5 * (a == b)).mean(axis=(-2, -1))


def aggregates_markdown(board: Any, table: Any, agg: dict | None = None) -> str:
    """The aggregates as a table, agents by IQM, with a note on the normalization."""
    from rov_gym.eval.verdict import poi_text, side, value_ci

    agg = agg or aggregates(board)
    if not agg["agents"]:
        return ""
    vs = agg["against"]
    header = ["agent", "side", "scenarios", "IQM [95 %]", "mean [95 %]",
              f"P(agent < {vs}) [95 %]" if vs else "P(agent < best classical)"]  # fmt: skip
    rows = []
    for a, e in sorted(agg["agents"].items(), key=lambda kv: (kv[1]["iqm"], kv[0])):
        poi = "reference" if a == vs else poi_text(e["poi"], e["poi_ci95"], a, vs)
        rows.append([a, side(board, a) or "-", str(e["scenarios"]), value_ci(e["iqm"], e["iqm_ci95"]),
                     value_ci(e["mean"], e["mean_ci95"]), poi])  # fmt: skip
    kinds = sorted(set(agg["normalization"].values()))
    note = "Normalized score: " + "; or ".join(kinds) + "."
    if agg["left_out"]:
        note += " Left out: " + "; ".join(f"{k} ({v})" for k, v in agg["left_out"].items()) + "."
    note += (" IQM and mean over every (run, scenario) score; P over runs, averaged over the "
             f"scenarios both were scored on; 95 % stratified bootstrap ({agg['resamples']} "
             "resamples, the seeds of each scenario drawn once for every agent).")  # fmt: skip
    return table(header, rows) + "\n\n" + note
