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
    """Plot the negated mean evaluation return and the depth MSE against timesteps and write ``path`` (PNG).

    Parameters
    ----------
    history
        Rows of ``evaluations.json`` (``timesteps``, ``mean_return``, ``depth_mse``).
    path
        Where the PNG goes (written atomically).
    title
        Figure title.
    baselines
        Optional figures of other agents on the same seeds, by name
        (``{"PD": {"mean_return": ..., "depth_mse": ...}}``), drawn as horizontal lines.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    steps = [r["timesteps"] for r in history]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    styles = ("--", ":", "-.")
    # returns are costs here (always negative): their magnitude on a log axis reads best
    ax1.plot(steps, [-r["mean_return"] for r in history], marker="o", ms=3, label="agent")
    ax2.plot(steps, [r["depth_mse"] for r in history], marker="o", ms=3, label="agent")
    for i, (name, figures) in enumerate((baselines or {}).items()):
        style = {"linestyle": styles[i % len(styles)], "linewidth": 1, "color": "gray"}
        if "mean_return" in figures:
            ax1.axhline(-figures["mean_return"], label=name, **style)
        if "depth_mse" in figures:
            ax2.axhline(figures["depth_mse"], label=name, **style)
    ax1.set_ylabel("-(mean evaluation return)")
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
