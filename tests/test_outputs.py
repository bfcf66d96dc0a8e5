"""rov_gym.outputs: output folders that never lose, mix or half-write a run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rov_gym.outputs import (
    MARKER,
    OutputError,
    check_output_dir,
    is_run,
    read_marker,
    remove_stale,
    staged_output,
    write_marker,
)


def _dead_pid() -> int:
    """The id of a process that has exited (and been reaped)."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _run(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True)
    (folder / "result.txt").write_text(text)
    write_marker(folder, "rov-test")
    return folder


def test_new_or_empty_folders_are_accepted(tmp_path):
    assert check_output_dir(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    (tmp_path / "empty").mkdir()
    assert check_output_dir(tmp_path / "empty") == tmp_path / "empty"
    assert not (tmp_path / "new").exists()  # checking creates nothing


def test_a_folder_rov_gym_did_not_write_is_refused_even_with_force(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("mine")
    for kwargs in ({}, {"force": True}, {"resume": True, "resumable": True}):
        with pytest.raises(OutputError, match="not written by rov-gym"):
            check_output_dir(mine, **kwargs)
    assert (mine / "thesis.tex").read_text() == "mine"
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        check_output_dir(tmp_path / "file", flag="--video")


def test_a_previous_run_needs_force_or_resume(tmp_path):
    run = _run(tmp_path / "run", "old")
    assert is_run(run) and read_marker(run)["command"] == "rov-test"
    with pytest.raises(OutputError, match="pass --force to replace it$"):
        check_output_dir(run)
    with pytest.raises(OutputError, match="or --resume to continue it"):
        check_output_dir(run, resumable=True)
    assert check_output_dir(run, force=True) == run
    assert check_output_dir(run, resume=True) == run
    assert (run / "result.txt").read_text() == "old"  # checking deletes nothing


def test_staged_output_replaces_a_run_only_when_the_block_finishes(tmp_path):
    out = _run(tmp_path / "out", "old")
    with pytest.raises(RuntimeError):
        with staged_output(out, "rov-test") as tmp:
            (tmp / "result.txt").write_text("half")
            raise RuntimeError("killed half way")
    assert (out / "result.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary left
    with staged_output(out, "rov-test", {"seeds": [1, 2]}) as tmp:
        assert tmp.parent == tmp_path and tmp != out
        (tmp / "result.txt").write_text("new")
        assert (out / "result.txt").read_text() == "old"  # not yet
    assert (out / "result.txt").read_text() == "new"
    marker = json.loads((out / MARKER).read_text())
    assert marker["command"] == "rov-test" and marker["seeds"] == [1, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_remove_stale_cleans_up_after_killed_runs_only(tmp_path):
    out = tmp_path / "out"
    dead = _dead_pid()
    stale = tmp_path / f".out.tmp-{dead}"
    stale.mkdir()
    alive = tmp_path / f".out.tmp-{os.getpid()}"  # a run still in progress: kept
    alive.mkdir()
    other = tmp_path / ".other.tmp-1"  # another folder's temporary: not ours to touch
    other.mkdir()
    assert remove_stale(out) == [stale]
    assert not stale.exists() and alive.is_dir() and other.is_dir()


def test_a_previous_run_moved_aside_by_a_killed_run_is_put_back(tmp_path):
    out = tmp_path / "out"
    aside = _run(tmp_path / f".out.tmp-{_dead_pid()}.old", "previous")
    assert remove_stale(out) == []
    assert (out / "result.txt").read_text() == "previous" and not aside.exists()
    # check_output_dir does the same before it looks at the folder
    out2 = tmp_path / "out2"
    _run(tmp_path / f".out2.tmp-{_dead_pid()}.old", "previous")
    with pytest.raises(OutputError, match="holds a previous run"):
        check_output_dir(out2)
    assert (out2 / "result.txt").read_text() == "previous"


def test_read_marker_of_a_folder_without_one_is_empty(tmp_path):
    assert read_marker(tmp_path) == {}
    (tmp_path / MARKER).write_text("{not json")
    assert read_marker(tmp_path) == {}
