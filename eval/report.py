"""Leaderboard output: the terminal and Markdown tables, CSV, JSON and plots, written atomically.

Every file goes to a temporary file in the destination folder first and is then
moved over the old one with :func:`os.replace`, so that a crash or Ctrl-C
leaves either the previous file or the new one, never a half-written one. The
numbers are rounded and formatted the same way every time, so that a rerun
with the same arguments gives byte-identical files except for the timing
columns (``step_us``), which are wall-clock measurements.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
from pathlib import Path
from typing import IO, Any

from rov_gym.atomic import atomic_write, atomic_write_text
from rov_gym.errors import one_line
from rov_gym.eval.runner import Leaderboard
from rov_gym.eval.verdict import (
    row_extras,
    seeds_text,
    verdict_csv,
    verdict_document,
    verdict_markdown,
)
from rov_gym.metrics import METRICS, TIMING_METRICS, UNITS, Summary
from rov_gym.scenarios import PAPER_CONTROLLER_NAMES

#: Output formats ``--format`` takes.
FORMATS = ("md", "csv", "json", "plots")
#: Significant digits kept in JSON and CSV.
DIGITS = 10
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
def _round(x: Any) -> Any:
    """``x`` rounded to :data:`DIGITS` significant digits; non-finite floats become None."""
    if isinstance(x, bool) or x is None:
        return x
    if isinstance(x, int):
        return x
    if isinstance(x, float):
        if not math.isfinite(x):
            return None
        return float(f"{x:.{DIGITS}g}")
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_round(v) for v in x]
    return x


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


# ---------------------------------------------------------------------- data files
def json_document(board: Leaderboard, provenance: dict | None = None) -> dict:
    """The JSON document: suite, seeds, scenarios and one row per agent and scenario.

    A row holds each metric's mean and interval, every episode's figures (``per_episode``)
    and, for a family, ``runs``, ``<metric>_iqm``, ``<metric>_iqm_ci95`` and ``per_run``.
    ``provenance`` (the command's, see :func:`provenance`) goes under ``run``, which like
    the timing keys is left out when two runs are compared.
    """
    rows = []
    for sc in board.scenarios:
        for rank, s in enumerate(board.ranked(sc.name), start=1):
            row = s.row()
            row["rank"] = rank
            row["per_episode"] = [e.as_dict() for e in s.per_episode]
            row["provenance"] = dict(board.agent_info.get(s.agent, {}))
            fam = board.family(s.agent, s.scenario)
            if fam is not None:
                row["runs"] = fam["runs"]
                for m in METRICS:
                    row[f"{m}_iqm"] = fam["iqm"][m]
                    ci = fam["iqm_ci95"][m]
                    row[f"{m}_iqm_ci95"] = None if ci is None else list(ci)
                row["per_run"] = fam["per_run"]
            row |= row_extras(board, s)  # worst_run, cost_mean, final (rov_gym.eval.verdict)
            row |= _excess_keys(board, s)
            rows.append(row)
    return _round(
        {
            "env": "PoseiBoT-Depth-v0",
            "suite": board.suite,
            "seeds": list(board.seeds),
            "ranking": RANKING,
            "intervals": INTERVALS,
            "units": dict(UNITS),
            "timing_keys": [
                k for m in TIMING_METRICS for k in (m, f"{m}_ci95", f"{m}_iqm", f"{m}_iqm_ci95")
            ],
            "volatile_keys": ["run", "timing_keys"],
            "scenarios": [
                {
                    "name": sc.name,
                    "version": sc.version,
                    "kwargs_hash": sc.kwargs_hash,
                    "description": sc.description,
                    "env_kwargs": sc.env_kwargs,
                    "paper_tables": sc.paper_tables or None,
                    "paper_figures": sc.paper_figures,
                }
                for sc in board.scenarios
            ],
            "rows": rows,
            "optimal": optimal_document(board),
            "verdict": verdict_document(board),
            "aggregates": _aggregates(board),
            "agents": {name: dict(info) for name, info in board.agent_info.items()},
            "not_scored": dict(board.not_scored),
            "failures": list(board.failures),
            "run": dict(provenance or {}),
        }
    )


def _excess_keys(board: Leaderboard, s: Summary) -> dict:
    from rov_gym.eval.verdict import row_excess

    if not _optimal_on(board):
        return {}
    ex = row_excess(board, s)
    return ex if ex is not None else {"excess": None, "excess_ci95": None, "excess_seeds": 0}


def optimal_document(board: Leaderboard) -> dict:
    """The JSON ``optimal``: the ``mode`` (``--optimal``), what the bound is, and per
    scenario its reference row (:func:`rov_gym.eval.optimal_ref.summary`: ``status``,
    ``cost``, ``cost_ci95``, ``text`` and every seed's record). Never ranked."""
    from rov_gym.eval.optimal_ref import mode, summary

    return {"mode": mode(board), "what": EXCESS,
            "scenarios": {sc.name: summary(board, sc.name) for sc in board.scenarios}}  # fmt: skip


def _aggregates(board: Leaderboard) -> dict:
    from rov_gym.eval.aggregates import aggregates

    return aggregates(board)


def provenance(argv: list[str] | None = None, wall_s: float | None = None) -> dict:
    """What made a result: rov-gym's version, the git commit of its source (when it runs
    from a checkout), the time, the command line and the wall time."""
    import subprocess
    import time as _time

    import rov_gym

    commit = None
    root = Path(rov_gym.__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=False)  # fmt: skip
        if out.returncode == 0:
            commit = out.stdout.strip()
            dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                    "--untracked-files=no"], capture_output=True, text=True,
                                   timeout=5, check=False)  # fmt: skip
            if dirty.stdout.strip():
                commit += "+modified"
    except (OSError, subprocess.SubprocessError):
        pass
    return {
        "rov_gym": rov_gym.__version__,
        "commit": commit,
        "created": _time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "command": list(sys.argv if argv is None else argv),
        "wall_s": wall_s,
    }


def csv_text(board: Leaderboard) -> str:
    """One CSV line per agent and scenario: each metric's mean and its interval bounds.

    Headers carry the unit in brackets (``mse_z [m^2]``); ``saturation`` is a fraction of
    the steps (the Markdown table shows it in percent). Each scenario's first line is the
    oracle bound's reference row (``agent`` ``optimal``, ``rank`` ``reference``, its task
    cost, ``episodes`` the seeds solved, ``optimal_status`` what it is, never blank); every
    agent's line has its ``excess`` over it [interval] on ``excess_seeds`` seeds.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    keys = ["scenario", "scenario_version", "rank", "agent", "episodes", "early_terminations"]
    head = list(keys)
    for m in METRICS:
        u = f" [{UNITS[m]}]"
        head += [m + u, f"{m}_ci95_lo{u}", f"{m}_ci95_hi{u}"]
    head += ["excess [1]", "excess_ci95_lo [1]", "excess_ci95_hi [1]", "excess_seeds",
             "optimal_status"]  # fmt: skip
    w.writerow(head)
    doc = json_document(board)

    def write(line: list) -> None:
        w.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in line])

    for sc in doc["scenarios"]:
        ref = doc["optimal"]["scenarios"][sc["name"]]
        ci = ref["cost_ci95"] or ["", ""]
        line = [sc["name"], sc["version"], "reference", "optimal", ref["seeds_solved"], ""]
        for m in METRICS:
            line += [ref["cost"], *ci] if m == "cost" else ["", "", ""]
        write(line + ["", "", "", "", ref["status"] + (f": {ref['text']}" if ref["text"] else "")])
        for row in (r for r in doc["rows"] if r["scenario"] == sc["name"]):
            line = [row[k] for k in keys]
            for m in METRICS:
                ci = row[f"{m}_ci95"]
                line += [row[m], *(ci if ci is not None else ["", ""])]
            ex = row.get("excess_ci95") or ["", ""]
            write(line + [row.get("excess"), *ex, row.get("excess_seeds"), ""])
    return buf.getvalue()


def write_json(path: str | os.PathLike, board: Leaderboard, provenance: dict | None = None) -> None:
    """``leaderboard.json``, atomically."""
    doc = json_document(board, provenance)

    def dump(f: IO) -> None:
        json.dump(doc, f, indent=2, ensure_ascii=False, allow_nan=False)
        f.write("\n")

    atomic_write(path, dump)


def write_outputs(
    board: Leaderboard,
    out_dir: str | os.PathLike,
    formats: tuple = FORMATS,
    provenance: dict | None = None,
) -> list[Path]:
    """Write the chosen formats into ``out_dir``; returns the files written.

    ``rov-leaderboard`` passes the temporary sibling of its ``--out`` folder
    (:func:`rov_gym.outputs.staged_output`), which then replaces the folder whole.
    """
    out = Path(out_dir)
    written = []
    if "md" in formats:
        atomic_write_text(out / "leaderboard.md", render_markdown(board))
        written.append(out / "leaderboard.md")
    if "csv" in formats:
        atomic_write_text(out / "leaderboard.csv", csv_text(board))
        atomic_write_text(out / "verdict.csv", verdict_csv(board))
        written += [out / "leaderboard.csv", out / "verdict.csv"]
    if "json" in formats:
        write_json(out / "leaderboard.json", board, provenance)
        written.append(out / "leaderboard.json")
    if "plots" in formats:
        try:
            written += write_plots(board, out)
            from rov_gym.eval.profile import write_profile

            profile = write_profile(board, out / "performance_profile.png")
            written += [profile] if profile is not None else []
            from rov_gym.eval.profile import write_normalized_profile

            normalized = write_normalized_profile(board, out / "performance_profile_normalized.png")
            written += [normalized] if normalized is not None else []
        except ImportError as e:  # matplotlib is the plot extra; the tables are written
            print(f"rov-leaderboard: no plots: {e} (pip install 'rov-gym[plot]')", file=sys.stderr)
    return written


# ---------------------------------------------------------------------------- plots
def write_plots(board: Leaderboard, out_dir: str | os.PathLike) -> list[Path]:
    """The PNG plots of every scenario (:func:`rov_gym.eval.plots.write_plots`)."""
    from rov_gym.eval.plots import write_plots as _write_plots

    return _write_plots(board, out_dir)


# ---------------------------------------------------------------------------- videos
def write_videos(board: Leaderboard, out_dir: str | os.PathLike, stride: int = 2) -> list[Path]:
    """Per scenario: a GIF of each agent's first-seed episode and one side-by-side GIF.

    Drawn by :mod:`rov_gym.eval.video` from the snapshots the run collected
    (``run_leaderboard(..., video=True)``), every ``stride``-th step, in real time.
    The side-by-side clip holds the best-ranked agents, as many as it has colours for.
    """
    from rov_gym.eval.filenames import unique_names
    from rov_gym.eval.video import AGENT_COLORS, write_episode_video, write_side_by_side

    out = Path(out_dir)
    written = []
    for sc in board.scenarios:
        recorded = {
            s.agent: board.snapshots[(s.agent, sc.name)][::stride]
            for s in board.ranked(sc.name)
            if (s.agent, sc.name) in board.snapshots
        }
        if not recorded:
            continue
        fps = 1.0 / (next(iter(recorded.values()))[0].control_period * stride)
        (out / sc.name).mkdir(parents=True, exist_ok=True)
        stems = unique_names([*recorded, "side_by_side"])  # (a name never takes its file)
        for agent, snaps in recorded.items():
            path = out / sc.name / f"{stems[agent]}.gif"
            written.append(write_episode_video(snaps, path, fps, label=f"{agent} - {sc.label}"))
        best = dict(list(recorded.items())[: len(AGENT_COLORS)])
        written.append(write_side_by_side(best, out / sc.name / "side_by_side.gif", fps))
    return [Path(p) for p in written]
