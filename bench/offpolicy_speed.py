"""Off-policy training speed: stable-baselines3 (torch) against sbx-rl (JAX), side by side.

Run ``python bench/offpolicy_speed.py`` (needs ``pip install 'rov-gym[jax]'``). For SAC and
TD3 it builds the training run that ``rov-train --algo <algo> [--impl sbx]`` builds (the
batched env with ``train/<algo>.yaml``'s sub-envs, transforms, normalization, network and
update-to-data ratio; ``--hyperparams``-style overrides with ``--set``), lets each model
learn past ``learning_starts`` and past its compilation (a warm-up ``learn``), then times
``learn`` over ``--steps`` env steps, alternating the two implementations for ``--rounds``
rounds in one process and keeping each one's best round (the least disturbed by other load
on a shared machine). Torch and XLA run on one thread each. The figure is the ratio of
env-steps/s, SBX over SB3, at the same settings (the issue's target: at least 3).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault(
    "XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
)
os.environ.setdefault("OMP_NUM_THREADS", "1")


def _model(algo: str, impl: str, overrides: dict, out: Path):
    from rov_gym.train import hyperparams as hpmod
    from rov_gym.train.training import TrainConfig, build

    hp = hpmod.load_defaults(algo, "PoseiBoT-Depth-v0")
    hp.update(overrides)
    hp = hpmod.validate(algo, hp)
    config = TrainConfig(algo=algo, env_id="PoseiBoT-Depth-v0", seed=0, timesteps=10**9,
                         out=out, hyperparams=hp, tensorboard=False, progress_bar=False,
                         plot=False, impl=impl)  # fmt: skip
    model, _, _ = build(config)
    return model, hp


def _rate(model, steps: int) -> float:
    t = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False, progress_bar=False)
    return steps / (time.perf_counter() - t)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algos", default="sac,td3")
    p.add_argument("--steps", type=int, default=4000, help="env steps per timed round")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="hyperparameter overrides for both (e.g. gradient_steps=16)")  # fmt: skip
    p.add_argument("--json", default=None, help="also write the results to this JSON file")
    args = p.parse_args(argv)
    import torch

    from rov_gym.train import hyperparams as hpmod

    torch.set_num_threads(1)
    overrides = hpmod.parse_overrides(args.set)
    results: dict = {"steps_per_round": args.steps, "rounds": args.rounds, "algos": {}}
    for algo in [a for a in args.algos.split(",") if a]:
        models = {}
        for impl in ("sb3", "sbx"):
            model, hp = _model(algo, impl, overrides, Path("/tmp/offpolicy_speed"))
            model.learn(
                int(hp.get("learning_starts", 100)) + 2 * hp.get("n_envs", 1) * 16,
                progress_bar=False,
            )  # fmt: skip  (past learning_starts, compiled)
            models[impl] = model
        best = {"sb3": 0.0, "sbx": 0.0}
        for _ in range(args.rounds):
            for impl, model in models.items():
                best[impl] = max(best[impl], _rate(model, args.steps))
        settings = {k: hp.get(k) for k in ("n_envs", "train_freq", "gradient_steps",
                                           "batch_size", "policy_kwargs")}  # fmt: skip
        ratio = best["sbx"] / best["sb3"]
        results["algos"][algo] = {"env_steps_per_s": best, "ratio": ratio, "settings": settings}
        print(f"{algo.upper()}: SB3 {best['sb3']:.0f} env-steps/s, SBX {best['sbx']:.0f} "
              f"env-steps/s: {ratio:.2f}x (target >= 3) at {settings}")  # fmt: skip
    if args.json:
        from rov_gym.atomic import atomic_write_json

        atomic_write_json(Path(args.json), results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
