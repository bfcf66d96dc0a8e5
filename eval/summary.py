"""A leaderboard in small: the terminal's summary, a short ``repr`` and flat records.

``rov-leaderboard`` prints :func:`compact_lines` (one row per agent, one column per
scenario, the task cost; never wider than the terminal width asked for, 120 columns by
default: scenario columns that do not fit go into a further block) and writes the wide
per-scenario tables only into its output folder. The Python API's
:class:`~rov_gym.eval.runner.Leaderboard` shows :func:`board_repr` as its ``repr`` and
exports its tables with :func:`to_records` (plain dicts) and :func:`to_dataframe`
(pandas, imported only then).
"""

from __future__ import annotations

import math
from typing import Any

from rov_gym.metrics import METRICS

#: The widest line :func:`compact_lines` prints.
WIDTH = 120


def _cost(board: Any, s: Any) -> float:
    """The ranking figure of a row: its mean task cost, or a family's IQM over its runs."""
    fam = board.family(s.agent, s.scenario)
    return fam["iqm"]["cost"] if fam is not None else s.means["cost"]


def _num(x: float | None) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:.0f}" if abs(x) >= 100 else f"{x:#.3g}"  # 0.200, 1.14, 12.0, 123


def _seeds_text(seeds: list[int]) -> str:
    """``0-9`` for consecutive seeds, else the list (as the report writes them)."""
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(str(s) for s in seeds)


def _fit(text: str, width: int) -> str:
    return text if len(text) <= width else text[: width - 3] + "..."


def _label(board: Any, s: Any) -> str:
    fam = board.family(s.agent, s.scenario)
    return s.agent if fam is None else f"{s.agent} x{fam['runs']}"


def cost_grid(board: Any) -> tuple[list[str], list[str], list[list[str]]]:
    """``(scenarios, agent labels, cells)``: every agent's task cost on every scenario (a
    family's IQM; ``*`` marks the lowest of each scenario, ``-`` a cell not scored),
    agents in the ranked order of the first scenario they were scored on."""
    by_cell = {(s.agent, s.scenario): s for s in board.summaries}
    first: dict[str, Any] = {}
    for s in board.summaries:
        first.setdefault(s.agent, s)
    best = {sc.name: board.ranked(sc.name)[0] for sc in board.scenarios if board.ranked(sc.name)}
    names = [sc.name for sc in board.scenarios]
    labels, cells = [], []
    for agent, head in first.items():
        labels.append(_label(board, head))
        row = []
        for name in names:
            s = by_cell.get((agent, name))
            if s is None:
                row.append("-")
            else:
                row.append(_num(_cost(board, s)) + ("*" if best.get(name) is s else " "))
        cells.append(row)
    return names, labels, cells


def compact_lines(board: Any, width: int = WIDTH) -> list[str]:
    """The terminal's summary of a leaderboard, every line at most ``width`` columns: the
    suite and seeds, the task cost of every agent on every scenario (blocks of scenario
    columns when they do not all fit), and one line each for agents not scored and
    failed episodes."""
    names, labels, cells = cost_grid(board)
    n = len(board.seeds)
    lines = [
        _fit(
            f"Task cost (mean over {n} episodes, seeds {_seeds_text(board.seeds)}; a family: "
            "IQM of its runs; lower is better, * lowest per scenario):",
            width,
        )
    ]
    agent_w = min(max([len("agent"), *map(len, labels)]), width // 3)
    col_w = [max(len(name), *(len(r[j]) for r in cells), 4) for j, name in enumerate(names)]
    start = 0 if cells else len(names)
    while start < len(names):
        stop, used = start, agent_w
        while stop < len(names) and (stop == start or used + 2 + col_w[stop] <= width):
            used += 2 + col_w[stop]
            stop += 1
        head = "agent".ljust(agent_w) + "".join(
            "  " + names[j].rjust(col_w[j]) for j in range(start, stop)
        )
        lines += ["", _fit(head, width)]
        for label, row in zip(labels, cells):
            text = _fit(label, agent_w).ljust(agent_w) + "".join(
                "  " + row[j].rjust(col_w[j]) for j in range(start, stop)
            )
            lines.append(_fit(text, width))
        start = stop
    if not cells:
        lines.append("no agent was scored")
    for name, why in board.not_scored.items():
        lines += _wrap(f"not scored: {name}: {why}", width)
    for failure in board.failures:
        lines += _wrap(f"failed: {failure}", width)
    return lines


def _wrap(text: str, width: int) -> list[str]:
    """``text`` in lines of at most ``width`` columns, the later ones indented (a long
    message is kept whole: it may list the accepted parameters or a file and line)."""
    import textwrap

    return textwrap.wrap(text, width, subsequent_indent="    ", break_on_hyphens=False) or [""]


def board_repr(board: Any) -> str:
    """A one-line ``repr``: suite, scenarios, seeds, agents and the best of each scenario."""
    best = []
    for sc in board.scenarios:
        ranked = board.ranked(sc.name)
        if ranked:
            best.append(f"{sc.name}: {ranked[0].agent} {_num(_cost(board, ranked[0]))}")
    scenarios = [sc.name for sc in board.scenarios]
    extra = ""
    if board.not_scored:
        extra += f", not_scored={sorted(board.not_scored)}"
    if board.failures:
        extra += f", failures={len(board.failures)}"
    return (
        f"Leaderboard(suite={board.suite!r}, scenarios={scenarios}, "
        f"seeds={len(board.seeds)}, agents={list(board.agents)}, "
        f"best={{{'; '.join(best)}}}{extra})"
    )


def to_records(board: Any) -> list[dict[str, Any]]:
    """One flat dict per scored (agent, scenario), in the ranked order: ``agent``,
    ``scenario``, ``rank`` (1 = lowest task cost), ``episodes``, ``early_terminations``,
    every metric's mean with its 95 % interval as ``<metric>_ci95_low`` and
    ``_high`` (None where there is none; units: :data:`rov_gym.metrics.UNITS`), and for a
    family ``runs`` and ``cost_iqm`` (None for a single agent)."""
    records = []
    for sc in board.scenarios:
        for rank, s in enumerate(board.ranked(sc.name), start=1):
            fam = board.family(s.agent, s.scenario)
            rec: dict[str, Any] = {
                "agent": s.agent,
                "scenario": s.scenario,
                "rank": rank,
                "episodes": s.episodes,
                "early_terminations": s.early_terminations,
            }
            for m in METRICS:
                ci = s.ci95.get(m)
                rec[m] = s.means[m]
                rec[f"{m}_ci95_low"] = None if ci is None else ci[0]
                rec[f"{m}_ci95_high"] = None if ci is None else ci[1]
            rec["runs"] = None if fam is None else fam["runs"]
            rec["cost_iqm"] = None if fam is None else fam["iqm"]["cost"]
            records.append(rec)
    return records


def to_dataframe(board: Any) -> Any:
    """:func:`to_records` as a ``pandas.DataFrame`` (pandas is imported only here)."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError(
            "Leaderboard.to_dataframe() needs pandas (pip install pandas, or 'rov-gym[all]'); "
            "Leaderboard.to_records() gives the same rows as plain dicts"
        ) from None
    return pd.DataFrame.from_records(to_records(board))
