"""Leaderboard wall time on a simulated multi-node Ray cluster with 1, 2 and 4 workers.

Each configuration is a fresh ``ray.cluster_utils.Cluster`` on this machine: a head node
with no CPUs (it schedules nothing) and N worker nodes of one CPU each, so that every
episode runs on a worker node, as on a real cluster. The same leaderboard is run twice on
each cluster: *cold* (every worker process starts, imports the project and loads the
agents) and *warm* (the workers are reused). The local runner with one process is the
reference, and every run's results are checked against it (timing columns aside). The
warm run is repeated (``--repeat``) and the fastest kept, against the noise of a shared
machine::

    python bench/ray_scale.py                          # pd, mpc, ppo on paper and current
    python bench/ray_scale.py --workers 1,2 --seeds 0-4 --json scale.json

Speedups are against the 1-worker cluster. A machine with C cores cannot run more than C
episodes at once, so beyond C workers the wall time stops falling (docs/scale.md).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from rov_gym.cli_args import parse_seeds


def _doc(board) -> dict:
    from rov_gym.eval import report
    from rov_gym.metrics import TIMING_METRICS

    doc = json.loads(json.dumps(report.json_document(board)))
    doc.pop("run", None)
    for key in doc.get("volatile_keys", []) + doc.get("timing_keys", []):
        doc.pop(key, None)
    for row in doc["rows"]:
        for key in [k for k in row if k.startswith(TIMING_METRICS)]:
            row.pop(key)
        for ep in row.get("per_episode", []):
            ep.pop("step_us", None)
    return doc


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agents", default="pd,mpc,ppo")
    p.add_argument("--scenarios", default="paper,current")
    p.add_argument("--seeds", default="0-9")
    p.add_argument("--workers", default="1,2,4", help="worker nodes per cluster, comma list")
    p.add_argument(
        "--repeat", type=int, default=3, help="warm runs per cluster (the fastest is shown)"
    )
    p.add_argument("--json", default=None, help="also write the figures to this file")
    args = p.parse_args(argv)

    # Ray runs its workers at niceness 15 by default (its worker_niceness setting), the
    # local runner's processes at the caller's: on a shared machine that alone would
    # decide the comparison. The nodes started below inherit this environment.
    os.environ.setdefault("RAY_worker_niceness", "0")
    import ray
    from ray.cluster_utils import Cluster

    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.eval.specs import resolve_agents
    from rov_gym.scenarios import resolve_scenarios

    agents = resolve_agents(args.agents.split(","))
    scenarios = resolve_scenarios(args.scenarios.split(","))
    seeds = parse_seeds(args.seeds)
    counts = [int(n) for n in args.workers.split(",")]
    episodes = len(agents) * len(scenarios) * len(seeds)

    t0 = time.perf_counter()
    reference = _doc(run_leaderboard(agents, scenarios, seeds, workers=1, progress=False))
    local_s = time.perf_counter() - t0
    load0 = os.getloadavg()[0]
    rows = []
    for n in counts:
        cluster = Cluster(
            initialize_head=True, head_node_args={"num_cpus": 0, "include_dashboard": False}
        )
        for _ in range(n):
            cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        ray.init(address=cluster.address, log_to_driver=False)
        try:
            times, same = [], True
            for _ in range(1 + max(1, args.repeat)):
                t0 = time.perf_counter()
                board = run_leaderboard(agents, scenarios, seeds, progress=False, backend="ray")
                times.append(time.perf_counter() - t0)
                same = same and _doc(board) == reference
        finally:
            ray.shutdown()
            cluster.shutdown()
        warm = min(times[1:])
        rows.append({"workers": n, "cold_s": times[0], "warm_s": warm, "warm_runs_s": times[1:],
                     "identical": same, "load_average": os.getloadavg()[0]})  # fmt: skip
        print(f"{n} worker(s): cold {times[0]:.1f} s, warm {', '.join(f'{t:.1f}' for t in times[1:])} s"
              f" (load average {os.getloadavg()[0]:.1f})", file=sys.stderr)  # fmt: skip

    base = rows[0]
    print(f"{episodes} episodes ({args.agents} on {args.scenarios}, seeds {args.seeds}); "
          f"{os.cpu_count()} cores; load average {load0:.1f} at the start, "
          f"{os.getloadavg()[0]:.1f} at the end")  # fmt: skip
    print(f"local runner, 1 process: {local_s:.1f} s\n")
    print(
        "| workers | wall, cold (s) | speedup | wall, warm (s), best of runs | speedup | = local |"
    )
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['workers']} | {r['cold_s']:.1f} | {base['cold_s'] / r['cold_s']:.2f}x | "
              f"{r['warm_s']:.1f} | {base['warm_s'] / r['warm_s']:.2f}x | "
              f"{'yes' if r['identical'] else 'NO'} |")  # fmt: skip
    if args.json:
        from rov_gym.atomic import atomic_write_json

        atomic_write_json(args.json, {"episodes": episodes, "local_s": local_s, "runs": rows,
                                      "cores": os.cpu_count(), "argv": sys.argv[1:]})  # fmt: skip
    return 0 if all(r["identical"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
