"""Bring an agent trained elsewhere with stable-baselines3 onto the leaderboard.

An SB3 ``.zip`` (``model.save``) and a VecNormalize ``.pkl`` hold pickled Python objects:
loading them runs code from the file. The leaderboard never does that. This command does
it once, on your own machine, for files you made yourself or trust, and writes an agent
directory of plain data (:func:`rov_gym.train.agent_io.save_agent`: safetensors and
JSON) that the leaderboard then loads safely::

    python -m rov_gym.train.export_sb3 my_ppo.zip agents/my-ppo --vecnormalize vecnorm.pkl
    rov-leaderboard --agents pd,agents/my-ppo

The model must be PPO, SAC or TD3 with an MLP policy on PoseiBoT-Depth-v0's observation
(or on the observation of the rov_gym.wrappers it was trained through: ``--wrappers``
takes their JSON). Its env keyword arguments are recorded from ``--scenario`` and
``--env-kwargs``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rov_gym.cli_args import exit_usage
from rov_gym.outputs import OutputError, check_output_dir

PROG = "python -m rov_gym.train.export_sb3"


def export(
    model_path: str | Path,
    out: str | Path,
    *,
    vecnormalize_path: str | Path | None = None,
    env_kwargs: dict | None = None,
    wrappers: list | None = None,
    algo: str | None = None,
) -> Path:
    """Load an SB3 model (this unpickles it: trusted files only) and save it as an agent dir."""
    from stable_baselines3 import PPO, SAC, TD3
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from rov_gym.train.agent_io import save_agent

    classes = {"ppo": PPO, "sac": SAC, "td3": TD3}
    model = None
    if algo is not None:
        model = classes[algo].load(str(model_path), device="cpu")
    else:
        for name, cls in classes.items():
            try:
                model = cls.load(str(model_path), device="cpu")
            except Exception:  # noqa: BLE001  (not this algorithm's archive)
                continue
            algo = name
            break
    if model is None:
        raise ValueError(f"{model_path}: not a PPO, SAC or TD3 model saved by stable-baselines3")
    vec_normalize = None
    if vecnormalize_path is not None:
        import gymnasium as gym

        import rov_gym  # noqa: F401

        venv = DummyVecEnv([lambda: gym.make("PoseiBoT-Depth-v0", **(env_kwargs or {}))])
        vec_normalize = VecNormalize.load(str(vecnormalize_path), venv)
    return save_agent(
        out,
        algo=algo,
        model=model,
        vec_normalize=vec_normalize,
        env_id="PoseiBoT-Depth-v0",
        env_kwargs=env_kwargs or {},
        hyperparameters={},
        seed=int(getattr(model, "seed", None) or 0),
        timesteps=int(model.num_timesteps),
        wrappers=wrappers,
        extra_metadata={"exported_from": str(model_path)},
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (2 for bad input)."""
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("model", type=Path, help="the SB3 .zip (loaded with SB3: trusted files only)")
    p.add_argument("out", type=Path, help="the agent directory to write")
    p.add_argument("--vecnormalize", type=Path, default=None, help="VecNormalize .pkl, if any")
    p.add_argument("--algo", choices=("ppo", "sac", "td3"), default=None)
    p.add_argument("--scenario", default=None, help="the scenario the agent was trained on")
    p.add_argument("--env-kwargs", default=None, help="env keyword arguments as JSON")
    p.add_argument("--wrappers", default=None, help="its rov_gym.wrappers as a JSON list")
    p.add_argument("--force", action="store_true", help="replace an agent already in OUT")
    args = p.parse_args(argv)
    try:
        if not args.model.is_file():
            raise ValueError(f"{args.model}: no such file")
        env_kwargs: dict[str, Any] = {}
        if args.scenario is not None:
            from rov_gym.scenarios import get_scenario

            env_kwargs = dict(get_scenario(args.scenario).env_kwargs)
        if args.env_kwargs is not None:
            env_kwargs |= json.loads(args.env_kwargs)
        wrappers = json.loads(args.wrappers) if args.wrappers else None
        if args.out.exists() and any(args.out.iterdir()):
            if not (args.out / "metadata.json").exists() or not args.force:
                check_output_dir(args.out, force=False, flag="OUT")
        path = export(args.model, args.out, vecnormalize_path=args.vecnormalize,
                      env_kwargs=env_kwargs, wrappers=wrappers, algo=args.algo)  # fmt: skip
    except (OutputError, ValueError, KeyError) as e:
        return exit_usage(PROG, str(e))
    print(f"wrote the agent directory {path} (plain data: safetensors and JSON)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
