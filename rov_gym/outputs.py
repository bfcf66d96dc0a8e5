"""Output folders that never lose, mix or half-write a result: the one mechanism every command uses.

A command that writes results into a folder (``rov-leaderboard --out``, ``--video``,
``rov-reproduce --out``, ``rov-sysid --out``, ``rov-sweep --out``, ``rov-train --out``):

1. checks the location before any work (:func:`check_output_dir`): it must be a folder
   or not exist yet, a place a folder can be renamed to (not ``.``, the working folder
   or one of its ancestors, not a symbolic link, not a folder that holds an input of the
   run such as an agent being scored, its name and path within the file system's
   limits), its parent must be writable, and a folder that already holds a previous run
   (it has the marker file :data:`MARKER`) is refused unless the user passes ``--force``
   (or ``--resume``, where a command continues a run), and ``--force`` replaces only a
   run of the same command (the marker's ``command``); a non-empty folder that is not a
   previous run is always refused, so that ``--force`` never deletes someone else's
   files. What the check saw is remembered (a listing of the folder);
2. writes the run into a temporary sibling folder, ``.<name>.tmp-<pid>``
   (:func:`staged_output`), and only when everything is written renames it into place,
   the previous run first moved aside and then removed, so that the folder holds one
   run or the other, never a mix (a crash leaves the previous run, or no folder). The
   final move is a transaction: it holds the sibling lock ``.<name>.lock`` (so that of
   two runs into one folder only one moves at a time), and moves the folder aside only
   if it still holds what the check saw; when anything else appeared there (a file
   someone wrote, another run that finished first) nothing there is touched, and the
   new run is kept complete under the sibling ``<name>.kept-<pid>``, which the
   :class:`OutputConflict` it raises names;
3. removes, on its next start, temporary siblings that a killed run left behind
   (:func:`remove_stale`: those whose process no longer exists, and their lock), and
   puts back a previous run that a run killed between its two renames had moved aside.

:class:`OutputError` (a ``ValueError``) carries a one-line message; the command lines
print it and exit with status 2.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rov_gym.atomic import atomic_write_json
from rov_gym.errors import check_path_name, one_line

#: The file that marks a folder as a run written by rov-gym (what, when, with which command).
MARKER = ".rov-gym-run.json"


class OutputError(ValueError):
    """An output location that cannot be used; the message says why and what to do."""

    def __init__(self, *args: Any) -> None:  # always one line, whatever it quotes
        super().__init__(*(one_line(a) if isinstance(a, str) else a for a in args))


class OutputConflict(OutputError):
    """The final move found the folder changed since the check; nothing there was touched,
    and the new run is complete in :attr:`kept` (a sibling folder)."""

    def __init__(self, message: str, kept: Path | None = None) -> None:
        super().__init__(message)
        self.kept = kept


#: Bytes of a path left for the files a command writes inside its output folder
#: (``traces/<scenario>/<agent>/<run>_seed_<n>.npz`` and the like).
PATH_RESERVE = 1024
#: The longest suffix a sibling name adds to the folder's name
#: (``.<name>.tmp-<pid>.old``, ``<name>.kept-<pid>-<n>``).
SIBLING_SUFFIX = 32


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
    lock = _lock_path(path)
    holder = _lock_holder(lock)
    if holder is not None and not pid_alive(holder):
        lock.unlink(missing_ok=True)
        removed.append(lock)
    return removed


def is_run(path: Path) -> bool:
    """Whether ``path`` is a folder a rov-gym command wrote (it holds :data:`MARKER`)."""
    return (Path(path) / MARKER).is_file()


def check_output_dir(path: str | os.PathLike, *, force: bool = False, flag: str = "--out",
                     resume: bool = False, resumable: bool = False, command: str | None = None,
                     inputs: Iterable[str | os.PathLike] = ()) -> Path:  # fmt: skip
    """Check, before any work, that a run can be written to ``path``; return it as a Path.

    Raises :class:`OutputError` when ``path`` is a file, a symbolic link, ``.``, the
    working folder or one of its ancestors, the folder of one of ``inputs`` or one of its
    ancestors (what the run reads: agents being scored, logs), when its name or path is
    too long for the file system, when its parent cannot be written, when it is a
    non-empty folder that no rov-gym run wrote, when it holds a previous run and neither
    ``force`` nor ``resume`` is given (``resumable``: the command has a ``--resume``,
    which the message then offers), and, with ``force``, when that run was written by
    another command than ``command`` (its marker's ``command``). What it saw is
    remembered for the final move of :func:`staged_output`.
    """
    raw = os.fsdecode(os.fspath(path))
    check_path_name(raw, flag, OutputError, " (the results record it in JSON)")
    p = Path(raw)
    _check_destination(p, flag, inputs)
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
            theirs = marker_command(read_marker(p))
            if command is not None and theirs != SAME_COMMAND.get(command, command) and not resume:
                what = (
                    f"a run of {theirs}" if isinstance(theirs, str) else "a run of another command"
                )
                raise OutputError(
                    f"{flag} {p}: holds {what}, not of {command}; --force replaces only a "
                    f"previous {command} run; choose another folder (nothing was deleted)"
                )
            if not (force or resume):
                raise OutputError(
                    f"{flag} {p}: holds a previous run; pass --force to replace it"
                    + (" or --resume to continue it" if resumable else "")
                )
    _CHECKED[_key(p)] = (flag, _listing(p))
    return p


#: What :func:`check_output_dir` saw of each folder (by its resolved path): the flag
#: and the folder's listing, compared again at the final move.
_CHECKED: dict[str, tuple[str, tuple | None]] = {}


def _key(path: Path) -> str:
    """``path`` resolved through its parent (not through itself, which may change)."""
    absolute = Path(os.path.abspath(path))
    return str(Path(os.path.realpath(absolute.parent)) / absolute.name)


def _listing(path: Path) -> tuple | None:
    """Every entry under ``path`` (not following links) with its type, size and
    modification time, sorted; None when ``path`` does not exist."""
    if not os.path.lexists(path):
        return None
    rows = []
    for root, dirs, files in os.walk(path):
        for n in dirs + files:
            full = os.path.join(root, n)
            try:
                st = os.lstat(full)
            except OSError:
                continue
            size = 0 if stat.S_ISDIR(st.st_mode) else st.st_size
            rows.append(
                (os.path.relpath(full, path), stat.S_IFMT(st.st_mode), size, st.st_mtime_ns)
            )
    return tuple(sorted(rows))


def _check_destination(p: Path, flag: str, inputs: Iterable[str | os.PathLike]) -> None:
    """Refuse a path that a folder cannot be renamed to, or whose replacement would delete
    what the run reads or where it runs."""
    if p.name in ("", ".", ".."):
        raise OutputError(
            f"{flag} {p}: must name a folder of its own, not '.' or '..' (the folder is "
            "replaced whole); give a new folder's name, e.g. results"
        )
    target = Path(_key(p))
    existing = target.parent
    while not _exists(existing) and existing != existing.parent:
        existing = existing.parent
    try:
        name_max = os.pathconf(existing, "PC_NAME_MAX")
        path_max = os.pathconf(existing, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    for part in target.parts[1:]:
        size = len(os.fsencode(part))
        limit = name_max - SIBLING_SUFFIX if part == target.name else name_max
        if size > limit:
            raise OutputError(
                f"{flag} {_short(p)}: the name {part[:40]!r}... is {size} bytes; at most {limit} are "
                f"allowed here (the file system allows {name_max}, the temporary sibling "
                "adds the rest)"
            )
    size = len(os.fsencode(str(target)))
    if size + SIBLING_SUFFIX + PATH_RESERVE > path_max:
        raise OutputError(
            f"{flag} {_short(p)}: the path is {size} bytes; at most "
            f"{path_max - SIBLING_SUFFIX - PATH_RESERVE} are allowed, so that the files "
            f"written inside stay within the file system's {path_max}; choose a shorter path"
        )
    if p.is_symlink():
        raise OutputError(
            f"{flag} {p}: is a symbolic link; give the folder itself (the link would be "
            "replaced, not what it points to)"
        )
    cwd = Path(os.path.realpath(os.getcwd()))
    if target == cwd or target in cwd.parents:
        raise OutputError(
            f"{flag} {p}: is the working folder or holds it; replacing it would delete "
            "the folder you run in; give a new folder's name"
        )
    for item in inputs:
        inp = Path(os.path.realpath(os.path.abspath(item)))
        if target == inp or target in inp.parents:
            raise OutputError(
                f"{flag} {p}: holds {item}, which this run reads; replacing it would delete "
                "it; give another folder"
            )


def _short(p: Path, limit: int = 120) -> str:
    """``p`` for a message: its start and its end when it is long."""
    text = str(p)
    return text if len(text) <= limit else f"{text[: limit // 2]}...{text[-limit // 2 :]}"


def _exists(p: Path) -> bool:
    try:
        return os.path.lexists(p)
    except (OSError, ValueError):
        return False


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
    """Write a run into a temporary sibling of ``path``, then move it into place.

    Yields the temporary folder; on a clean exit it is marked (:func:`write_marker`) and
    replaces ``path`` (a previous run there is moved aside first, then removed), as one
    transaction (:func:`commit`): if the folder no longer holds what
    :func:`check_output_dir` saw, nothing there is touched, the run is kept under a
    reported sibling name and :class:`OutputConflict` is raised. If the block raises,
    the temporary folder is removed and ``path`` is untouched; if it raises an
    :class:`OutputConflict` (another folder of the same command could not be placed),
    this complete run is still moved into place. Call :func:`check_output_dir` first.
    """
    final = Path(path)
    parent = final.parent if str(final.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    flag, seen = _CHECKED.get(_key(final), ("--out", _listing(final)))
    tmp = parent / f".{final.name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        yield tmp
    except OutputConflict as other:
        try:
            commit(tmp, final, command, details, seen, flag)
        except OutputConflict as mine:
            raise OutputConflict(f"{other}; {mine}", mine.kept) from other
        raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    commit(tmp, final, command, details, seen, flag)


def commit(tmp: Path, final: Path, command: str, details: dict[str, Any] | None,
           seen: tuple | None, flag: str = "--out") -> None:  # fmt: skip
    """Mark the complete run ``tmp`` and move it to ``final``, if ``final`` still holds
    what was ``seen`` (:func:`_listing` at the check: absent, empty or a previous run);
    else keep ``tmp`` under a sibling name and raise :class:`OutputConflict`.

    The move holds the lock ``.<name>.lock`` beside ``final`` (another rov-gym run
    waits for it), moves the previous folder aside and compares what it moved with what
    was seen, so that a file written there up to the last moment is never deleted."""
    _CHECKED.pop(_key(final), None)
    parent = tmp.parent
    old = parent / f".{final.name}.tmp-{os.getpid()}.old"
    try:
        write_marker(tmp, command, details)
        lock = _acquire(final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if lock is None:
        _conflict(tmp, final, flag, f"another run (process {_lock_holder(_lock_path(final))}) "
                  "is moving its results there")  # fmt: skip
    moved = False
    try:
        if os.path.lexists(final):
            if os.path.islink(final) or not os.path.isdir(final):
                _conflict(tmp, final, flag, "it is no longer a folder")
            os.replace(final, old)
            moved = True
            why = _changed(old, seen)
            if why is not None:
                os.replace(old, final)  # put back, untouched
                moved = False
                _conflict(tmp, final, flag, why)
        # a kill here leaves the previous run as ``old``: remove_stale puts it back
        try:
            os.replace(tmp, final)
        except OSError as e:
            if moved and not os.path.lexists(final):
                os.replace(old, final)
                moved = False
            _conflict(tmp, final, flag, f"something appeared there ({e.strerror or e})")
    except OutputConflict:
        raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if moved and not os.path.lexists(final):
            os.replace(old, final)  # the previous run, back in place
        raise
    finally:
        _release(final, lock)
    if moved:
        shutil.rmtree(old, ignore_errors=True)


def _changed(folder: Path, seen: tuple | None) -> str | None:
    """Why ``folder`` (moved aside) is not what the check saw, or None."""
    now = _listing(folder) or ()
    if now == (seen or ()):
        return None
    if not seen and (folder / MARKER).is_file():
        theirs = marker_command(read_marker(folder)) or "another command"
        return f"another run ({theirs}) finished writing there during this run"
    before = {row[0]: row for row in seen or ()}
    new = [row[0] for row in now if before.get(row[0]) != row]
    gone = [n for n in before if n not in {row[0] for row in now}]
    what = new[0] if new else gone[0]
    return (
        f"it changed during this run ({len(new)} entries new or modified, {len(gone)} "
        f"removed, e.g. {what!r})"
    )


def _conflict(tmp: Path, final: Path, flag: str, why: str) -> None:
    """Keep the complete run ``tmp`` as a sibling of ``final`` and raise OutputConflict."""
    n = 0
    while True:
        kept = final.parent / (f"{final.name}.kept-{os.getpid()}" + (f"-{n}" if n else ""))
        if not os.path.lexists(kept):
            try:
                os.rename(tmp, kept)
                break
            except OSError:
                pass
        n += 1
        if n > 1000:
            kept = tmp  # cannot rename: the temporary itself holds the run
            break
    raise OutputConflict(
        f"{flag} {final}: {why}; nothing there was changed, and this run's results are "
        f"kept complete in {kept}",
        kept,
    )


def _lock_path(final: Path) -> Path:
    parent = final.parent if str(final.parent) else Path(".")
    return parent / f".{final.name}.lock"


def _lock_holder(lock: Path) -> int | None:
    try:
        return int(lock.read_text().strip() or "0")
    except (OSError, ValueError):
        return None


#: Seconds a final move waits for another run's (a few renames) before it gives up.
LOCK_WAIT_S = 30.0


def _acquire(final: Path, wait_s: float | None = None) -> Path | None:
    """Create the lock of ``final`` exclusively (O_EXCL), holding this process's id;
    a lock whose process is gone is removed. None if another run held it ``wait_s``."""
    lock = _lock_path(final)
    deadline = time.monotonic() + (LOCK_WAIT_S if wait_s is None else wait_s)
    while True:
        try:
            fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            holder = _lock_holder(lock)
            if holder is not None and holder != 0 and not pid_alive(holder):
                lock.unlink(missing_ok=True)  # a killed run's
                continue
            if not holder and _age(lock) > LOCK_WAIT_S:
                lock.unlink(missing_ok=True)  # killed between creating and filling it
                continue
            if time.monotonic() > deadline:
                return None
            time.sleep(0.05)
            continue
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
        return lock


def _age(p: Path) -> float:
    try:
        return time.time() - p.stat().st_mtime
    except OSError:
        return 0.0


def _release(final: Path, lock: Path | None) -> None:
    if lock is not None and _lock_holder(lock) == os.getpid():
        lock.unlink(missing_ok=True)


#: Commands that write the same kind of run under another name (the Python API of the
#: leaderboard marks its runs with its own call, and they are leaderboard runs).
SAME_COMMAND = {"rov_gym.eval.run": "rov-leaderboard"}


def marker_command(marker: dict) -> str | None:
    """The command that wrote a run, from its marker: ``command`` is the command's name or,
    where the run records its whole command line there, that line's program."""
    command = marker.get("command")
    if isinstance(command, list) and command and isinstance(command[0], str):
        command = command[0]
    if not isinstance(command, str):
        return None
    return SAME_COMMAND.get(command, command)


def read_marker(path: str | os.PathLike) -> dict:
    """The marker of a run folder (``{}`` if there is none)."""
    try:
        return json.loads((Path(path) / MARKER).read_text())
    except (OSError, ValueError):
        return {}
