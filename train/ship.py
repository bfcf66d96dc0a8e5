"""Copy a run's best agent into the repository's shipped agents, with run totals and test figures.

``python -m rov_gym.train.ship RUN_DIR eval/agents/sac`` copies ``RUN_DIR/best`` (weights and JSON
only: the model, its normalization, its wrappers and its metadata), adds the whole run's step count and wall time to its metadata (``training.run_*``;
from ``RUN_DIR/final`` or, for a run stopped before its budget, from its last
evaluation, with a note saying so) and the figures on the leaderboard's test seeds
1000-1009 (``test_evaluation``), the final agent's held-out and test figures
(``final_evaluation``, when the run finished), checks that it loads with the safe loader, and replaces
the destination atomically (a sibling folder renamed into place).

A family (``rov-train --seeds``: ``RUN_DIR/seed_<k>/``) is shipped whole, each run's best
as ``DEST/seed_<k>/``, which the leaderboard scores as one row.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from rov_gym.train.agent_io import (
    METADATA_FILE,
    MODEL_FILE,
    NORMALIZATION_FILE,
    WRAPPERS_FILE,
    atomic_write_json,
    load_agent,
)
from rov_gym.train.compare import TEST_SEEDS, score_agent
from rov_gym.train.training import record_run_totals

#: The fewest held-out episodes a shipped ``best/`` may have been chosen on: on 10, the
#: best of a run scored about 30 % better than on the next 10 seeds (docs/training.md).
MIN_SELECTION_EPISODES = 30


def family_runs(run: Path) -> list[Path]:
    """The ``seed_<k>`` run folders of a family folder, by seed (empty for a single run)."""
    runs = [p for p in Path(run).glob("seed_*") if p.name[5:].isdigit() and (p / "best").is_dir()]
    return sorted(runs, key=lambda p: int(p.name[5:]))


def check_selection(run: Path, min_episodes: int) -> dict:
    """The metadata of ``run/best``; ``ValueError`` if it was chosen on fewer than
    ``min_episodes`` held-out episodes (``rov-train --eval-episodes``)."""
    meta = json.loads((run / "best" / METADATA_FILE).read_text())
    chosen_on = len(meta.get("evaluation", {}).get("seeds", []))
    if chosen_on < min_episodes:
        raise ValueError(
            f"{run / 'best'} was chosen on {chosen_on} held-out episodes, fewer than "
            f"{min_episodes}: train with --eval-episodes {min_episodes} or more"
        )
    return meta


def ship_family(run: Path, dest: Path, min_episodes: int = MIN_SELECTION_EPISODES) -> list[dict]:
    """Ship every run of the family ``run`` as ``dest/seed_<k>``; replace ``dest`` at once."""
    runs = family_runs(run)
    if not runs:
        raise ValueError(f"{run} holds no seed_<k>/best run folders")
    for r in runs:  # every run checked before the first is copied
        check_selection(r, min_episodes)
    tmp = dest.with_name(dest.name + ".new")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    metas = [ship(r, tmp / r.name, min_episodes) for r in runs]
    shutil.rmtree(dest, ignore_errors=True)
    tmp.rename(dest)
    return metas


def ship(run: Path, dest: Path, min_episodes: int = MIN_SELECTION_EPISODES) -> dict:
    """Copy ``run/best`` to ``dest`` as described in the module docstring; return its metadata.

    Raises ``ValueError`` (before anything is written) if ``best/`` was chosen on fewer
    than ``min_episodes`` held-out episodes (``rov-train --eval-episodes``).
    """
    check_selection(run, min_episodes)
    final = run / "final" / METADATA_FILE
    note = None
    if final.is_file():
        meta = json.loads(final.read_text())
        steps = meta["timesteps"]
        wall = meta["training"].get("run_wall_time_s", meta["training"]["wall_time_s"])
    else:
        last = json.loads((run / "evaluations.json").read_text())[-1]
        steps, wall = last["timesteps"], last["wall_time"]
        note = "stopped before its budget; run_* give where it stopped"
    tmp = dest.with_name(dest.name + ".new")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name in (MODEL_FILE, NORMALIZATION_FILE, METADATA_FILE, WRAPPERS_FILE):
        if name != WRAPPERS_FILE or (run / "best" / name).is_file():
            shutil.copyfile(run / "best" / name, tmp / name)
    record_run_totals(tmp, steps, wall)
    agent = load_agent(tmp)
    figures = score_agent(agent, agent.metadata["env_kwargs"], TEST_SEEDS)
    meta = json.loads((tmp / METADATA_FILE).read_text())
    if note:
        meta["training"]["note"] = note
    meta["test_evaluation"] = {
        **{k: v for k, v in figures.items() if k != "episodes"},
        "seeds": list(TEST_SEEDS),
    }
    if final.is_file():  # the agent at the end of the run, reported beside the best one
        last = load_agent(run / "final")
        test = score_agent(last, last.metadata["env_kwargs"], TEST_SEEDS)
        meta["final_evaluation"] = {
            "timesteps": last.metadata["timesteps"],
            "held_out": last.metadata.get("evaluation"),
            "test": {**{k: v for k, v in test.items() if k != "episodes"},
                     "seeds": list(TEST_SEEDS)},
        }  # fmt: skip
    atomic_write_json(tmp / METADATA_FILE, meta)
    load_agent(tmp)
    shutil.rmtree(dest, ignore_errors=True)
    tmp.rename(dest)
    return meta


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: ``python -m rov_gym.train.ship RUN_DIR DEST``."""
    p = argparse.ArgumentParser(prog="python -m rov_gym.train.ship", description=__doc__)
    p.add_argument("run", type=Path, help="a rov-train output folder (one run or a family)")
    p.add_argument("dest", type=Path, help="the agent folder to (re)place, e.g. eval/agents/sac")
    p.add_argument("--min-episodes", type=int, default=MIN_SELECTION_EPISODES,
                   help="fewest held-out episodes best/ may be chosen on (default 30)")  # fmt: skip
    args = p.parse_args(argv)
    try:
        return _ship(args)
    except ValueError as e:
        print(f"{p.prog}: error: {e}", file=sys.stderr)
        return 2


def _ship(args: argparse.Namespace) -> int:
    if family_runs(args.run):
        metas = ship_family(args.run, args.dest, args.min_episodes)
        for r, meta in zip(family_runs(args.run), metas, strict=True):
            print(r.name, json.dumps({"timesteps": meta["timesteps"], **meta["test_evaluation"]}))
        return 0
    meta = ship(args.run, args.dest, args.min_episodes)
    print(json.dumps({"timesteps": meta["timesteps"], **meta["test_evaluation"]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
