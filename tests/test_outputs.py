"""Output folders (rov_gym.outputs): checked before work, never lost, mixed or left half-written."""

from __future__ import annotations

import os

import pytest
from child_limits import temporaries

import rov_gym  # noqa: F401
from rov_gym.outputs import check_output_dir, write_marker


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


# ------------------------------------------------ refusals (issue 27's reproducers)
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
