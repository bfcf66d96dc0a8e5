"""The speed suite of rov-gym: every figure beside its reference, measured in the same run.

Run ``python bench/run_all.py`` (``--help`` for options; ``--quick`` for a short check).
It prints, and writes as JSON (default ``bench/results.json``):

- single env steps/s through ``gym.make`` against Pendulum-v1 (``bench/env_speed.py``);
- batched env-steps/s (:mod:`rov_gym.vector`) at N = 1, 64, 1024 against
  ``SyncVectorEnv`` of the single env at the same N, with the vehicles held at hover
  trim (whole 60 s episodes: the workload of a controller that keeps them in the
  pool), and at N = 1024 under zero thrust and random commands (vehicles that leave
  the pool: short episodes and frequent resets);
- resident memory of the batched env at N = 1024 (a fresh process: RSS after the
  imports, then after construction and 1000 steps);
- the first ``gym.make`` + ``reset`` + ``step`` in a fresh process, with numba's cache
  cold (an empty ``NUMBA_CACHE_DIR``: the kernel is compiled) and warm;
- MPC per-step solve time per solver (``bench/mpc_speed.py``, when present);
- the wall time of the default leaderboard (``rov-leaderboard``, batched by default, and
  with ``--no-batched``: one env per episode);
- training steps/s of ``rov-train``'s own setup (the batched env, the YAML settings of
  ``train/<algo>.yaml``, one torch thread) for PPO, SAC and TD3, with the update-to-data
  ratio of each, beside PPO on Pendulum-v1 through ``DummyVecEnv``.

Throughput figures are the best of alternating rounds (the least disturbed by other
load on a shared machine). Every figure is printed beside a reference measured in the same
run (Pendulum-v1, ``SyncVectorEnv``, the interpreter's own memory); the targets of
:data:`TARGETS` are a ratio for the single env and absolute for the rest (issues 12 and
13; docs/speed.md).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import rov_gym  # noqa: F401  (registers the env)
from rov_gym.atomic import atomic_write_json

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from env_speed import steps_per_second  # noqa: E402  (bench/ is not a package)

ENV_ID = "PoseiBoT-Depth-v0"


def _numba_info() -> dict:
    """numba's version and the threading layer its parallel kernel runs on."""
    import numba

    out = {"version": numba.__version__}
    try:
        out["threading_layer"] = numba.threading_layer()
    except ValueError:  # no parallel function has run yet in this process
        out["threading_layer"] = os.environ.get("NUMBA_THREADING_LAYER", "default")
    return out


SECTIONS = ("single", "vector", "memory", "startup", "mpc", "leaderboard", "training")
TARGETS = {
    "single_ratio": 1.0,
    "vector_steps_per_s_1024": 3_000_000,
    "vector_steps_per_s_1024_resets": 2_000_000,
    "vector_speedup_1024": 20.0,
    "memory_mb_1024": 50.0,
    "warm_start_s": 2.0,
    "ppo_steps_per_s": 15_000,
    "leaderboard_s": 60.0,
}


def _verdict(value: float, target: float, below: bool = False) -> str:
    ok = value <= target if below else value >= target
    return f"(target {'<=' if below else '>='} {target:g}: {'met' if ok else 'NOT met'})"


#: Action workloads of the batched-env rows (the same actions for both envs of a row).
ACTIONS = {
    "hover": "hover trim on T3/T4 (vehicles hold depth: 60 s episodes, truncations only)",
    "zero": "zero thrust (the buoyant vehicles surface after about 7 s: a reset every ~70 steps)",
    "random": "uniform in [-0.3, 0.3] (vehicles leave the pool: frequent resets)",
}


def _action_batches(n: int, n_act: int, kind: str, count: int = 16) -> np.ndarray:
    """A fixed cycle of action batches of one :data:`ACTIONS` kind (drawn once, outside
    the timed loop)."""
    if kind == "hover":
        from rov_gym.baselines.linearize import trim_thrust
        from rov_gym.vehicle import VehicleParams

        params = VehicleParams()
        trim = np.asarray(trim_thrust(params))[4 - n_act :] / params.thrust_limit
        return np.broadcast_to(trim, (count, n, n_act)).astype(np.float32)
    if kind == "zero":
        return np.zeros((count, n, n_act), dtype=np.float32)
    rng = np.random.default_rng(0)
    return rng.uniform(-0.3, 0.3, (count, n, n_act)).astype(np.float32)


def vector_rate(envs: gym.vector.VectorEnv, steps: int, batches: np.ndarray) -> tuple[float, float]:
    """Env-steps per second of a vector env under a cycle of action batches, and the
    mean episode length (env-steps per finished episode) seen while timing."""
    envs.reset(seed=0)
    for b in batches[:2]:  # warm up caches and lazy allocations
        envs.step(b)
    ended = 0
    t = time.perf_counter()
    for i in range(steps):
        _, _, terminated, truncated, _ = envs.step(batches[i % len(batches)])
        ended += int(np.count_nonzero(terminated | truncated))
    rate = steps * envs.num_envs / (time.perf_counter() - t)
    return rate, steps * envs.num_envs / max(ended, 1)


# ------------------------------------------------------------------------- sections
def bench_single(rounds: int, steps: int) -> dict[str, Any]:
    ours, pendulum = gym.make(ENV_ID), gym.make("Pendulum-v1")
    best = {ENV_ID: 0.0, "Pendulum-v1": 0.0}
    for _ in range(rounds):
        best[ENV_ID] = max(best[ENV_ID], steps_per_second(ours, steps))
        best["Pendulum-v1"] = max(best["Pendulum-v1"], steps_per_second(pendulum, steps))
    ratio = best[ENV_ID] / best["Pendulum-v1"]
    print(
        f"single env (gym.make)        {best[ENV_ID]:>11.0f} steps/s   Pendulum-v1 "
        f"{best['Pendulum-v1']:>9.0f} steps/s   ratio {ratio:.2f} "
        f"{_verdict(ratio, TARGETS['single_ratio'])}"
    )
    return {"steps_per_s": best, "ratio": ratio, "target_ratio": TARGETS["single_ratio"]}


def bench_vector(
    rounds: int, budget_s: float, sizes: list[int], actions: str = "hover"
) -> dict[str, Any]:
    """Batched env against SyncVectorEnv at each N, the same actions for both."""
    out: dict[str, Any] = {}
    for n in sizes:
        batched = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
        sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync")
        batches = _action_batches(n, batched.single_action_space.shape[0], actions)
        # size each measurement to about budget_s from a short probe
        probe = {
            "batched": vector_rate(batched, 3, batches)[0],
            "sync": vector_rate(sync, 2, batches)[0],
        }
        steps = {k: max(3, int(budget_s * v / n)) for k, v in probe.items()}
        best = {"batched": 0.0, "sync": 0.0}
        length = float("nan")
        for _ in range(rounds):
            rate, length = vector_rate(batched, steps["batched"], batches)
            best["batched"] = max(best["batched"], rate)
            best["sync"] = max(best["sync"], vector_rate(sync, steps["sync"], batches)[0])
        speedup = best["batched"] / best["sync"]
        row = {
            "num_envs": n,
            "actions": ACTIONS[actions],
            "mean_episode_steps": length,
            "threads": "numba threads" if batched.unwrapped._sim.parallel else "one thread",
            "batched_env_steps_per_s": best["batched"],
            "sync_env_steps_per_s": best["sync"],
            "speedup": speedup,
        }
        note = ""
        if n == 1024 and actions == "hover":
            note = (
                f" {_verdict(best['batched'], TARGETS['vector_steps_per_s_1024'])[:-1]}; "
                f"speedup {_verdict(speedup, TARGETS['vector_speedup_1024'])[1:]}"
            )
        elif n == 1024:
            note = " " + _verdict(best["batched"], TARGETS["vector_steps_per_s_1024_resets"])
        label = f"N={n}, {actions}"
        print(
            f"batched env {label:<17} ({row['threads']}) {best['batched']:>9.0f} env-steps/s   "
            f"SyncVectorEnv {best['sync']:>9.0f}   x{speedup:.1f} (episodes of "
            f"{min(length, 99999):.0f} steps){note}"
        )
        out[str(n)] = row
        batched.close()
        sync.close()
    return out


_MEMORY_CHILD = r"""
import json, os, sys
import numpy as np
import gymnasium as gym
import rov_gym
from rov_gym.vector import PoseiBoTDepthVectorEnv

def rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20

def hwm_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")

n, steps = int(sys.argv[1]), int(sys.argv[2])
process_before = rss_mb()
# the compiled kernel (numba and LLVM's code, loaded from the cache) is a fixed cost of the
# process: load it with a one-vehicle env first, so that the figure is the env's own
small = PoseiBoTDepthVectorEnv(1, parallel=n >= 256)
small.reset(seed=0)
small.step(np.zeros((1, small.single_action_space.shape[0]), dtype=np.float32))
before, hwm_before = rss_mb(), hwm_mb()
env = PoseiBoTDepthVectorEnv(n)
env.reset(seed=0)
a = np.zeros((n, env.single_action_space.shape[0]), dtype=np.float32)
for _ in range(steps):
    env.step(a)
print(json.dumps({"rss_after_imports_mb": process_before, "rss_after_kernel_mb": before,
                  "rss_after_mb": rss_mb(), "peak_before_mb": hwm_before,
                  "peak_after_mb": hwm_mb()}))
"""


def bench_memory(n: int = 1024, steps: int = 1000) -> dict[str, Any]:
    """RSS of the batched env in a fresh process, beyond the interpreter and its imports."""
    proc = subprocess.run(
        [sys.executable, "-c", _MEMORY_CHILD, str(n), str(steps)],
        capture_output=True,
        text=True,
        check=True,
    )
    m = json.loads(proc.stdout.strip().splitlines()[-1])
    m["num_envs"], m["steps"] = n, steps
    m["rss_delta_mb"] = m["rss_after_mb"] - m["rss_after_kernel_mb"]
    m["kernel_mb"] = m["rss_after_kernel_mb"] - m["rss_after_imports_mb"]
    m["peak_delta_mb"] = m["peak_after_mb"] - m["peak_before_mb"]
    print(
        f"memory, batched env N={n}     {m['rss_delta_mb']:>8.1f} MB resident for the env after "
        f"{steps} steps (peak +{m['peak_delta_mb']:.1f} MB), beyond the interpreter and imports "
        f"({m['rss_after_imports_mb']:.0f} MB) and the compiled kernel ({m['kernel_mb']:.0f} MB) "
        f"{_verdict(m['rss_delta_mb'], TARGETS['memory_mb_1024'], below=True)}"
    )
    return m


_ROW = re.compile(
    r"^(?P<label>\S.{0,43}?)\s+(?P<median>\d+\.\d)\s+(?P<p99>\d+\.\d)\s+(?P<flag>.+)$"
)


def bench_mpc(episodes: int, timeout: float) -> dict[str, Any]:
    script = HERE / "mpc_speed.py"
    if not script.exists():
        print("MPC per-step time            not available (bench/mpc_speed.py is missing)")
        return {"available": False}
    try:
        proc = subprocess.run(
            [sys.executable, str(script), "--episodes", str(episodes)],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        print(f"MPC per-step time            not available (timed out after {timeout:.0f} s)")
        return {"available": False, "reason": "timeout"}
    if proc.returncode != 0:
        print("MPC per-step time            not available (bench/mpc_speed.py failed)")
        return {"available": False, "reason": proc.stderr[-2000:]}
    rows = {}
    for line in proc.stdout.splitlines():
        if not line.strip():
            if rows:
                break  # the table ends at the first blank line after it
            continue
        match = _ROW.match(line.rstrip())
        if match:
            rows[match["label"].strip()] = {
                "median_us": float(match["median"]),
                "p99_us": float(match["p99"]),
                "check": match["flag"].strip(),
            }
    print("MPC per-step solve time (us, median / p99), bench/mpc_speed.py:")
    for label, row in rows.items():
        print(f"  {label:<44}{row['median_us']:>9.1f}{row['p99_us']:>9.1f}")
    return {"available": True, "episodes": episodes, "rows": rows, "output": proc.stdout}


def bench_leaderboard(timeout: float) -> dict[str, Any]:
    """Wall time of the default ``rov-leaderboard`` (batched) and with ``--no-batched``."""
    exe = shutil.which("rov-leaderboard")
    if exe is None:
        print("default leaderboard          not available (no rov-leaderboard console script)")
        return {"available": False}
    walls: dict[str, float] = {}
    for mode, extra in (("batched", []), ("per_episode", ["--no-batched"])):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            try:
                proc = subprocess.run(
                    [exe, "--no-progress", "--out", tmp, *extra],
                    capture_output=True,
                    text=True,
                    timeout=timeout,
                )
            except subprocess.TimeoutExpired:
                print(f"default leaderboard          not available (over {timeout:.0f} s)")
                return {"available": False, "reason": "timeout", "timeout_s": timeout}
            walls[mode] = time.perf_counter() - t
        if proc.returncode != 0:
            print(f"default leaderboard          not available (exit {proc.returncode})")
            return {"available": False, "reason": proc.stderr[-2000:]}
    ratio = walls["per_episode"] / walls["batched"]
    print(
        f"default leaderboard          {walls['batched']:>8.1f} s wall (rov-leaderboard), "
        f"{walls['per_episode']:.1f} s with --no-batched (x{ratio:.2f}) "
        f"{_verdict(walls['batched'], TARGETS['leaderboard_s'], below=True)}"
    )
    return {
        "available": True,
        "wall_s": walls["batched"],
        "per_episode_wall_s": walls["per_episode"],
        "cpu_count": os.cpu_count(),
        "load_average": list(os.getloadavg()),
    }


_STARTUP_CHILD = r"""
import time
t = time.perf_counter()
import numpy as np
import gymnasium as gym
import rov_gym
env = gym.make("PoseiBoT-Depth-v0")
env.reset(seed=0)
env.step(np.zeros(2, dtype=np.float32))
print(time.perf_counter() - t)
"""


def bench_startup() -> dict[str, Any]:
    """The first make + reset + step in a fresh process, numba's cache cold, then warm."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold", "warm"):
            proc = subprocess.run([sys.executable, "-c", _STARTUP_CHILD], capture_output=True,
                                  text=True, check=True, env=env)  # fmt: skip
            out[f"{label}_s"] = float(proc.stdout.strip().splitlines()[-1])
    print(
        f"first make+reset+step        {out['cold_s']:>8.2f} s with numba's cache cold "
        f"(the kernel compiles), {out['warm_s']:.2f} s warm "
        f"{_verdict(out['warm_s'], TARGETS['warm_start_s'], below=True)}"
    )
    return out


_TRAIN_CHILD = r"""
import json, sys, time
import torch
torch.set_num_threads(1)
from pathlib import Path
import tempfile

which, steps = sys.argv[1], int(sys.argv[2])
if which == "pendulum-ppo":
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor
    env = VecMonitor(DummyVecEnv([lambda: gym.make("Pendulum-v1")] * 4))
    model = PPO("MlpPolicy", env, n_steps=512, batch_size=64, n_epochs=10, seed=0, device="cpu")
    info = {"settings": "SB3 PPO defaults but n_steps=512, batch_size=64, 4 DummyVecEnv envs"}
else:
    from rov_gym.train import hyperparams as hp
    from rov_gym.train.training import TrainConfig, build
    params = hp.validate(which, hp.load_defaults(which, "PoseiBoT-Depth-v0"))
    config = TrainConfig(algo=which, env_id="PoseiBoT-Depth-v0", seed=0, timesteps=steps,
                         out=Path(tempfile.mkdtemp()), hyperparams=params, tensorboard=False)
    model, env, _ = build(config)
    n_envs = params.get("n_envs", 1)
    tf = params.get("train_freq", 1)
    tf = tf[0] if isinstance(tf, (list, tuple)) else tf
    gs = params.get("gradient_steps", 1)
    utd = None if which == "ppo" else (n_envs * tf if gs == -1 else gs) / (n_envs * tf)
    info = {"settings": f"train/{which}.yaml, {n_envs} sub-envs of the batched env",
            "update_to_data": utd}
t = time.perf_counter()
model.learn(steps)
wall = time.perf_counter() - t
print(json.dumps({"steps": model.num_timesteps, "wall_s": wall, **info}))
"""


def bench_training(rounds: int, steps: dict[str, int]) -> dict[str, Any]:
    """Training steps/s of rov-train's setup per algorithm, each in a fresh process."""
    out: dict[str, Any] = {}
    for which, n in steps.items():
        best = None
        for _ in range(rounds):
            proc = subprocess.run([sys.executable, "-c", _TRAIN_CHILD, which, str(n)],
                                  capture_output=True, text=True, check=True)  # fmt: skip
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            r["steps_per_s"] = r["steps"] / r["wall_s"]
            if best is None or r["steps_per_s"] > best["steps_per_s"]:
                best = r
        out[which] = best
        note = ""
        if which == "ppo":
            note = " " + _verdict(best["steps_per_s"], TARGETS["ppo_steps_per_s"])
        utd = best.get("update_to_data")
        utd_text = f", {utd:.3g} gradient steps per env step" if utd is not None else ""
        print(f"training {which:<13}       {best['steps_per_s']:>9.0f} env-steps/s "
              f"({best['settings']}{utd_text}){note}")  # fmt: skip
    return out


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write atomically: a temporary file in the same folder, then os.replace."""
    atomic_write_json(path, data, indent=2, default=float)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", default=str(HERE / "results.json"), help="result file")
    parser.add_argument(
        "--only", nargs="+", choices=SECTIONS, default=list(SECTIONS), help="sections to run"
    )
    parser.add_argument("--skip", nargs="+", choices=SECTIONS, default=[], help="sections to skip")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds per figure")
    parser.add_argument("--quick", action="store_true", help="short runs, to check the script")
    parser.add_argument("--leaderboard-timeout", type=float, default=3600.0, help="s")
    args = parser.parse_args(argv)
    sections = [s for s in args.only if s not in args.skip]
    quick = args.quick
    rounds = 1 if quick else args.rounds
    results: dict[str, Any] = {
        "command": "python bench/run_all.py "
        + " ".join(argv if argv is not None else sys.argv[1:]),
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "gymnasium": gym.__version__,
            "numba": _numba_info(),
            "cpu_count": os.cpu_count(),
            "load_average_at_start": os.getloadavg(),
            "platform": platform.platform(),
        },
        "targets": TARGETS,
    }
    t0 = time.perf_counter()
    if "single" in sections:
        results["single"] = bench_single(rounds, 2000 if quick else 20000)
    if "vector" in sections:
        budget = 0.2 if quick else 1.5
        # the workload of a controller that keeps the vehicles in the pool: whole episodes
        results["vector"] = bench_vector(rounds, budget, [1, 64, 1024], "hover")
        # vehicles that leave the pool: short episodes, each reset drawing a fresh block
        results["vector_zero_actions"] = bench_vector(rounds, budget, [1024], "zero")
        results["vector_random_actions"] = bench_vector(rounds, budget, [1024], "random")
    if "memory" in sections:
        results["memory"] = bench_memory(1024, 100 if quick else 1000)
    if "startup" in sections:
        results["startup"] = bench_startup()
    if "mpc" in sections:
        results["mpc"] = bench_mpc(1, 120 if quick else 1800)
    if "leaderboard" in sections:
        results["leaderboard"] = bench_leaderboard(60 if quick else args.leaderboard_timeout)
    if "training" in sections:
        budget = {"ppo": 16384 * (1 if quick else 8), "sac": 4000 if quick else 40000,
                  "td3": 4000 if quick else 40000, "pendulum-ppo": 2048 if quick else 16384}  # fmt: skip
        results["training"] = bench_training(rounds, budget)
    results["machine"]["load_average_at_end"] = os.getloadavg()
    results["machine"]["numba"] = _numba_info()  # the threading layer is known once used
    results["total_wall_s"] = time.perf_counter() - t0
    write_json(Path(args.json), results)
    print(f"results written to {args.json} ({results['total_wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
