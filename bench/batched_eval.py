"""Batched against one-at-a-time evaluation of one agent: ``python bench/batched_eval.py``.

Times ``eval.batched.run_batched`` and ``eval.runner.run_episode`` (one env per
episode) on the same agent, scenario and seeds, in the same run, after one warm-up
call that loads the agent.
"""

from __future__ import annotations

import argparse
import time

from eval.batched import run_batched
from eval.runner import build_agent, resolve_agents, run_episode
from eval.scenarios import get_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent", default="ppo")
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--seeds", type=int, default=64, help="episodes (seeds 0..N-1)")
    args = parser.parse_args()
    if args.seeds < 1:
        parser.error("--seeds must be >= 1")
    spec = resolve_agents([args.agent])[0]
    sc = get_scenario(args.scenario)
    run_batched(args.agent, args.scenario, [0])  # warm-up: loads a learned agent once
    t = time.perf_counter()
    run_batched(args.agent, args.scenario, range(args.seeds))
    batched = time.perf_counter() - t
    t = time.perf_counter()
    for seed in range(args.seeds):
        env = sc.make_env()
        run_episode(build_agent(spec, env), env, seed)
    single = time.perf_counter() - t
    print(
        f"{args.agent} on {args.scenario}, {args.seeds} episodes: batched {batched:.2f} s, "
        f"one at a time {single:.2f} s, ratio {single / batched:.1f}x"
    )


if __name__ == "__main__":
    main()
