"""Debugging your own controller on the leaderboard: where it failed (file and line, the
whole traceback with ``-v``), parameters it does not take refused before any work with the
accepted ones listed, and the provenance of what was scored (every parameter, defaults
included; a learned agent's weights by absolute path and SHA-256)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from rov_gym.cli_args import EXIT_USAGE
from rov_gym.eval.cli import main
from rov_gym.eval.specs import check_agent, resolve_agents

CONTROLLER = """\
import numpy as np


class Crash:
    def __init__(self, env, gain=2.0, depth_bias=0.0):
        self.gain = gain

    def reset(self):
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        readings = np.zeros(3)
        return np.array([readings[100], 0.0]), state
"""
CRASH_LINE = 13  # the line of readings[100] above


@pytest.fixture
def crash(tmp_path) -> Path:
    path = tmp_path / "my_ctrl.py"
    path.write_text(CONTROLLER)
    return path


def _run(agent: str, tmp_path: Path, *extra: str) -> int:
    return main(["--agents", agent, "--scenarios", "paper", "--episodes", "1", "--no-progress",
                 "--out", str(tmp_path / "board"), *extra])  # fmt: skip


def test_a_crashing_controller_shows_its_file_and_line(crash, tmp_path, capsys):
    assert _run(f"{crash}:Crash", tmp_path) == 1
    err = capsys.readouterr().err
    md = (tmp_path / "board" / "leaderboard.md").read_text("utf-8")
    assert f"(at {crash}:{CRASH_LINE}, in predict)" in md  # the one-line failure says where
    assert "-v (--verbose) prints the traceback" in err and "Traceback" not in err
    assert _run(f"{crash}:Crash", tmp_path, "--force", "-v") == 1
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err
    assert f'File "{crash}", line {CRASH_LINE}, in predict' in err
    assert "IndexError: index 100 is out of bounds" in err


def test_unknown_parameters_are_refused_before_any_work(crash, tmp_path, capsys, monkeypatch):
    import rov_gym.eval.runner as runner

    def never(*args, **kwargs):
        raise AssertionError("no episode may run")

    monkeypatch.setattr(runner, "run_leaderboard", never)
    assert _run("pd?kpp=3", tmp_path) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "'kpp'" in err and "allowed: " in err and " kp," in err and " kd," in err
    assert _run(f"{crash}:Crash?gainn=3", tmp_path) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "unknown parameter(s) ['gainn']" in err and "did you mean 'gain'" in err
    assert "accepted: gain=2.0, depth_bias=0.0" in err
    assert not (tmp_path / "board").exists()


def test_provenance_records_every_parameter_and_the_weights(crash):
    pd = check_agent(resolve_agents(["pd"])[0])
    assert pd["parameters"] == {} and pd["effective_parameters"]["kp"] > 0
    assert set(pd["effective_parameters"]) >= {"kp", "kd", "derivative"}
    tuned = check_agent(resolve_agents(["pd?kp=7"])[0])
    assert tuned["parameters"] == {"kp": 7} and tuned["effective_parameters"]["kp"] == 7
    mine = check_agent(resolve_agents([f"{crash}:Crash?gain=3"])[0])
    assert mine["effective_parameters"] == {"gain": 3, "depth_bias": 0.0}
    learned = check_agent(resolve_agents(["ppo"])[0])  # a shipped family
    assert Path(learned["abs_path"]).is_absolute() and Path(learned["abs_path"]).is_dir()
    assert len(learned["weights"]) == learned["runs"]
    for w in learned["weights"]:
        path = Path(w["path"])
        assert path.is_absolute() and w["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    json.dumps([pd, tuned, mine, learned])  # what leaderboard.json records
