"""Sample efficiency and wall time of learned families: task cost against steps and seconds.

``python -m rov_gym.eval.efficiency [FAMILY ...] --out docs/figures`` writes two figures:

- ``sample_efficiency.png``: the task cost of each training run's periodic evaluations
  against the environment steps it had taken;
- ``wall_time.png``: the same against the wall-clock time of the run (training and its
  evaluations, on the machine that trained it: compare families trained on one machine).

Each family is its median over its runs with a band from the best to the worst run (its
seed band); the runs are cut to the evaluations they all have, and on the time axis each
evaluation is placed at the runs' median time. Families are grouped by the env they were
trained and evaluated on (one panel each), and each panel has PD and MPC on the same
evaluation seeds of that env as horizontal lines (``rov_gym.train.plotting.baseline_costs``).

A run's curve is its ``evaluations.json`` (``rov-train`` writes it into the run folder:
``RUN/evaluations.json`` beside ``RUN/best``, or in a shipped ``seed_<k>/``). A run whose
curve was not kept (the shipped agent directories hold only the chosen agent) is drawn as
one point, the evaluation its ``metadata.json`` records for the agent (steps, cost and
wall time when it was saved), and the legend says so. FAMILY is any family folder, run
folder or agent directory the leaderboard takes; without one, every shipped family.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rov_gym.eval.specs import SHIPPED_DIR, family_members, is_agent_dir, is_run_dir

PROG = "python -m rov_gym.eval.efficiency"
FILES = ("sample_efficiency.png", "wall_time.png")


@dataclass
class Run:
    """One training run's evaluations: ``steps``, ``cost`` and ``wall`` (s) per evaluation."""

    steps: np.ndarray
    cost: np.ndarray
    wall: np.ndarray
    curve: bool
    """False when only the saved agent's own evaluation was found (one point)."""


@dataclass
class Family:
    """A family's runs and the env (and seeds) their evaluations ran on."""

    name: str
    runs: list
    env_kwargs: dict | None
    seeds: list = field(default_factory=list)


def _members(path: Path) -> list[Path]:
    if is_run_dir(path):
        return [path / "best"]
    if is_agent_dir(path):
        return [path]
    return family_members(path)


def read_run(member: Path) -> tuple[Run, dict]:
    """The evaluations of the run an agent directory ``member`` came from, and its metadata."""
    meta = json.loads((member / "metadata.json").read_text())
    where = [member / "evaluations.json"]
    if member.name in ("best", "final"):
        where.append(member.parent / "evaluations.json")
    for path in where:
        if path.is_file():
            rows = [r for r in json.loads(path.read_text()) if "cost" in r]
            if rows:
                return Run(
                    np.array([float(r["timesteps"]) for r in rows]),
                    np.array([float(r["cost"]) for r in rows]),
                    np.array([float(r.get("wall_time", np.nan)) for r in rows]),
                    True,
                ), meta
    ev, tr = meta.get("evaluation") or {}, meta.get("training") or {}
    if "cost" not in ev:
        raise ValueError(f"{member}: no evaluations.json and no evaluation in its metadata.json")
    steps = ev.get("timesteps", meta.get("timesteps"))
    wall = ev.get("wall_time", tr.get("wall_time_s", np.nan))
    return Run(np.array([float(steps)]), np.array([float(ev["cost"])]),
               np.array([float(wall)]), False), meta  # fmt: skip


def read_family(path: Path, name: str | None = None) -> Family:
    """Every run of the family (or run, or agent) folder ``path``."""
    members = _members(Path(path))
    if not members:
        raise ValueError(f"{path} is not a family folder, a run folder or an agent directory")
    runs, metas = zip(*(read_run(m) for m in members), strict=True)
    meta = metas[0]
    seeds = list((meta.get("evaluation") or {}).get("seeds") or [])
    return Family(name or Path(path).resolve().name, list(runs), meta.get("env_kwargs"), seeds)


def band(runs: Sequence[Run], axis: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(x, median, lo, hi)`` over the runs, cut to the evaluations they all have; ``x`` is
    the first run's steps (``axis="steps"``) or the runs' median wall time (``"wall"``)."""
    n = min(len(r.cost) for r in runs)
    cost = np.stack([r.cost[:n] for r in runs])
    if axis == "steps":
        x = runs[0].steps[:n]
    else:
        x = np.median(np.stack([r.wall[:n] for r in runs]), axis=0)
    return x, np.median(cost, axis=0), cost.min(axis=0), cost.max(axis=0)


def _panels(families: Sequence[Family]) -> list[tuple[str, dict | None, list, list[Family]]]:
    from rov_gym.eval.specs import trained_on
    from rov_gym.scenarios import canonical_json

    groups: dict[str, tuple[str, dict | None, list, list]] = {}
    for f in families:
        key = canonical_json([f.env_kwargs, f.seeds])
        label = trained_on(f.env_kwargs) or "unrecorded env"
        groups.setdefault(key, (label, f.env_kwargs, f.seeds, []))[3].append(f)
    return list(groups.values())


def plot(families: Sequence[Family], out: Path, baselines: bool = True) -> list[Path]:
    """Write :data:`FILES` into ``out``; PD and MPC lines unless ``baselines`` is False."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rov_gym.atomic import atomic_write

    panels = _panels(families)
    lines = []
    for _, env_kwargs, seeds, _ in panels:
        if not baselines:
            lines.append({})
            continue
        from rov_gym.train.plotting import baseline_costs

        lines.append(baseline_costs(env_kwargs=env_kwargs, seeds=seeds or range(900, 910)))
    colors = plt.get_cmap("tab10").colors
    color = {f.name: colors[i % len(colors)] for i, f in enumerate(families)}
    written = []
    for axis, fname, xlabel in (("steps", FILES[0], "environment steps"),
                                ("wall", FILES[1], "wall-clock time of the run (s)")):  # fmt: skip
        fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.4), squeeze=False)
        for ax, (label, _, seeds, fams), base in zip(axes[0], panels, lines, strict=True):
            for f in fams:
                x, med, lo, hi = band(f.runs, axis)
                curve = all(r.curve for r in f.runs)
                text = f"{f.name} ({len(f.runs)} runs)" + ("" if curve else ": best/ only")
                c = color[f.name]
                if curve:
                    ax.plot(x, med, color=c, lw=1.4, label=text)
                    ax.fill_between(x, lo, hi, color=c, alpha=0.2, lw=0)
                else:
                    xs = [r.steps[0] if axis == "steps" else r.wall[0] for r in f.runs]
                    ax.scatter(xs, [r.cost[0] for r in f.runs], color=c, s=18, label=text)
            for name, value in base.items():
                ax.axhline(value, color="k", lw=1, ls="--" if name == "pd" else ":",
                           label=f"{name} {value:.3g}")  # fmt: skip
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(xlabel)
            ax.set_ylabel("task cost on the evaluation seeds")
            seeds_txt = f"seeds {seeds[0]}-{seeds[-1]}" if seeds else "seeds ?"
            ax.set_title(f"trained and evaluated on {label}\n({seeds_txt})", fontsize=8)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        fig.tight_layout()
        path = out / fname
        try:
            atomic_write(path, lambda fh, fig=fig: fig.savefig(fh, format="png", dpi=110),
                         binary=True)  # fmt: skip
        finally:
            plt.close(fig)
        written.append(path)
    return written


def shipped_families() -> list[Path]:
    """The family folders of ``eval/agents``."""
    return [p for p in sorted(SHIPPED_DIR.iterdir()) if family_members(p)]


def main(argv: Sequence[str] | None = None) -> int:
    """Write the two figures; exit status 0, or 2 with a one-line error for bad input."""
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("families", nargs="*", type=Path,
                   help="family folders, run folders or agent directories (default: every "
                   "shipped family in eval/agents)")  # fmt: skip
    p.add_argument("--out", type=Path, required=True, help="the folder the PNGs go into")
    p.add_argument("--no-baselines", action="store_true",
                   help="leave out the PD and MPC lines (they cost a few MPC episodes)")  # fmt: skip
    args = p.parse_args(argv)
    try:
        paths = args.families or shipped_families()
        families = [read_family(f) for f in paths]
        if not args.out.is_dir():
            raise ValueError(f"--out {args.out} is not an existing folder")
    except (OSError, ValueError, KeyError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    for path in plot(families, args.out, baselines=not args.no_baselines):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__: Any = ["Family", "Run", "band", "main", "plot", "read_family", "read_run"]
