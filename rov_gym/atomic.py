"""Result files written atomically: a crash or Ctrl-C never leaves a half-written file.

Every writer of the project (leaderboard tables, agent directories, checkpoints,
reproduction and benchmark results, figures) goes through :func:`atomic_write`.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike, write: Callable[[IO], Any], binary: bool = False) -> Path:
    """Write ``path`` atomically: ``write(f)`` fills a temporary file that then replaces it.

    The temporary file is in the same folder (so :func:`os.replace` is atomic),
    flushed and synced before the replace, given the permissions a plain ``open``
    would (``mkstemp`` makes it private), and removed if ``write`` raises
    (``KeyboardInterrupt`` included); the previous ``path`` is then untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        mode = "wb" if binary else "w"
        kwargs = {} if binary else {"encoding": "utf-8", "newline": ""}
        with os.fdopen(fd, mode, **kwargs) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda f: f.write(text))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    return atomic_write(path, lambda f: f.write(data), binary=True)


def atomic_write_json(path: str | os.PathLike, obj: Any, **dump_kwargs: Any) -> Path:
    """Write ``obj`` as JSON (``json.dumps`` keywords, default indent 2) plus a newline."""
    dump_kwargs.setdefault("indent", 2)
    text = json.dumps(obj, **dump_kwargs) + "\n"
    return atomic_write_text(path, text)
