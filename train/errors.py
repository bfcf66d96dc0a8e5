"""The error of a training run that cannot start or resume (one line, exit status 2)."""

from __future__ import annotations


class TrainingError(ValueError):
    """A training run cannot start with the settings given."""


#: The libraries a training run needs, by import name, and the extra that installs them.
TRAINING_LIBRARIES = ("torch", "stable_baselines3")
TRAIN_EXTRA = "pip install 'rov-gym[train]'"


def require_training_libraries() -> None:
    """A :class:`TrainingError` naming the extra when torch or stable-baselines3 is not
    installed (``rov-gym[eval]`` scores agents without them; training needs both)."""
    import importlib.util

    missing = []
    for name in TRAINING_LIBRARIES:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):  # a broken or refused installation
            found = False
        if not found:
            missing.append(name)
    if missing:
        raise TrainingError(
            f"training needs torch and stable-baselines3; {' and '.join(missing)} "
            f"{'is' if len(missing) == 1 else 'are'} not installed: {TRAIN_EXTRA}"
        )
