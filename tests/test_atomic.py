"""The shared atomic writer."""

import os
import stat

import pytest

from rov_gym.atomic import atomic_write, atomic_write_json


def test_result_files_get_ordinary_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        path = atomic_write_json(tmp_path / "r.json", {"a": 1})
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644  # mkstemp alone would give 0o600
    assert path.read_text() == '{\n  "a": 1\n}\n'


def test_failed_write_keeps_previous_file_and_leaves_no_temporary(tmp_path):
    path = atomic_write_json(tmp_path / "r.json", [1, 2])

    def crash(f):
        f.write("[3,")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(path, crash)
    assert path.read_text() == "[\n  1,\n  2\n]\n"
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]
