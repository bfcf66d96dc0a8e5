"""Score trained agent directories against the PD baseline on the leaderboard's test seeds.

``python -m rov_gym.train.compare eval/agents/ppo/seed_0 ...`` prints, for each agent and for
PD (``rov_gym.baselines.make_agent("pd", env)``; MPC+PD too where it can be built), the
leaderboard's figures (:mod:`rov_gym.metrics`: task cost, mse_z, mse_pitch, rms_t3, rms_t4)
over seeds 1000-1009, and with ``--json FILE`` writes them.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from rov_gym.train.agent_io import atomic_write_json, load_agent
from rov_gym.train.training import evaluate

TEST_SEEDS = tuple(range(1000, 1010))
ENV_ID = "PoseiBoT-Depth-v0"
FIGURES = ("cost", "mse_z", "mse_pitch", "rms_t3", "rms_t4", "terminations")


def score_agent(agent, env_kwargs: dict, seeds: Sequence[int]) -> dict:
    """Figures of :func:`rov_gym.train.training.evaluate` for any agent with ``predict`` and
    ``reset``; a learned agent's transforms get each episode's own loop (``set_loop``)."""
    pipeline = getattr(agent, "pipeline", None)
    loop = pipeline.set_loop if pipeline else None
    return evaluate(lambda o: agent.predict(o)[0], ENV_ID, env_kwargs, seeds, reset=agent.reset,
                    loop=loop)  # fmt: skip


def baseline_scores(env_kwargs: dict, seeds: Sequence[int]) -> dict:
    """The classical agents of ``baselines`` that can be built here, by name."""
    import gymnasium as gym

    import rov_gym  # noqa: F401

    out = {}
    try:
        from rov_gym import baselines
    except ImportError as e:
        print(f"baselines cannot be imported ({e}); no classical agents", file=sys.stderr)
        return out
    for name in ("pd", "mpc-pd"):
        env = gym.make(ENV_ID, **env_kwargs)
        try:
            agent = baselines.make_agent(name, env)
        except Exception as e:  # a baseline that cannot be built is reported, not fatal
            print(f"baseline {name!r} not available: {e}", file=sys.stderr)
            continue
        out[name] = score_agent(agent, env_kwargs, seeds)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: print the comparison table."""
    p = argparse.ArgumentParser(prog="python -m rov_gym.train.compare", description=__doc__)
    p.add_argument("agents", nargs="+", type=Path, help="agent directories")
    p.add_argument("--seeds", type=int, nargs=2, default=(1000, 1010), metavar=("FIRST", "STOP"))
    p.add_argument("--no-baselines", action="store_true")
    p.add_argument("--json", type=Path, default=None, help="also write the figures here")
    args = p.parse_args(argv)
    seeds = tuple(range(*args.seeds))
    rows = {}
    for path in args.agents:
        agent = load_agent(path)
        rows[f"{agent.metadata['algo']} ({path})"] = score_agent(
            agent, agent.metadata["env_kwargs"], seeds
        )
    if not args.no_baselines:
        rows.update(baseline_scores({}, seeds))
    print(f"seeds {seeds[0]}-{seeds[-1]}, {ENV_ID}")
    print(
        "| agent | task cost | MSE z (m^2) | MSE pitch (deg^2) | RMS T3 (N) | RMS T4 (N) | left the pool |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        print(
            f"| {name} | {r['cost']:.4g} | {r['mse_z']:.3g} | {r['mse_pitch']:.3g} | "
            f"{r['rms_t3']:.3g} | {r['rms_t4']:.3g} | {r['terminations']} |"
        )
    if args.json:
        atomic_write_json(args.json, {n: {k: r[k] for k in FIGURES} for n, r in rows.items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
