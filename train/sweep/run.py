"""Running (or continuing) a prepared sweep on Ray Tune: the scheduler, the searcher, the
tuner, and what the sweep says at the end."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rov_gym.train.sweep.layout import (
    BEST_FILE,
    PROG,
    SCORE,
    TABLE,
    TUNE_DIR,
    _say,
)
from rov_gym.train.sweep.space import SearchSpace
from rov_gym.train.sweep.table import best_row, read_rows
from rov_gym.train.sweep.tuning import _dirname, _recorder, _trial, make_search


@dataclass
class Sweep:
    """A validated sweep: its settings, search space and the template of its trials."""

    out: Path
    settings: dict
    space: SearchSpace
    template: Any
    resume: bool
    workers: int
    address: str | None

    def info(self) -> dict:
        """What the tables say about the sweep."""
        s = self.settings
        return {"algo": s["algo"], "env_id": self.space.env_id, "trials": s["trials"],
                "timesteps": s["timesteps"], "scheduler": s["scheduler"], "seed": s["seed"],
                "scenario": s["scenario"], "search_space": self.space.source,
                "score": SCORE, "parameters": [p.name for p in self.space.params],
                "out": str(self.out)}  # fmt: skip


def run_sweep(sweep: Sweep) -> int:
    """Run (or continue) the sweep; the exit status (0 when a trial was scored, else 1)."""
    from ray import tune

    from rov_gym.ray_backend import ray_session

    s = sweep.settings
    _quiet_and_checkpointed()
    out = sweep.out.resolve()
    trial_settings = {"out": str(out), "timesteps": s["timesteps"],
                      "space": sweep.space.to_json(), "template": sweep.template}  # fmt: skip
    info = sweep.info()
    with ray_session(sweep.workers, sweep.address):
        trainable = tune.with_resources(
            tune.with_parameters(_trial, settings=trial_settings), {"cpu": 1}
        )
        recorder = _recorder(out, info, sweep.space.to_json())
        if sweep.resume:
            tuner = tune.Tuner.restore(str(out / TUNE_DIR), trainable, resume_unfinished=True,
                                       resume_errored=False, restart_errored=False)  # fmt: skip
            _say(f"resuming the sweep in {sweep.out}")
        else:
            tuner = _new_tuner(sweep, trainable, recorder, out)
            _say(f"{s['trials']} trials of {s['algo']}, {s['timesteps']} steps each, "
                 f"{sweep.workers} at a time, in {sweep.out}")  # fmt: skip
        tuner.fit()
    return _report(sweep, out)


def _quiet_and_checkpointed() -> None:
    """Optuna's and Tune's warnings and logs silenced, Tune's result logs as JSON and CSV,
    its experiment state saved at least every 10 s."""
    import logging
    import warnings

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    # a retried trial reports its evaluations again; Optuna keeps the first of each step
    warnings.filterwarnings("ignore", message="The reported value is ignored because")
    logging.getLogger("ray.tune").setLevel(logging.ERROR)
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    # Tune's own result logs as JSON and CSV (OUT/tune/<trial>/), not TensorBoard files
    os.environ["TUNE_DISABLE_AUTO_CALLBACK_LOGGERS"] = "1"
    # Tune's experiment state (what --resume restores) saved at least every 10 s
    os.environ.setdefault("TUNE_GLOBAL_CHECKPOINT_S", "10")


def _scheduler(s: dict) -> Any:
    """The trial scheduler of ``--scheduler``: ASHA, the median stopping rule or FIFO."""
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler, MedianStoppingRule

    if s["scheduler"] == "asha":
        return ASHAScheduler(time_attr="timesteps", max_t=s["timesteps"],
                             grace_period=s["grace_period"],
                             reduction_factor=s["reduction_factor"])  # fmt: skip
    if s["scheduler"] == "median":
        return MedianStoppingRule(time_attr="timesteps", grace_period=s["grace_period"],
                                  min_samples_required=3)  # fmt: skip
    return FIFOScheduler()


def _new_tuner(sweep: Sweep, trainable: Any, recorder: Any, out: Path) -> Any:
    """A new sweep's Tune tuner: Optuna's search, the scheduler, ``sweep.workers`` trials at
    a time, the results recorded in ``out`` (the table, Tune's JSON and CSV logs)."""
    from ray import tune
    from ray.tune.logger import CSVLoggerCallback, JsonLoggerCallback

    s = sweep.settings
    search = make_search(sweep.space, s["seed"], s["startup_trials"])
    return tune.Tuner(
        trainable,
        tune_config=tune.TuneConfig(
            metric=SCORE,
            mode="min",
            search_alg=search,
            scheduler=_scheduler(s),
            num_samples=s["trials"],
            max_concurrent_trials=sweep.workers,
            trial_dirname_creator=_dirname,
        ),  # fmt: skip
        run_config=tune.RunConfig(
            name=TUNE_DIR,
            storage_path=str(out),
            verbose=0,
            callbacks=[recorder, JsonLoggerCallback(), CSVLoggerCallback()],
            failure_config=tune.FailureConfig(max_failures=s["max_failures"]),
        ),  # fmt: skip
    )


def _report(sweep: Sweep, out: Path) -> int:
    """What the sweep found, said on stderr: the exit status (0 when a trial was scored)."""
    rows = read_rows(out)
    best = best_row(rows)
    unfinished = [r for r in rows if r["state"] in ("pending", "running")]
    if len([r for r in rows if r["state"] != "lost"]) < sweep.settings["trials"] or unfinished:
        _say(f"the sweep stopped early; continue it with: {PROG} --resume {sweep.out}")
    if best is None:
        _say(f"no trial was scored; see {sweep.out / (TABLE + '.md')}")
        return 1
    _say(f"best: trial {best['trial']}, cost {best['score']:.4g} at {best['best_timesteps']} "
         f"steps; wrote {sweep.out / BEST_FILE} and {sweep.out / (TABLE + '.md')}")  # fmt: skip
    return 0
