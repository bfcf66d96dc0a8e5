"""Learning curves: the periodic evaluations of a training run as a PNG."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rov_gym.atomic import atomic_write


def plot_learning_curve(
    history: Sequence[Mapping[str, Any]],
    path: str | os.PathLike,
    title: str = "",
    baselines: Mapping[str, Mapping[str, float]] | None = None,
) -> Path:
    """Plot the evaluations' task cost and depth MSE against timesteps and write ``path`` (PNG).

    Parameters
    ----------
    history
        Rows of ``evaluations.json`` (``timesteps``, ``cost``, ``mse_z``).
    path
        Where the PNG goes (written atomically).
    title
        Figure title.
    baselines
        Optional figures of other agents on the same seeds, by name
        (``{"PD": {"cost": ..., "mse_z": ...}}``), drawn as horizontal lines.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    steps = [r["timesteps"] for r in history]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    styles = ("--", ":", "-.")
    ax1.plot(steps, [r["cost"] for r in history], marker="o", ms=3, label="agent")
    ax2.plot(steps, [r["mse_z"] for r in history], marker="o", ms=3, label="agent")
    for i, (name, figures) in enumerate((baselines or {}).items()):
        style = {"linestyle": styles[i % len(styles)], "linewidth": 1, "color": "gray"}
        if "cost" in figures:
            ax1.axhline(figures["cost"], label=name, **style)
        if "mse_z" in figures:
            ax2.axhline(figures["mse_z"], label=name, **style)
    ax1.set_ylabel("task cost (leaderboard)")
    ax1.set_yscale("log")
    ax1.grid(True, alpha=0.3)
    ax2.set_yscale("log")
    ax2.set_ylabel("depth MSE (m$^2$)")
    ax2.set_xlabel("environment steps")
    ax2.grid(True, alpha=0.3)
    if baselines:
        ax2.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    try:
        atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110), binary=True)
    finally:
        plt.close(fig)
    return path
