"""Output folders (rov_gym.outputs): checked before work, never lost, mixed or left half-written."""

from __future__ import annotations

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
