"""rov_gym.outputs: output folders that never lose, mix or half-write a run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from child_limits import temporaries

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


# ------------------------------------ a run moved aside by a killed command is put back
def test_check_output_dir_puts_back_a_run_moved_aside_by_a_killed_command(tmp_path):
    dead = 999_999_999  # no such process
    old = tmp_path / f".board.tmp-{dead}.old"
    old.mkdir()
    write_marker(old, "rov-leaderboard")
    (old / "leaderboard.md").write_text("the previous run")
    (tmp_path / f".board.tmp-{dead}").mkdir()  # the new run, complete or not
    check_output_dir(tmp_path / "board", force=True)
    assert (tmp_path / "board" / "leaderboard.md").read_text() == "the previous run"
    assert temporaries(tmp_path, "board") == []
    # with the folder in place, a leftover .old is only removed
    again = tmp_path / f".board.tmp-{dead}.old"
    again.mkdir()
    write_marker(again, "rov-leaderboard")
    check_output_dir(tmp_path / "board", force=True)
    assert temporaries(tmp_path, "board") == []
    assert (tmp_path / "board" / "leaderboard.md").read_text() == "the previous run"


# ---------------------------------------- unwritable output folders refused before work
@pytest.mark.parametrize(
    "path, needle",
    [("", "must not be empty"), ("/sys/newdir", "not writable"), ("/proc/1/x", "not writable"),
     (os.fsdecode(b"/tmp/results\xff"), "not valid UTF-8"), ("a\0b", "NUL byte")],
)  # fmt: skip
def test_output_folders_that_cannot_be_written_are_refused_before_work(path, needle):
    from rov_gym.outputs import OutputError

    if path.startswith(("/sys", "/proc")) and not os.path.isdir(path.rsplit("/", 1)[0]):
        pytest.skip("no such file system here")
    with pytest.raises(OutputError, match=needle):
        check_output_dir(path)


def test_the_writability_probe_leaves_nothing_behind(tmp_path):
    check_output_dir(tmp_path / "run")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------ the final move as a transaction
def test_a_file_that_appears_during_the_run_is_never_deleted(tmp_path):
    out = tmp_path / "out"
    check_output_dir(out)
    with pytest.raises(OutputError, match="nothing there was changed") as info:
        with staged_output(out, "rov-test") as tmp:
            (tmp / "result.txt").write_text("new")
            out.mkdir()  # someone else writes there while the run works
            (out / "notes.txt").write_text("theirs")
    assert (out / "notes.txt").read_text() == "theirs" and sorted(os.listdir(out)) == ["notes.txt"]
    kept = info.value.kept
    assert kept.parent == tmp_path and str(kept) in str(info.value)
    assert (kept / "result.txt").read_text() == "new" and is_run(kept)
    assert temporaries(tmp_path, "out") == [] and not (tmp_path / ".out.lock").exists()


def test_a_file_added_to_a_forced_previous_run_is_never_deleted(tmp_path):
    out = _run(tmp_path / "out", "old")
    check_output_dir(out, force=True, command="rov-test")
    with pytest.raises(OutputError, match="changed during this run") as info:
        with staged_output(out, "rov-test") as tmp:
            (tmp / "result.txt").write_text("new")
            (out / "added.txt").write_text("theirs")
    assert (out / "added.txt").read_text() == "theirs"
    assert (out / "result.txt").read_text() == "old"
    assert (info.value.kept / "result.txt").read_text() == "new"


def test_a_forced_run_replaces_the_previous_run_it_was_checked_against(tmp_path):
    out = _run(tmp_path / "out", "old")
    check_output_dir(out, force=True, command="rov-test")
    with staged_output(out, "rov-test") as tmp:
        (tmp / "result.txt").write_text("new")
    assert (out / "result.txt").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_run_that_finished_first_in_the_same_folder_is_kept_and_so_is_this_one(tmp_path):
    out = tmp_path / "out"
    check_output_dir(out)  # both runs pass the check: the folder does not exist yet
    with pytest.raises(OutputError, match="another run .rov-other. finished writing there") as info:
        with staged_output(out, "rov-test") as tmp:
            (tmp / "result.txt").write_text("second")
            _run(out, "first")  # the other run, moved into place meanwhile
            write_marker(out, "rov-other")
    assert (out / "result.txt").read_text() == "first"
    assert (info.value.kept / "result.txt").read_text() == "second"


def test_two_concurrent_processes_into_one_folder_both_keep_their_results(tmp_path):
    code = (
        "import sys, time\n"
        "from pathlib import Path\n"
        "from rov_gym.outputs import check_output_dir, staged_output, OutputConflict\n"
        "out = check_output_dir(sys.argv[1])\n"
        "Path(sys.argv[2]).touch()\n"
        "while not Path(sys.argv[3]).exists(): time.sleep(0.01)\n"
        "try:\n"
        "    with staged_output(out, 'rov-test') as tmp:\n"
        "        (tmp / 'result.txt').write_text(sys.argv[4])\n"
        "except OutputConflict as e:\n"
        "    print('KEPT', e.kept); sys.exit(1)\n"
    )
    out, go = tmp_path / "out", tmp_path / "go"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, str(out), str(tmp_path / f"r{i}"), str(go), f"run {i}"],
            stdout=subprocess.PIPE,
            text=True,
        )  # fmt: skip
        for i in range(2)
    ]
    while not all((tmp_path / f"r{i}").exists() for i in range(2)):
        assert all(p.poll() is None for p in procs)
    go.touch()  # both checked before either writes
    results = [(p.wait(timeout=60), p.stdout.read()) for p in procs]
    assert sorted(rc for rc, _ in results) == [0, 1]  # one wins, the other is told
    loser = next(text for rc, text in results if rc == 1)
    kept = Path(loser.split("KEPT ", 1)[1].strip())
    texts = {(out / "result.txt").read_text(), (kept / "result.txt").read_text()}
    assert texts == {"run 0", "run 1"}
    assert temporaries(tmp_path, "out") == [] and not (tmp_path / ".out.lock").exists()


def test_a_lock_left_by_a_killed_run_is_removed(tmp_path):
    out = tmp_path / "out"
    (tmp_path / ".out.lock").write_text(str(_dead_pid()))
    check_output_dir(out)
    assert not (tmp_path / ".out.lock").exists()
    (tmp_path / ".out.lock").write_text(str(_dead_pid()))  # left between check and move
    with staged_output(out, "rov-test") as tmp:
        (tmp / "result.txt").write_text("new")
    assert (out / "result.txt").read_text() == "new" and not (tmp_path / ".out.lock").exists()


def test_a_lock_held_by_a_live_run_keeps_the_results_aside(tmp_path, monkeypatch):
    import rov_gym.outputs as outputs

    monkeypatch.setattr(outputs, "LOCK_WAIT_S", 0.2)
    out = tmp_path / "out"
    check_output_dir(out)
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (tmp_path / ".out.lock").write_text(str(holder.pid))
        with pytest.raises(OutputError, match=f"another run .process {holder.pid}.") as info:
            with staged_output(out, "rov-test") as tmp:
                (tmp / "result.txt").write_text("new")
    finally:
        holder.kill()
        holder.wait()
    assert not out.exists() and (info.value.kept / "result.txt").read_text() == "new"
    assert (tmp_path / ".out.lock").read_text() == str(holder.pid)  # not ours to remove


# ------------------------------------------------ --force and the marker's command
def test_force_replaces_only_a_run_of_the_same_command(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "best").mkdir()
    (run / "best" / "policy.safetensors").write_bytes(b"weights")
    write_marker(run, "rov-train")
    for force in (False, True):  # without --force the message does not offer it
        with pytest.raises(
            OutputError,
            match="holds a run of rov-train, not of rov-leaderboard; --force replaces only a "
            "previous rov-leaderboard run",
        ):
            check_output_dir(run, force=force, command="rov-leaderboard")
    with pytest.raises(OutputError, match="holds a previous run; pass --force"):
        check_output_dir(run, command="rov-train")
    assert check_output_dir(run, force=True, command="rov-train") == run
    assert (run / "best" / "policy.safetensors").read_bytes() == b"weights"


# ------------------------------------------------ destinations checked before any work
@pytest.mark.parametrize("given", [".", "new/..", "./", "sub/../.."])
def test_the_working_folder_is_refused_as_an_output_folder(tmp_path, monkeypatch, given):
    (tmp_path / "work" / "sub").mkdir(parents=True)
    monkeypatch.chdir(tmp_path / "work")
    with pytest.raises(OutputError, match="'.' or '..'|working folder"):
        check_output_dir(given, force=True)


def test_an_ancestor_of_the_working_folder_is_refused(tmp_path, monkeypatch):
    _run(tmp_path / "run", "old")
    (tmp_path / "run" / "inside").mkdir()
    monkeypatch.chdir(tmp_path / "run" / "inside")
    with pytest.raises(OutputError, match="is the working folder or holds it"):
        check_output_dir(tmp_path / "run", force=True, command="rov-test")


def test_a_folder_holding_an_input_is_refused(tmp_path):
    run = _run(tmp_path / "run", "old")
    (run / "best").mkdir()
    for out in (run, tmp_path):
        with pytest.raises(OutputError, match="which this run reads"):
            check_output_dir(out, force=True, command="rov-test", inputs=[run / "best"])
    assert check_output_dir(tmp_path / "new", inputs=[run / "best"]) == tmp_path / "new"


def test_a_symbolic_link_is_refused_as_an_output_folder(tmp_path):
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    with pytest.raises(OutputError, match="symbolic link"):
        check_output_dir(tmp_path / "link")


def test_names_and_paths_past_the_file_system_limits_are_refused_before_work(tmp_path):
    with pytest.raises(OutputError, match="bytes; at most"):
        check_output_dir(tmp_path / ("n" * 250))
    with pytest.raises(OutputError, match="bytes; at most"):
        check_output_dir(tmp_path / ("x" * 300) / "out")
    deep = tmp_path.joinpath(*["d" * 200] * 17)
    with pytest.raises(OutputError, match="the path is .* bytes; at most"):
        check_output_dir(deep)
    assert check_output_dir(tmp_path / ("n" * 200)) == tmp_path / ("n" * 200)
    assert list(tmp_path.iterdir()) == []
