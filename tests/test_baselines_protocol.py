"""The paper protocol's calibration, its RMS figure, and the reproduction command."""

from __future__ import annotations

import json
import math
import time

import gymnasium as gym
import numpy as np
import pytest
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
    vertical_thrust_rms,
)
from rov_gym.baselines.reproduce import main, write_json_atomic

import rov_gym  # noqa: F401
from rov_gym.vehicle import DEFAULT_VEHICLE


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


def test_vertical_thrust_rms_is_about_trim() -> None:
    trim = np.array([0.0, 0.0, 2.140, 2.164])
    held = np.zeros((10, 4))
    held[:, 2:] = [2.1401, 2.1642]  # a vehicle hovering at trim spends no control effort
    assert vertical_thrust_rms(held) < 1e-3
    assert vertical_thrust_rms(held, relative_to="zero") == pytest.approx(
        np.sqrt(np.mean(np.square(trim[2:]))), rel=1e-3
    )
    step = held.copy()
    step[:, 2] += 3.0
    step[:, 3] -= 4.0
    assert vertical_thrust_rms(step, DEFAULT_VEHICLE) == pytest.approx(np.sqrt(12.5), rel=1e-3)
    with pytest.raises(ValueError, match=r"shape \(n_steps >= 1, 4\)"):
        vertical_thrust_rms(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="relative_to"):
        vertical_thrust_rms(held, relative_to="mean")


def test_write_json_atomic_replaces_whole_files(tmp_path) -> None:
    path = tmp_path / "out" / "r.json"
    write_json_atomic(path, {"a": 1})
    write_json_atomic(path, {"b": [1.5, 2]})
    assert json.loads(path.read_text()) == {"b": [1.5, 2]}
    assert [p.name for p in path.parent.iterdir()] == ["r.json"]  # no temporary left behind
    with pytest.raises(TypeError):
        write_json_atomic(path, {"c": object()})
    assert json.loads(path.read_text()) == {"b": [1.5, 2]}  # a failed write leaves the old file


def test_reproduce_refuses_bad_arguments(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["--seeds", "0"])
    with pytest.raises(SystemExit):
        main(["--solver", "nope"])
    assert "--solver must be one of" in capsys.readouterr().err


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
    assert main(["--out", str(tmp_path)]) == 0
    assert time.perf_counter() - start < 180.0
    data = json.loads((tmp_path / "reproduce.json").read_text())
    assert len(data["evaluation_seeds"]) >= 10
    assert not set(data["evaluation_seeds"]) & set(data["tuning_seeds"])
    pd_row = data["paper_protocol"]["rows"]["PD"]
    assert pd_row["mse_z"] == pytest.approx(0.0066, rel=0.15)
    assert (tmp_path / "reproduce_tradeoff.png").stat().st_size > 10_000
    assert (tmp_path / "reproduce_depth.png").stat().st_size > 10_000
