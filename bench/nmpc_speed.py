"""Per-step compute of the nonlinear MPCs against the control period, beside ``pid-ff-kf``.

Run ``python bench/nmpc_speed.py`` (``--help`` for options). Each agent runs whole
episodes of a scenario (default ``paper`` and ``heavy-payload``, seeds 0-2) and the wall
time of every ``predict`` call (estimation, the delay line, the plant rollout, the
Jacobians, condensing and the QP) is recorded; the table gives the median, the 99th
percentile and the maximum in milliseconds, each as a share of the control period, and
the episode's task cost. ``pid-ff-kf``, measured in the same run, is the reference: the
cheapest agent of the classical field. A 99th percentile under the control period is
what running the controller in the loop needs.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import rov_gym  # noqa: F401
from rov_gym.baselines import make_agent
from rov_gym.scenarios import get_scenario

AGENTS = ("nmpc-ekf", "nmpc", "pid-ff-kf")
SCENARIOS = ("paper", "heavy-payload")


def step_times(name: str, scenario: str, seeds: list[int]) -> dict:
    """Every ``predict`` time (s) of ``name`` over ``seeds`` of ``scenario``, and the costs."""
    from rov_gym.metrics import episode_metrics
    from rov_gym.rollout import run_episode

    env = get_scenario(scenario).make_env()
    agent = make_agent(name, env)
    predict = agent.predict
    times: list[float] = []

    def timed(*args, **kwargs):
        clock = time.perf_counter()
        out = predict(*args, **kwargs)
        times.append(time.perf_counter() - clock)
        return out

    agent.predict = timed
    costs = [episode_metrics(run_episode(agent, env, s), env.config).cost for s in seeds]
    return {"times": times, "cost": float(np.mean(costs)), "period": env.config.control_period}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", default=",".join(AGENTS), help="comma-separated agents")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated")
    parser.add_argument("--seeds", type=int, default=3, help="episodes per scenario (seeds 0..)")
    parser.add_argument("--json", default=None, help="also write the figures to this file")
    args = parser.parse_args(argv)
    seeds = list(range(args.seeds))
    rows = []
    print("| agent | scenario | task cost | median (ms) | p99 (ms) | max (ms) | p99 / period |")
    print("|---|---|---|---|---|---|---|")
    for scenario in args.scenarios.split(","):
        for name in args.agents.split(","):
            r = step_times(name, scenario, seeds)
            t = 1e3 * np.asarray(r["times"])
            row = {"agent": name, "scenario": scenario, "cost": r["cost"],
                   "median_ms": float(np.median(t)), "p99_ms": float(np.percentile(t, 99)),
                   "max_ms": float(t.max()), "period_ms": 1e3 * r["period"]}  # fmt: skip
            rows.append(row)
            print(f"| `{name}` | {scenario} | {row['cost']:.4f} | {row['median_ms']:.2f} | "
                  f"{row['p99_ms']:.2f} | {row['max_ms']:.1f} | "
                  f"{row['p99_ms'] / row['period_ms']:.2f} |", flush=True)  # fmt: skip
    if args.json:
        from rov_gym.atomic import atomic_write_json

        atomic_write_json(Path(args.json), {"seeds": seeds, "rows": rows}, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
