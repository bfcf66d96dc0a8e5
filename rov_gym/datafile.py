"""Reading a user's data file (JSON or YAML) as data, with one-line errors.

Files that users hand to rov-gym (an ``identified.json``, a search space, an episode
log) are parsed by ``json.loads`` or ``yaml.safe_load``: plain values, never objects or
code. A file that cannot be read or parsed raises the caller's error class (a
``ValueError``) with one line naming the file and, for a syntax error, where it is.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def _text(path: Path, error: type[Exception]) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise error(f"{path}: not a text file (UTF-8)") from None
    except OSError as exc:
        raise error(f"{path}: cannot be read: {exc.strerror or exc}") from None


def read_json(path: str | os.PathLike, error: type[Exception] = ValueError) -> Any:
    """The JSON document in ``path``; ``error(message)`` if it cannot be read or parsed.

    The message of a syntax error names the line and column (a truncated file ends in one).
    """
    path = Path(path)
    text = _text(path, error)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(
            f"{path} line {exc.lineno} column {exc.colno}: malformed or truncated JSON ({exc.msg})"
        ) from None


def read_yaml(path: str | os.PathLike, error: type[Exception] = ValueError) -> Any:
    """The YAML document in ``path`` (``yaml.safe_load``: plain values only); ``error(message)``
    if it cannot be read or parsed."""
    import yaml  # the rl extra's; imported only when a YAML file is read

    path = Path(path)
    text = _text(path, error)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        at = f" line {where.line + 1} column {where.column + 1}" if where is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise error(f"{path}{at}: not valid YAML ({problem})") from None


def mapping_entry(document: Any, key: str, path: str | os.PathLike,
                  error: type[Exception] = ValueError, keys: Any = None) -> dict:  # fmt: skip
    """``document[key]``, checked to be a mapping (``keys``: the keys it may have, for the
    message); ``error(message)`` naming the file and the entries it has otherwise."""
    if not isinstance(document, dict) or key not in document:
        known = sorted(document) if isinstance(document, dict) else []
        raise error(f"{path} has no entry for {key!r} (entries: {known})")
    entry = document[key]
    if not isinstance(entry, dict):
        of = f" of {list(keys)}" if keys is not None else ""
        raise error(f"{path}: the entry {key!r} must be a mapping{of}")
    return entry
