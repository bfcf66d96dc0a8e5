"""rov_gym.datafile: a user's JSON or YAML file read as data, with one-line errors."""

from __future__ import annotations

import pytest

from rov_gym.datafile import mapping_entry, read_json, read_yaml


class MyError(ValueError):
    pass


def test_documents_are_read_as_plain_values(tmp_path):
    (tmp_path / "a.json").write_text('{"x": [1, 2.5, null]}')
    assert read_json(tmp_path / "a.json") == {"x": [1, 2.5, None]}
    (tmp_path / "a.yaml").write_text("x: [1, 2.5, ~]\ny: {z: text}\n")
    assert read_yaml(tmp_path / "a.yaml") == {"x": [1, 2.5, None], "y": {"z": "text"}}


def test_yaml_objects_are_refused_not_built(tmp_path):
    path = tmp_path / "evil.yaml"
    path.write_text("x: !!python/object/apply:os.system ['echo hacked']\n")
    with pytest.raises(MyError) as e:
        read_yaml(path, MyError)
    assert str(path) in str(e.value) and "not valid YAML" in str(e.value)


@pytest.mark.parametrize(
    ("name", "text", "reader", "message"),
    [
        (
            "cut.json",
            '{"x": [1, 2',
            read_json,
            "cut.json line 1 column 12: malformed or truncated JSON",
        ),
        ("bad.yaml", "x: [1, 2\n", read_yaml, "bad.yaml line 2 column 1: not valid YAML"),
        ("bin.json", b"\xff\xfe\x00", read_json, "bin.json: not a text file (UTF-8)"),
    ],
)
def test_bad_files_raise_the_callers_error_in_one_line(tmp_path, name, text, reader, message):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(MyError) as e:
        reader(path, MyError)
    assert message in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(MyError, match="missing.json: cannot be read: No such file"):
        read_json(tmp_path / "missing.json", MyError)


def test_mapping_entry_names_the_entries_there_are():
    doc = {"A-v0": {"lr": 1}, "B-v0": 3}
    assert mapping_entry(doc, "A-v0", "f.yaml") == {"lr": 1}
    with pytest.raises(
        MyError, match=r"f.yaml has no entry for 'C-v0' \(entries: \['A-v0', 'B-v0'\]\)"
    ):
        mapping_entry(doc, "C-v0", "f.yaml", MyError)
    with pytest.raises(MyError, match=r"the entry 'B-v0' must be a mapping of \['space'\]"):
        mapping_entry(doc, "B-v0", "f.yaml", MyError, keys=("space",))
    with pytest.raises(MyError, match=r"entries: \[\]"):
        mapping_entry([1, 2], "A-v0", "f.yaml", MyError)
