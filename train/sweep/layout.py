"""What every part of ``rov-sweep`` shares: the command's name, the sweep folder's layout,
the score, the error and the progress line."""

from __future__ import annotations

import sys

PROG = "rov-sweep"
SCHEDULERS = ("asha", "median", "none")
#: What the scheduler and the sampler minimise: the best evaluation cost of the run so far,
#: that is the cost of its ``best/`` agent.
SCORE = "best_cost"
SETTINGS_FILE = "sweep.json"
TABLE = "trials"
TRIALS_DIR = "trials"
TUNE_DIR = "tune"
BEST_FILE = "best.yaml"


class SweepError(ValueError):
    """A sweep cannot start with the settings given; the message names what and why."""


def _say(text: str) -> None:
    print(f"{PROG}: {text}", file=sys.stderr, flush=True)
