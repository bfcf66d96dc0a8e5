"""Batched against one-at-a-time evaluation: ``python bench/batched_eval.py [--leaderboard]``.

Without ``--leaderboard``: times :func:`rov_gym.rollout.run_batch` (all seeds in the batched
env) and :func:`rov_gym.rollout.run_episode` (one env per episode) on the same agent,
scenario and seeds, in the same run, after one warm-up call that loads the agent.

With ``--leaderboard``: times the whole ``rov-leaderboard`` (the default suite, or
what ``--args`` says) without and with ``--batched``, each in a fresh process, in
the same run (``--rounds R``: R alternating runs of each, the best kept), and prints both wall times, their ratio, the largest relative
difference of a non-timing mean between the two ``leaderboard.json`` files (for the
classical agents, and for each learned agent and scenario), and whether the rankings
agree.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rov_gym.eval.specs import build_agent, classical_agents, resolve_agents
from rov_gym.rollout import run_batch, run_episode
from rov_gym.scenarios import get_scenario

CLASSICAL_AGENTS = classical_agents()


def time_agent(agent: str, scenario: str, seeds: int) -> None:
    """Print the wall time of ``seeds`` episodes batched and one at a time."""
    spec = resolve_agents([agent])[0]
    sc = get_scenario(scenario)

    def make(env):
        return build_agent(spec, env)

    run_batch(make, sc.env_kwargs, [0])  # warm-up: loads a learned agent once
    t = time.perf_counter()
    run_batch(make, sc.env_kwargs, range(seeds))
    batched = time.perf_counter() - t
    t = time.perf_counter()
    for seed in range(seeds):
        env = sc.make_env()
        run_episode(build_agent(spec, env), env, seed)
    single = time.perf_counter() - t
    print(
        f"{agent} on {scenario}, {seeds} episodes: batched {batched:.2f} s, "
        f"one at a time {single:.2f} s, ratio {single / batched:.1f}x"
    )


def _leaderboard(extra: list[str], out: Path) -> float:
    """Wall time (s) of one ``rov-leaderboard`` run in a fresh process, writing JSON to ``out``."""
    cmd = [sys.executable, "-m", "rov_gym.eval", "--no-progress", "--format", "json", "--out",
           str(out)]  # fmt: skip
    t = time.perf_counter()
    run = subprocess.run(cmd + extra, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if run.returncode != 0:
        raise SystemExit(f"{' '.join(cmd + extra)} failed ({run.returncode}):\n{run.stderr}")
    return time.perf_counter() - t


def _compare(a: Path, b: Path) -> tuple[dict, list[str]]:
    """Largest relative difference of a non-timing mean per (agent, scenario), and the
    scenarios whose ranking differs between the two ``leaderboard.json`` files."""
    docs = [json.loads(p.read_text("utf-8"))["rows"] for p in (a, b)]
    rows = [{(r["agent"], r["scenario"]): r for r in doc} for doc in docs]
    worst: dict[tuple[str, str], tuple[float, str]] = {}
    for key, ra in rows[0].items():
        rb = rows[1][key]
        worst[key] = (0.0, "")
        for m, x in ra.items():
            y = rb[m]
            if m.startswith("step_us") or m.endswith("_ci95") or isinstance(x, (bool, str)):
                continue
            if not isinstance(x, (int, float)) or y is None:
                continue
            rel = abs(x - y) / abs(x) if x else abs(y)
            if rel > worst[key][0]:
                worst[key] = (rel, m)
    order = [{}, {}]
    for i, doc in enumerate(docs):
        for r in doc:
            order[i].setdefault(r["scenario"], []).append(r["agent"])
    reranked = [sc for sc in order[0] if order[0][sc] != order[1].get(sc)]
    return worst, reranked


def time_leaderboard(extra: list[str], rounds: int = 1) -> None:
    """Print the wall time of ``rov-leaderboard`` with ``--no-batched`` and ``--batched`` (the best
    of ``rounds`` alternating runs of each), and how far apart their results are."""
    with tempfile.TemporaryDirectory() as tmp:
        alone_dir, batched_dir = Path(tmp, "alone"), Path(tmp, "batched")
        alone = batched = math.inf
        for _ in range(rounds):
            alone = min(alone, _leaderboard(extra + ["--no-batched"], alone_dir))
            batched = min(batched, _leaderboard(extra + ["--batched"], batched_dir))
        worst, reranked = _compare(alone_dir / "leaderboard.json", batched_dir / "leaderboard.json")
    args = " ".join(extra) or "(default suite)"
    load = " ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    print(
        f"rov-leaderboard {args}: per episode {alone:.1f} s, --batched {batched:.1f} s, "
        f"ratio {alone / batched:.2f}x (best of {rounds}; load average now {load})"
    )
    classical = max(
        (w for (agent, _), w in worst.items() if agent in CLASSICAL_AGENTS), default=None
    )
    if classical is not None:
        print(f"  classical agents, largest relative difference of a mean: {classical[0]:.2g}")
    scenarios = list(dict.fromkeys(sc for _, sc in worst))
    learned = list(dict.fromkeys(a for a, _ in worst if a not in CLASSICAL_AGENTS))
    if learned:
        print("  learned agents, largest relative difference of a mean (metric):")
        for agent in learned:
            cells = [
                f"{sc} {worst[(agent, sc)][0]:.1g} ({worst[(agent, sc)][1]})"
                for sc in scenarios
                if (agent, sc) in worst
            ]
            print(f"    {agent}: " + ", ".join(cells))
    print("  rankings: " + (f"differ on {', '.join(reranked)}" if reranked else "identical"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent", default="ppo")
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--seeds", type=int, default=64, help="episodes (seeds 0..N-1)")
    parser.add_argument(
        "--leaderboard",
        action="store_true",
        help="time the whole rov-leaderboard without and with --batched instead",
    )
    parser.add_argument(
        "--args",
        default="",
        help="with --leaderboard: rov-leaderboard arguments for both runs, e.g. "
        '--args="--scenarios paper --seeds 3" (default: none, the default suite)',
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=1,
        help="with --leaderboard: alternating runs of each, the best kept (default 1)",
    )
    args = parser.parse_args()
    if args.leaderboard:
        if args.rounds < 1:
            parser.error("--rounds must be >= 1")
        time_leaderboard(shlex.split(args.args), args.rounds)
        return
    if args.seeds < 1:
        parser.error("--seeds must be >= 1")
    time_agent(args.agent, args.scenario, args.seeds)


if __name__ == "__main__":
    main()
