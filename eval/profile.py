"""The performance profile of a leaderboard: every agent's runs over every scenario at once.

rliable's score distribution (Agarwal et al., NeurIPS 2021, Sec. 4.1), for a cost: for
each agent, the fraction of its (run, scenario) scores at or below a threshold ``tau``,

.. math:: \\hat F(\\tau) = \\frac{1}{M N} \\sum_{m=1}^{M} \\sum_{n=1}^{N}
    \\left[ c_{m,n} / c^*_n \\le \\tau \\right],

``c_{m,n}`` run ``m``'s mean task cost over the evaluation seeds of scenario ``n`` (a
classical agent is one run), normalised by ``c^*_n``, the best classical agent's mean
cost on that scenario (the best agent's where no classical agent was scored). A curve
further left and higher is better; at ``tau = 1`` it reads the fraction of runs at least
as cheap as the best classical agent. A family's curve carries a 95 % band from the
stratified bootstrap (its runs resampled with replacement within each scenario).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.eval.verdict import CLASSICAL_KINDS, score, side
from rov_gym.stats import BOOTSTRAP_SEED, performance_profile

#: Bootstrap resamples of a family's band (a figure, not a table: fewer than the tables').
BAND_RESAMPLES = 2000
NORMALISATION = (
    "task cost of each run (its mean over the seeds) divided by the best classical agent's "
    "mean task cost on the same scenario"
)


def normalised_scores(board: Any) -> dict[str, list[np.ndarray]]:
    """Per agent, one array per scenario of its runs' normalised mean task costs."""
    out: dict[str, list[np.ndarray]] = {}
    for sc in board.scenarios:
        rows = board.ranked(sc.name)
        if not rows:
            continue
        classical = [
            s for s in rows if (board.agent_info.get(s.agent) or {}).get("kind") in CLASSICAL_KINDS
        ]
        ref = min(score(board, s) for s in (classical or rows))  # fmt: skip
        if not np.isfinite(ref) or ref <= 0:
            continue
        for s in rows:
            fam = board.family(s.agent, sc.name)
            runs = [r["cost"] for r in fam["per_run"]] if fam else [s.means["cost"]]
            out.setdefault(s.agent, []).append(np.asarray(runs, dtype=float) / ref)
    return out


def profile_curves(board: Any, taus: np.ndarray) -> dict[str, dict]:
    """Per agent: ``fraction`` at each of ``taus`` and, for a family, the band ``lo``/``hi``."""
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    out = {}
    for agent, per_scenario in normalised_scores(board).items():
        allruns = np.concatenate(per_scenario)
        entry = {"fraction": performance_profile(allruns, taus)}
        if any(len(x) > 1 for x in per_scenario):
            boots = np.empty((BAND_RESAMPLES, len(taus)))
            for b in range(BAND_RESAMPLES):
                pick = [x[rng.integers(0, len(x), len(x))] for x in per_scenario]
                boots[b] = performance_profile(np.concatenate(pick), taus)
            entry["lo"], entry["hi"] = np.quantile(boots, [0.025, 0.975], axis=0)
        out[agent] = entry
    return out


#: Line style of each side in the profiles: classical solid, learned dashed, yours
#: dash-dot and thicker (your own controller stands out from both).
STYLES = {
    "classical": {"ls": "-", "lw": 1.4},
    "learned": {"ls": "--", "lw": 1.4},
    "yours": {"ls": "-.", "lw": 2.4},
}


def line_style(board: Any, agent: str) -> dict:
    """Matplotlib line keywords of an agent's side (:data:`STYLES`)."""
    return STYLES.get(side(board, agent) or "", {"ls": ":", "lw": 1.4})


def write_normalized_profile(board: Any, path: str | os.PathLike) -> Path | None:
    """The normalized variant: each run's excess over the oracle bound divided by ``pd``'s
    on the same scenario and seeds (:mod:`rov_gym.eval.aggregates`; 0 optimal, 1 the
    paper's PD; the stated cost ratio where a scenario has no bound), the fraction of an
    agent's (run, scenario) scores at or below each ``tau``; None when nothing could be
    normalized (``pd`` not scored)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rov_gym.eval.aggregates import NORMALIZED, normalized_scores
    from rov_gym.eval.colors import agent_colors

    scores = {a: np.concatenate(list(v.values())) for a, v in normalized_scores(board).items()}
    if not scores:
        return None
    values = np.concatenate(list(scores.values()))
    values = values[np.isfinite(values)]
    hi = max(1.2, float(np.quantile(values, 0.9)) * 1.1) if values.size else 1.2
    taus = np.linspace(min(0.0, float(values.min()) if values.size else 0.0), hi, 500)
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    colors = agent_colors(scores)
    for agent, x in scores.items():
        ax.step(taus, performance_profile(x, taus), where="post", color=colors[agent],
                label=agent, **line_style(board, agent))  # fmt: skip
    ax.axvline(0.0, color="k", lw=0.8, ls=":")
    ax.axvline(1.0, color="0.4", lw=0.8, ls=":")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("normalized score: " + NORMALIZED, fontsize=8)
    ax.set_ylabel("fraction of (run, scenario) scores <= tau")
    ax.set_title("performance profile, normalized: 0 = optimal, 1 = pd", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="lower right")
    return _save(fig, plt, path)


def write_profile(board: Any, path: str | os.PathLike) -> Path | None:
    """Draw the performance profile into ``path`` (PNG); None when nothing was scored."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scores = normalised_scores(board)
    if not scores:
        return None
    values = np.concatenate([np.concatenate(v) for v in scores.values()])
    values = values[np.isfinite(values) & (values > 0)]
    lo, hi = float(values.min()), float(values.max())
    taus = np.geomspace(min(lo, 1.0) / 1.05, max(hi, 1.0) * 1.05, 400)
    curves = profile_curves(board, taus)
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    from rov_gym.eval.colors import agent_colors  # the report's distinct colours (20)

    colors = agent_colors(curves)
    for agent, c in curves.items():
        (line,) = ax.step(taus, c["fraction"], where="post", color=colors[agent], label=agent,
                          **line_style(board, agent))  # fmt: skip
        if "lo" in c:
            ax.fill_between(taus, c["lo"], c["hi"], step="post", color=line.get_color(),
                            alpha=0.15, lw=0)  # fmt: skip
    ax.axvline(1.0, color="k", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("task cost / best classical agent's (per scenario), tau")
    ax.set_ylabel("fraction of runs with cost <= tau")
    names = ", ".join(sc.name for sc in board.scenarios)
    ax.set_title(f"performance profile over {names}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="lower right")
    return _save(fig, plt, path)


def _save(fig: Any, plt: Any, path: str | Path) -> Path:
    """Write ``fig`` as a PNG at ``path``, atomically, and close it."""
    from rov_gym.atomic import atomic_write

    fig.tight_layout()
    path = Path(path)
    try:
        atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120), binary=True)
    finally:
        plt.close(fig)
    return path
