"""The paper protocol's calibration, its RMS figure, and the reproduction command."""

from __future__ import annotations

import json
import math
import time

import gymnasium as gym
import pytest

import rov_gym  # noqa: F401
from rov_gym.baselines import make_agent
from rov_gym.baselines.paper_protocol import (
    HEAVE_MASS,
    PAPER_ENV_KWARGS,
    PAPER_IMPROVEMENTS,
    PAPER_PD_GAINS,
    PAPER_TABLES,
    TUNING_SEEDS,
    calibrate,
    evaluate,
    pooled,
)
from rov_gym.baselines.reproduce import main, write_json_atomic


def test_paper_env_kwargs_are_plain_json_and_make_the_env() -> None:
    assert json.loads(json.dumps(PAPER_ENV_KWARGS)) == PAPER_ENV_KWARGS
    env = gym.make("PoseiBoT-Depth-v0", **PAPER_ENV_KWARGS)
    assert env.unwrapped.sensor.depth_noise_std == PAPER_ENV_KWARGS["sensor"]["depth_noise_std"]
    assert PAPER_TABLES["PD"] == {"mse_z": 0.0066, "rms_t3_t4": 4.1139}
    assert PAPER_TABLES["MPC+PD"] == {"mse_z": 0.0040, "rms_t3_t4": 0.9578}
    assert round(100 * PAPER_IMPROVEMENTS["rms_t3_t4"]) == 77  # the paper's text rounds to 76


def test_pd_defaults_are_the_calibrated_critically_damped_gains() -> None:
    agent = make_agent("pd", gym.make("PoseiBoT-Depth-v0"))
    assert (agent.pd.kp, agent.pd.kd) == (PAPER_PD_GAINS["kp"], PAPER_PD_GAINS["kd"])
    zeta = PAPER_PD_GAINS["kd"] / (2 * math.sqrt(PAPER_PD_GAINS["kp"] * HEAVE_MASS))
    assert zeta == pytest.approx(1.0, abs=1e-4)


def test_our_pd_row_reproduces_the_papers_within_15_percent() -> None:
    row = pooled(evaluate("pd", PAPER_ENV_KWARGS, range(10)))
    for key in ("mse_z", "rms_t3_t4"):
        assert row[key] == pytest.approx(PAPER_TABLES["PD"][key], rel=0.15), key


def test_protocol_figures_are_the_leaderboards() -> None:
    from rov_gym.metrics import episode_metrics
    from rov_gym.rollout import run_episode

    [ep] = evaluate("pd", PAPER_ENV_KWARGS, [4])
    env = gym.make("PoseiBoT-Depth-v0", **PAPER_ENV_KWARGS)
    m = episode_metrics(run_episode(make_agent("pd", env), env, 4), env.unwrapped.config)
    assert (ep.mse_z, ep.rms_t3_t4, ep.cost) == (m.mse_z, m.rms_trim, m.cost)


def test_write_json_atomic_replaces_whole_files(tmp_path) -> None:
    path = tmp_path / "out" / "r.json"
    write_json_atomic(path, {"a": 1})
    write_json_atomic(path, {"b": [1.5, 2]})
    assert json.loads(path.read_text()) == {"b": [1.5, 2]}
    assert [p.name for p in path.parent.iterdir()] == ["r.json"]  # no temporary left behind
    with pytest.raises(TypeError):
        write_json_atomic(path, {"c": object()})
    assert json.loads(path.read_text()) == {"b": [1.5, 2]}  # a failed write leaves the old file


def test_reproduce_refuses_bad_arguments(capsys, tmp_path) -> None:
    assert main(["--episodes", "0"]) == 2
    assert main(["--solver", "nope"]) == 2
    assert "--solver must be one of" in capsys.readouterr().err
    (tmp_path / "mine.txt").write_text("not a run")
    assert main(["--out", str(tmp_path)]) == 2  # a folder that is not a run: never touched
    assert "not empty" in capsys.readouterr().err
    assert (tmp_path / "mine.txt").read_text() == "not a run"


def test_reproduce_writes_nothing_without_out(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["--episodes", "1", "--tune-seeds", "1", "--no-plots"]) == 0
    assert list(tmp_path.iterdir()) == []  # no docs/figures created where it runs
    assert "no files written" in capsys.readouterr().out


@pytest.mark.slow
def test_calibration_rederives_the_constants() -> None:
    result = calibrate(TUNING_SEEDS)
    assert result["kp"] == pytest.approx(PAPER_PD_GAINS["kp"], rel=0.01)
    assert result["depth_noise_std"] == pytest.approx(
        PAPER_ENV_KWARGS["sensor"]["depth_noise_std"], rel=0.01
    )


@pytest.mark.slow
def test_reproduce_runs_both_protocols_within_three_minutes(tmp_path) -> None:
    start = time.perf_counter()
    assert main(["--out", str(tmp_path / "run")]) == 0
    tmp_path = tmp_path / "run"
    assert time.perf_counter() - start < 180.0
    data = json.loads((tmp_path / "reproduce.json").read_text())
    assert len(data["evaluation_seeds"]) >= 10
    assert not set(data["evaluation_seeds"]) & set(data["tuning_seeds"])
    pd_row = data["paper_protocol"]["rows"]["PD"]
    assert pd_row["mse_z"] == pytest.approx(0.0066, rel=0.15)
    assert (tmp_path / "reproduce_tradeoff.png").stat().st_size > 10_000
    assert (tmp_path / "reproduce_depth.png").stat().st_size > 10_000
