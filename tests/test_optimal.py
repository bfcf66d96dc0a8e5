"""The oracle bound: the kernel's plant on CasADi symbols, the bound's replay and its data."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rov_gym import kernel
from rov_gym.baselines import make_agent, optimal
from rov_gym.metrics import episode_metrics
from rov_gym.rollout import run_episode
from rov_gym.scenarios import SUITES, get_scenario

casadi_plant = pytest.importorskip("rov_gym.baselines.casadi_plant")
pytest.importorskip("casadi")

#: A short heavy ascent: the thrust limits bind and the plan must anticipate the ascent.
SHORT_HEAVY = get_scenario("heavy-payload").with_overrides(episode_duration=12.0)


def test_the_symbolic_step_is_the_kernels_step():
    env = get_scenario("mismatch").make_env()
    env.reset(seed=3)
    sim = env._sim
    f = casadi_plant.period_function(env.plant, env.config.control_period)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = sim.sim[0, :12].copy()
        t = sim.sim[0, kernel.S_THRUST : kernel.S_THRUST + 4].copy()
        a = rng.uniform(-0.3, 0.3, env.config.n_act).astype(np.float32)
        env.step(a)
        cmd = np.zeros(4)
        cmd[list(env.config.active)] = a.astype(float) * env.config.vehicle.thrust_limit
        xn, tn = f(x, t, cmd, np.zeros(6))
        np.testing.assert_allclose(np.asarray(xn).ravel(), sim.sim[0, :12], rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            np.asarray(tn).ravel(), sim.sim[0, kernel.S_THRUST : kernel.S_THRUST + 4], atol=1e-12
        )


@pytest.fixture(scope="module")
def short_solution():
    return optimal.solve(SHORT_HEAVY, 4)


def test_the_replayed_plan_costs_what_the_optimiser_found(short_solution):
    sol = short_solution
    assert sol.record.status == "solved"
    assert sol.record.cost == pytest.approx(sol.objective, rel=1e-7)
    shares = sol.record.depth_share + sol.record.pitch_share + sol.record.thrust_share
    assert shares == pytest.approx(sol.record.cost, rel=1e-9)


def test_no_nearby_plan_and_no_controller_beats_the_bound(short_solution):
    sol = short_solution
    env = SHORT_HEAVY.make_env()
    rng = np.random.default_rng(1)
    for _ in range(3):
        plan = np.clip(sol.actions + rng.normal(0.0, 0.01, sol.actions.shape), -1.0, 1.0)
        cost = episode_metrics(run_episode(optimal.PlanAgent(plan), env, 4), env.config).cost
        assert cost > sol.record.cost
    for name in ("pid-ff-kf", "mpc-task", "pd"):
        cost = episode_metrics(run_episode(make_agent(name, env), env, 4), env.config).cost
        assert cost > sol.record.cost, name


def test_the_shipped_bounds_cover_the_default_suite_and_one_seed_recomputes():
    data = optimal.shipped_bounds()
    suite = SUITES["default"]
    for name in suite.scenarios:
        sc = get_scenario(name)
        assert name in data, name
        assert data[name]["kwargs_hash"] == sc.kwargs_hash, f"{name}: regenerate the bounds"
        assert sorted(data[name]["seeds"]) == list(range(suite.seeds)), name
        for rec in data[name]["seeds"].values():
            assert rec.status == "solved", (name, rec.reason)
    # the paper's bound agrees with an independent transcription (shared/reference) to 1 %
    paper = np.mean([r.cost for r in data["paper"]["seeds"].values()])
    assert paper == pytest.approx(0.1631, rel=0.01)
    # one seed, solved again: the same cost
    again = optimal.solve_bound(get_scenario("heavy-payload"), 0)
    assert again.cost == pytest.approx(data["heavy-payload"]["seeds"][0].cost, rel=1e-6)


def test_no_classical_agent_beats_the_shipped_bound_on_any_seed():
    data = optimal.shipped_bounds()
    for name in SUITES["default"].scenarios:
        env = get_scenario(name).make_env()
        agent = make_agent("pid-ff-kf", env)
        for seed, rec in data[name]["seeds"].items():
            cost = episode_metrics(run_episode(agent, env, seed), env.config).cost
            assert cost >= rec.cost, (name, seed, cost, rec.cost)


def test_a_bound_is_looked_up_only_for_the_same_scenario_arguments(tmp_path, monkeypatch):
    sc = get_scenario("paper")
    other = sc.with_overrides(episode_duration=20.0)
    path = tmp_path / "optimal.json"
    rec = {"status": "solved", "cost": 0.2, "depth_share": 0.01, "pitch_share": 0.0,
           "thrust_share": 0.19, "reason": ""}  # fmt: skip
    entry = {"version": 1, "kwargs_hash": sc.kwargs_hash, "seeds": {"0": rec}}
    path.write_text(json.dumps({"scenarios": {"paper": entry}}))
    monkeypatch.setattr(optimal, "DATA_PATH", path)
    assert optimal.bounds_for(sc, [0])[0].cost == 0.2
    missing = optimal.bounds_for(sc, [1])[1]
    assert missing.status == "not-shipped" and "--optimal compute" in missing.reason
    assert optimal.bounds_for(other, [0])[0].status == "not-shipped"
