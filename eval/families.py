"""The family figures beside the ranking: an agent trained with several seeds, run by run.

A family (one agent per training seed, :mod:`rov_gym.eval.specs`) is ranked by the IQM
over its runs; beside it the tables and the JSON rows give its mean over runs, its worst
run and, where ``--final`` scored them, the ``final/`` agents' figures beside ``best/``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def _f(x: float | None, digits: int = 3) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.{digits}g}"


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
