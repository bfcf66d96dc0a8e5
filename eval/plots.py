"""The leaderboard's PNG plots: per scenario, the first seed's depth error and the
error-effort plane with the task cost's contours (one colour per agent, :mod:`rov_gym.eval.colors`).

Written atomically, as every output of :mod:`rov_gym.eval.report`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rov_gym.atomic import atomic_write
from rov_gym.eval.runner import Leaderboard
from rov_gym.scenarios import PAPER_CONTROLLER_NAMES

#: The detail window of the depth plot (s), the paper's Fig. 6; drawn only for episodes
#: that reach its end.
DETAIL = (14.0, 34.0)


def _save_figure(fig: Any, path: Path) -> None:
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120), binary=True)


def write_plots(board: Leaderboard, out_dir: str | os.PathLike) -> list[Path]:
    """Per scenario: the depth error from the reference against time on the first seed (the
    paper's Figs. 5 and 6 show the depth itself) and the error-effort plane (depth MSE
    against the RMS of T3 and T4 about the hover trim, with intervals and the task cost's
    contours, :mod:`rov_gym.eval.html`); one colour per agent (:mod:`rov_gym.eval.colors`)."""
    import matplotlib

    matplotlib.use("Agg")
    from rov_gym.eval.colors import agent_colors

    colors = agent_colors(s.agent for sc in board.scenarios for s in board.ranked(sc.name))
    out = Path(out_dir)
    written = []
    for sc in board.scenarios:
        ranked = board.ranked(sc.name)
        traces = [
            (s.agent, board.traces[(s.agent, sc.name)])
            for s in ranked
            if (s.agent, sc.name) in board.traces
        ]
        if traces:
            written.append(_depth_plot(board, sc, traces, colors, out / f"depth_{sc.name}.png"))
        if ranked:
            path = out / f"error_effort_{sc.name}.png"
            written.append(_error_effort_plot(sc, ranked, colors, path))
    return written


def _depth_plot(board: Leaderboard, sc: Any, traces: list, colors: dict, path: Path) -> Path:
    """The depth error of each agent's first-seed ``traces`` against time, with the paper's
    Fig. 6 window as a second panel where the episodes reach it; written to ``path``."""
    import matplotlib.pyplot as plt

    end = max(max(tr.time) for _, tr in traces if tr.time)
    detail = end >= DETAIL[1]  # the paper's Fig. 6 window, only where it fits
    if detail:
        fig, (full, zoom) = plt.subplots(2, 1, figsize=(8, 7))
        axes = (full, zoom)
    else:
        fig, full = plt.subplots(1, 1, figsize=(8, 4))
        axes = (full,)
    for ax in axes:
        ax.axhline(0.0, color="k", ls="--", lw=1.0, label="reference")
        for agent, tr in reversed(traces):  # the best drawn last, on top
            err = [z - r for z, r in zip(tr.depth, tr.depth_ref)]
            ax.plot(tr.time, err, lw=1.0, label=agent, color=colors[agent])
        ax.set_xlabel("time (s)")
        ax.set_ylabel("depth error z - z_ref (m, + deeper)")
        ax.grid(alpha=0.3)
    if detail:
        zoom.set_xlim(*DETAIL)
        _zoom_ylim(zoom, traces, *DETAIL)
        zoom.set_title("detail, 14 s <= t <= 34 s (as the paper's Fig. 6)")
    full.set_title(f"{sc.label}: depth error from the reference, seed {board.seeds[0]}")
    handles, labels = full.get_legend_handles_labels()
    full.legend(handles[::-1], labels[::-1], fontsize=8, ncol=2)
    fig.tight_layout()
    _save_figure(fig, path)
    plt.close(fig)
    return path


def _error_effort_plot(sc: Any, ranked: list, colors: dict, path: Path) -> Path:
    """The ``ranked`` agents in the plane of depth MSE (m²) against the RMS of T3 and T4
    about the hover trim (N), log-log, with 95 % intervals, the paper's figures and the
    task cost's contours; written to ``path``."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    for i, s in enumerate(ranked):
        x, y = s.means["rms_trim"], s.means["mse_z"]
        xe = _err(x, s.ci95["rms_trim"])
        ye = _err(y, s.ci95["mse_z"])
        ax.errorbar([x], [y], xerr=xe, yerr=ye, fmt="o", capsize=3,
                    label=f"{i + 1}. {s.agent}", color=colors[s.agent])  # fmt: skip
        # staggered labels: agents with nearly equal figures stay readable
        ax.annotate(
            f"{i + 1}",
            (x, y),
            textcoords="offset points",
            xytext=(6, 4 - 10 * (i % 3)),
            fontsize=8,
        )
    _paper_points(ax, sc)
    ax.set_xscale("log")
    ax.set_yscale("log")
    _cost_contours(ax, sc, ranked)
    _plain_log_ticks(ax)
    ax.set_xlabel("RMS of T3 and T4 about the hover trim (N)")
    ax.set_ylabel("depth MSE (m²)")
    ax.set_title(f"{sc.label}: error against effort (95 % intervals), ranked")
    ax.legend(fontsize=7, ncol=2, loc="best", title="rank. agent", title_fontsize=7)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    _save_figure(fig, path)
    plt.close(fig)
    return path


def _paper_points(ax: Any, sc: Any) -> None:
    """The paper's figures for the scenario's controllers, as labelled crosses."""
    for agent, fig_vals in (sc.paper_figures or {}).items():
        px = _paper_rms(fig_vals)
        if px is not None and "mse_z" in fig_vals:
            label = f"paper {PAPER_CONTROLLER_NAMES.get(agent, agent)}"
            ax.plot([px], [fig_vals["mse_z"]], "kx", ms=8)
            ax.annotate(
                label,
                (px, fig_vals["mse_z"]),
                textcoords="offset points",
                xytext=(5, -10),
                fontsize=8,
            )


def _plain_log_ticks(ax: Any) -> None:
    """Log axes ticked at 1, 2 and 5 times the powers of ten, labelled as plain numbers."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(plain)
        axis.set_minor_formatter(FuncFormatter(lambda v, _: ""))


def _cost_contours(ax: Any, sc: Any, ranked: list) -> None:
    """Dashed lines of equal task cost (depth and thrust terms, as on the web page)."""
    import numpy as np

    wz, wt, trim = task_cost_weights(sc)
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    xs = np.geomspace(x0, x1, 200)
    pts = [(s.means["rms_trim"], s.means["mse_z"]) for s in ranked]
    for c in contour_levels(
        [wz * y + 2 * wt * (x**2 + trim**2) for x, y in pts if x > 0 and y > 0]
    ):
        ys = (c - 2 * wt * (xs**2 + trim**2)) / wz
        ok = ys > 0
        if ok.sum() > 1:
            ax.plot(xs[ok], ys[ok], color="0.7", ls=":", lw=1.0, zorder=0)
            k = int(np.flatnonzero(ok)[min(10, ok.sum() - 1)])
            if y0 <= ys[k] <= y1:
                ax.annotate(f"cost {c:g}", (xs[k], ys[k]), fontsize=7, color="0.5")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)


def _err(mean: float, ci: tuple[float, float] | None) -> list | None:
    if ci is None:
        return None
    return [[max(mean - ci[0], 0.0)], [max(ci[1] - mean, 0.0)]]


def _paper_rms(fig: dict) -> float | None:
    # Table V's pool figures are RMS of the thrust itself, not about the trim: the 2 N
    # trim is negligible beside 72-88 N, so they are placed on the same axis.
    if "rms_trim" in fig:
        return fig["rms_trim"]
    if "rms_t3" in fig and "rms_t4" in fig:
        return math.sqrt(0.5 * (fig["rms_t3"] ** 2 + fig["rms_t4"] ** 2))
    return None


def _zoom_ylim(ax: Any, traces: list, t0: float, t1: float) -> None:
    values = [0.0]
    for _, tr in traces:
        for t, z, r in zip(tr.time, tr.depth, tr.depth_ref, strict=False):
            if t0 <= t <= t1:
                values.append(z - r)
    lo, hi = min(values), max(values)
    pad = 0.05 * (hi - lo) + 1e-3
    ax.set_ylim(lo - pad, hi + pad)


def contour_levels(costs: Sequence[float]) -> list[float]:
    """Round task costs (1, 2, 5 times a power of ten) from a third of the smallest of
    ``costs`` to three times the largest."""
    costs = [c for c in costs if c > 0 and math.isfinite(c)]
    if not costs:
        return []
    lo, hi = min(costs) / 3, max(costs) * 3
    return [f * 10.0**d for d in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
            for f in (1, 2, 5) if lo <= f * 10.0**d <= hi]  # fmt: skip


def task_cost_weights(scenario: Any) -> tuple[float, float, float]:
    """(depth_weight, thrust_weight, hover trim per vertical thruster) of a scenario."""
    from rov_gym.config import TaskConfig
    from rov_gym.dynamics import hover_trim

    cfg = TaskConfig.from_kwargs(**dict(scenario.env_kwargs))
    trim = hover_trim(cfg.vehicle)
    return float(cfg.depth_weight), float(cfg.thrust_weight), float(abs(trim[2:]).mean())
