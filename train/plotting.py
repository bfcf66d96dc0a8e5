"""Learning curves: the periodic evaluations of a training run as a PNG."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rov_gym.atomic import atomic_write
from rov_gym.train.evaluation import baseline_figures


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


def plot_seed_bands(
    groups: Mapping[str, Sequence[Sequence[Sequence[float]]]],
    path: str | os.PathLike,
    title: str = "",
    baselines: Mapping[str, float] | None = None,
) -> Path:
    """Learning curves of several groups of training runs (the variants of an ablation, or
    agent families), each as the median over its runs and the band from min to max.

    ``groups`` maps a label to its runs, a run being its ``(timesteps, cost)`` rows; the
    runs of a group are cut to the evaluations they all have. ``baselines`` (by name, a
    task cost on the same held-out seeds) are horizontal lines.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, runs in groups.items():
        curves = [np.asarray(r, dtype=float)[:, :2] for r in runs]
        n = min(len(c) for c in curves)
        steps = curves[0][:n, 0]
        costs = np.stack([c[:n, 1] for c in curves])
        (line,) = ax.plot(steps, np.median(costs, axis=0), label=f"{label} ({len(curves)} seeds)")
        ax.fill_between(steps, costs.min(axis=0), costs.max(axis=0), color=line.get_color(),
                        alpha=0.2)  # fmt: skip
    for name, value in (baselines or {}).items():
        ax.axhline(value, color="gray", ls="--" if name == "pd" else ":", lw=1, label=name)
    ax.set_yscale("log")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("task cost on the held-out seeds")
    if title:
        ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    try:
        atomic_write(Path(path), lambda f: fig.savefig(f, format="png", dpi=110), binary=True)
    finally:
        plt.close(fig)
    return Path(path)


def family_curves(folder: str | os.PathLike) -> list[list[tuple[int, float]]]:
    """The ``(timesteps, cost)`` evaluations of every run ``seed_<k>`` of a family folder."""
    runs = sorted(
        (p for p in Path(folder).glob("seed_*") if (p / "evaluations.json").is_file()),
        key=lambda p: int(p.name[5:]) if p.name[5:].isdigit() else -1,
    )
    if not runs:
        raise ValueError(f"{folder} holds no seed_<k>/evaluations.json")
    return [
        [
            (int(r["timesteps"]), float(r["cost"]))
            for r in json.loads((p / "evaluations.json").read_text())
        ]
        for p in runs
    ]


def baseline_costs(
    scenario: str | None = None,
    seeds: Sequence[int] = tuple(range(900, 910)),
    env_kwargs: Mapping[str, Any] | None = None,
) -> dict:
    """PD's and MPC's mean task cost on the training runs' held-out evaluation seeds (900
    on), on a scenario or on env kwargs (neither: the env's defaults): the lines of the
    learning curves."""
    import gymnasium as gym

    from rov_gym.baselines import make_agent
    from rov_gym.metrics import episode_metrics
    from rov_gym.rollout import run_episode

    kwargs = dict(env_kwargs or {})
    if scenario:
        kwargs["scenario"] = scenario
    out = {}
    for name in ("pd", "mpc"):
        env = gym.make("PoseiBoT-Depth-v0", **kwargs)
        agent = make_agent(name, env)
        costs = [episode_metrics(run_episode(agent, env, s), env.unwrapped.config).cost
                 for s in seeds]  # fmt: skip
        out[name] = float(sum(costs) / len(costs))
    return out


def finish_run(config: Any, history: Sequence[Mapping[str, Any]], best: Mapping[str, Any],
               num_timesteps: int,
               baselines: Mapping[str, Mapping[str, float]] | None = None,
               ) -> dict[str, dict[str, float]]:  # fmt: skip
    """What ``rov-train`` says and draws at the end of a run (on stderr and in its folder).

    - when the run took more steps than ``--timesteps`` (SB3 collects whole rollouts of
      ``n_steps x n_envs``), a line saying so;
    - PD (and, for the plot, MPC) on the run's evaluation seeds, and a warning when the
      best evaluation's task cost is worse than PD's (docs/training.md, "Quick budget");
    - ``learning_curve.png`` with the PD and MPC lines (unless ``config.plot`` is off).

    ``baselines``: the figures already computed on these seeds (the run's evaluation
    lines'), used instead of running PD and MPC again.

    Returns the baselines' figures (``{"PD": {"cost", "mse_z"}, "MPC": ...}``).
    """
    import sys

    if num_timesteps != config.timesteps:
        hp = config.hyperparams
        unit = f"rollouts of n_steps x n_envs = {hp.get('n_steps', '?')} x {hp.get('n_envs', 1)}"
        print(f"rov-train: ran {num_timesteps:,} steps for --timesteps {config.timesteps:,} "
              f"({config.algo.upper()} trains in whole {unit} steps; the count was rounded up)",
              file=sys.stderr)  # fmt: skip
    names = ("pd", "mpc") if config.plot else ("pd",)
    if baselines is not None and "PD" in baselines:
        lines = {k: dict(v) for k, v in baselines.items()}
    else:
        try:
            lines = baseline_figures(config.env_id, config.env_kwargs, config.eval_seeds, names)
        except Exception as e:  # a custom env id the classical agents cannot drive
            print(f"rov-train: no PD/MPC reference on this env ({type(e).__name__}: {e})",
                  file=sys.stderr)  # fmt: skip
            lines = {}
    pd = lines.get("PD")
    if pd is not None and best.get("cost") is not None and best["cost"] > pd["cost"]:
        seeds = list(config.eval_seeds)
        print(f"rov-train: warning: the best evaluation (task cost {best['cost']:.4g} at "
              f"{best.get('timesteps', '?')} steps) is worse than PD's ({pd['cost']:.4g}) on the "
              f"same seeds {seeds[0]}-{seeds[-1]}; train longer or with more sub-envs "
              "(docs/training.md, 'Quick budget')", file=sys.stderr)  # fmt: skip
    if config.plot and history:
        try:
            plot_learning_curve(history, config.out / "learning_curve.png",
                                title=f"{config.algo.upper()} on {config.env_id}",
                                baselines=lines)  # fmt: skip
        except ImportError as e:  # matplotlib is the optional "plot" extra
            print(f"rov-train: no learning curve: matplotlib is not installed ({e})",
                  file=sys.stderr)  # fmt: skip
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rov_gym.train.plotting FAMILY... --out PNG``: families' curves with bands."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m rov_gym.train.plotting", description=main.__doc__)
    p.add_argument("families", nargs="+", type=Path, help="family folders (seed_<k>/ runs)")
    p.add_argument("--out", type=Path, required=True, help="the PNG to write")
    p.add_argument(
        "--scenario",
        default=None,
        help="scenario of the PD and MPC lines (default: the env the first family trained on)",
    )
    p.add_argument("--title", default="")
    args = p.parse_args(argv)
    groups = {f.name: family_curves(f) for f in args.families}
    env_kwargs, mixture = None, []
    if args.scenario is None:
        configs = sorted(args.families[0].glob("seed_*/config.json"))
        if configs:
            saved = json.loads(configs[0].read_text())
            env_kwargs, mixture = saved.get("env_kwargs"), saved.get("mixture") or []
    lines = baseline_costs(args.scenario, env_kwargs=env_kwargs)
    if mixture:  # a mixture's curve is the geometric mean over its components: so are PD's
        from rov_gym.train.mixture import combined_cost

        parts = [lines, *(baseline_costs(env_kwargs=c["env_kwargs"]) for c in mixture)]
        lines = {name: combined_cost([p[name] for p in parts]) for name in lines}
    print(f"wrote {plot_seed_bands(groups, args.out, args.title, lines)}")
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main())
