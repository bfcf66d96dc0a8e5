"""Output folders that never lose, mix or half-write a result: the one mechanism every command uses.

A command that writes results into a folder (``rov-leaderboard --out``, ``--video``,
``rov-reproduce --out``, ``rov-sysid --out``, ``rov-sweep --out``, ``rov-train --out``):

1. checks the location before any work (:func:`check_output_dir`): it must be a folder
   or not exist yet, its parent must be writable, and a folder that already holds a
   previous run (it has the marker file :data:`MARKER`) is refused unless the user
   passes ``--force`` (or ``--resume``, where a command continues a run); a non-empty
   folder that is not a previous run is always refused, so that ``--force`` never
   deletes someone else's files;
2. writes the run into a temporary sibling folder, ``.<name>.tmp-<pid>``
   (:func:`staged_output`), and only when everything is written renames it into place,
   the previous run first moved aside and then removed, so that the folder holds one
   run or the other, never a mix (a crash leaves the previous run, or no folder);
3. removes, on its next start, temporary siblings that a killed run left behind
   (:func:`remove_stale`: those whose process no longer exists), and puts back a
   previous run that a run killed between its two renames had moved aside.

:class:`OutputError` (a ``ValueError``) carries a one-line message; the command lines
print it and exit with status 2.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rov_gym.atomic import atomic_write_json
from rov_gym.errors import one_line

#: The file that marks a folder as a run written by rov-gym (what, when, with which command).
MARKER = ".rov-gym-run.json"


class OutputError(ValueError):
    """An output location that cannot be used; the message says why and what to do."""

    def __init__(self, *args: Any) -> None:  # always one line, whatever it quotes
        super().__init__(*(one_line(a) if isinstance(a, str) else a for a in args))


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this machine."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        p.unlink(missing_ok=True)


def remove_stale(path: Path) -> list[Path]:
    """Clean up after runs into ``path`` that were killed (SIGKILL, power loss); return the
    temporaries removed.

    Removes the temporary siblings ``.<name>.tmp-<pid>`` whose process is gone (a run
    killed before it could rename its folder into place). A previous run moved aside as
    ``.<name>.tmp-<pid>.old`` by a run killed between its two renames
    (:func:`staged_output`) is put back in place when ``path`` is missing, so that a kill
    at any moment leaves the previous run or the new one, never neither.
    """
    path = Path(path)
    removed: list[Path] = []
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        return removed
    prefix = f".{path.name}.tmp-"
    stale = []
    for p in parent.iterdir():
        if p.name.startswith(prefix):
            pid_text, _, suffix = p.name[len(prefix) :].partition(".")
            try:
                pid = int(pid_text)
            except ValueError:
                continue
            if not pid_alive(pid):
                stale.append((suffix == "old", p))
    for is_old, p in sorted(stale, key=lambda t: t[1].name):
        if is_old and not os.path.lexists(path) and is_run(p):
            os.replace(p, path)  # the previous run, back in place
            continue
        _remove(p)
        removed.append(p)
    return removed


def is_run(path: Path) -> bool:
    """Whether ``path`` is a folder a rov-gym command wrote (it holds :data:`MARKER`)."""
    return (Path(path) / MARKER).is_file()


def check_output_dir(path: str | os.PathLike, *, force: bool = False, flag: str = "--out",
                     resume: bool = False, resumable: bool = False) -> Path:  # fmt: skip
    """Check, before any work, that a run can be written to ``path``; return it as a Path.

    Raises :class:`OutputError` when ``path`` is a file, when its parent cannot be
    written, when it is a non-empty folder that no rov-gym run wrote, and when it holds a
    previous run and neither ``force`` nor ``resume`` is given (``resumable``: the
    command has a ``--resume``, which the message then offers).
    """
    raw = os.fsdecode(os.fspath(path))
    if not raw.strip():
        raise OutputError(f"{flag} must not be empty; give a folder")
    try:
        raw.encode("utf-8")
    except UnicodeEncodeError:
        raise OutputError(
            f"{flag} {ascii(raw)}: the name is not valid UTF-8 (the results record it in "
            "JSON); choose a name that is"
        ) from None
    if "\0" in raw:
        raise OutputError(f"{flag} {ascii(raw)}: a file name cannot hold a NUL byte")
    p = Path(raw)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{flag} {p}: is a file, not a folder; choose a folder")
    parent = p.parent if str(p.parent) else Path(".")
    existing = parent
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise OutputError(f"{flag} {p}: not writable: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(
            f"{flag} {p}: not writable: cannot write in {existing} (permission denied)"
        )
    _probe(existing, p, flag)
    remove_stale(p)  # a killed run's leftovers (and its moved-aside previous run) first
    if p.is_dir():
        if not os.access(p, os.R_OK | os.W_OK | os.X_OK):
            raise OutputError(f"{flag} {p}: not writable: the folder's permissions forbid it")
        if any(p.iterdir()):
            if not is_run(p):
                raise OutputError(
                    f"{flag} {p}: the folder is not empty and was not written by rov-gym; "
                    "choose a new or empty folder (nothing there is ever overwritten)"
                )
            if not (force or resume):
                raise OutputError(
                    f"{flag} {p}: holds a previous run; pass --force to replace it"
                    + (" or --resume to continue it" if resumable else "")
                )
    return p


def _probe(folder: Path, path: Path, flag: str) -> None:
    """Create and remove a folder in ``folder``, named as a temporary of ``path`` (so that
    :func:`remove_stale` would find one a kill left): ``os.access`` says yes on read-only
    or virtual file systems (``/sys``, ``/proc``) where nothing can be created."""
    probe = folder / f".{path.name or 'out'}.tmp-{os.getpid()}.probe"
    try:
        probe.mkdir()
        probe.rmdir()
    except FileExistsError:
        _remove(probe)
    except OSError as e:
        raise OutputError(
            f"{flag} {path}: not writable: cannot create a folder in {folder} "
            f"({e.strerror or type(e).__name__})"
        ) from None


def write_marker(folder: Path, command: str, details: dict[str, Any] | None = None) -> None:
    """Mark ``folder`` as a run of ``command``, with the time and any details."""
    info = {"command": command, "written_at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    atomic_write_json(Path(folder) / MARKER, info | dict(details or {}))


@contextmanager
def staged_output(path: str | os.PathLike, command: str,
                  details: dict[str, Any] | None = None) -> Iterator[Path]:  # fmt: skip
    """Write a run into a temporary sibling of ``path``, then rename it into place.

    Yields the temporary folder; on a clean exit it is marked (:func:`write_marker`) and
    replaces ``path`` (a previous run there is moved aside first, then removed). If the
    block raises, the temporary folder is removed and ``path`` is untouched. Call
    :func:`check_output_dir` first.
    """
    final = Path(path)
    parent = final.parent if str(final.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    tmp = parent / f".{final.name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    old = parent / f".{final.name}.tmp-{os.getpid()}.old"
    try:
        yield tmp
        write_marker(tmp, command, details)
        moved = False
        if final.exists():
            os.replace(final, old)
            moved = True
        # a kill here leaves the previous run as ``old``: remove_stale puts it back
        os.replace(tmp, final)
        if moved:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if old.exists() and not os.path.lexists(final):
            os.replace(old, final)  # the previous run, back in place
        raise


def read_marker(path: str | os.PathLike) -> dict:
    """The marker of a run folder (``{}`` if there is none)."""
    try:
        return json.loads((Path(path) / MARKER).read_text())
    except (OSError, ValueError):
        return {}
