"""``rov-train``: train PPO, SAC or TD3 on PoseiBoT-Depth-v0 (or another registered env).

Examples
--------
::

    rov-train --algo sac --seed 1 --timesteps 300000 --out runs/sac
    rov-train --algo ppo --seeds 0-4 --scenario random-dive --out runs/ppo  # a family
    rov-train --algo ppo --seeds 0-4 --workers 2 --out runs/ppo              # 2 at a time
    rov-train --algo ppo --seeds 0-4 --backend ray --out runs/ppo            # Ray tasks
    rov-train --algo ppo --seed 1 --timesteps 1000 --out runs/ppo --hyperparams n_envs=2 \
        "policy_kwargs=dict(net_arch=[16])"
    rov-train --resume runs/sac --timesteps 500000      # continue to 500k steps

With ``--seeds`` the run folder is a *family*: ``OUT/seed_<k>/`` holds the run of seed
``k`` (``best/``, ``final/``, checkpoints, evaluations), and the leaderboard scores
``OUT`` as one row over its training runs. The seeds' runs are independent and torch runs
on one thread in each, so they give the same numbers one after another, in parallel
processes (``--workers``) or as Ray tasks (``--backend ray``).

Bad input (unknown algorithm or hyperparameter, a value out of range, unparsable JSON,
an output folder that holds another run or cannot be written, a device this machine does
not have) exits with status 2 and a one-line message before anything is trained.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TextIO

from rov_gym.cli_args import (
    SEED_FORMS,
    Parser,
    UsageError,
    exit_usage,
    integer,
    nonempty,
    output_path,
    parse_seeds,
    worker_count,
)
from rov_gym.outputs import OutputError, check_output_dir
from rov_gym.train import hyperparams as hpmod
from rov_gym.train.errors import require_training_libraries
from rov_gym.train.hyperparams import HyperparameterError
from rov_gym.train.training import TrainConfig, TrainingError, check_config

PROG = "rov-train"
DEFAULT_ENV = "PoseiBoT-Depth-v0"


#: Step counts (timesteps, frequencies) a run may ask for.
MAX_STEP_COUNT = 10**12
_positive_int = integer(1, MAX_STEP_COUNT)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rov-train``."""
    p = Parser(
        prog=PROG,
        description="Train a stable-baselines3 agent (PPO, SAC, TD3) on PoseiBoT-Depth-v0.",
    )
    _add_run_arguments(p)
    _add_task_arguments(p)
    _add_schedule_arguments(p)
    _add_execution_arguments(p)
    return p


def _add_step_count(p: argparse.ArgumentParser, flag: str, help: str) -> None:
    """An option counting environment steps, in ``[1, MAX_STEP_COUNT]`` (None if not given)."""
    p.add_argument(flag, type=_positive_int, default=None, help=help)


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    """What is trained and where: ``--algo``, ``--env``, ``--seed(s)``, ``--timesteps``,
    ``--out``, ``--force``."""
    p.add_argument("--algo", choices=hpmod.ALGOS, help="algorithm (required unless --resume)")
    p.add_argument("--env", default=None, help=f"environment id (default {DEFAULT_ENV})")
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seed", default=None, help="random seed of one run (default 0)")
    seeds.add_argument(
        "--seeds", default=None, help=f"one run per seed, a family in --out: {SEED_FORMS}"
    )
    _add_step_count(
        p,
        "--timesteps",
        "total environment steps of the run (default: n_timesteps of the YAML file)",
    )
    p.add_argument("--out", type=str, default=None, help="output folder (required unless --resume)")
    p.add_argument(
        "--force",
        action="store_true",
        help="replace a previous rov-train run in --out (nothing else)",
    )


def _add_task_arguments(p: argparse.ArgumentParser) -> None:
    """The env and the hyperparameters: ``--env-kwargs``, ``--scenario``, ``--mix``,
    ``--hyperparams``, ``--config``, ``--resume``."""
    p.add_argument(
        "--env-kwargs",
        default=None,
        help="env keyword arguments as JSON, e.g. '{\"preview_steps\": 10}'",
    )
    p.add_argument(
        "--scenario",
        default=None,
        help="take env kwargs from a scenario of rov_gym.scenarios (e.g. random-dive)",
    )
    p.add_argument(
        "--mix",
        nargs="+",
        default=[],
        metavar="SCENARIO:SHARE",
        help="also train on these scenarios, each on SHARE of the sub-envs (e.g. "
        "random-heavy:0.25); the run's own env keeps the rest; best/ is chosen on the "
        "geometric mean of the held-out cost over all of them",
    )
    p.add_argument(
        "--hyperparams",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="override entries of the algorithm's YAML file",
    )
    p.add_argument(
        "--config",
        type=str,
        default=None,
        help="YAML file instead of train/<algo>.yaml (e.g. the best.yaml of rov-sweep)",
    )
    p.add_argument("--resume", type=str, default=None, help="run folder or checkpoint to continue")


def _add_schedule_arguments(p: argparse.ArgumentParser) -> None:
    """How often the run evaluates and saves: ``--eval-freq``, ``--eval-episodes``,
    ``--checkpoint-freq``."""
    _add_step_count(p, "--eval-freq", "steps between evaluations (10000)")
    p.add_argument(
        "--eval-episodes",
        type=integer(1, 100),
        default=None,
        help="held-out seeds per evaluation, from 900 (5; at most 100: seeds 900-999, apart "
        "from the leaderboard's)",
    )
    _add_step_count(p, "--checkpoint-freq", "steps between checkpoints (50000)")


def _add_execution_arguments(p: argparse.ArgumentParser) -> None:
    """Where and how the runs execute, and what they print: ``--workers``, ``--backend``,
    ``--address``, ``--impl``, ``--threads``, ``--device``, the ``--no-*`` switches, ``-v``."""
    p.add_argument("--workers", default="1",
                   help="with --seeds: runs at a time, in separate processes (default 1; at "
                   "most 4 per CPU), or Ray CPUs with --backend ray")  # fmt: skip
    p.add_argument(
        "--backend", choices=("local", "ray"), default="local",
        help="with --seeds: run each seed as a Ray task (pip install 'rov-gym[scale]')",
    )  # fmt: skip
    p.add_argument("--address", default=None, help="with --backend ray: the cluster to join")
    p.add_argument(
        "--impl", choices=("sb3", "sbx"), default=None,
        help="implementation: sb3 (stable-baselines3, torch; default) or sbx (sbx-rl, JAX; "
        "sac and td3 only, pip install 'rov-gym[jax]'); taken from the checkpoint with --resume",
    )  # fmt: skip
    p.add_argument("--threads", type=integer(1, 1024), default=1,
                   help="torch threads (default 1, at most 1024)")  # fmt: skip
    p.add_argument("--device", default="cpu", help="torch device: cpu (default), cuda, cuda:N")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-tensorboard", action="store_true", help="no TensorBoard logs")
    p.add_argument("--no-plot", action="store_true", help="no learning-curve PNG at the end")
    p.add_argument("-v", "--verbose", type=integer(0, 2), default=0,
                   help="SB3 verbosity (0, 1, 2)")  # fmt: skip


def _env_kwargs(args: argparse.Namespace) -> dict:
    kwargs: dict = {}
    if args.scenario is not None:
        from rov_gym.scenarios import UnknownScenarioError, get_scenario

        try:
            kwargs.update(dict(get_scenario(args.scenario).env_kwargs))
        except UnknownScenarioError as e:
            raise TrainingError(f"--scenario {args.scenario!r}: {e}") from e
    if args.env_kwargs is not None:
        try:
            extra = json.loads(args.env_kwargs)
        except ValueError as e:
            raise TrainingError(f"--env-kwargs is not valid JSON ({e}): {args.env_kwargs!r}") from e
        if not isinstance(extra, dict):
            raise TrainingError(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
        from rov_gym.scenarios import merge_kwargs

        kwargs = merge_kwargs(kwargs, extra)
    return kwargs


def _check_env(env_id: str, env_kwargs: dict, wrappers: list | None = None) -> None:
    import gymnasium as gym

    import rov_gym  # noqa: F401

    try:
        env = gym.make(env_id, **env_kwargs)
    except gym.error.Error as e:
        raise TrainingError(f"--env {env_id!r}: {e}") from e
    except (TypeError, ValueError) as e:
        raise TrainingError(f"the env rejects --env-kwargs {env_kwargs}: {e}") from e
    try:
        if wrappers:  # each transform checked against the env it will wrap, before work
            from rov_gym.wrappers import Wrapped

            Wrapped(env, wrappers)
    except ValueError as e:
        raise TrainingError(f"env_wrapper: {e}") from None
    finally:
        env.close()


def check_device(device: str) -> str:
    """``device`` if torch can use it here, else a TrainingError saying what can."""
    import torch

    name = str(device)
    if name in ("cpu", "auto"):
        return name
    if name == "cuda" or name.startswith("cuda:"):
        if not torch.cuda.is_available():
            raise TrainingError(
                f"--device {name}: this machine has no CUDA device "
                "(torch.cuda.is_available() is False); use --device cpu"
            )
        try:
            torch.device(name)
        except RuntimeError as e:
            raise TrainingError(f"--device {name}: {e}") from None
        return name
    if name == "mps" and getattr(torch.backends, "mps", None) and torch.backends.mps.is_available():
        return name
    raise TrainingError(f"--device {name!r} is not a device here; use cpu, cuda or cuda:N")


def check_text_arguments(args: argparse.Namespace) -> None:
    """Refuse empty values (never read as "the default" or "the current folder") and
    output names that cannot be written; ``--out``, ``--config`` and ``--resume`` become
    Paths. Raises :class:`~rov_gym.cli_args.UsageError`."""
    for option in ("env", "scenario", "env_kwargs", "device", "address", "seed", "seeds"):
        nonempty(getattr(args, option, None), "--" + option.replace("_", "-"))
    out = output_path(args.out, "--out")
    args.out = None if out is None else Path(out)
    for option in ("config", "resume"):
        value = getattr(args, option)
        value = nonempty(None if value is None else str(value), f"--{option}")
        setattr(args, option, None if value is None else Path(value))


def config_from_args(args: argparse.Namespace) -> tuple[TrainConfig, Path | None]:
    """Validate the command line into one TrainConfig (and the checkpoint to resume, if any)."""
    try:
        check_text_arguments(args)
    except UsageError as e:
        raise TrainingError(str(e)) from None
    seed = _seed_argument(args)
    if args.resume is not None:
        ckpt, saved, run = _resumed_run(args, seed)
    else:
        ckpt, saved, run = None, {}, _new_run(args, seed)
    config = TrainConfig(**run, **_run_options(args, saved))
    check_config(config)  # step counts, seeds, and the buffers' memory, before any work
    return config, ckpt


def _seed_argument(args: argparse.Namespace) -> int | None:
    """``--seed``, one seed (None when not given)."""
    if args.seed is None:
        return None
    try:
        seeds = parse_seeds(args.seed, "--seed")
    except UsageError as e:
        raise TrainingError(str(e)) from None
    if len(seeds) != 1:
        raise TrainingError(f"--seed takes one seed, got {args.seed!r}; use --seeds for more")
    return seeds[0]


def _resumed_run(args: argparse.Namespace, seed: int | None) -> tuple[Path, dict, dict]:
    """``--resume``: the checkpoint, its saved config, and the run's fields of
    :class:`TrainConfig` (the checkpoint's, with ``--timesteps`` and ``--out``)."""
    from rov_gym.train.mixture import components_from_json
    from rov_gym.train.training import find_checkpoint, read_checkpoint_config, verify_checkpoint

    ckpt = find_checkpoint(args.resume)
    verify_checkpoint(ckpt)  # plain data only, refused before any work
    saved = read_checkpoint_config(ckpt)["config"]
    _check_resume_options(args, saved, seed)
    mixture = components_from_json(saved.get("mixture") or [])
    hp = hpmod.validate(saved["algo"], saved["hyperparams"])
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
    run = dict(algo=saved["algo"], env_id=saved["env_id"], seed=saved["seed"],
               timesteps=int(timesteps), out=Path(out), env_kwargs=saved["env_kwargs"],
               hyperparams=hp, mixture=tuple(mixture))  # fmt: skip
    return ckpt, saved, run


def _check_resume_options(args: argparse.Namespace, saved: dict, seed: int | None) -> None:
    """With ``--resume``, the options given must agree with the checkpoint's, and none may
    change its settings."""
    for name, given in (("algo", args.algo), ("env_id", args.env), ("seed", seed)):
        if given is not None and given != saved[name]:
            raise TrainingError(
                f"--resume: the checkpoint was trained with {name}={saved[name]!r}, "
                f"not {given!r}; leave it out or start a new run"
            )
    if args.impl is not None and args.impl != saved.get("impl", "sb3"):
        raise TrainingError(
            f"--resume: the checkpoint was trained with --impl {saved.get('impl', 'sb3')}, "
            f"not {args.impl}; leave it out or start a new run"
        )
    if args.hyperparams or args.env_kwargs or args.scenario or args.mix:
        raise TrainingError(
            "--resume continues with the checkpoint's own settings; "
            "--hyperparams, --env-kwargs, --scenario and --mix cannot change them"
        )


def _new_run(args: argparse.Namespace, seed: int | None) -> dict:
    """A new run: its fields of :class:`TrainConfig` from the options, the YAML file and
    the overrides, its env (and each mixture component's) built once to check them."""
    from rov_gym.train.mixture import MixtureError, parse_mix

    if args.algo is None:
        raise TrainingError("--algo is required (one of ppo, sac, td3)")
    if args.out is None:
        raise TrainingError("--out is required: the folder the run writes into")
    algo, env_id = args.algo, args.env or DEFAULT_ENV
    env_kwargs = _env_kwargs(args)
    try:
        mixture = parse_mix(args.mix)
    except MixtureError as e:
        raise TrainingError(str(e)) from None
    hp = hpmod.load_defaults(algo, env_id, args.config)
    hp.update(hpmod.parse_overrides(args.hyperparams))
    hp = hpmod.validate(algo, hp)
    timesteps = args.timesteps or hp.get("n_timesteps")
    if not isinstance(timesteps, int) or timesteps <= 0:
        raise TrainingError(f"timesteps must be a positive integer, got {timesteps!r}")
    hp["n_timesteps"] = timesteps  # what the run is asked for, recorded with the agent
    _check_env(env_id, env_kwargs, hp.get("env_wrapper"))
    for component in mixture:
        _check_env(env_id, dict(component.env_kwargs), hp.get("env_wrapper"))
    return dict(algo=algo, env_id=env_id, seed=seed if seed is not None else 0,
                timesteps=int(timesteps), out=Path(args.out), env_kwargs=env_kwargs,
                hyperparams=hp, mixture=tuple(mixture))  # fmt: skip


def _run_options(args: argparse.Namespace, saved: dict) -> dict:
    """The fields of :class:`TrainConfig` a resumed run may also change: evaluations,
    checkpoints, output, threads, device (checked), implementation; given, else the
    checkpoint's (``saved``), else the defaults."""
    return dict(
        eval_freq=_pick(args.eval_freq, saved.get("eval_freq"), 10_000),
        eval_seeds=tuple(
            range(900, 900 + args.eval_episodes)
            if args.eval_episodes
            else saved.get("eval_seeds", range(900, 905))
        ),
        checkpoint_freq=_pick(args.checkpoint_freq, saved.get("checkpoint_freq"), 50_000),
        progress_bar=not args.no_progress,
        tensorboard=not args.no_tensorboard and tensorboard_available(),
        plot=not args.no_plot,
        n_threads=args.threads,
        device=check_device(args.device),
        verbose=args.verbose,
        impl=args.impl or saved.get("impl", "sb3"),
        scenario=args.scenario if args.scenario is not None else saved.get("scenario"),
    )


def tensorboard_available(stream: TextIO | None = None) -> bool:
    """Whether TensorBoard logs can be written (the ``tensorboard`` package is installed);
    if not, says so once on ``stream`` (default stderr) and the run goes on without them
    (``rov-gym[eval]`` leaves TensorBoard out; ``rov-gym[tensorboard]`` adds it)."""
    import importlib.util

    if importlib.util.find_spec("tensorboard") is not None:
        return True
    print(
        f"{PROG}: no TensorBoard logs (tensorboard is not installed: pip install "
        "'rov-gym[tensorboard]'); --no-tensorboard silences this",
        file=sys.stderr if stream is None else stream,
    )
    return False


def _pick(given: int | None, saved: int | None, default: int) -> int:
    return given if given is not None else saved if saved is not None else default


def seed_configs(config: TrainConfig, seeds: Sequence[int]) -> list[TrainConfig]:
    """One config per seed, each writing into ``config.out / f"seed_{k}"``."""
    return [replace(config, seed=int(k), out=config.out / f"seed_{k}") for k in seeds]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``rov-train``; returns the exit status (2 for bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from rov_gym.train.training import run, run_seeds

    try:
        require_training_libraries()
        check_text_arguments(args)
        if args.seeds is not None and args.resume is not None:
            raise TrainingError("--resume continues one run; resume each seed_<k> folder")
        workers = worker_count(args.workers, "--workers", args.backend)
        if (workers > 1 or args.backend == "ray") and args.seeds is None:
            raise TrainingError("--workers and --backend share out the runs of --seeds")
        if args.address is not None and args.backend != "ray":
            raise TrainingError("--address joins a Ray cluster; give --backend ray too")
        config, ckpt = config_from_args(args)
        if args.backend == "ray":
            from rov_gym.ray_backend import require_ray

            require_ray()
        check_output_dir(config.out, force=args.force, resume=ckpt is not None, resumable=True,
                         command="rov-train")  # fmt: skip
        configs = [config]
        if args.seeds is not None:
            configs = seed_configs(config, parse_seeds(args.seeds))
            for c in configs:
                check_config(c)
    except (HyperparameterError, TrainingError, OutputError, UsageError) as e:
        return exit_usage(PROG, str(e))
    try:
        if args.seeds is None:
            run(config, resume_from=ckpt, force=args.force)
            print(f"{PROG}: agent written to {config.out / 'best'} (best) and "
                  f"{config.out / 'final'}")  # fmt: skip
            return 0
        run_seeds(configs, workers=workers, backend=args.backend, address=args.address,
                  family=config.out, force=args.force)  # fmt: skip
    except TrainingError as e:  # what the checks above let through (the API checks again)
        return exit_usage(PROG, str(e))
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; the checkpoints in {config.out} can be resumed with "
              "--resume", file=sys.stderr)  # fmt: skip
        return 130
    print(f"{PROG}: {len(configs)} runs in {config.out} (seed_<k>/best, seed_<k>/final)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
