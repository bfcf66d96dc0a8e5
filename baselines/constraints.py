"""Constraints that count: saturation, clipping and the worth of handling the limits.

``python -m rov_gym.baselines.constraints`` runs agents on a scenario (default
``heavy-payload``, seeds 0-9) and prints, per agent: the task cost, the depth MSE, the
share of steps with a saturated command (the leaderboard's ``saturated``: ``|a| >= 0.999``),
the steps whose command had to be clipped to the thrust limits (a constraint violation of
the controller's output, ``stats["clipped"]``) and the largest excess over a limit, and
the cost of each agent relative to ``lqr-preview``, the same cost without constraints.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

import numpy as np

#: The agents compared by default: the constrained MPCs, the regulator, the PIDs.
AGENTS = ("mpc-task", "lqr-preview", "mpc", "mpc-pd", "pid-ff", "pd")
#: A second constrained/unconstrained pair on the MPC's own (tuned) weights: the
#: pitch-aware model (no loop added after it, so no thrust margin) with its hard limits, and
#: the same cost without them (the penalty MPC with zero penalty is the unconstrained LQ).
VARIANTS: dict[str, tuple[str, dict]] = {
    "mpc-dp-limits": ("mpc", {"model": "depth-pitch", "thrust_margin": 0.0}),
    "mpc-dp-unconstrained": ("penalty-mpc", {"model": "depth-pitch",
                                                     "penalty_weight": 0.0}),
    # the nonlinear MPC (the plant's drag and buoyancy in its model) with its limits in the
    # QP, and the same plan without them, clipped by the thrusters
    "nmpc-ekf-unconstrained": ("nmpc-ekf", {"constrained": False}),
}  # fmt: skip


def constraint_rows(agents: Sequence[str], scenario: str, seeds: Sequence[int]) -> list[dict]:
    """Per agent: cost, MSE, saturated share, clipped steps, max violation (means over seeds)."""
    from rov_gym.baselines import make_agent
    from rov_gym.metrics import episode_metrics
    from rov_gym.rollout import run_episode
    from rov_gym.scenarios import get_scenario

    rows = []
    for name in agents:
        env = get_scenario(scenario).make_env()
        base, overrides = VARIANTS.get(name, (name, {}))
        agent = make_agent(base, env, **overrides)
        cfg = env.config
        metrics, clipped, worst = [], 0, 0.0
        for s in seeds:
            agent.stats.clear()
            metrics.append(episode_metrics(run_episode(agent, env, s), cfg))
            clipped += agent.stats["clipped"]
            worst = max(worst, agent.stats["max_violation"])
        steps = sum(m.steps for m in metrics)
        rows.append({
            "agent": name,
            "cost": float(np.mean([m.cost for m in metrics])),
            "mse_z": float(np.mean([m.mse_z for m in metrics])),
            "saturated": float(np.mean([m.saturation for m in metrics])),
            "clipped_share": clipped / steps,
            "max_violation": worst,
        })  # fmt: skip
    ref = next((r["cost"] for r in rows if r["agent"] == "lqr-preview"), None)
    for r in rows:
        r["vs_lqr_preview"] = None if ref is None else r["cost"] / ref
    return rows


def format_rows(rows: list[dict[str, Any]], scenario: str, seeds: Sequence[int]) -> str:
    """The rows as a markdown table."""
    lines = [f"{scenario}, seeds {seeds[0]}-{seeds[-1]}", "",
             "| agent | task cost | x lqr-preview | MSE z (m²) | saturated | clipped | "
             "max excess (N) |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        rel = "" if r["vs_lqr_preview"] is None else f"{r['vs_lqr_preview']:.4f}"
        lines.append(f"| `{r['agent']}` | {r['cost']:.4f} | {rel} | {r['mse_z']:.3g} | "
                     f"{100 * r['saturated']:.1f} % | {100 * r['clipped_share']:.1f} % | "
                     f"{r['max_violation']:.3g} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring)."""
    from rov_gym.cli_args import parse_seeds

    parser = argparse.ArgumentParser(prog="python -m rov_gym.baselines.constraints",
                                     description=__doc__.splitlines()[0])  # fmt: skip
    parser.add_argument("--agents", default=",".join(AGENTS + tuple(VARIANTS)),
                        help="comma-separated agents (and the variants "
                        f"{', '.join(VARIANTS)})")  # fmt: skip
    parser.add_argument("--scenario", default="heavy-payload", help="a scenario name")
    parser.add_argument("--seeds", default="0-9", help="seeds (0-9, 3,7 ...)")
    args = parser.parse_args(argv)
    try:
        seeds = parse_seeds(args.seeds)
        rows = constraint_rows([a for a in args.agents.split(",") if a], args.scenario, seeds)
    except (ValueError, KeyError) as exc:
        parser.error(str(exc))
    print(format_rows(rows, args.scenario, seeds))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
