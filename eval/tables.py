"""The leaderboard's tables: the terminal and Markdown text, every number formatted one way.

:func:`render_markdown` is ``leaderboard.md`` and what the terminal shows: the task cost
and the excess over the oracle bound of every agent on every scenario, the aggregates,
each scenario's ranked table with every metric and its 95 % interval, the paper's figures
beside ours, the verdict (:mod:`rov_gym.eval.verdict`) and what was not scored. The
numbers are rounded and formatted the same way every time, so that a rerun with the same
arguments gives byte-identical text except for the timing columns (``step_us``), whose
width is fixed (:data:`TIMING_WIDTH`) so that the clock changes no other byte.
"""

from __future__ import annotations

import math
from typing import Any

from rov_gym.errors import one_line
from rov_gym.eval.runner import Leaderboard
from rov_gym.eval.verdict import seeds_text, verdict_markdown
from rov_gym.metrics import TIMING_METRICS, Summary
from rov_gym.scenarios import PAPER_CONTROLLER_NAMES

#: Width of a timing column in the tables, fixed so that the clock changes no other byte.
TIMING_WIDTH = 19

#: (metric, column title) of the tables, in order.
COLUMNS = (
    ("cost", "task cost"),
    ("mse_z", "MSE z (m²)"),
    ("mse_pitch", "MSE pitch (deg²)"),
    ("rms_t3", "RMS T3 (N)"),
    ("rms_t4", "RMS T4 (N)"),
    ("max_abs_ez", "max abs e_z (m)"),
    ("saturation", "saturated"),
    ("step_us", "step (µs)"),
    ("step_us_p99", "step p99 (µs)"),
)
_PAPER_TITLES = {
    "mse_z": "MSE z (m²)",
    "mse_pitch": "MSE pitch (deg²)",
    "rms_t3": "RMS T3 (N)",
    "rms_t4": "RMS T4 (N)",
    "rms_trim": "RMS T3-T4 about trim (N)",
}
RANKING = (
    "ranked by task cost: the mean per-step cost the reward is built from, "
    "depth_weight e_z² + pitch_weight θ² (deg) + thrust_weight ΣT² (N), "
    "early terminations charged as the env charges them"
)
INTERVALS = (
    "Each cell is the mean over seeds [95 % bootstrap interval of the mean]; a family row "
    "(an agent trained with several seeds, 'xN runs') shows the interquartile mean over its "
    "training runs [95 % stratified-bootstrap interval] (Agarwal et al., NeurIPS 2021), "
    "each run scored on every seed, and is ranked by that IQM"
)

EXCESS = (
    "excess over optimal: an agent's task cost minus the oracle bound's (optimal: whole-"
    "episode optimal control on the exact plant, knowing the future reference and the "
    "seed's realisation; no causal controller beats it) on the same seeds, with the same "
    "interval as the cost"
)


# ---------------------------------------------------------------------------- numbers
def fmt(x: float | None, digits: int = 4) -> str:
    """A number with ``digits`` significant digits (a number of more integer digits is
    printed whole, ``1194``, not ``1.19e+03``), or ``n/a``."""
    if x is None or not math.isfinite(x):
        return "n/a"
    if abs(x) >= 10**digits and abs(x) < 1e15:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def fmt_ci(mean: float, ci: tuple[float, float] | None, percent: bool = False) -> str:
    """``mean [lo, hi]``: the value with its interval (bounds to 3 digits)."""
    scale = 100.0 if percent else 1.0
    unit = " %" if percent else ""
    if ci is None:
        return fmt(mean * scale) + unit
    return f"{fmt(mean * scale)} [{fmt(ci[0] * scale, 3)}, {fmt(ci[1] * scale, 3)}]{unit}"


def _cell(board: Leaderboard, s: Summary, metric: str) -> str:
    fam = board.family(s.agent, s.scenario)
    if fam is not None:
        return fmt_ci(fam["iqm"][metric], fam["iqm_ci95"][metric], percent=metric == "saturation")
    return fmt_ci(s.means[metric], s.ci95[metric], percent=metric == "saturation")


def _agent_label(board: Leaderboard, s: Summary) -> str:
    fam = board.family(s.agent, s.scenario)
    return s.agent if fam is None else f"{s.agent} x{fam['runs']} runs"


# ---------------------------------------------------------------------------- tables
#: The longest text a Markdown list item quotes (an agent's refusal, an episode's error).
MAX_ITEM_CHARS = 500


def md_cell(text: Any) -> str:
    """``text`` as one Markdown table cell: on one line, its ``|`` escaped (``\\|``), so that
    no name or message can end the cell and move the others."""
    return one_line(str(text)).replace("|", "\\|")


def md_item(text: Any, limit: int = MAX_ITEM_CHARS) -> str:
    """``text`` as the text of one Markdown list item: one line, at most ``limit``
    characters."""
    line = one_line(str(text))
    return line if len(line) <= limit else line[: limit - 3] + "..."


def markdown_table(header: list[str], rows: list[list[str]], fixed: dict | None = None) -> str:
    """A Markdown table padded so that it also reads as a plain-text table; every cell
    goes through :func:`md_cell`.

    ``fixed`` maps column indices to a width that does not depend on the cells (for
    timing columns, so that the other columns' bytes do not change with the clock).
    """
    fixed = fixed or {}
    header = [md_cell(h) for h in header]
    rows = [[md_cell(c) for c in r] for r in rows]
    widths = []
    for i, h in enumerate(header):
        cells = [len(r[i]) for r in rows]
        widths.append(max([len(h), fixed[i]] if i in fixed else [len(h), *cells]))

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(header), sep, *(line(r) for r in rows)])


def _optimal_on(board: Leaderboard) -> bool:
    from rov_gym.eval.optimal_ref import mode

    return mode(board) != "off"


def _excess_cell(board: Leaderboard, s: Summary) -> str:
    from rov_gym.eval.verdict import row_excess

    ex = row_excess(board, s)
    if ex is None:
        return "no bound"
    text = fmt_ci(ex["excess"], None if ex["excess_ci95"] is None else tuple(ex["excess_ci95"]))
    return (
        text if ex["excess_seeds"] == len(board.seeds) else f"{text} ({ex['excess_seeds']} seeds)"
    )


def optimal_cell(board: Leaderboard, scenario: str) -> str:
    """The reference row's task-cost cell: the bound's mean [95 %] over the seeds, or what
    stands in its place (``not shipped ...``, ``failed on seed k: reason``)."""
    from rov_gym.eval.optimal_ref import summary

    ref = summary(board, scenario)
    if ref["cost"] is None:
        return ref["text"]
    ci = None if ref["cost_ci95"] is None else tuple(ref["cost_ci95"])
    return fmt_ci(ref["cost"], ci) + (f" ({ref['text']})" if ref["text"] else "")


def scenario_table(board: Leaderboard, scenario: str) -> str:
    """The ranked table of one scenario: every metric with its 95 % interval, each agent's
    excess over the oracle bound beside its task cost, and the bound's reference row
    (``optimal``, not ranked) first."""
    excess = _optimal_on(board)
    titles = [title for _, title in COLUMNS]
    if excess:
        titles.insert(1, "excess over optimal")
    header = ["rank", "agent", *titles, "early"]
    rows = []
    if excess:
        ref = ["ref", "optimal", optimal_cell(board, scenario)] + ["-"] * (len(header) - 3)
        rows.append(ref)
    for rank, s in enumerate(board.ranked(scenario), start=1):
        cells = [_cell(board, s, m) for m, _ in COLUMNS]
        if excess:
            cells.insert(1, _excess_cell(board, s))
        rows.append([str(rank), _agent_label(board, s), *cells,
                     f"{s.early_terminations}/{s.episodes}"])  # fmt: skip
    off = 3 if excess else 2
    timing = {i + off: TIMING_WIDTH for i, (m, _) in enumerate(COLUMNS) if m in TIMING_METRICS}
    return markdown_table(header, rows, fixed=timing)


def _agents_in_order(board: Leaderboard) -> dict:
    first = {}  # each agent's first summary, in the summaries' (ranked) order
    for s in board.summaries:
        first.setdefault(s.agent, s)
    return first


def cost_summary_table(board: Leaderboard) -> str:
    """Task cost of every agent on every scenario in one table (a family's IQM over its runs),
    with its 95 % interval; the lowest cost of each scenario in bold; the bound's reference
    row (``optimal``) first. Agents in the ranked order of the first scenario they were
    scored on."""
    by_cell = {(s.agent, s.scenario): s for s in board.summaries}
    # ranked() lists a scenario's rows by the ranking cost (a family by its IQM)
    best = {sc.name: board.ranked(sc.name)[0] for sc in board.scenarios if board.ranked(sc.name)}
    rows = []
    if _optimal_on(board):
        rows.append(
            ["optimal (reference)", *(optimal_cell(board, sc.name) for sc in board.scenarios)]
        )
    for agent, head in _agents_in_order(board).items():
        cells = []
        for sc in board.scenarios:
            s = by_cell.get((agent, sc.name))
            cell = "" if s is None else _cell(board, s, "cost")
            cells.append(f"**{cell}**" if s is not None and best.get(sc.name) is s else cell)
        rows.append([_agent_label(board, head), *cells])
    return markdown_table(["task cost", *(f"`{sc.name}`" for sc in board.scenarios)], rows)


def excess_summary_table(board: Leaderboard) -> str | None:
    """Every agent's excess over the oracle bound on every scenario [95 %] (a family's IQM
    over its runs), the lowest of each scenario in bold; None when no scenario has a bound."""
    from rov_gym.eval.optimal_ref import bound_costs

    if not _optimal_on(board) or not any(bound_costs(board, sc.name) for sc in board.scenarios):
        return None
    from rov_gym.eval.verdict import row_excess

    by_cell = {(s.agent, s.scenario): s for s in board.summaries}
    ex = {k: row_excess(board, s) for k, s in by_cell.items()}
    best = {}
    for (agent, sc), e in ex.items():
        if e is not None and (sc not in best or e["excess"] < ex[(best[sc], sc)]["excess"]):
            best[sc] = agent
    rows = []
    for agent, head in _agents_in_order(board).items():
        cells = []
        for sc in board.scenarios:
            s = by_cell.get((agent, sc.name))
            cell = "not scored" if s is None else _excess_cell(board, s)
            cells.append(f"**{cell}**" if best.get(sc.name) == agent else cell)
        rows.append([_agent_label(board, head), *cells])
    return markdown_table(
        ["excess over optimal", *(f"`{sc.name}`" for sc in board.scenarios)], rows
    )


def paper_table(board: Leaderboard, scenario: Any) -> str | None:
    """Our figures beside the paper's (Tables II-III or IV-V), or None without paper figures."""
    figures = scenario.paper_figures
    if not figures:
        return None
    ours = {s.agent: s for s in board.ranked(scenario.name)}
    metrics = [m for m in _PAPER_TITLES if any(m in f for f in figures.values())]
    header = ["controller"]
    for m in metrics:
        header += [f"{_PAPER_TITLES[m]} ours", "paper"]
    rows = []
    for agent, fig in figures.items():
        row = [f"{PAPER_CONTROLLER_NAMES.get(agent, agent)} ({agent})"]
        for m in metrics:
            row.append(_cell(board, ours[agent], m) if agent in ours else "not scored")
            row.append(fmt(fig.get(m)))
        rows.append(row)
    text = markdown_table(header, rows)
    if "pd" in figures and "mpc-pd" in figures:
        parts = []
        for m in metrics:
            paper = _change(figures["pd"].get(m), figures["mpc-pd"].get(m))
            our = None
            if "pd" in ours and "mpc-pd" in ours:
                our = _change(ours["pd"].means[m], ours["mpc-pd"].means[m])
            parts.append(f"{_PAPER_TITLES[m]}: ours {_pct(our)}, paper {_pct(paper)}")
        text += "\n\nChange from PD to MPC+PD: " + "; ".join(parts) + "."
    return text


def _change(before: float | None, after: float | None) -> float | None:
    if before is None or after is None or before == 0:
        return None
    return (after - before) / before


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:+.0f} %"


def render_markdown(board: Leaderboard, terminal: bool = False) -> str:
    """The whole leaderboard as Markdown (also what the terminal shows)."""
    names = ", ".join(sc.label for sc in board.scenarios)
    out = [] if terminal else ["# PoseiBoT-Depth-v0 leaderboard", ""]
    out.append(
        f"Suite `{board.suite}`: {names}; seeds {seeds_text(board.seeds)} "
        f"({len(board.seeds)} episodes per agent and scenario). Agents {RANKING}. "
        f"{INTERVALS}."
    )
    if not terminal and len(board.scenarios) > 1:
        out += ["", "## Task cost by scenario", "", cost_summary_table(board)]
        excess = excess_summary_table(board)
        if excess is not None:
            out += ["", "## Excess over the oracle bound by scenario", "", EXCESS + ".", "",
                    excess]  # fmt: skip
    if not terminal:
        from rov_gym.eval.aggregates import aggregates_markdown

        agg = aggregates_markdown(board, markdown_table)
        if agg:
            out += ["", "## Aggregates across scenarios", "", agg]
    for sc in board.scenarios:
        out += ["", f"## {sc.label}" if not terminal else f"Scenario {sc.label}", ""]
        if not terminal:
            out += [sc.description, ""]
        out.append(scenario_table(board, sc.name))
        side = paper_table(board, sc)
        if side is not None:
            title = f"Beside the paper ({sc.paper_tables})"
            out += ["", f"### {title}" if not terminal else title + ":", "", side]
    verdict = verdict_markdown(board, markdown_table, terminal)  # rov_gym.eval.verdict
    if verdict:
        out += ["", verdict.rstrip("\n")]
    learned = {n: i for n, i in board.agent_info.items() if i.get("kind") == "dir"}
    if learned:
        out += ["", "Learned agents:" if terminal else "## Learned agents", ""]
        out += [
            "- " + md_item(f"{name}: {info.get('algo') or '?'} from {info.get('path')}, trained "
                           f"on {info.get('trained_on') or 'unrecorded env kwargs'}")
            for name, info in learned.items()
        ]  # fmt: skip
    if board.not_scored:
        out += ["", "Not scored:" if terminal else "## Not scored", ""]
        out += [f"- {md_item(f'{name}: {why}')}" for name, why in board.not_scored.items()]
    if board.failures:
        out += ["", "Failed episodes:" if terminal else "## Failed episodes", ""]
        out += [f"- {md_item(msg)}" for msg in board.failures]
    return "\n".join(out) + "\n"
