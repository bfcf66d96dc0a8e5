"""rov_gym.baselines.compare_estimators: per-episode figures, their aggregation, the tables."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rov_gym.baselines import compare_estimators as ce
from rov_gym.baselines import make_agent
from rov_gym.metrics import episode_metrics
from rov_gym.rollout import run_episode
from rov_gym.scenarios import get_scenario

SHORT = {"episode_duration": 3.0}


def test_episode_figures_agree_with_the_metrics_module():
    env = get_scenario("noisy-sensor").make_env(**SHORT)
    m = ce.episode_metrics(make_agent("pd", env), env, 4)
    ref = episode_metrics(run_episode(make_agent("pd", env), env, 4), env.config)
    assert not ref.terminated and m["terminated"] is False
    assert m["mse_z"] == pytest.approx(ref.mse_z, rel=1e-12)
    assert m["cost"] == pytest.approx(ref.cost, rel=1e-12)  # the negated mean reward
    # the RMS over T3 and T4 together is the pooled RMS of the two
    assert m["rms_thrust"] == pytest.approx(math.hypot(ref.rms_t3, ref.rms_t4) / math.sqrt(2))
    assert abs(m["mean_ez"]) <= math.sqrt(m["mse_z"]) and m["step_us"] > 0.0
    # another seed, another episode
    assert ce.episode_metrics(make_agent("pd", env), env, 5)["mse_z"] != m["mse_z"]


def test_evaluate_averages_the_seeds_with_a_t_interval():
    from scipy import stats

    out = ce.evaluate("pd", "paper", [0, 1, 2], env=SHORT)
    assert out["seeds"] == [0, 1, 2] and out["early"] == 0
    for key in ("mse_z", "mean_ez", "rms_thrust", "cost"):
        per_seed = np.array(out[f"{key}_per_seed"])
        assert per_seed.size == 3 and out[key] == pytest.approx(per_seed.mean())
        half = stats.t.ppf(0.975, 2) * per_seed.std(ddof=1) / math.sqrt(3)
        assert out[f"{key}_ci95"] == pytest.approx(half)
    assert len(set(out["mse_z_per_seed"])) == 3  # the seeds give different episodes
    one = ce.evaluate("pd", "paper", [0], env=SHORT)
    assert one["mse_z_ci95"] == 0.0 and one["mse_z"] == out["mse_z_per_seed"][0]


def test_the_table_has_a_row_per_run():
    rows = {"pd": ce.evaluate("pd", "paper", [0, 1], env=SHORT)}
    rows["pd, again"] = rows["pd"]
    lines = ce.table("paper", rows).splitlines()
    assert lines[0] == "#### paper" and len(lines) == 4 + 2
    assert lines[4].startswith("| pd | ") and lines[4].endswith("| 0/2 |")
    assert f"{rows['pd']['mse_z']:.3g} ± " in lines[4]


def test_main_prints_and_writes_every_figure(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(ce, "RUNS", {"paper": [("pd", "pd", {"env": SHORT})]})
    path = tmp_path / "figures.json"
    assert ce.main(["--seeds", "2", "--no-sysid", "--json", str(path)]) == 0
    doc = json.loads(path.read_text())
    assert doc["seeds"] == [0, 1] and list(doc["scenarios"]) == ["paper"]
    assert doc["scenarios"]["paper"]["pd"]["seeds"] == [0, 1] and "sysid" not in doc
    assert "| pd | " in capsys.readouterr().out
