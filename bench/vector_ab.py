"""The batched env's env-steps/s at several N, optionally against an earlier version of it.

``python bench/vector_ab.py`` times ``rov_gym.vector.PoseiBoTDepthVectorEnv`` at
N = 1024, 2048, 4096 with the vehicles at hover trim. ``--against REV`` also times
``rov_gym/vector.py`` as it was at git revision ``REV`` (loaded from ``git show`` as a
separate module, next to the current ``rov_gym`` for everything else), alternating the
two round by round in one process, so that the ratio compares them under the same load:

    python bench/vector_ab.py --against 83cc5ea --num-envs 1024 --actions hover zero

Rates are the best round of each (the least disturbed by other load on a shared machine),
measured with ``time.process_time``.
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from run_all import ACTIONS, _action_batches  # noqa: E402  (bench/ is not a package)

import rov_gym.vector  # noqa: E402


def module_at(rev: str, folder: Path) -> ModuleType:
    """``rov_gym/vector.py`` at git revision ``rev``, imported under another name."""
    try:
        source = subprocess.run(
            ["git", "show", f"{rev}:rov_gym/vector.py"],
            cwd=HERE.parent,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    except subprocess.CalledProcessError as e:
        raise SystemExit(
            f"--against {rev!r}: git could not show rov_gym/vector.py: {e.stderr}"
        ) from None
    path = folder / f"vector_at_{rev.replace('/', '_')}.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def rate(env: object, batches: np.ndarray, steps: int) -> float:
    """Env-steps per CPU second over ``steps`` steps from a seeded reset."""
    env.reset(seed=0)
    for b in batches[:2]:
        env.step(b)
    t = time.process_time()
    for i in range(steps):
        env.step(batches[i % len(batches)])
    return steps * env.num_envs / (time.process_time() - t)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", metavar="REV", help="git revision to compare with")
    parser.add_argument("--num-envs", type=int, nargs="+", default=[1024, 2048, 4096])
    parser.add_argument("--actions", nargs="+", choices=list(ACTIONS), default=["hover"])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument(
        "--env-steps", type=int, default=300_000, help="env-steps per round (N x steps)"
    )
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.env_steps < 1 or min(args.num_envs) < 1:
        parser.error("--rounds, --env-steps and --num-envs must be >= 1")
    with tempfile.TemporaryDirectory() as tmp:
        versions = {"current": rov_gym.vector}
        if args.against:
            versions[args.against] = module_at(args.against, Path(tmp))
        for n in args.num_envs:
            envs = {k: m.PoseiBoTDepthVectorEnv(n, backend="numpy") for k, m in versions.items()}
            for kind in args.actions:
                batches = _action_batches(n, 2, kind)
                steps = max(10, args.env_steps // n)
                best = dict.fromkeys(envs, 0.0)
                for _ in range(args.rounds):
                    for k, env in envs.items():
                        best[k] = max(best[k], rate(env, batches, steps))
                line = f"N={n:<5} {kind:<7}" + "".join(
                    f"  {k}: {v:>10,.0f} env-steps/s" for k, v in best.items()
                )
                if args.against:
                    line += f"  ratio {best['current'] / best[args.against]:.3f}"
                print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
