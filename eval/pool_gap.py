"""Where the paper's pool gap comes from: the ``pool`` scenario built up one condition at a time.

The paper blames its simulation-to-pool gap (Tables II-III against IV-V) on
added-mass approximations, an inaccurate linear model, sensor communication
errors and a controller slow against the vehicle. This script starts from the
``paper`` scenario, adds the ``pool`` scenario's conditions one group at a time,
and scores PD and MPC+PD after each, so that each condition's share of the
degradation can be read off::

    python -m rov_gym.eval.pool_gap            # 10 seeds, about a minute on 2 cores
    python -m rov_gym.eval.pool_gap --episodes 3 --buoyancy 1.02
    python -m rov_gym.eval.pool_gap --agents pd,ppo,td3 --episodes 3   # any agents, families too

``--buoyancy F`` adds a last row with the plant's buoyancy scaled by ``F``: the
paper's pool thrusts (83-88 N RMS) are far above what tracking the dive needs,
and a static load such as a trim error is the simplest thing that makes a
controller spend them.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from rov_gym.eval.specs import AgentSpec, build_agent, resolve_agents
from rov_gym.metrics import episode_metrics
from rov_gym.rollout import run_episode
from rov_gym.scenarios import get_scenario, merge_kwargs

AGENTS = ("pd", "mpc-pd")


def stages(buoyancy: float | None = None) -> list[tuple[str, dict]]:
    """(label, env kwargs) from ``paper`` to ``pool``, each adding one group of conditions."""
    paper = get_scenario("paper").env_kwargs
    pool = get_scenario("pool").env_kwargs
    sensor = {"sensor": pool["sensor"]}
    timing = {"control_period": pool["control_period"], "actuation_delay": pool["actuation_delay"]}
    mismatch = {"mismatch": pool["mismatch"]}
    out = [
        ("paper", paper),
        ("+ sensor communication errors", merge_kwargs(paper, sensor)),
        ("+ slow controller and delay", merge_kwargs(paper, sensor | timing)),
        ("+ model mismatch (= pool)", merge_kwargs(paper, sensor | timing | mismatch)),
    ]
    if buoyancy is not None:
        extra = {"mismatch": pool["mismatch"] | {"buoyancy": buoyancy}}
        out.append((f"+ buoyancy x{buoyancy}", merge_kwargs(paper, sensor | timing | extra)))
    return out


def score(agent: str | AgentSpec, env_kwargs: dict, seeds: Sequence[int]) -> dict:
    """Mean task cost, depth MSE, pitch MSE, vertical-thrust RMS and early ends over
    ``seeds``; ``agent`` is anything ``rov-leaderboard --agents`` takes, or its resolved
    spec (a family: the mean over its training runs too)."""
    from rov_gym import PoseiBoTDepthEnv

    (spec,) = resolve_agents([agent]) if isinstance(agent, str) else (agent,)
    rows = []
    for run in spec.runs():
        for seed in seeds:
            env = PoseiBoTDepthEnv(**env_kwargs)
            rows.append(episode_metrics(run_episode(build_agent(run, env), env, seed), env.config))
    return {
        "cost": float(np.mean([m.cost for m in rows])),
        "mse_z": float(np.mean([m.mse_z for m in rows])),
        "mse_pitch": float(np.mean([m.mse_pitch for m in rows])),
        "rms": float(np.mean([0.5 * (m.rms_t3 + m.rms_t4) for m in rows])),
        "early": sum(m.terminated for m in rows),
        "episodes": len(rows),
    }


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10, help="seeds 0..N-1 (default 10)")
    parser.add_argument(
        "--agents",
        default=",".join(AGENTS),
        help="comma-separated agents as rov-leaderboard --agents takes them (default pd,mpc-pd)",
    )
    parser.add_argument(
        "--buoyancy", type=float, default=None, help="also a row with the plant's buoyancy x F"
    )
    args = parser.parse_args(argv)
    if not 1 <= args.episodes <= 100_000:
        parser.error(f"--episodes must be in [1, 100000], got {args.episodes}")
    seeds = range(args.episodes)
    try:
        agents = resolve_agents([a.strip() for a in args.agents.split(",") if a.strip()])
    except ValueError as e:  # UnknownAgentError included
        parser.error(str(e))
    header = (
        "| conditions | agent | task cost | MSE z (m²) | MSE pitch (deg²) | RMS T3/T4 (N) | early |"
    )
    print(header)
    print("|---|---|---|---|---|---|---|")
    for label, kwargs in stages(args.buoyancy):
        for agent in agents:
            r = score(agent, kwargs, seeds)
            print(
                f"| {label} | {agent.name} | {r['cost']:.4g} | {r['mse_z']:.4g} | "
                f"{r['mse_pitch']:.4g} | {r['rms']:.3g} | {r['early']}/{r['episodes']} |"
            )
    if {"pd", "mpc-pd"} & {a.name for a in agents}:
        print("| paper's pool (Tables IV-V) | pd | | 0.4869 | 0.1360 | 83.4 / 88.3 | |")
        print("| paper's pool (Tables IV-V) | mpc-pd | | 0.0969 | 0.1367 | 72.4 / 75.4 | |")


if __name__ == "__main__":
    main()
