"""The nonlinear MPC: its bookkeeping of the thrusters, its constraints, its settings."""

from __future__ import annotations

import numpy as np
import pytest

from rov_gym.baselines import make_agent
from rov_gym.errors import ParameterError
from rov_gym.metrics import episode_metrics
from rov_gym.rollout import run_episode
from rov_gym.scenarios import get_scenario

pytest.importorskip("casadi")

#: The heavy ascent, cut after it: the thrust limits bind from about 5 s to 11 s.
SHORT_HEAVY = get_scenario("heavy-payload").with_overrides(episode_duration=12.0)


@pytest.mark.parametrize("scenario", ["paper", "pool"])
def test_the_agent_knows_the_thrust_the_thrusters_produce(scenario):
    """The lag state it predicts from is its own bookkeeping of the commands it sent
    through the delay line: it equals the plant's lagged thrust before the plant's gain
    (up to the float32 action)."""
    env = get_scenario(scenario).make_env()
    agent = make_agent("nmpc-ekf", env)
    obs, _ = env.reset(seed=1)
    agent.reset()
    for _ in range(15):
        action, _ = agent.predict(obs)
        obs, *_ = env.step(action)
        lagged = env.sim_state.thrust / env.plant.thrust_gain
        np.testing.assert_allclose(agent._thrust, lagged, atol=1e-4)


def test_the_limits_are_kept_by_the_plan_and_exceeded_without_them():
    env = SHORT_HEAVY.make_env()
    constrained = make_agent("nmpc-ekf", env)
    rec = run_episode(constrained, env, 0)
    assert float((np.abs(rec.actions).max(axis=1) >= 0.999).mean()) > 0.05  # rides the limit
    assert constrained.stats["clipped"] == 0 and constrained.stats["failures"] == 0
    free = make_agent("nmpc-ekf", env, constrained=False)
    free_rec = run_episode(free, env, 0)
    assert free.stats["clipped"] > 0  # the plan asks for more than the thrusters have
    # the same cost and model: knowing the limits is what the constrained plan gains
    assert episode_metrics(rec, env.config).cost < episode_metrics(free_rec, env.config).cost


def test_the_nonlinear_mpc_beats_the_paper_pd_and_runs_in_the_loop():
    env = get_scenario("paper").make_env()
    nmpc, pd = make_agent("nmpc-ekf", env), make_agent("pd", env)
    cost = episode_metrics(run_episode(nmpc, env, 2), env.config).cost
    assert cost < 0.5 * episode_metrics(run_episode(pd, env, 2), env.config).cost
    assert nmpc.stats["solves"] == env.config.n_steps and nmpc.stats["fallbacks"] == 0


def test_settings_are_checked_and_the_tuned_ones_are_read():
    from rov_gym.baselines.tuned import tuned_defaults

    env = get_scenario("paper").make_env()
    agent = make_agent("nmpc", env)
    for name, value in tuned_defaults("nmpc").items():
        assert getattr(agent.settings, name) == value
    with pytest.raises(ParameterError, match="stage_cost"):
        make_agent("nmpc-ekf", env, stage_cost="economic")
    with pytest.raises(ParameterError, match="horizon"):
        make_agent("nmpc-ekf", env, horizon=0)
    with pytest.raises(TypeError, match="allowed"):
        make_agent("nmpc-ekf", env, horizons=20)


def test_the_terminal_cost_is_the_riccati_cost_to_go_and_lets_a_short_horizon_plan_further():
    env = get_scenario("paper").with_overrides(episode_duration=25.0).make_env()
    with_tail = make_agent("nmpc-ekf", env, terminal_cost=True, horizon=20)
    p = with_tail._terminal
    np.testing.assert_allclose(p, p.T, rtol=1e-9, atol=1e-12)
    assert np.linalg.eigvalsh(0.5 * (p + p.T)).min() > 0.0  # every error left costs
    without = make_agent("nmpc-ekf", env, terminal_cost=False, horizon=20)
    assert without._terminal is None
    costs = [episode_metrics(run_episode(a, env, 0), env.config).cost for a in (with_tail, without)]
    assert costs[0] < costs[1]  # the dive's blend is longer than the 2 s horizon
    with pytest.raises(ParameterError, match="terminal_cost"):
        make_agent("nmpc-ekf", env, terminal_cost="yes")


def test_the_terminal_target_holds_the_vehicle_against_the_estimated_disturbance():
    """At rest on a constant reference, the target thrust plus the disturbance gives the
    hover trim's heave force and pitch moment: the cost-to-go charges no thrust that the
    disturbance needs."""
    env = get_scenario("paper").make_env()
    agent = make_agent("nmpc-ekf", env, terminal_cost=True, horizon=20)
    lmap = env.unwrapped.config.vehicle.thrust_map
    ref = np.full(21, 2.0)
    d = np.array([0.0, 0.0, 3.0, 0.0, -0.4, 0.0])
    target = agent._terminal_target(ref, d)
    np.testing.assert_allclose(target[:4], [2.0, 0.0, 0.0, 0.0])
    thrust = agent._trim.copy()
    thrust[2:4] = target[4:]
    still = lmap @ agent._trim
    np.testing.assert_allclose((lmap @ thrust + d)[[2, 4]], still[[2, 4]], atol=1e-9)
    assert not np.allclose(target[4:], agent._trim[2:4])  # the disturbance moved it


def test_the_disturbance_prior_sets_the_filters_first_uncertainty_of_the_missing_force():
    """``disturbance_prior`` is the initial standard deviation of the heave-force
    disturbance (the pitch moment's a fifth of it); a smaller one lets the first
    measurements move the estimate less."""
    env = get_scenario("paper").make_env()
    obs, _ = env.reset(seed=3)
    moves = []
    for prior in (1.0, 10.0):
        agent = make_agent("nmpc-ekf", env, disturbance=True, disturbance_prior=prior)
        agent.reset()
        est = agent.estimator
        agent.predict(obs)  # the first step initialises the filter with its prior
        p0 = est._p0[est.model.disturbance, est.model.disturbance]
        np.testing.assert_allclose(np.diag(p0), [prior**2, (0.2 * prior) ** 2])
        o = obs
        for _ in range(10):
            action, _ = agent.predict(o)
            o, *_ = env.step(action)
        moves.append(abs(est.value("Z_d")))
        obs, _ = env.reset(seed=3)
    assert moves[0] < moves[1]
    with pytest.raises(ParameterError, match="disturbance_prior"):
        make_agent("nmpc-ekf", env, disturbance_prior=-1.0)


def test_settings_tuned_before_the_protocol_searched_them_keep_their_fixed_values(monkeypatch):
    from rov_gym.baselines import nmpc

    old_entry = {"horizon": 40, "force_noise": 0.5, "disturbance": True,
                 "disturbance_noise": 0.05}  # fmt: skip
    monkeypatch.setattr(nmpc, "tuned_defaults", lambda agent: dict(old_entry))
    st = nmpc.NMPCSettings().resolved("nmpc-ekf")
    assert st.terminal_cost is False and st.disturbance_prior == nmpc.DISTURBANCE_PRIOR[0]
    assert st.horizon == 40
