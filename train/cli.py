"""``rov-train``: train PPO, SAC or TD3 on PoseiBoT-Depth-v0 (or another registered env).

Examples
--------
::

    rov-train --algo sac --env PoseiBoT-Depth-v0 --seed 1 --timesteps 300000 --out runs/sac
    rov-train --algo ppo --seed 1 --timesteps 1000 --out runs/ppo --hyperparams n_envs=2 \
        "policy_kwargs=dict(net_arch=[16])"
    rov-train --resume runs/sac --timesteps 500000      # continue to 500k steps

Bad input (unknown algorithm or hyperparameter, non-positive timesteps, unparsable
JSON, an output folder that cannot be written) exits with status 2 and a message
before anything is trained.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from rov_gym.train import hyperparams as hpmod
from rov_gym.train.hyperparams import HyperparameterError
from rov_gym.train.training import TrainConfig, TrainingError

DEFAULT_ENV = "PoseiBoT-Depth-v0"


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value}")
    return value


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rov-train``."""
    p = argparse.ArgumentParser(
        prog="rov-train",
        description="Train a stable-baselines3 agent (PPO, SAC, TD3) on PoseiBoT-Depth-v0.",
    )
    p.add_argument("--algo", choices=hpmod.ALGOS, help="algorithm (required unless --resume)")
    p.add_argument("--env", default=None, help=f"environment id (default {DEFAULT_ENV})")
    p.add_argument("--seed", type=_int, default=None, help="random seed (default 0)")
    p.add_argument(
        "--timesteps",
        type=_positive_int,
        default=None,
        help="total environment steps of the run (default: n_timesteps of the YAML file)",
    )
    p.add_argument(
        "--out", type=Path, default=None, help="output folder (required unless --resume)"
    )
    p.add_argument(
        "--env-kwargs",
        default=None,
        help="env keyword arguments as JSON, e.g. '{\"preview_steps\": 10}'",
    )
    p.add_argument(
        "--scenario",
        default=None,
        help="take env kwargs from rov_gym.scenarios (e.g. randomized)",
    )
    p.add_argument(
        "--hyperparams",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="override entries of the algorithm's YAML file",
    )
    p.add_argument(
        "--config", type=Path, default=None, help="YAML file instead of train/<algo>.yaml"
    )
    p.add_argument("--resume", type=Path, default=None, help="run folder or checkpoint to continue")
    p.add_argument(
        "--eval-freq", type=_positive_int, default=None, help="steps between evaluations (10000)"
    )
    p.add_argument(
        "--eval-episodes",
        type=_positive_int,
        default=None,
        help="held-out seeds per evaluation, from 900 (5)",
    )
    p.add_argument(
        "--checkpoint-freq",
        type=_positive_int,
        default=None,
        help="steps between checkpoints (50000)",
    )
    p.add_argument("--threads", type=_positive_int, default=1, help="torch threads (default 1)")
    p.add_argument("--device", default="cpu", help="torch device (default cpu)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-tensorboard", action="store_true", help="no TensorBoard logs")
    p.add_argument("--no-plot", action="store_true", help="no learning-curve PNG at the end")
    p.add_argument("-v", "--verbose", type=int, default=0, help="SB3 verbosity (0, 1, 2)")
    return p


def _env_kwargs(args: argparse.Namespace) -> dict:
    kwargs: dict = {}
    if args.scenario is not None:
        try:
            from rov_gym.scenarios import get_scenario
        except ImportError as e:
            raise TrainingError(
                f"--scenario needs rov_gym.scenarios, which cannot be imported ({e})"
            ) from e
        try:
            kwargs.update(dict(get_scenario(args.scenario).env_kwargs))
        except (KeyError, ValueError) as e:
            raise TrainingError(f"--scenario {args.scenario!r}: {e}") from e
    if args.env_kwargs is not None:
        try:
            extra = json.loads(args.env_kwargs)
        except ValueError as e:
            raise TrainingError(f"--env-kwargs is not valid JSON ({e}): {args.env_kwargs!r}") from e
        if not isinstance(extra, dict):
            raise TrainingError(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
        kwargs.update(extra)
    return kwargs


def _check_env(env_id: str, env_kwargs: dict) -> None:
    import gymnasium as gym

    import rov_gym  # noqa: F401

    try:
        env = gym.make(env_id, **env_kwargs)
    except gym.error.Error as e:
        raise TrainingError(f"--env {env_id!r}: {e}") from e
    except (TypeError, ValueError) as e:
        raise TrainingError(f"the env rejects --env-kwargs {env_kwargs}: {e}") from e
    env.close()


def config_from_args(args: argparse.Namespace) -> tuple[TrainConfig, Path | None]:
    """Validate the command line into a TrainConfig (and the checkpoint to resume, if any)."""
    from rov_gym.train.training import find_checkpoint, read_checkpoint_config

    ckpt = None
    saved: dict = {}
    if args.resume is not None:
        ckpt = find_checkpoint(args.resume)
        saved = read_checkpoint_config(ckpt)["config"]
        for name, given in (("algo", args.algo), ("env_id", args.env), ("seed", args.seed)):
            if given is not None and given != saved[name]:
                raise TrainingError(
                    f"--resume: the checkpoint was trained with {name}={saved[name]!r}, "
                    f"not {given!r}; leave it out or start a new run"
                )
        if args.hyperparams or args.env_kwargs or args.scenario:
            raise TrainingError(
                "--resume continues with the checkpoint's own settings; "
                "--hyperparams, --env-kwargs and --scenario cannot change them"
            )
        algo, env_id, seed = saved["algo"], saved["env_id"], saved["seed"]
        env_kwargs, hp = saved["env_kwargs"], hpmod.validate(saved["algo"], saved["hyperparams"])
        out = (
            args.out
            if args.out is not None
            else Path(args.resume if ckpt != args.resume else ckpt.parent.parent)
        )
        timesteps = args.timesteps or saved["timesteps"]
        hp["n_timesteps"] = timesteps
        done = read_checkpoint_config(ckpt)["num_timesteps"]
        if timesteps <= done:
            raise TrainingError(
                f"--resume: the checkpoint is at {done} timesteps, which already reaches "
                f"--timesteps {timesteps}; ask for more"
            )
    else:
        if args.algo is None:
            raise TrainingError("--algo is required (one of ppo, sac, td3)")
        if args.out is None:
            raise TrainingError("--out is required: the folder the run writes into")
        algo, env_id, seed = (
            args.algo,
            args.env or DEFAULT_ENV,
            args.seed if args.seed is not None else 0,
        )
        env_kwargs = _env_kwargs(args)
        hp = hpmod.load_defaults(algo, env_id, args.config)
        hp.update(hpmod.parse_overrides(args.hyperparams))
        hp = hpmod.validate(algo, hp)
        timesteps = args.timesteps or hp.get("n_timesteps")
        if not isinstance(timesteps, int) or timesteps <= 0:
            raise TrainingError(f"timesteps must be a positive integer, got {timesteps!r}")
        hp["n_timesteps"] = timesteps  # what the run is asked for, recorded with the agent
        out = args.out
        _check_env(env_id, env_kwargs)
    config = TrainConfig(
        algo=algo,
        env_id=env_id,
        seed=seed,
        timesteps=int(timesteps),
        out=Path(out),
        env_kwargs=env_kwargs,
        hyperparams=hp,
        eval_freq=_pick(args.eval_freq, saved.get("eval_freq"), 10_000),
        eval_seeds=tuple(
            range(900, 900 + args.eval_episodes)
            if args.eval_episodes
            else saved.get("eval_seeds", range(900, 905))
        ),
        checkpoint_freq=_pick(args.checkpoint_freq, saved.get("checkpoint_freq"), 50_000),
        progress_bar=not args.no_progress,
        tensorboard=not args.no_tensorboard,
        plot=not args.no_plot,
        n_threads=args.threads,
        device=args.device,
        verbose=args.verbose,
    )
    return config, ckpt


def _pick(given: int | None, saved: int | None, default: int) -> int:
    return given if given is not None else saved if saved is not None else default


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``rov-train``; returns the exit status (2 for bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from rov_gym.train.training import prepare_output, run

    try:
        config, ckpt = config_from_args(args)
        prepare_output(config.out)
    except (HyperparameterError, TrainingError) as e:
        parser.exit(2, f"rov-train: error: {e}\n")
    run(config, resume_from=ckpt)
    print(f"rov-train: agent written to {config.out / 'best'} (best) and {config.out / 'final'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
