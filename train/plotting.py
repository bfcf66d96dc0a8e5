"""Learning curves: the periodic evaluations of a training run as a PNG."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any


def plot_learning_curve(
    history: Sequence[Mapping[str, Any]],
    path: str | os.PathLike,
    title: str = "",
    baselines: Mapping[str, float] | None = None,
) -> Path:
    """Plot mean evaluation return and depth MSE against timesteps and write ``path`` (PNG).

    Parameters
    ----------
    history
        Rows of ``evaluations.json`` (``timesteps``, ``mean_return``, ``depth_mse``).
    path
        Where the PNG goes (written atomically).
    title
        Figure title.
    baselines
        Optional depth MSE (m^2) of other agents, drawn as horizontal lines.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    steps = [r["timesteps"] for r in history]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    ax1.plot(steps, [r["mean_return"] for r in history], marker="o", ms=3)
    ax1.set_ylabel("mean evaluation return")
    ax1.set_yscale("symlog")
    ax1.grid(True, alpha=0.3)
    ax2.plot(steps, [r["depth_mse"] for r in history], marker="o", ms=3, label="agent")
    for name, value in (baselines or {}).items():
        ax2.axhline(value, linestyle="--", linewidth=1, label=name, color="gray")
    ax2.set_yscale("log")
    ax2.set_ylabel("depth MSE (m$^2$)")
    ax2.set_xlabel("environment steps")
    ax2.grid(True, alpha=0.3)
    if baselines:
        ax2.legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
