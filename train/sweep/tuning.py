"""The Ray Tune glue of ``rov-sweep``: one trial as a rov-train run, its evaluations
reported to Tune as they appear, the Tune callback that keeps the trials table, and the
seeded Optuna searcher."""

from __future__ import annotations

import json
import math
import os
import socket
import traceback
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from rov_gym.cli_args import UsageError
from rov_gym.ray_backend import EXTRA
from rov_gym.train.sweep.layout import (
    PROG,
    SCORE,
    TRIALS_DIR,
    _say,
)
from rov_gym.train.sweep.space import SearchSpace
from rov_gym.train.sweep.table import (
    _last_line,
    add_result,
    finish_row,
    mark_lost,
    new_row,
    read_rows,
    write_tables,
)


def require_tune() -> Any:
    """Import Ray Tune and Optuna, or raise :class:`UsageError` naming the extra."""
    try:
        import optuna  # noqa: F401
        import ray
        from ray import tune  # noqa: F401
        from ray.tune.search.optuna import OptunaSearch  # noqa: F401
    except ImportError as e:
        missing = getattr(e, "name", None) or "ray[tune]"
        raise UsageError(
            f"{PROG} needs Ray Tune and Optuna ({missing} is not installed or not importable): "
            f"pip install 'rov-gym[{EXTRA}]'"
        ) from None
    return ray


# ----------------------------------------------------------------------- one trial
class _Reporter:
    """Sends the rows of a run's ``evaluations.json`` to Tune as they appear."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.sent: set[int] = set()
        self.best = math.inf
        self.stamp = self._stamp()
        self.worker = f"{socket.gethostname()}:{os.getpid()}"

    def _stamp(self) -> tuple | None:
        try:
            st = self.path.stat()
        except OSError:
            return None
        return (st.st_mtime_ns, st.st_size)

    def _rows(self) -> list[dict]:
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return []

    def metrics(self, row: Mapping[str, Any], finished: bool) -> dict:
        self.best = min(self.best, float(row["cost"]))
        return {
            "timesteps": int(row["timesteps"]),
            "cost": float(row["cost"]),
            SCORE: self.best,
            "mse_z": float(row.get("mse_z", math.nan)),
            "return": float(row.get("return", math.nan)),
            "terminations": int(row.get("terminations", 0)),
            "finished": bool(finished),
            "worker": self.worker,
        }

    def poll(self) -> None:
        """Report the rows not sent yet, if the file changed."""
        stamp = self._stamp()
        if stamp == self.stamp:
            return
        self.stamp = stamp
        self._send([r for r in self._rows() if int(r["timesteps"]) not in self.sent], False)

    def finish(self) -> None:
        """Report what is left, the last row marked ``finished`` (sent again if need be)."""
        rows = self._rows()
        new = [r for r in rows if int(r["timesteps"]) not in self.sent] or rows[-1:]
        self._send(new, True)

    def fail(self, text: str) -> None:
        """Report the trial's failure (its traceback) as its final result."""
        from ray import tune

        tune.report({"timesteps": 0, "cost": math.inf, SCORE: math.inf, "finished": True,
                     "failed": True, "error": text, "worker": self.worker})  # fmt: skip

    def _send(self, rows: list[dict], finished: bool) -> None:
        from ray import tune

        for i, row in enumerate(rows):
            self.sent.add(int(row["timesteps"]))
            tune.report(self.metrics(row, finished and i == len(rows) - 1))


def _report_callback(reporter: _Reporter) -> Any:
    """An SB3 callback that polls ``reporter`` at every rollout start (after the run's own
    evaluation callback, which writes ``evaluations.json`` there)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class TuneReport(BaseCallback):
        def _on_step(self) -> bool:
            return True

        def _on_rollout_start(self) -> None:
            reporter.poll()

    return TuneReport()


def _trial(config: dict, settings: dict) -> None:
    """One trial: a rov-train run in ``OUT/trials/<trial_id>``, its evaluations reported.

    A folder left by an earlier attempt of the same trial (its worker was killed, or the
    sweep resumed) is continued from its latest checkpoint; without one it starts afresh.
    Any exception is reported as the trial's failure, with its traceback, and not raised:
    retrying it would fail the same way (worker deaths are what Tune retries).
    """
    from ray import tune

    from rov_gym.train import hyperparams as hpmod
    from rov_gym.train.checkpoints import find_checkpoint, read_checkpoint_config
    from rov_gym.train.errors import TrainingError
    from rov_gym.train.training import run

    trial_id = tune.get_context().get_trial_id()
    out = Path(settings["out"]) / TRIALS_DIR / trial_id
    reporter = _Reporter(out / "evaluations.json")
    try:
        space = SearchSpace.from_json(settings["space"])
        hp = hpmod.validate(space.algo, space.hyperparameters(config, settings["timesteps"]))
        train = replace(settings["template"], out=out, hyperparams=hp)
        ckpt, done = None, 0
        if (out / "checkpoints" / "latest.json").is_file():
            try:
                ckpt = find_checkpoint(out)
                done = int(read_checkpoint_config(ckpt)["num_timesteps"])
            except (TrainingError, KeyError, ValueError):
                ckpt, done = None, 0
        if ckpt is None or done < train.timesteps:
            run(train, resume_from=ckpt, extra_callbacks=[_report_callback(reporter)], force=True)
        reporter.finish()
    except Exception:
        reporter.fail(traceback.format_exc())


def _dirname(trial: Any) -> str:
    return str(trial.trial_id)


def _recorder(out: Path, info: dict, space_json: dict) -> Any:
    """A Tune callback that keeps the trials table and writes it as trials finish."""
    from ray import tune

    class Recorder(tune.Callback):
        def __init__(self) -> None:
            self.out, self.info, self.space_json = Path(out), info, space_json
            self.rows: dict[str, dict] = {}

        def setup(self, **info: Any) -> None:
            self.rows = {r["trial"]: r for r in read_rows(self.out)}

        def _row(self, trial: Any) -> dict:
            tid = str(trial.trial_id)
            if tid not in self.rows:
                number = 1 + max((r["number"] for r in self.rows.values()), default=0)
                space = SearchSpace.from_json(self.space_json)
                self.rows[tid] = new_row(tid, number, trial.config, space)
            return self.rows[tid]

        def _write(self) -> None:
            write_tables(self.out, self.info, list(self.rows.values()),
                         SearchSpace.from_json(self.space_json))  # fmt: skip

        def on_trial_start(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            row = self._row(trial)
            row["state"] = "running"
            mark_lost(self.rows.values(), {str(t.trial_id) for t in trials})
            self._write()

        def on_trial_result(self, iteration: int, trials: list, trial: Any, result: dict,
                            **info: Any) -> None:  # fmt: skip
            add_result(self._row(trial), result)
            self._write()

        def on_trial_recover(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            row = self._row(trial)
            row["failures"] = int(row.get("failures", 0)) + 1
            row["why"] = f"retried after: {_last_line(_error_text(trial))}"
            self._write()

        def on_trial_complete(self, iteration: int, trials: list, trial: Any,
                              **info: Any) -> None:  # fmt: skip
            row = self._row(trial)
            finish_row(row, trial.last_result, self.info.get("scheduler", "the scheduler"))
            self._write()
            _say(f"trial {row['trial']}: {row['why']}"
                 + (f", best cost {row['score']:.4g}" if row["state"] != "failed"
                    and row["score"] is not None else ""))  # fmt: skip

        def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            row = self._row(trial)
            text = _error_text(trial)
            row["state"], row["traceback"], row["error"] = "failed", text, _last_line(text)
            row["why"] = f"failed: {row['error']}"
            self._write()
            _say(f"trial {row['trial']}: {row['why']}")

        def on_experiment_end(self, trials: list, **info: Any) -> None:
            mark_lost(self.rows.values(), {str(t.trial_id) for t in trials})
            self._write()

    return Recorder()


def _error_text(trial: Any) -> str:
    path = getattr(trial, "error_file", None)
    if path:
        try:
            return Path(path).read_text()
        except OSError:
            pass
    try:
        err = trial.get_error()
    except Exception:  # the error file may be missing on another node's storage
        err = None
    return str(err) if err is not None else "the trial's worker failed (no error text)"


def make_search(space: SearchSpace, seed: int, startup_trials: int) -> Any:
    """Ray Tune's ``OptunaSearch`` with a seeded TPE sampler (multivariate, the first
    ``startup_trials`` drawn at random) and the space's start points enqueued first: with
    one trial at a time, the same seed gives the same suggestions for the same results."""
    import warnings

    import optuna
    from ray.tune.search.optuna import OptunaSearch

    with warnings.catch_warnings():  # multivariate TPE is "experimental" in Optuna
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(
            seed=seed, multivariate=True, n_startup_trials=startup_trials
        )
    return OptunaSearch(
        space=space.tune_space(),
        metric=SCORE,
        mode="min",
        sampler=sampler,
        points_to_evaluate=space.points() or None,
    )
