"""Leaderboard output: the data files (JSON, CSV), the plots and videos, written atomically.

Every file goes to a temporary file in the destination folder first and is then
moved over the old one with :func:`os.replace`, so that a crash or Ctrl-C
leaves either the previous file or the new one, never a half-written one. The
numbers are rounded and formatted the same way every time, so that a rerun
with the same arguments gives byte-identical files except for the timing
columns (``step_us``), which are wall-clock measurements.

The terminal and Markdown tables are :mod:`rov_gym.eval.tables` (their names, such as
:func:`render_markdown` and :func:`markdown_table`, are importable from here too); the
page is :mod:`rov_gym.eval.html`.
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
from rov_gym.eval.families import row_extras
from rov_gym.eval.runner import Leaderboard
from rov_gym.eval.tables import (  # noqa: F401  (the tables' public names, importable from here)
    COLUMNS,
    EXCESS,
    INTERVALS,
    MAX_ITEM_CHARS,
    RANKING,
    TIMING_WIDTH,
    _optimal_on,
    cost_summary_table,
    excess_summary_table,
    fmt,
    fmt_ci,
    markdown_table,
    md_cell,
    md_item,
    optimal_cell,
    paper_table,
    render_markdown,
    scenario_table,
)
from rov_gym.eval.verdict import seeds_text, verdict_csv, verdict_document  # noqa: F401
from rov_gym.metrics import METRICS, TIMING_METRICS, UNITS, Summary

#: Output formats ``--format`` takes.
FORMATS = ("md", "csv", "json", "plots")
#: Significant digits kept in JSON and CSV.
DIGITS = 10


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
            row |= row_extras(board, s)  # worst_run, cost_mean, final (rov_gym.eval.families)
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
