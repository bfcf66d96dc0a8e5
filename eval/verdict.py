"""The leaderboard's verdict: where the best learned agent stands against the best classical one.

Per scenario the verdict names the best classical agent (lowest mean task cost over the
evaluation seeds) and the best learned agent (an agent directory by its mean, a family by
the IQM of its training runs, as the ranking has them), their task-cost ratio

.. math:: r = \\frac{\\text{cost}_\\text{learned}}{\\text{cost}_\\text{classical}}

(below 1: the learned agent is cheaper), and the probability of improvement of the learned
agent over the classical one (Agarwal et al., NeurIPS 2021, as rliable defines it, for a
cost: :func:`rov_gym.stats.probability_of_improvement`), ``P(X < Y)`` with ``X`` a
learned run's task cost and ``Y`` the classical agent's on the same evaluation seed, with
its 95 % stratified-bootstrap interval over runs and seeds. Above 0.5 the learned agent is
more often the cheaper one; an interval that lies above 0.5 is a win that the runs and
seeds support.

Beside it, each learned agent's training distribution (:mod:`rov_gym.eval.ranges`) and
which evaluation scenarios lie inside it. The family figures beside the ranking (mean,
IQM and worst run, and the ``final/`` agents' beside ``best/``) are made here too.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from typing import Any

import numpy as np

from rov_gym.eval.ranges import scenarios_inside
from rov_gym.stats import probability_of_improvement

#: Agent kinds on each side of the verdict (others, such as a user's factory, on neither).
CLASSICAL_KINDS = ("classical",)
LEARNED_KINDS = ("dir", "family")
DIRECTION = (
    "probability of improvement P(X < Y): X a training run's task cost of the best learned "
    "agent, Y the best classical agent's on the same evaluation seed (lower cost is better), "
    "ties counted 1/2, averaged over runs x seeds (Agarwal et al., NeurIPS 2021); above 0.5 "
    "the learned agent is more often cheaper; [95 % stratified-bootstrap interval: runs and "
    "seeds resampled with replacement, the seed pairing kept]"
)
RATIO = (
    "ratio: the best learned agent's ranking cost (a family's IQM over its runs) over the "
    "best classical agent's mean cost; below 1 the learned agent is cheaper"
)


def _kind(board: Any, agent: str) -> str | None:
    return (board.agent_info.get(agent) or {}).get("kind")


def score(board: Any, s: Any) -> float:
    """The ranking figure of a row: mean task cost, or a family's IQM over its runs."""
    fam = board.family(s.agent, s.scenario)
    return fam["iqm"]["cost"] if fam is not None else s.means["cost"]


def cost_table(board: Any, s: Any) -> tuple[list[int], np.ndarray]:
    """A row's per-episode task costs as ``(seeds, (runs, seeds) array)`` (one run for a
    single agent), columns in seed order."""
    fam = board.family(s.agent, s.scenario)
    if fam is not None:
        return list(fam["seeds"]), np.asarray(fam["cost_by_run"], dtype=float)
    eps = sorted(s.per_episode, key=lambda e: e.seed)
    return [e.seed for e in eps], np.asarray([[e.cost for e in eps]], dtype=float)


def _paired(seeds_a: list, a: np.ndarray, seeds_b: list, b: np.ndarray):
    common = sorted(set(seeds_a) & set(seeds_b))
    ia = [seeds_a.index(x) for x in common]
    ib = [seeds_b.index(x) for x in common]
    return common, a[:, ia], b[:, ib]


def _best(board: Any, scenario: str, kinds: tuple) -> Any:
    rows = [s for s in board.ranked(scenario) if _kind(board, s.agent) in kinds]
    return min(rows, key=lambda s: (score(board, s), s.agent)) if rows else None


def verdict_rows(board: Any) -> list[dict]:
    """One verdict per scenario (module docstring); a side that was not scored is None."""
    out = []
    for sc in board.scenarios:
        c, ln = _best(board, sc.name, CLASSICAL_KINDS), _best(board, sc.name, LEARNED_KINDS)
        row: dict = {
            "scenario": sc.name,
            "best_classical": None if c is None else c.agent,
            "classical_cost": None if c is None else score(board, c),
            "best_learned": None if ln is None else ln.agent,
            "learned_cost": None if ln is None else score(board, ln),
            "learned_runs": None,
            "ratio": None,
            "poi": None,
            "poi_ci95": None,
            "paired_seeds": 0,
        }
        if ln is not None:
            fam = board.family(ln.agent, sc.name)
            row["learned_runs"] = 1 if fam is None else fam["runs"]
        if c is not None and ln is not None:
            row["ratio"] = row["learned_cost"] / row["classical_cost"]
            seeds, x, y = _paired(*cost_table(board, ln), *cost_table(board, c))
            if seeds:
                poi, ci = probability_of_improvement(x, y)
                row["poi"], row["paired_seeds"] = poi, len(seeds)
                row["poi_ci95"] = None if ci is None else list(ci)
        out.append(row)
    return out


def training_ranges(board: Any) -> dict[str, dict]:
    """Per learned agent: its training distribution and the scenarios inside it
    (:func:`rov_gym.eval.ranges.scenarios_inside`)."""
    out = {}
    for name, info in board.agent_info.items():
        if info.get("kind") in LEARNED_KINDS:
            entry = scenarios_inside(info.get("env_kwargs"), board.scenarios)
            out[name] = {"trained_on": info.get("trained_on"), **entry}
    return out


def verdict_document(board: Any) -> dict:
    """The JSON ``verdict``: ``direction``, ``ratio``, ``rows`` and ``training_ranges``."""
    return {
        "direction": DIRECTION,
        "ratio": RATIO,
        "rows": verdict_rows(board),
        "training_ranges": training_ranges(board),
    }


# ------------------------------------------------------------------ text and tables
def _f(x: float | None, digits: int = 3) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.{digits}g}"


def _poi_text(row: dict) -> str:
    if row["poi"] is None:
        return "n/a"
    ci = row["poi_ci95"]
    text = f"{row['poi']:.2f}" + ("" if ci is None else f" [{ci[0]:.2f}, {ci[1]:.2f}]")
    if ci is not None and ci[0] > 0.5:
        text += " (learned better)"
    elif ci is not None and ci[1] < 0.5:
        text += " (classical better)"
    return text


def verdict_markdown(board: Any, table: Callable[..., str], terminal: bool = False) -> str:
    """The verdict section: the table (when both sides were scored), the training
    distributions (when a learned agent was) and the family figures (when a family was).
    ``table(header, rows)`` draws a table (``rov_gym.eval.report.markdown_table``)."""
    rows = verdict_rows(board)
    ranges = training_ranges(board)
    out: list[str] = []
    if any(r["best_classical"] and r["best_learned"] for r in rows):
        out += _verdict_table(rows, ranges, table, terminal)
    if ranges:
        out += ["", "Training distributions:" if terminal else "### Training distributions", ""]
        out += _ranges_lines(ranges)
    fam = family_markdown(board, table)
    if fam:
        title = "Families over their runs:" if terminal else "### Families over their runs"
        out += ["", title, "", fam]
    return "\n".join(out).lstrip("\n") + "\n" if out else ""


def _verdict_table(rows: list[dict], ranges: dict, table: Callable, terminal: bool) -> list[str]:
    header = ["scenario", "best classical", "cost", "best learned", "cost", "learned/classical",
              "P(learned < classical) [95 %]", "learned trained on it"]  # fmt: skip
    lines = []
    for r in rows:
        inside = (ranges.get(r["best_learned"]) or {}).get("inside")
        lines.append(
            [
                r["scenario"],
                r["best_classical"] or "none scored",
                _f(r["classical_cost"]),
                (r["best_learned"] or "none scored")
                + (f" (x{r['learned_runs']} runs)" if (r["learned_runs"] or 1) > 1 else ""),
                _f(r["learned_cost"]),
                _f(r["ratio"]),
                _poi_text(r),
                "n/a" if inside is None else "inside" if r["scenario"] in inside else "outside",
            ]
        )
    head = "Verdict:" if terminal else "## Verdict"
    return [head, "", table(header, lines), "", RATIO + "; " + DIRECTION + "."]


def _ranges_lines(ranges: dict) -> list[str]:
    out = []
    for name, entry in ranges.items():
        if "unknown" in entry:
            out.append(f"- {name}: {entry['unknown']}")
            continue
        out.append(
            f"- {name} (trained on {entry.get('trained_on') or 'unrecorded env kwargs'}): "
            f"{entry['text']}. Inside: {', '.join(entry['inside']) or 'none'}; outside: "
            + "; ".join(
                f"{k} ({', '.join(v[:3])}{', ...' if len(v) > 3 else ''})"
                for k, v in entry["outside"].items()
            )
            + "."  # fmt: skip
        )
    return out


def verdict_csv(board: Any) -> str:
    """``verdict.csv``: the verdict rows, one line per scenario."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    keys = ["scenario", "best_classical", "classical_cost", "best_learned", "learned_cost",
            "learned_runs", "ratio", "poi", "poi_ci95_lo", "poi_ci95_hi", "paired_seeds"]  # fmt: skip
    w.writerow(keys)
    for r in verdict_rows(board):
        ci = r["poi_ci95"] or [None, None]
        vals = {**r, "poi_ci95_lo": ci[0], "poi_ci95_hi": ci[1]}
        w.writerow(["" if vals[k] is None else repr(vals[k]) if isinstance(vals[k], float)
                    else vals[k] for k in keys])  # fmt: skip
    return buf.getvalue()


# ---------------------------------------------------------------- family figures
def _fam_cells(fam: dict | None, summary: Any) -> list[str]:
    if fam is None:  # a single run's final/
        return [_f(summary.means["cost"], 4), _f(summary.means["cost"], 4), "-"]
    ci = fam["iqm_ci95"]["cost"]
    iqm = _f(fam["iqm"]["cost"], 4) + ("" if ci is None else f" [{_f(ci[0])}, {_f(ci[1])}]")
    w = fam["worst"]
    return [iqm, _f(summary.means["cost"], 4), f"{_f(w['cost'], 4)} ({_run_name(w['run'])})"]


def _run_name(path: str) -> str:
    from pathlib import Path

    p = Path(path)
    return f"{p.parent.name}/{p.name}" if p.name in ("best", "final") else p.name


def family_markdown(board: Any, table: Callable[..., str]) -> str:
    """Task cost of every family (and run with a ``final/``) per scenario: IQM [95 %],
    mean and worst run, for ``best/`` and, where it was scored, ``final/``."""
    header = ["scenario", "agent", "runs", "IQM [95 %]", "mean", "worst run"]
    with_final = bool(board.finals)
    if with_final:
        header += ["final/ IQM [95 %]", "final/ mean", "final/ worst run"]
    lines = []
    for sc in board.scenarios:
        for s in board.ranked(sc.name):
            fam, fin = board.family(s.agent, sc.name), board.final(s.agent, sc.name)
            if fam is None and fin is None:
                continue
            line = [sc.name, s.agent, str(fam["runs"] if fam else 1), *_fam_cells(fam, s)]
            if with_final:
                line += (_fam_cells(fin.get("family"), fin["summary"]) if fin
                         else ["not scored"] * 3)  # fmt: skip
            lines.append(line)
    return table(header, lines) if lines else ""


def _untimed(row: dict) -> dict:
    """``row`` without its timing figures (only a row's own keys carry those: the rest of
    the document is the same on a rerun)."""
    from rov_gym.metrics import TIMING_METRICS

    return {k: v for k, v in row.items() if k not in TIMING_METRICS}


def _figures(fam: dict | None, summary: Any) -> dict:
    from rov_gym.metrics import METRICS, TIMING_METRICS

    out: dict = {"episodes": summary.episodes}
    for m in (m for m in METRICS if m not in TIMING_METRICS):
        out[m] = summary.means[m]
        ci = summary.ci95[m]
        out[f"{m}_ci95"] = None if ci is None else list(ci)
    if fam is not None:
        out["runs"] = fam["runs"]
        for m in (m for m in METRICS if m not in TIMING_METRICS):
            out[f"{m}_iqm"] = fam["iqm"][m]
            ci = fam["iqm_ci95"][m]
            out[f"{m}_iqm_ci95"] = None if ci is None else list(ci)
        out["worst_run"] = _untimed(fam["worst"])
        out["per_run"] = [_untimed(r) for r in fam["per_run"]]
    return out


def row_extras(board: Any, s: Any) -> dict:
    """What a JSON row gets beside the ranking's figures: a family's ``worst_run`` (its run
    of highest mean task cost, every metric) and ``cost_mean`` (the mean over runs of the
    runs' means), and ``final`` (the ``final/`` agents' figures, as a row has them) where
    they were scored; timing figures (``step_us``) only at the row's own level."""
    out: dict = {}
    fam = board.family(s.agent, s.scenario)
    if fam is not None:
        out["cost_mean"] = float(np.mean([r["cost"] for r in fam["per_run"]]))
        out["worst_run"] = _untimed(fam["worst"])
    fin = board.final(s.agent, s.scenario)
    if fin is not None:
        out["final"] = _figures(fin.get("family"), fin["summary"])
    return out
