"""Env-steps per CPU-second on one thread: a kernel A/B that a loaded machine cannot blur.

``python bench/kernel_cpu.py [--rounds R] [--json PATH]`` prints, as one JSON line, the
steps per CPU-second (``time.process_time``, this process alone) of the single env
through ``gym.make`` at hover trim (resetting at episode ends) and of the batched env at
N = 64 and N = 1024 on the calling thread (``parallel=False``) at hover trim and under
zero thrust (a reset every ~70 steps), each the best of ``R`` rounds of about 0.5 s.
``--draws`` times a block of the kernel's random draws against numpy's instead.

Wall-clock throughput on a machine shared with other processes measures the share of
the cores this process got; CPU time measures the work of a step, which is what a
change of the kernel changes. To compare two commits, run this script from each
(a ``git worktree`` of the old commit with its own venv, ``pip install --no-deps -e``)
in alternation and compare the best figures; docs/speed.md, "Measured changes", has the
results. The threaded step's gain on top (N >= 256 uses numba's threads) is the wall-clock
figure of ``bench/run_all.py --only vector`` on an idle machine.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import rov_gym
from rov_gym.vector import PoseiBoTDepthVectorEnv

CLOCK = time.process_time


def _trim(n_act: int = 2) -> np.ndarray:
    from rov_gym.baselines.linearize import trim_thrust
    from rov_gym.vehicle import VehicleParams

    params = VehicleParams()
    return (np.asarray(trim_thrust(params))[4 - n_act :] / params.thrust_limit).astype(np.float32)


def batched_rate(n: int, kind: str, rounds: int, seconds: float = 0.5) -> float:
    """Env-steps per CPU-second of the batched env at ``n`` on the calling thread."""
    env = PoseiBoTDepthVectorEnv(n, parallel=False)
    shape = (n, env.single_action_space.shape[0])
    a = np.broadcast_to(_trim(), shape).copy() if kind == "hover" else np.zeros(shape, np.float32)
    env.reset(seed=0)
    env.step(a)
    best = 0.0
    for _ in range(rounds):
        steps, t = 0, CLOCK()
        while CLOCK() - t < seconds:
            for _ in range(5):
                env.step(a)
            steps += 5
        best = max(best, steps * n / (CLOCK() - t))
    return best


def single_rate(rounds: int, seconds: float = 0.5) -> float:
    """Steps per CPU-second of the single env through ``gym.make`` at hover trim."""
    env = gym.make(rov_gym.ENV_ID)
    env.reset(seed=0)
    a = _trim()
    best = 0.0
    for _ in range(rounds):
        steps, t = 0, CLOCK()
        while CLOCK() - t < seconds:
            for _ in range(100):
                _, _, terminated, truncated, _ = env.step(a)
                if terminated or truncated:
                    env.reset()
            steps += 100
        best = max(best, steps / (CLOCK() - t))
    return best


def draw_cost(rounds: int, n: int = 1024) -> dict:
    """CPU ns per env-step of a block of standard normals (64 steps x 13 per sub-env) drawn
    in the kernel (``kernel.draw_block``) and by numpy (``Generator.standard_normal(out=)``),
    the same generators and blocks; the two give the same numbers."""
    from rov_gym import kernel

    rngs = [np.random.default_rng(i) for i in range(n)]
    gens = np.array([kernel.generator_row(r) for r in rngs])
    normals = np.zeros((n, kernel.BLOCK, kernel.N_NORMALS))
    spare = np.zeros((1, kernel.N_UNIFORMS))
    kernel.draw_block(gens[0], normals[0], spare, False)  # compile or load
    best = {"kernel": np.inf, "numpy": np.inf}
    for _ in range(rounds):
        t = CLOCK()
        for i in range(n):
            kernel.draw_block(gens[i], normals[i], spare, False)
        best["kernel"] = min(best["kernel"], CLOCK() - t)
        t = CLOCK()
        for i in range(n):
            rngs[i].standard_normal(out=normals[i])
        best["numpy"] = min(best["numpy"], CLOCK() - t)
    return {f"draws_ns_per_env_step_{k}": 1e9 * v / (n * kernel.BLOCK) for k, v in best.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--json", type=Path, default=None, help="also write the figures here")
    p.add_argument("--draws", action="store_true", help="time the random draws alone instead")
    args = p.parse_args(argv)
    if args.rounds < 1:
        p.error("--rounds must be >= 1")
    if args.draws:
        print(json.dumps({k: round(v, 1) for k, v in draw_cost(args.rounds).items()}))
        return 0
    out = {
        "single": single_rate(args.rounds),
        "N64_hover": batched_rate(64, "hover", args.rounds),
        "N1024_hover": batched_rate(1024, "hover", args.rounds),
        "N1024_zero": batched_rate(1024, "zero", args.rounds),
    }
    out = {k: round(v) for k, v in out.items()}
    out["tree"] = str(Path(rov_gym.__file__).resolve().parents[1])
    print(json.dumps(out))
    if args.json is not None:
        from rov_gym.atomic import atomic_write_json

        atomic_write_json(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
