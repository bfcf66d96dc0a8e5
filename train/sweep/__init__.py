"""``rov-sweep``: hyperparameter search for ``rov-train`` on Ray Tune (Optuna's TPE, ASHA).

Examples
--------
::

    rov-sweep --algo sac --trials 12 --timesteps 150000 --out sweeps/sac
    rov-sweep --algo td3 --trials 8 --timesteps 100000 --scenario current --workers 2 \\
        --out sweeps/td3-current
    rov-sweep --resume sweeps/sac                  # continue an interrupted sweep
    rov-train --algo sac --config sweeps/sac/best.yaml --timesteps 300000 --out runs/sac

Each trial is one ``rov-train`` run (:func:`rov_gym.train.training.run`) in
``OUT/trials/<trial_id>/``, with the hyperparameters of ``train/<algo>.yaml`` and the
values Optuna's TPE sampler suggests from the search space ``train/<algo>_search.yaml``
(or ``--search-space FILE``; the format is :func:`load_search_space`'s). Every periodic
evaluation the run computes (the task cost on the held-out seeds, lower is better) is
reported to Ray Tune, whose ASHA scheduler (or the median stopping rule) stops the trials
that fall behind. The sweep writes::

    OUT/
      sweep.json            the sweep's settings (what --resume continues)
      trials.md/.csv/.json  every trial: its hyperparameters, its curve of (timesteps, cost),
                            its score, its state and why it stopped (completed, stopped by
                            the scheduler, failed with its traceback)
      best.yaml             the best trial's hyperparameters in the layout of
                            train/<algo>.yaml, for rov-train --config best.yaml
      trials/<trial_id>/    each trial's rov-train run folder (best/, evaluations.json, ...)
      tune/                 Ray Tune's experiment state (Tuner.restore reads it)

The tables and ``best.yaml`` are rewritten (atomically) after every evaluation and every
finished trial, so that a sweep killed at any moment leaves them readable;
``--resume OUT`` continues it through ``Tuner.restore``. A trial whose worker process or
node dies is retried (``FailureConfig(max_failures=--max-failures)``) and continues from
its last rov-train checkpoint if its folder has one; a trial that raises is recorded as
failed with its traceback, and the sweep goes on. docs/scale.md has the details.

Modules: :mod:`.space` the search-space language, :mod:`.table` the trials table,
:mod:`.tuning` the Ray Tune glue (a trial, its reporter, the table's callback, the
searcher), :mod:`.run` the orchestration, :mod:`.cli` the command line; :mod:`.layout`
the names they share.
"""

from __future__ import annotations

from rov_gym.train.sweep.cli import build_parser, main, prepare
from rov_gym.train.sweep.layout import (
    BEST_FILE,
    PROG,
    SCHEDULERS,
    SCORE,
    SETTINGS_FILE,
    TABLE,
    TRIALS_DIR,
    TUNE_DIR,
    SweepError,
)
from rov_gym.train.sweep.run import Sweep, run_sweep
from rov_gym.train.sweep.space import (
    CONFIG_DIR,
    DEFAULT_ENV,
    DISTRIBUTIONS,
    ENTRY_KEYS,
    MAPPING_KEYS,
    NOT_SEARCHED,
    Param,
    SearchSpace,
    default_search_space_file,
    load_search_space,
)
from rov_gym.train.sweep.table import (
    UNRANKED,
    add_result,
    best_row,
    best_yaml,
    finish_row,
    mark_lost,
    new_row,
    read_rows,
    render_csv,
    render_markdown,
    write_tables,
)
from rov_gym.train.sweep.tuning import make_search, require_tune

__all__ = [
    "BEST_FILE",
    "CONFIG_DIR",
    "DEFAULT_ENV",
    "DISTRIBUTIONS",
    "ENTRY_KEYS",
    "MAPPING_KEYS",
    "NOT_SEARCHED",
    "PROG",
    "SCHEDULERS",
    "SCORE",
    "SETTINGS_FILE",
    "TABLE",
    "TRIALS_DIR",
    "TUNE_DIR",
    "UNRANKED",
    "Param",
    "SearchSpace",
    "Sweep",
    "SweepError",
    "add_result",
    "best_row",
    "best_yaml",
    "build_parser",
    "default_search_space_file",
    "finish_row",
    "load_search_space",
    "main",
    "make_search",
    "mark_lost",
    "new_row",
    "prepare",
    "read_rows",
    "render_csv",
    "render_markdown",
    "require_tune",
    "run_sweep",
    "write_tables",
]
