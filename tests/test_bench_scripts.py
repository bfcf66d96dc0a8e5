"""The benchmark scripts still run against the code they measure (their figures are in docs)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


def test_mpc_speed_reports_hard_limits_for_mpc_and_soft_ones_for_the_penalty_mpc():
    pytest.importorskip("qpsolvers")
    out = subprocess.run(
        [sys.executable, str(BENCH / "mpc_speed.py"), "--episodes", "1"],
        capture_output=True, text=True, timeout=600, check=True,
    ).stdout  # fmt: skip
    over = dict(re.findall(r"^\s+(\S+(?: \S+)*?)\s+steps over the limit\s+(\d+)", out, re.M))
    assert int(over["mpc clarabel"]) == 0  # the hard-constrained MPC never asks past 100 N
    assert int(over["penalty-mpc"]) > 0  # the penalty MPC's limits are soft
    assert re.search(r"qpsolvers clarabel\s+\d+\.\d", out)  # a per-step time for the default


def _time_to_solution():
    import importlib.util

    spec = importlib.util.spec_from_file_location("time_to_solution", BENCH / "time_to_solution.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_time_to_solution_stops_at_the_first_evaluation_within_the_target(tmp_path, monkeypatch):
    import json
    import statistics

    pytest.importorskip("stable_baselines3")
    tts = _time_to_solution()
    # the classical agents' costs come from the leaderboard's agents (tested there); here a
    # stand-in, so that the test trains only
    monkeypatch.setattr(tts, "baseline_costs", lambda seeds, names=(): {"pd": 2.0, "mpc": 0.5})
    # the shipped settings, shrunk to iterations of 8 x 32 env steps
    text = (BENCH.parent / "train" / "ppo.yaml").read_text()
    for key, value in (("n_envs", 8), ("n_steps", 32), ("batch_size", 64), ("n_epochs", 1)):
        text = re.sub(rf"^  {key}: \d+$", f"  {key}: {value}", text, flags=re.M)
    config = tmp_path / "tiny.yaml"
    config.write_text(text)
    out = tmp_path / "tts.json"
    argv = ["--config", str(config), "--seeds", "0,1", "--eval-seeds", "900", "--eval-freq",
            "512", "--max-steps", "5000", "--factor", "1e6", "--json", str(out)]  # fmt: skip
    assert tts.main(argv) == 0
    doc = json.loads(out.read_text())
    assert doc["scenario"] == "random-dive" and doc["best_classical"] == "mpc"
    assert doc["target_cost"] == 1e6 * doc["best_classical_cost"] == 1e6 * 0.5
    for run in doc["runs"]:  # any policy is within 1e6 x MPC: solved at the first evaluation
        assert run["solved"] and run["env_steps"] == 512 and run["trained_steps"] < 1024
        assert run["curve"][0][:2] == [512, run["cost"]]
    assert doc["median_wall_s"] == statistics.median(r["wall_s"] for r in doc["runs"])
    # an unreachable target: every evaluation is recorded, none stops the run
    run = tts.solve(config, 0, -1.0, 1024, [900], 3000)
    assert not run["solved"] and run["wall_s"] is None and run["trained_steps"] >= 3000
    assert [c[0] for c in run["curve"]] == [1024, 2048]


def test_time_to_solution_clears_the_policy_memory_between_episodes(tmp_path):
    pytest.importorskip("stable_baselines3")
    import numpy as np

    from rov_gym.train.training import build
    from rov_gym.wrappers import from_specs

    tts = _time_to_solution()
    config = tts._train_config(BENCH.parent / "train" / "ppo.yaml", 0, 1, tmp_path)
    assert any(s == "ErrorIntegral" or "ErrorIntegral" in str(s) for s in config.wrappers)
    model, _, vec_normalize = build(config)
    pipeline = from_specs(config.wrappers, config.task_config())
    policy = tts._Policy(model, vec_normalize, pipeline)
    first = tts.task_cost(policy, [900])
    # memory left over from elsewhere (an error integral, a history) must not reach the
    # next episode: each starts from zero, so the same seed costs the same
    for _ in range(50):
        pipeline.observation(np.full(33, 3.0, dtype=np.float32))
    assert tts.task_cost(policy, [900]) == first
    policy.reset = lambda: None  # without the reset the leftover memory changes the episode
    for _ in range(50):
        pipeline.observation(np.full(33, 3.0, dtype=np.float32))
    assert tts.task_cost(policy, [900]) != first
