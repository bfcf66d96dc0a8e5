"""The command line of ``rov-sweep``: its arguments, the checks before any work
(:func:`prepare`) and :func:`main`."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rov_gym import cli_args
from rov_gym.atomic import atomic_write_json
from rov_gym.cli_args import UsageError, integer
from rov_gym.outputs import OutputError, check_output_dir, is_run, read_marker, write_marker
from rov_gym.train.sweep.layout import (
    PROG,
    SCHEDULERS,
    SETTINGS_FILE,
    TRIALS_DIR,
    TUNE_DIR,
    SweepError,
)
from rov_gym.train.sweep.run import Sweep, run_sweep
from rov_gym.train.sweep.space import DEFAULT_ENV, SearchSpace, load_search_space
from rov_gym.train.sweep.tuning import require_tune

# ----------------------------------------------------------------------- the command
#: Step counts, trial counts and the ASHA factor a sweep may ask for.
MAX_STEPS, MAX_TRIALS, MAX_REDUCTION = 10**12, 100_000, 100
_steps = integer(1, MAX_STEPS)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rov-sweep``."""
    p = cli_args.Parser(
        prog=PROG,
        description="Hyperparameter search for rov-train on Ray Tune: Optuna's TPE sampler, "
        "ASHA (or the median stopping rule) on the periodic evaluations' task cost.",
    )
    p.add_argument("--algo", choices=("ppo", "sac", "td3"), help="algorithm (required)")
    p.add_argument("--trials", type=integer(1, MAX_TRIALS), help="number of trials (required)")
    p.add_argument("--timesteps", type=_steps, help="environment steps per trial (required)")
    p.add_argument(
        "--scenario", default=None, help="train on a scenario's env kwargs (rov_gym.scenarios)"
    )
    p.add_argument(
        "--env-kwargs", default=None, help="env keyword arguments as JSON, on top of --scenario"
    )
    p.add_argument("--mix", nargs="+", default=None, metavar="SCENARIO:SHARE",
                   help="every trial also trains on these scenarios, each on SHARE of the "
                   "sub-envs (rov-train --mix; e.g. random-heavy:0.25)")  # fmt: skip
    p.add_argument("--search-space", type=str, default=None,
                   help="search-space YAML file (default train/<algo>_search.yaml)")  # fmt: skip
    p.add_argument("--out", type=str, default=None, help="the sweep's folder (required)")
    p.add_argument("--resume", type=str, default=None, metavar="DIR",
                   help="continue the interrupted sweep in DIR with its own settings")  # fmt: skip
    p.add_argument(
        "--force",
        action="store_true",
        help="replace a previous rov-sweep run in --out (nothing else)",
    )
    p.add_argument("--address", default=None,
                   help="the Ray cluster to join ('auto', 'ray://HOST:PORT'); default: a local "
                   "Ray with --workers CPUs")  # fmt: skip
    p.add_argument("--workers", type=integer(1, cli_args.MAX_RAY_WORKERS), default=1,
                   help="trials at a time (default 1)")  # fmt: skip
    p.add_argument("--eval-freq", type=_steps, default=None,
                   help="steps between evaluations (default 10000)")  # fmt: skip
    p.add_argument("--eval-episodes", type=integer(1, 100), default=None,
                   help="held-out seeds per evaluation, from 900 (default 5)")  # fmt: skip
    p.add_argument("--checkpoint-freq", type=_steps, default=None,
                   help="steps between a trial's checkpoints, which a retried trial resumes "
                   "from (default 50000)")  # fmt: skip
    p.add_argument("--seed", type=integer(0, cli_args.MAX_SEED), default=None,
                   help="seed of the sampler and of every trial's training (default 0)")  # fmt: skip
    p.add_argument("--scheduler", choices=SCHEDULERS, default=None,
                   help="asha (default), median (median stopping rule) or none")  # fmt: skip
    p.add_argument("--grace-period", type=_steps, default=None,
                   help="steps before the scheduler may stop a trial "
                   "(default: a quarter of --timesteps, at least --eval-freq)")  # fmt: skip
    p.add_argument("--reduction-factor", type=integer(2, MAX_REDUCTION), default=None,
                   help="ASHA's reduction factor (default 3)")  # fmt: skip
    p.add_argument("--startup-trials", type=integer(1, MAX_TRIALS), default=None,
                   help="random trials before TPE models the results (default: a third of "
                   "--trials, 1 to 10)")  # fmt: skip
    p.add_argument("--max-failures", type=integer(0, 100), default=None,
                   help="retries of a trial whose worker or node died (default 2)")  # fmt: skip
    return p


#: Settings a sweep records in sweep.json, and their defaults.
_DEFAULTS = {
    "scenario": None,
    "env_kwargs": None,
    "mix": None,
    "search_space": None,
    "eval_freq": 10_000,
    "eval_episodes": 5,
    "checkpoint_freq": 50_000,
    "seed": 0,
    "scheduler": "asha",
    "grace_period": None,
    "reduction_factor": 3,
    "startup_trials": None,
    "max_failures": 2,
}
_REQUIRED = ("algo", "trials", "timesteps")


def _arg_value(args: argparse.Namespace, key: str) -> Any:
    value = getattr(args, key)
    return str(value) if isinstance(value, Path) else value


def check_settings(s: Mapping[str, Any]) -> None:
    """The sweep's settings against each other, before Ray starts: a :class:`SweepError`
    naming the options, where Ray Tune's scheduler would fail once started
    (``AssertionError: grace_period must be <= max_t!``) or a trial would never report."""
    steps, every = s["timesteps"], s["eval_freq"]
    if steps < every:
        raise SweepError(
            f"--timesteps {steps} must be at least --eval-freq {every}: a trial reports its "
            "task cost at each evaluation, and the scheduler ranks trials by those reports"
        )
    if s["scheduler"] != "none" and s["grace_period"] > steps:
        raise SweepError(
            f"--grace-period {s['grace_period']} must be at most --timesteps {steps} (the "
            f"scheduler may stop a trial only after the grace period)"
        )
    if s["scheduler"] == "asha" and not 2 <= s["reduction_factor"] <= MAX_REDUCTION:
        raise SweepError(
            f"--reduction-factor must be an integer in [2, {MAX_REDUCTION}] (ASHA keeps 1 in "
            f"that many trials at each rung), got {s['reduction_factor']}"
        )
    if s["startup_trials"] > s["trials"]:
        raise SweepError(
            f"--startup-trials {s['startup_trials']} must be at most --trials {s['trials']}"
        )


def prepare(args: argparse.Namespace) -> Sweep:
    """Check the command line, the output folder, the search space and the trials' rov-train
    settings before any work; write ``sweep.json`` and mark the folder.

    Raises
    ------
    SweepError, UsageError, OutputError, HyperparameterError, TrainingError
    """
    # an empty value is refused, never read as the default or the current folder
    for option in ("scenario", "env_kwargs", "search_space", "address"):
        cli_args.nonempty(getattr(args, option), "--" + option.replace("_", "-"))
    args.out, args.resume = (
        cli_args.output_path(args.out, "--out"),
        cli_args.output_path(args.resume, "--resume"),
    )
    given = {k: _arg_value(args, k) for k in (*_REQUIRED, *_DEFAULTS)}
    if args.resume is not None:
        out, saved = _resumed_settings(args, given)
        s = saved["settings"]
    else:
        out, s = _new_settings(args, given)
    _fill_derived_defaults(s)
    check_settings(s)  # against each other, before Ray starts
    if args.resume is not None:  # the space the trials were drawn from, even if the file changed
        space = SearchSpace.from_json(saved["space"])
    else:
        if s["search_space"] is not None:
            s["search_space"] = str(Path(s["search_space"]).resolve())
        space = load_search_space(s["algo"], DEFAULT_ENV, s["search_space"])
    template = _template(s, out)
    sweep = Sweep(out, s, space, template, args.resume is not None, args.workers, args.address)
    if not sweep.resume:
        _start_folder(out, s, space, force=args.force)
    return sweep


def _resumed_settings(args: argparse.Namespace, given: dict) -> tuple[Path, dict]:
    """``--resume DIR``: the folder and its ``sweep.json`` (settings and space), checked to
    be a sweep Tune can restore, with no option given that would change its settings."""
    if args.force:
        raise SweepError("--resume continues a sweep and --force replaces one; choose one")
    if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
        raise SweepError("--resume DIR continues the sweep in DIR; leave out --out")
    out = Path(args.resume)
    require_tune()
    check_output_dir(out, resume=True, resumable=True, flag="--resume")
    if read_marker(out).get("command") != PROG or not (out / SETTINGS_FILE).is_file():
        raise SweepError(f"--resume {out}: not a folder written by {PROG} (no {SETTINGS_FILE})")
    try:
        saved = json.loads((out / SETTINGS_FILE).read_text())
        settings = saved["settings"]
    except (OSError, ValueError, KeyError) as e:
        raise SweepError(f"--resume {out}: cannot read {SETTINGS_FILE} ({e})") from None
    if given["search_space"] is not None:
        given["search_space"] = str(Path(given["search_space"]).resolve())
    for key, value in given.items():
        if value is not None and value != settings.get(key):
            raise SweepError(
                f"--resume continues the sweep with its own settings ({key}="
                f"{settings.get(key)!r}); leave out --{key.replace('_', '-')}"
            )
    from ray import tune

    if not tune.Tuner.can_restore(str((out / TUNE_DIR).resolve())):
        raise SweepError(f"--resume {out}: no Ray Tune state in {out / TUNE_DIR} to restore")
    return out, saved


def _new_settings(args: argparse.Namespace, given: dict) -> tuple[Path, dict]:
    """A new sweep: its folder (checked) and settings (given, else the defaults)."""
    for key in ("algo", "trials", "timesteps", "out"):
        if getattr(args, key) is None:
            raise SweepError(f"--{key} is required (or --resume DIR to continue a sweep)")
    out = Path(args.out)
    settings = {k: (given[k] if given[k] is not None else _DEFAULTS.get(k)) for k in given}
    require_tune()
    check_output_dir(out, force=args.force, resumable=True, command=PROG)
    return out, settings


def _fill_derived_defaults(s: dict) -> None:
    """The settings whose defaults follow from others: ``grace_period`` (a quarter of the
    steps, rounded up to whole evaluations) and ``startup_trials`` (a third of the trials,
    1 to 10)."""
    if s["grace_period"] is None:
        quarter = -(-s["timesteps"] // 4)
        s["grace_period"] = max(s["eval_freq"], -(-quarter // s["eval_freq"]) * s["eval_freq"])
    if s["startup_trials"] is None:
        s["startup_trials"] = max(1, min(10, s["trials"] // 3))


def _start_folder(out: Path, s: dict, space: SearchSpace, *, force: bool) -> None:
    """A new sweep's folder: a previous sweep replaced (``force``), the trials' folder
    made, the folder marked and ``sweep.json`` written."""
    import shutil

    if force and is_run(out):
        shutil.rmtree(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / TRIALS_DIR).mkdir(exist_ok=True)
    except OSError as e:
        raise SweepError(f"--out {out} is not writable ({e.strerror or e})") from None
    write_marker(out, PROG, {"algo": s["algo"], "trials": s["trials"]})
    atomic_write_json(out / SETTINGS_FILE, {"settings": s, "space": space.to_json()})


def _template(s: Mapping[str, Any], out: Path) -> Any:
    """The rov-train settings every trial shares, checked as rov-train checks them."""
    from rov_gym.train import cli as train_cli

    argv = ["--algo", s["algo"], "--out", str((out / TRIALS_DIR / "_").resolve()),
            "--seed", str(s["seed"]), "--timesteps", str(s["timesteps"]),
            "--eval-freq", str(s["eval_freq"]), "--eval-episodes", str(s["eval_episodes"]),
            "--checkpoint-freq", str(s["checkpoint_freq"]), "--no-progress",
            "--no-tensorboard", "--threads", "1"]  # fmt: skip
    if s["scenario"] is not None:
        argv += ["--scenario", s["scenario"]]
    if s["env_kwargs"] is not None:
        argv += ["--env-kwargs", s["env_kwargs"]]
    if s.get("mix"):  # a sweep written before --mix existed has no entry
        argv += ["--mix", *s["mix"]]
    parser = train_cli.build_parser()
    parser.prog, parser.raises = PROG, SweepError  # its refusals are rov-sweep's
    config, _ = train_cli.config_from_args(parser.parse_args(argv))
    return config


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``rov-sweep``; returns the exit status (2 for bad input)."""
    from rov_gym.train.errors import TrainingError, require_training_libraries
    from rov_gym.train.hyperparams import HyperparameterError

    args = build_parser().parse_args(argv)
    try:
        require_training_libraries()
        sweep = prepare(args)
    except (SweepError, UsageError, OutputError, HyperparameterError, TrainingError) as e:
        return cli_args.exit_usage(PROG, str(e))
    return run_sweep(sweep)


if __name__ == "__main__":
    sys.exit(main())
