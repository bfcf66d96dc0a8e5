"""The error of a training run that cannot start or resume (one line, exit status 2)."""

from __future__ import annotations


class TrainingError(ValueError):
    """A training run cannot start with the settings given."""
