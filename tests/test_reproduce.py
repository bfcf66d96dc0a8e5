"""rov-reproduce (rov_gym.baselines.reproduce): its output folder and its checks."""

from __future__ import annotations

import json

import pytest
from child_limits import tree

import rov_gym  # noqa: F401
from rov_gym.cli_args import EXIT_USAGE
from rov_gym.outputs import MARKER


# ======================================================================= rov-reproduce
@pytest.fixture
def quick_reproduce(monkeypatch):
    """rov-reproduce with two gains per sweep (the protocol itself is unchanged)."""
    import rov_gym.baselines.reproduce as reproduce

    monkeypatch.setattr(reproduce, "PD_SWEEP", (20.9, 30.0))
    monkeypatch.setattr(reproduce, "MPC_PD_SWEEP", (1e4, 3e4))
    return reproduce


def test_reproduce_writes_nothing_without_out(tmp_path, monkeypatch, capsys, quick_reproduce):
    # old: rov-reproduce wrote into ./docs/figures relative to the current folder
    pytest.importorskip("qpsolvers")
    monkeypatch.chdir(tmp_path)
    assert quick_reproduce.main(["--episodes", "1", "--tune-seeds", "1", "--no-plots"]) == 0
    assert "no --out, no files written" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []


def test_reproduce_checks_out_before_work_and_replaces_it_whole(tmp_path, capsys, monkeypatch,
                                                                quick_reproduce):  # fmt: skip
    pytest.importorskip("qpsolvers")
    out = tmp_path / "repro"
    args = ["--episodes", "1", "--tune-seeds", "1", "--no-plots", "--out", str(out)]
    assert quick_reproduce.main(args) == 0
    assert sorted(tree(out)) == [MARKER, "reproduce.json"]
    doc = json.loads((out / "reproduce.json").read_text())
    assert doc["evaluation_seeds"] == [0] and doc["tuning_seeds"] == [1000]

    def never(*a, **k):
        raise AssertionError("the protocol ran before the output check")

    monkeypatch.setattr(quick_reproduce, "paper_protocol", never)
    before = tree(out)
    assert quick_reproduce.main(args) == EXIT_USAGE
    assert "holds a previous run; pass --force" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert quick_reproduce.main([*args[:-1], str(tmp_path / "file")]) == EXIT_USAGE
    assert "is a file" in capsys.readouterr().err
    assert tree(out) == before
