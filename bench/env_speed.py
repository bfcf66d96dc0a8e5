"""Single-environment speed: PoseiBoT-Depth-v0 against Pendulum-v1, both through gym.make.

Run ``python bench/env_speed.py``. Both are measured in the same process,
alternately, several rounds each, and the best round of each is kept (the
least disturbed by other load on a shared machine); the ratio is the figure
that issue targets are stated in.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import rov_gym  # noqa: F401  (registers the env)


def steps_per_second(env: gym.Env, n: int, seed: int = 0) -> float:
    """Steps per second of ``env`` under a fixed action, resetting at episode ends."""
    env.reset(seed=seed)
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    t = time.perf_counter()
    for _ in range(n):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return n / (time.perf_counter() - t)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="steps per round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--json", help="also write the results to this JSON file")
    args = parser.parse_args()
    ours, pendulum = gym.make("PoseiBoT-Depth-v0"), gym.make("Pendulum-v1")
    best = {"PoseiBoT-Depth-v0": 0.0, "Pendulum-v1": 0.0}
    for _ in range(args.rounds):
        best["PoseiBoT-Depth-v0"] = max(
            best["PoseiBoT-Depth-v0"], steps_per_second(ours, args.steps)
        )
        best["Pendulum-v1"] = max(best["Pendulum-v1"], steps_per_second(pendulum, args.steps))
    ratio = best["PoseiBoT-Depth-v0"] / best["Pendulum-v1"]
    for name, rate in best.items():
        print(f"{name:20s} {rate:10.0f} steps/s")
    print(f"ratio PoseiBoT / Pendulum: {ratio:.2f} (target >= 0.5)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"steps_per_s": best, "ratio": ratio}, f, indent=2)


if __name__ == "__main__":
    main()
