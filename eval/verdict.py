"""The leaderboard's verdict: where the best learned agent stands against the best classical
one, and where your own agents stand against both.

Per scenario the evaluation seeds are split in two (:func:`split_seeds`): the **selection
seeds** (the first half) pick the best agent of each side, the **reported seeds** (the
rest) give every figure of the verdict, so that the winner of a side is not also favoured
by the seeds it won on (with one seed both are that seed, and the row says so). The sides
are the agent kinds: classical (:data:`CLASSICAL_KINDS`), learned (agent directories and
families, :data:`LEARNED_KINDS`) and yours (controllers named by path, ``module:Class``,
an entry point or :func:`~rov_gym.eval.register_agent`, :data:`YOURS_KINDS`). The best of
a side has the lowest selection score: the IQM over its runs of their mean task cost on
the selection seeds (a single agent is one run: its mean). ``optimal``, the oracle bound
(:mod:`rov_gym.eval.optimal_ref`), is a reference and on no side.

On the reported seeds, best learned X against best classical Y (:func:`head_to_head`,
:func:`rov_gym.stats.paired_comparison`):

- each side's cost (the IQM over its runs of their mean cost) and, where the bound was
  solved on those seeds, its excess over ``optimal``;
- the ratio ``X / Y`` of the costs and of the excesses, and the seed-paired difference
  ``X - Y`` (the same for costs and excesses: the bound cancels);
- the probability of improvement ``P(X < Y)`` as rliable defines it, over training runs:
  the fraction of (learned run, classical run) pairs in which the learned run's mean cost
  over the reported seeds is the lower, ties 1/2. Against a deterministic classical agent
  (one run) it is the fraction of the learned runs cheaper than it; between two single
  runs it is 0, 1/2 or 1, the sign of the paired difference, which then carries the
  information (``poi_reduces_to`` says which);
- the seed-paired probability of improvement ``P(X < Y on a seed)``
  (:func:`rov_gym.stats.seed_paired_probability_of_improvement`): the chance that, on a
  random reported seed and for a random pair of runs, X's episode costs less than Y's,
  ties 1/2; between two deterministic agents the fraction of the seeds on which X is the
  cheaper. It stays informative where the per-seed costs straddle or approach each other
  and the run-level figure is stuck at 0 or 1;
- every figure with its 95 % interval from resamples that draw the reported seeds once for
  both sides (the pairing kept) and each side's runs independently.

Each of your agents gets a head-to-head line against the best classical and the best
learned agent. Beside it, each learned agent's training distribution
(:mod:`rov_gym.eval.ranges`) and which evaluation scenarios lie inside it. The family
figures beside the ranking are :mod:`rov_gym.eval.families`.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from typing import Any

import numpy as np

from rov_gym.eval.families import _f, family_markdown, row_extras  # noqa: F401  (row_extras: importable from here)
from rov_gym.eval.ranges import scenarios_inside
from rov_gym.stats import iqm, paired_comparison

#: Agent kinds of each side of the verdict.
CLASSICAL_KINDS = ("classical",)
LEARNED_KINDS = ("dir", "family")
YOURS_KINDS = ("user", "factory")
SIDES = {"classical": CLASSICAL_KINDS, "learned": LEARNED_KINDS, "yours": YOURS_KINDS}
DIRECTION = (
    "probability of improvement P(X < Y) (Agarwal et al., NeurIPS 2021, over training runs): "
    "the fraction of (X run, Y run) pairs in which X's run has the lower mean task cost on "
    "the reported seeds, ties 1/2; against a deterministic agent (one run) the fraction of "
    "X's runs cheaper than it, between two single runs 0, 1/2 or 1 (the sign of the "
    "difference); above 0.5 X is more often the cheaper"
)
SEED_PAIRED = (
    "P(X < Y on a seed): the probability that, on a random reported seed and for a random "
    "pair of runs (one of X, one of Y), X's episode has the lower task cost, ties 1/2 (two "
    "deterministic agents: the fraction of the seeds on which X is cheaper); 0.5 is even, 1 "
    "means X is cheaper on every seed for every pair of runs; [95 %: the reported seeds "
    "resampled once for both agents, each agent's runs resampled]"
)
RATIO = (
    "best agents picked on the selection seeds, every figure on the other (reported) seeds; "
    "cost: the IQM over runs of each run's mean task cost (a single agent: its mean); "
    "excess: the cost minus the oracle bound's (optimal) on the same seeds; ratio X / Y and "
    "seed-paired difference X - Y, below 1 / below 0 X is cheaper; [95 % intervals: the "
    "reported seeds resampled once for both agents, each agent's runs resampled]"
)


def kind(board: Any, agent: str) -> str | None:
    """An agent's kind as :func:`~rov_gym.eval.specs.check_agent` recorded it."""
    return (board.agent_info.get(agent) or {}).get("kind")


def side(board: Any, agent: str) -> str | None:
    """``classical``, ``learned``, ``yours`` or None (:data:`SIDES`)."""
    k = kind(board, agent)
    return next((name for name, kinds in SIDES.items() if k in kinds), None)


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


def row_excess(board: Any, s: Any) -> dict | None:
    """A ranked row's excess over the bound: ``excess`` (a family: the IQM over runs of the
    runs' mean excess; else the mean over seeds), ``excess_ci95`` and ``excess_seeds`` (how
    many seeds had a bound); None without one."""
    from rov_gym.eval.optimal_ref import excess_table
    from rov_gym.stats import bootstrap_mean_ci, stratified_bootstrap_ci

    got = excess_table(board, *cost_table(board, s), s.scenario)
    if got is None:
        return None
    seeds, ex = got
    if board.family(s.agent, s.scenario) is not None:
        value, ci = stratified_bootstrap_ci(ex)
    else:
        value, ci = bootstrap_mean_ci(ex[0])
    return {"excess": value, "excess_ci95": None if ci is None else list(ci),
            "excess_seeds": len(seeds)}  # fmt: skip


def split_seeds(seeds: list[int]) -> tuple[list[int], list[int]]:
    """``(selection, reported)``: the first half of the sorted seeds (rounded down) and the
    rest; with one seed, both are that seed."""
    seeds = sorted(int(s) for s in seeds)
    if len(seeds) < 2:
        return seeds, seeds
    return seeds[: len(seeds) // 2], seeds[len(seeds) // 2 :]


def _columns(seeds: list, table: np.ndarray, keep: list) -> np.ndarray:
    idx = {s: i for i, s in enumerate(seeds)}
    return table[:, [idx[s] for s in keep]]


def _summary(board: Any, scenario: str, agent: str) -> Any:
    return next((s for s in board.ranked(scenario) if s.agent == agent), None)


def selection_score(board: Any, s: Any, seeds: list[int]) -> float:
    """The IQM over a row's runs of their mean task cost on ``seeds`` (those it has)."""
    have, table = cost_table(board, s)
    keep = [x for x in seeds if x in have] or have
    return float(iqm(_columns(have, table, keep).mean(axis=1)))


def best_of(board: Any, scenario: str, which: str, seeds: list[int]) -> Any:
    """The row of side ``which`` of lowest :func:`selection_score` on ``seeds`` (None when
    that side was not scored)."""
    rows = [s for s in board.ranked(scenario) if side(board, s.agent) == which]
    if not rows:
        return None
    return min(rows, key=lambda s: (selection_score(board, s, seeds), s.agent))


def head_to_head(board: Any, scenario: str, x: str, y: str, seeds: list[int] | None = None) -> dict:
    """Agent ``x`` against agent ``y`` on one scenario, on ``seeds`` (default: every seed
    both were scored on): :func:`rov_gym.stats.paired_comparison` of their task costs
    (``x``, ``y``, ``difference``, ``ratio``, ``poi`` with ``*_ci95``), and, where the bound
    was solved on those seeds, ``x_excess``, ``y_excess`` and ``excess_ratio`` with their
    intervals (``excess_seeds``); ``seeds`` (those used) and ``poi_reduces_to``."""
    from rov_gym.eval.optimal_ref import excess_table

    sx, sy = _summary(board, scenario, x), _summary(board, scenario, y)
    if sx is None or sy is None:
        missing = x if sx is None else y
        raise ValueError(f"{missing!r} was not scored on {scenario!r}")
    (ax, tx), (ay, ty) = cost_table(board, sx), cost_table(board, sy)
    common = sorted(set(ax) & set(ay) & (set(seeds) if seeds is not None else set(ax)))
    if not common:
        raise ValueError(f"{x!r} and {y!r} share no evaluation seed on {scenario!r}")
    cx, cy = _columns(ax, tx, common), _columns(ay, ty, common)
    out = {"scenario": scenario, "x_agent": x, "y_agent": y, "seeds_used": common}
    out |= paired_comparison(cx, cy)
    m, k = out["runs_x"], out["runs_y"]
    if m == 1 and k == 1:
        out["poi_reduces_to"] = "0, 1/2 or 1: the sign of the paired difference (read it)"
    elif k == 1:
        out["poi_reduces_to"] = f"the fraction of {x}'s {m} runs cheaper than {y}"
    elif m == 1:
        out["poi_reduces_to"] = f"the fraction of {y}'s {k} runs dearer than {x}"
    else:
        out["poi_reduces_to"] = f"rliable's: over {m} x {k} pairs of runs"
    ex, ey = excess_table(board, common, cx, scenario), excess_table(board, common, cy, scenario)
    if ex is not None and ey is not None and ex[0] == ey[0]:
        pe = paired_comparison(ex[1], ey[1])
        out |= {"x_excess": pe["x"], "x_excess_ci95": pe["x_ci95"], "y_excess": pe["y"],
                "y_excess_ci95": pe["y_ci95"], "excess_ratio": pe["ratio"],
                "excess_ratio_ci95": pe["ratio_ci95"], "excess_seeds": len(ex[0])}  # fmt: skip
    return out


def verdict_rows(board: Any) -> list[dict]:
    """One verdict per scenario (module docstring); a side that was not scored is None."""
    out = []
    for sc in board.scenarios:
        selection, reported = split_seeds(board.seeds)
        c = best_of(board, sc.name, "classical", selection)
        ln = best_of(board, sc.name, "learned", selection)
        row: dict = {
            "scenario": sc.name,
            "selection_seeds": selection,
            "reported_seeds": reported,
            "selected_on_reported": selection == reported,
            "best_classical": None if c is None else c.agent,
            "best_learned": None if ln is None else ln.agent,
            "classical_cost_selection": None if c is None else selection_score(board, c, selection),
            "learned_cost_selection": None if ln is None else selection_score(board, ln, selection),
            "classical_cost": None, "classical_cost_ci95": None,
            "learned_cost": None, "learned_cost_ci95": None,
            "learned_runs": None,
            "ratio": None, "ratio_ci95": None,
            "difference": None, "difference_ci95": None,
            "poi": None, "poi_ci95": None, "poi_reduces_to": None,
            "poi_seed_paired": None, "poi_seed_paired_ci95": None,
            "classical_excess": None, "classical_excess_ci95": None,
            "learned_excess": None, "learned_excess_ci95": None,
            "excess_ratio": None, "excess_ratio_ci95": None,
            "paired_seeds": 0,
        }  # fmt: skip
        if ln is not None:
            fam = board.family(ln.agent, sc.name)
            row["learned_runs"] = 1 if fam is None else fam["runs"]
        if c is not None and ln is not None:
            h = head_to_head(board, sc.name, ln.agent, c.agent, reported)
            row |= {"learned_cost": h["x"], "learned_cost_ci95": h["x_ci95"],
                    "classical_cost": h["y"], "classical_cost_ci95": h["y_ci95"],
                    "ratio": h["ratio"], "ratio_ci95": h["ratio_ci95"],
                    "difference": h["difference"], "difference_ci95": h["difference_ci95"],
                    "poi": h["poi"], "poi_ci95": h["poi_ci95"],
                    "poi_reduces_to": h["poi_reduces_to"],
                    "poi_seed_paired": h["poi_seed_paired"],
                    "poi_seed_paired_ci95": h["poi_seed_paired_ci95"],
                    "paired_seeds": h["seeds"]}  # fmt: skip
            if "excess_ratio" in h:
                row |= {"learned_excess": h["x_excess"], "learned_excess_ci95": h["x_excess_ci95"],
                        "classical_excess": h["y_excess"],
                        "classical_excess_ci95": h["y_excess_ci95"],
                        "excess_ratio": h["excess_ratio"],
                        "excess_ratio_ci95": h["excess_ratio_ci95"]}  # fmt: skip
        row["yours"] = _yours(board, sc.name, c, ln, reported)
        out.append(row)
    return out


def _yours(board: Any, scenario: str, c: Any, ln: Any, reported: list[int]) -> list[dict]:
    """Each of your agents on one scenario against the best classical and best learned."""
    out = []
    for s in board.ranked(scenario):
        if side(board, s.agent) != "yours":
            continue
        entry: dict = {"agent": s.agent, "vs_classical": None, "vs_learned": None}
        for key, other in (("vs_classical", c), ("vs_learned", ln)):
            if other is not None:
                entry[key] = _compact(head_to_head(board, scenario, s.agent, other.agent,
                                                   reported))  # fmt: skip
        out.append(entry)
    return out


def _compact(h: dict) -> dict:
    keep = ("y_agent", "x", "x_ci95", "y", "y_ci95", "difference", "difference_ci95", "ratio",
            "ratio_ci95", "poi", "poi_ci95", "poi_reduces_to", "poi_seed_paired",
            "poi_seed_paired_ci95", "x_excess", "x_excess_ci95",
            "y_excess", "y_excess_ci95", "excess_ratio", "excess_ratio_ci95", "seeds")  # fmt: skip
    return {("against" if k == "y_agent" else k): h[k] for k in keep if k in h}


def training_ranges(board: Any) -> dict[str, dict]:
    """Per learned agent: its training distribution and the scenarios inside it
    (:func:`rov_gym.eval.ranges.scenarios_inside`)."""
    out = {}
    for name, info in board.agent_info.items():
        if info.get("kind") in LEARNED_KINDS:
            entry = scenarios_inside(info.get("env_kwargs"), board.scenarios,
                                     mixture=info.get("mixture"))  # fmt: skip
            out[name] = {"trained_on": info.get("trained_on"), **entry}
    return out


def verdict_document(board: Any) -> dict:
    """The JSON ``verdict``: ``direction`` (what ``poi`` is), ``seed_paired`` (what
    ``poi_seed_paired`` is), ``ratio``, ``rows`` and ``training_ranges``."""
    return {
        "direction": DIRECTION,
        "seed_paired": SEED_PAIRED,
        "ratio": RATIO,
        "rows": verdict_rows(board),
        "training_ranges": training_ranges(board),
    }


# ------------------------------------------------------------------ text and tables


def value_ci(x: float | None, ci: Any, digits: int = 3, sign: bool = False) -> str:
    """``x [lo, hi]`` (``+`` before a positive value with ``sign``), or ``n/a``."""
    if x is None or not np.isfinite(x):
        return "n/a"
    f = (lambda v: f"{v:+.{digits}g}") if sign else (lambda v: f"{v:.{digits}g}")
    return f(x) + ("" if ci is None else f" [{f(ci[0])}, {f(ci[1])}]")


def poi_text(poi: float | None, ci: Any, x: str = "learned", y: str = "classical") -> str:
    """``0.60 [0.20, 1.00]``, with ``(x better)`` or ``(y better)`` when the interval lies
    on one side of 0.5."""
    if poi is None:
        return "n/a"
    text = f"{poi:.2f}" + ("" if ci is None else f" [{ci[0]:.2f}, {ci[1]:.2f}]")
    if ci is not None and ci[0] > 0.5:
        text += f" ({x} better)"
    elif ci is not None and ci[1] < 0.5:
        text += f" ({y} better)"
    return text


def _poi_text(row: dict) -> str:
    return poi_text(row["poi"], row["poi_ci95"])


def seeds_text(seeds: list[int]) -> str:
    """``0-9`` for a run of consecutive seeds, else the list."""
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))


def _seeds(seeds: list[int]) -> str:
    return seeds_text(list(seeds))


def verdict_markdown(board: Any, table: Callable[..., str], terminal: bool = False) -> str:
    """The verdict section: the table (when both sides were scored), your agents' lines
    (when any were scored), the training distributions (when a learned agent was) and the
    family figures (when a family was). ``table(header, rows)`` draws a table
    (``rov_gym.eval.tables.markdown_table``)."""
    rows = verdict_rows(board)
    ranges = training_ranges(board)
    out: list[str] = []
    if any(r["best_classical"] and r["best_learned"] for r in rows):
        out += _verdict_table(rows, ranges, table, terminal)
    yours = yours_lines(rows)
    if yours:
        title = "Your agents:" if terminal else "### Your agents"
        out += ["", title, "", table(YOURS_HEADER, yours)]
    if ranges:
        out += ["", "Training distributions:" if terminal else "### Training distributions", ""]
        out += _ranges_lines(ranges)
    fam = family_markdown(board, table)
    if fam:
        title = "Families over their runs:" if terminal else "### Families over their runs"
        out += ["", title, "", fam]
    return "\n".join(out).lstrip("\n") + "\n" if out else ""


#: The verdict table's columns.
VERDICT_HEADER = ["scenario", "best classical", "best learned", "classical cost",
                  "learned cost", "classical excess", "learned excess",
                  "learned/classical excess [95 %]", "learned/classical cost [95 %]",
                  "learned - classical [95 %]", "P(learned < classical) [95 %]",
                  "P(learned < classical on a seed) [95 %]",
                  "learned trained on it"]  # fmt: skip


def verdict_cells(r: dict, ranges: dict) -> list[str]:
    """One verdict row as the table's cells (:data:`VERDICT_HEADER`)."""
    inside = (ranges.get(r["best_learned"]) or {}).get("inside")
    runs = f" (x{r['learned_runs']} runs)" if (r["learned_runs"] or 1) > 1 else ""
    no_bound = "no bound" if r["classical_cost"] is not None else "n/a"
    return [
        r["scenario"],
        r["best_classical"] or "none scored",
        (r["best_learned"] or "none scored") + runs,
        value_ci(r["classical_cost"], r["classical_cost_ci95"]),
        value_ci(r["learned_cost"], r["learned_cost_ci95"]),
        value_ci(r["classical_excess"], r["classical_excess_ci95"])
        if r["classical_excess"] is not None else no_bound,
        value_ci(r["learned_excess"], r["learned_excess_ci95"])
        if r["learned_excess"] is not None else no_bound,
        value_ci(r["excess_ratio"], r["excess_ratio_ci95"])
        if r["excess_ratio"] is not None else no_bound,
        value_ci(r["ratio"], r["ratio_ci95"]),
        value_ci(r["difference"], r["difference_ci95"], sign=True),
        _poi_text(r),
        poi_text(r["poi_seed_paired"], r["poi_seed_paired_ci95"]),
        "n/a" if inside is None else "inside" if r["scenario"] in inside else "outside",
    ]  # fmt: skip


def seeds_note(rows: list[dict]) -> str:
    """Which seeds picked the best agents and which gave the figures."""
    if not rows:
        return ""
    r = rows[0]
    if r["selected_on_reported"]:
        return (f"Best agents picked and reported on the same seed ({_seeds(r['reported_seeds'])}): "
                "one seed cannot be split, so the figures carry the selection's luck.")  # fmt: skip
    return (f"Best agents picked on seeds {_seeds(r['selection_seeds'])} (selection), figures "
            f"on seeds {_seeds(r['reported_seeds'])} (reported).")  # fmt: skip


def _verdict_table(rows: list[dict], ranges: dict, table: Callable, terminal: bool) -> list[str]:
    lines = [verdict_cells(r, ranges) for r in rows]
    picked = "; ".join(
        f"{r['scenario']}: {r['best_classical']} {_f(r['classical_cost_selection'])}, "
        f"{r['best_learned']} {_f(r['learned_cost_selection'])}"
        for r in rows if r["best_classical"] and r["best_learned"]
    )  # fmt: skip
    reduces = {r["poi_reduces_to"] for r in rows if r["poi_reduces_to"]}
    head = "Verdict:" if terminal else "## Verdict"
    notes = [seeds_note(rows) + f" Selection costs: {picked}.",
             RATIO + "; " + DIRECTION + "; " + SEED_PAIRED + "."]  # fmt: skip
    if reduces:
        notes.append("Here P(learned < classical) is " + "; ".join(sorted(reduces)) + ".")
    return [head, "", table(VERDICT_HEADER, lines), "", *(n for n in notes)]


#: Your agents' table's columns.
YOURS_HEADER = ["scenario", "your agent", "cost [95 %]", "excess [95 %]", "against",
                "yours - other [95 %]", "yours/other cost [95 %]",
                "P(yours < other) [95 %]", "P(yours < other on a seed) [95 %]"]  # fmt: skip


def yours_lines(rows: list[dict]) -> list[list[str]]:
    """Your agents' head-to-head lines: against the best classical and the best learned."""
    out = []
    for r in rows:
        for y in r.get("yours") or []:
            for key, label in (("vs_classical", "best classical"), ("vs_learned", "best learned")):
                h = y[key]
                if h is None:
                    continue
                out.append([r["scenario"], y["agent"], value_ci(h["x"], h["x_ci95"]),
                            value_ci(h.get("x_excess"), h.get("x_excess_ci95"))
                            if h.get("x_excess") is not None else "no bound",
                            f"{label}: {h['against']}",
                            value_ci(h["difference"], h["difference_ci95"], sign=True),
                            value_ci(h["ratio"], h["ratio_ci95"]),
                            poi_text(h["poi"], h["poi_ci95"], "yours", "other"),
                            poi_text(h["poi_seed_paired"], h["poi_seed_paired_ci95"], "yours",
                                     "other")])  # fmt: skip
    return out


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


#: ``verdict.csv``'s columns; an interval ``X_ci95`` is written as ``X_ci95_lo``, ``X_ci95_hi``.
CSV_KEYS = ("scenario", "best_classical", "best_learned", "classical_cost_selection",
            "learned_cost_selection", "classical_cost", "classical_cost_ci95", "learned_cost",
            "learned_cost_ci95", "learned_runs", "classical_excess", "classical_excess_ci95",
            "learned_excess", "learned_excess_ci95", "excess_ratio", "excess_ratio_ci95",
            "ratio", "ratio_ci95", "difference", "difference_ci95", "poi", "poi_ci95",
            "poi_reduces_to", "poi_seed_paired", "poi_seed_paired_ci95", "paired_seeds", "your_cost", "your_cost_ci95", "your_excess",
            "your_excess_ci95")  # fmt: skip


def verdict_csv(board: Any) -> str:
    """``verdict.csv``: one line per scenario (best classical against best learned, with
    ``agent`` empty) and one per your agent and opponent (``agent`` yours, ``best_classical``
    or ``best_learned`` the opponent and its cost, ``your_cost``, and ``ratio``,
    ``difference`` and ``poi`` of yours against it); intervals as ``_lo``/``_hi`` columns."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["agent"]
    for k in CSV_KEYS:
        head += [f"{k}_lo", f"{k}_hi"] if k.endswith("_ci95") else [k]
    w.writerow(head)

    def cell(v: Any) -> Any:
        return "" if v is None else repr(v) if isinstance(v, float) else v

    def line(agent: str, vals: dict) -> None:
        out = [agent]
        for k in CSV_KEYS:
            if k.endswith("_ci95"):
                ci = vals.get(k) or [None, None]
                out += [cell(ci[0]), cell(ci[1])]
            else:
                out.append(cell(vals.get(k)))
        w.writerow(out)

    for r in verdict_rows(board):
        line("", r)
        for y in r.get("yours") or []:
            for key, opp in (("vs_classical", "best_classical"), ("vs_learned", "best_learned")):
                h = y[key]
                if h is None:
                    continue
                cost = "classical_cost" if opp == "best_classical" else "learned_cost"
                mine = {"scenario": r["scenario"], opp: h["against"], cost: h["y"],
                        f"{cost}_ci95": h["y_ci95"], "your_cost": h["x"],
                        "your_cost_ci95": h["x_ci95"], "your_excess": h.get("x_excess"),
                        "your_excess_ci95": h.get("x_excess_ci95"), "ratio": h["ratio"],
                        "ratio_ci95": h["ratio_ci95"], "difference": h["difference"],
                        "difference_ci95": h["difference_ci95"], "poi": h["poi"],
                        "poi_ci95": h["poi_ci95"], "poi_reduces_to": h["poi_reduces_to"],
                        "poi_seed_paired": h["poi_seed_paired"],
                        "poi_seed_paired_ci95": h["poi_seed_paired_ci95"],
                        "paired_seeds": h["seeds"]}  # fmt: skip
                line(y["agent"], mine)
    return buf.getvalue()
