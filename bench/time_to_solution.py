"""Time to solution: PPO from scratch until its task cost on held-out random dives is
within 1.1x the best classical agent's.

Run ``python bench/time_to_solution.py`` (``--help`` for options). For each training seed
(default 0, 1, 2) it trains PPO on ``random-dive`` (a new LSPB dive or ascent at every
reset) with the settings of a YAML file (default ``train/ppo.yaml``, the shipped
settings; ``--config`` another), through ``rov-train``'s own construction
(:func:`rov_gym.train.training.build`: the batched env, the transforms, VecNormalize, one
torch thread). After every ``--eval-freq`` env steps (at the start of a rollout, the
policy just updated) it scores the deterministic policy on the held-out seeds (default
900-929: random dives no training episode starts from, disjoint from the leaderboard's
0-9 and the tuning's 1000 on) of ``random-dive``, one episode per seed as ``rov-train``'s
own evaluation runs them (:func:`rov_gym.train.evaluation.evaluate`: the transforms'
memory reset and the episode's loop set at every episode start), with the leaderboard's
task cost (:mod:`rov_gym.metrics`), and stops at the first evaluation whose mean cost is
at most ``--factor`` (1.1) times the lowest mean cost of the classical agents
``--classical`` on the same seeds (the best classical agent there, not MPC alone). The
wall time counts everything from building the model to that evaluation, evaluations
included; the classical agents' costs are computed once before and not counted.

It prints, and writes as JSON (default ``bench/results_time_to_solution.json``): per seed
the wall time, the CPU time of this process (training is single-threaded below numba's
``PARALLEL_MIN`` sub-envs with one torch thread, so on an idle machine the two agree;
on a shared one the CPU time is the figure the load does not inflate), the env steps,
the cost reached and the time spent evaluating; the median
wall time over the seeds; every classical agent's cost on the same seeds and the best
one; the CPU count and the load average before and after (the machine may be shared:
the load says how much).

``--profile K`` instead runs K PPO iterations of the same settings and prints where an
iteration's time goes: the rollout (the policy's forward passes, the batched env, the
transforms and VecNormalize), GAE, and the update (forward and backward passes, the
optimizer, the rest of SB3's loop).
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import rov_gym
from rov_gym.atomic import atomic_write_json

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DEFAULT_CONFIG = ROOT / "train" / "ppo.yaml"
SCENARIO = "random-dive"
TARGET_S = 300.0
#: The classical agents whose best cost on the held-out dives sets the target.
CLASSICAL = ("pd", "pid", "pid-ff", "pid-ff-kf", "lqr-preview", "mpc", "mpc-task", "mpc-kf",
             "mpc-offset-free")  # fmt: skip


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else []


def _cores() -> dict:
    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    return {"cpu_count": os.cpu_count(), "usable_cpus": affinity}


def _train_config(config_file: Path, seed: int, max_steps: int, out: Path) -> Any:
    from rov_gym.scenarios import get_scenario
    from rov_gym.train import hyperparams as hpmod
    from rov_gym.train.training import TrainConfig

    hp = hpmod.validate("ppo", hpmod.load_defaults("ppo", rov_gym.ENV_ID, config_file))
    return TrainConfig(
        algo="ppo", env_id=rov_gym.ENV_ID, seed=seed, timesteps=max_steps, out=out,
        env_kwargs=dict(get_scenario(SCENARIO).env_kwargs), hyperparams=hp,
        progress_bar=False, tensorboard=False, plot=False, n_threads=1,
    )  # fmt: skip


class _Policy:
    """The training model's deterministic policy as the saved agent acts (the transforms,
    the observation normalization, the policy, the action transform), with the
    transforms' memory cleared and the episode's loop set at every episode start."""

    def __init__(self, model: Any, vec_normalize: Any, pipeline: Any) -> None:
        from rov_gym.train.evaluation import predictor

        self.pipeline = pipeline
        self.predict = predictor(model, vec_normalize, pipeline)

    def reset(self) -> None:
        """An episode starts: the memory transforms start from zero."""
        if self.pipeline:
            self.pipeline.reset()

    def set_loop(self, control_period: Any, delay_steps: Any) -> None:
        """The episode's control period (s) and delay (periods), as the env drew them."""
        if self.pipeline:
            self.pipeline.set_loop(control_period, delay_steps)


def task_cost(policy: _Policy, seeds: list[int]) -> float:
    """Mean task cost of ``policy`` on ``SCENARIO`` over ``seeds``, one episode a seed."""
    from rov_gym.scenarios import get_scenario
    from rov_gym.train.evaluation import evaluate

    kwargs = dict(get_scenario(SCENARIO).env_kwargs)
    figures = evaluate(policy.predict, rov_gym.ENV_ID, kwargs, seeds, reset=policy.reset,
                       loop=policy.set_loop)  # fmt: skip
    return figures["cost"]


def baseline_costs(seeds: list[int], names: tuple = CLASSICAL) -> dict:
    """Each classical agent's mean task cost on ``SCENARIO`` over ``seeds`` (the
    leaderboard's agents, tuned settings); one that cannot be built here is left out."""
    from rov_gym.scenarios import get_scenario
    from rov_gym.train.evaluation import baseline_figures

    kwargs = dict(get_scenario(SCENARIO).env_kwargs)
    figures = baseline_figures(rov_gym.ENV_ID, kwargs, seeds, names)
    return {name: figures[name.upper()]["cost"] for name in names if name.upper() in figures}


def solve(config_file: Path, seed: int, target: float, eval_freq: int, seeds: list[int],
          max_steps: int) -> dict:  # fmt: skip
    """Train one seed until the cost on ``seeds`` is at most ``target``; its figures."""
    from stable_baselines3.common.callbacks import BaseCallback

    from rov_gym.train.training import build
    from rov_gym.wrappers import from_specs

    with tempfile.TemporaryDirectory() as tmp:
        config = _train_config(config_file, seed, max_steps, Path(tmp))
        t0, c0 = time.perf_counter(), time.process_time()
        model, _, vec_normalize = build(config)
        pipeline = from_specs(config.wrappers, config.task_config())
        policy = _Policy(model, vec_normalize, pipeline)
        curve: list[list[float]] = []
        state = {"solved": False, "last": 0, "eval_s": 0.0}

        class StopAtTarget(BaseCallback):
            """Evaluate at the start of a rollout (after an update); stop once solved."""

            def _on_rollout_start(self) -> None:
                if self.num_timesteps - state["last"] < eval_freq or state["solved"]:
                    return
                state["last"] = self.num_timesteps
                te = time.perf_counter()
                cost = task_cost(policy, seeds)
                state["eval_s"] += time.perf_counter() - te
                curve.append([self.num_timesteps, cost, time.perf_counter() - t0])
                state["solved"] = cost <= target

            def _on_step(self) -> bool:
                return not state["solved"]

        model.learn(total_timesteps=max_steps, callback=StopAtTarget())
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    solved = bool(state["solved"])
    steps, cost = (curve[-1][0], curve[-1][1]) if curve else (model.num_timesteps, float("nan"))
    return {
        "seed": seed,
        "solved": solved,
        "wall_s": wall if solved else None,
        "env_steps": int(steps) if solved else None,
        "cost": cost,
        "cpu_s": cpu if solved else None,
        "eval_s": state["eval_s"],
        "trained_steps": int(model.num_timesteps),
        "trained_wall_s": wall,
        "curve": curve,
    }


def profile(config_file: Path, iterations: int) -> dict:
    """Where ``iterations`` PPO iterations spend their time (cProfile, cumulative seconds)."""
    from rov_gym.train.training import build

    with tempfile.TemporaryDirectory() as tmp:
        hp_steps = _train_config(config_file, 0, 1, Path(tmp)).hyperparams
        per_iter = hp_steps["n_envs"] * hp_steps.get("n_steps", 2048)
        config = _train_config(config_file, 0, per_iter * (iterations + 1), Path(tmp))
        model, _, _ = build(config)
        model.learn(total_timesteps=per_iter)  # first iteration: lazy allocations, numba
        prof = cProfile.Profile()
        t = time.perf_counter()
        prof.enable()
        model.learn(total_timesteps=per_iter * iterations, reset_num_timesteps=False)
        prof.disable()
        wall = time.perf_counter() - t
    stats = pstats.Stats(prof)
    table = stats.stats  # type: ignore[attr-defined]

    def cum(module_part: str, name: str) -> float:
        return sum(v[3] for (f, _, fn), v in table.items() if module_part in f and fn == name)

    parts = {
        "rollout (collect_rollouts)": cum("on_policy_algorithm", "collect_rollouts"),
        "  policy forward in the rollout": cum("policies", "forward"),
        "  batched env step (PoseiBoTSB3VecEnv.step_wait)": cum("sb3_vec", "step_wait"),
        "  VecNormalize step": cum("vec_normalize", "step_wait")
        - cum("rov_gym/wrappers", "step_wait"),
        "  transforms step (rov_gym.wrappers)": cum("rov_gym/wrappers", "step_wait")
        - cum("vec_monitor", "step_wait"),
        "  GAE (compute_returns_and_advantage)": cum("buffers", "compute_returns_and_advantage"),
        "update (PPO.train)": cum("ppo/ppo", "train"),
        "  forward (evaluate_actions)": cum("policies", "evaluate_actions"),
        "  backward": cum("torch/_tensor", "backward"),
        "  optimizer step": cum("torch/optim", "step") or cum("optimizer", "wrapper"),
        "  gradient clipping": cum("clip_grad", "clip_grad_norm_"),
        "  minibatch sampling (RolloutBuffer.get)": cum("buffers", "get"),
    }
    steps = per_iter * iterations
    print(f"{iterations} PPO iterations of {per_iter} env steps ({config_file.name}): "
          f"{wall:.2f} s, {steps / wall:,.0f} env-steps/s; load average {_load()}")  # fmt: skip
    for name, s in parts.items():
        print(f"  {name:<52} {s:7.2f} s  {100 * s / wall:5.1f} %")
    return {"wall_s": wall, "env_steps": steps, "parts_s": parts, "load_average": _load(),
            **_cores()}  # fmt: skip


def _seeds(text: str) -> list[int]:
    from rov_gym.cli_args import parse_seeds

    return list(parse_seeds(text))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="PPO YAML settings")
    p.add_argument("--seeds", default="0-2", help="training seeds (default 0-2)")
    p.add_argument("--eval-seeds", default="900-929", help="held-out seeds of random-dive")
    p.add_argument("--eval-freq", type=int, default=262_144, help="env steps between evaluations")
    p.add_argument("--factor", type=float, default=1.1,
                   help="stop at this multiple of the best classical agent's cost")  # fmt: skip
    p.add_argument("--classical", default=",".join(CLASSICAL),
                   help="the classical agents the best is taken from (comma-separated)")  # fmt: skip
    p.add_argument("--max-steps", type=int, default=10_000_000, help="give up after these")
    p.add_argument("--json", type=Path, default=HERE / "results_time_to_solution.json")
    p.add_argument("--profile", type=int, default=0, metavar="K",
                   help="profile K PPO iterations instead")  # fmt: skip
    args = p.parse_args(argv)
    for name in ("eval_freq", "max_steps"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1")
    if not args.factor > 0:
        p.error("--factor must be > 0")
    if not args.config.is_file():
        p.error(f"--config {args.config}: no such file")
    import torch

    torch.set_num_threads(1)
    if args.profile:
        result = {"profile": profile(args.config, args.profile), "config": str(args.config)}
        atomic_write_json(args.json, result)
        return 0
    seeds, eval_seeds = _seeds(args.seeds), _seeds(args.eval_seeds)
    load_before = _load()
    t = time.perf_counter()
    base = baseline_costs(eval_seeds, tuple(n for n in args.classical.split(",") if n))
    base_s = time.perf_counter() - t
    if not base:
        p.error(f"--classical {args.classical}: no classical agent could be built")
    best = min(base, key=base.get)
    target = args.factor * base[best]
    listed = ", ".join(f"{k} {v:.4f}" for k, v in sorted(base.items(), key=lambda kv: kv[1]))
    print(f"{SCENARIO}, seeds {args.eval_seeds}: {listed}; target {target:.4f} "
          f"({args.factor}x {best}); {_cores()}, load {load_before}")  # fmt: skip
    runs = []
    for s in seeds:
        r = solve(args.config, s, target, args.eval_freq, eval_seeds, args.max_steps)
        runs.append(r)
        if r["solved"]:
            print(f"seed {s}: {r['wall_s']:.1f} s ({r['cpu_s']:.1f} s of CPU), {r['env_steps']:,} "
                  f"env steps, cost {r['cost']:.4f} (evaluations {r['eval_s']:.1f} s)")  # fmt: skip
        else:
            print(f"seed {s}: not within {args.factor}x {best} after {r['trained_steps']:,} steps "
                  f"({r['trained_wall_s']:.1f} s; last cost {r['cost']:.4f})")  # fmt: skip
    walls = [r["wall_s"] if r["solved"] else float("inf") for r in runs]
    median = statistics.median(walls)
    cpu_median = statistics.median(r["cpu_s"] if r["solved"] else float("inf") for r in runs)
    verdict = "met" if median <= TARGET_S else "NOT met"
    print(f"median wall time to {args.factor}x {best}: {median:.1f} s over {len(runs)} seeds "
          f"(target <= {TARGET_S:.0f} s: {verdict}), median CPU time {cpu_median:.1f} s; "
          f"load average now {_load()}")  # fmt: skip
    atomic_write_json(
        args.json,
        {
            "config": str(args.config.relative_to(ROOT) if args.config.is_relative_to(ROOT)
                          else args.config),
            "scenario": SCENARIO,
            "eval_seeds": eval_seeds,
            "factor": args.factor,
            "classical_costs": base,
            "best_classical": best,
            "best_classical_cost": base[best],
            "target_cost": target,
            "baselines_s": base_s,
            "runs": runs,
            "median_wall_s": median if np.isfinite(median) else None,
            "median_cpu_s": cpu_median if np.isfinite(cpu_median) else None,
            "target_s": TARGET_S,
            "load_average_before": load_before,
            "load_average_after": _load(),
            **_cores(),
            "python": sys.version.split()[0],
        },
    )  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
