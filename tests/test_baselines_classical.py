"""The registry, pid-ff, pid-ff-kf, lqr-preview, mpc-task, and the models the MPCs are built on.

Each modelling choice has its test here: the MPC's actuation-delay model, the heave-row thrust map,
the damping linearized about the cruise speed, the filters' innovation statistics.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym.baselines import AGENT_NAMES, make_agent, register, registered_names
from rov_gym.baselines.innovations import autocorrelation, chi2_quantile_95, ljung_box
from rov_gym.baselines.pd import PDAgent
from rov_gym.metrics import episode_metrics
from rov_gym.rollout import run_episode
from rov_gym.scenarios import get_scenario, resolve_scenarios

QUIET = {"sensor": {"depth_noise_std": 0.0, "attitude_noise_std": 0.0,
                    "rate_noise_std": 0.0, "velocity_noise_std": 0.0}}  # fmt: skip


def _cost(name, env, seeds=(0,), **kw):
    agent = make_agent(name, env, **kw)
    cfg = env.unwrapped.config
    return [episode_metrics(run_episode(agent, env, s), cfg) for s in seeds]


# ---------------------------------------------------------------- registry
def test_register_adds_a_name_make_agent_builds_and_clashes_are_refused():
    register("test-stiff-pd", lambda env, **kw: PDAgent(env, kp=80.0, **kw), replace=True)
    env = gym.make("PoseiBoT-Depth-v0")
    agent = make_agent("test-stiff-pd", env, kd=50.0)
    assert (agent.pd.kp, agent.pd.kd) == (80.0, 50.0)
    assert "test-stiff-pd" in registered_names()
    with pytest.raises(ValueError, match="already registered"):
        register("test-stiff-pd", lambda env: None)
    with pytest.raises(ValueError, match="unknown agent 'nope'.*pid-ff"):
        make_agent("nope", env)
    with pytest.raises(ValueError, match="no spaces"):
        register("a b", lambda env: None)


def test_every_list_of_builtin_names_comes_from_the_registry_table(monkeypatch):
    from rov_gym.baselines import registry
    from rov_gym.eval import names
    from rov_gym.eval.user_agents import AgentTargetError, register_agent

    assert AGENT_NAMES == tuple(a.name for a in registry.BUILTIN_AGENTS if a.leaderboard)
    assert registered_names()[: len(registry.BUILTIN_AGENTS)] == registry.builtin_names()
    # a row added to the table is built, listed by the leaderboard and reserved everywhere
    row = registry.BuiltinAgent("pd-copy", "pd", "PDAgent")
    monkeypatch.setattr(registry, "BUILTIN_AGENTS", (*registry.BUILTIN_AGENTS, row))
    assert names.classical_agents()[-1] == "pd-copy" and "pd-copy" in names.builtin_agents()
    assert type(make_agent("pd-copy", gym.make("PoseiBoT-Depth-v0"))) is PDAgent
    with pytest.raises(ValueError, match="already registered"):
        register("pd-copy", PDAgent)
    with pytest.raises(AgentTargetError, match="built-in"):
        register_agent("pd-copy", PDAgent)
    # one rule for the names of both registries
    for bad in ("My-PD", "a b", "", 3):
        with pytest.raises(ValueError, match="register: an agent name is lower-case"):
            register(bad, PDAgent)
        with pytest.raises(AgentTargetError, match="register_agent: an agent name is lower-case"):
            register_agent(bad, PDAgent)


def test_a_prefix_family_gets_its_argument():
    register("test-kp:", lambda env, arg, **kw: PDAgent(env, kp=float(arg), **kw), replace=True)
    agent = make_agent("test-kp:33", gym.make("PoseiBoT-Depth-v0"))
    assert agent.pd.kp == 33.0


def test_the_default_leaderboard_builds_each_classical_agent_and_it_acts():
    # what rov-leaderboard and rov_gym.eval.run score without --agents: the registry's
    # classical agents, in its order, each built by the leaderboard into its own class
    from rov_gym.eval.specs import build_agent, builtin_agents, resolve_agents

    classical = [s for s in resolve_agents(list(builtin_agents())) if s.kind == "classical"]
    assert [s.name for s in classical] == list(AGENT_NAMES)
    env = get_scenario("paper").make_env()
    classes = {"pid-ff": "PIDFFAgent", "pid-ff-kf": "PIDFFKFAgent",
               "lqr-preview": "LQRPreviewAgent", "mpc-task": "TaskCostMPCAgent"}  # fmt: skip
    for spec in classical:
        agent = build_agent(spec, env)
        assert type(agent).__name__ == classes.get(spec.name, type(agent).__name__), spec.name
        obs, _ = env.reset(seed=0)
        action, _ = agent.predict(obs)
        assert env.action_space.contains(np.asarray(action, dtype=np.float32)), spec.name
        assert np.all(np.isfinite(action)), spec.name


def test_the_agents_read_their_defaults_from_the_tuned_file():
    from rov_gym.baselines.tuned import tuned_defaults

    env = gym.make("PoseiBoT-Depth-v0")
    pid = make_agent("pid-ff", env)
    tuned = tuned_defaults("pid-ff")
    assert (pid.kp, pid.kd, pid.ki, pid.lead) == (
        tuned["kp"], tuned["kd"], tuned["ki"], tuned["lead"])  # fmt: skip
    mpc = make_agent("mpc", env)
    assert mpc.weights["depth_weight"] == tuned_defaults("mpc")["depth_weight"]
    assert make_agent("lqr-preview", env).qp.np == tuned_defaults("lqr-preview")["horizon"]


# ---------------------------------------------------------------- pid-ff
def test_pid_ff_feedforward_is_the_heave_model_along_the_reference():
    env = gym.make("PoseiBoT-Depth-v0")
    agent = make_agent("pid-ff", env, lead=0.2)
    dt = agent.config.control_period
    t = np.arange(25) * dt
    ref = 1.0 + 0.5 * 0.2 * t**2  # constant acceleration 0.2 m/s^2
    v = 0.2 * 0.2  # the reference rate 0.2 s ahead
    p = agent.config.vehicle
    expected = agent.heave_mass * 0.2 + (p.linear_damping[2] + p.quadratic_damping[2] * abs(v)) * v
    assert agent.feedforward_force(ref) == pytest.approx(expected, rel=1e-6)


def test_pid_ff_feedforward_cuts_the_tracking_error_on_a_quiet_sensor():
    env = gym.make("PoseiBoT-Depth-v0", **QUIET)
    with_ff = _cost("pid-ff", env)[0].mse_z
    without = _cost("pid-ff", env, feedforward=False)[0].mse_z
    assert with_ff < 0.5 * without


def test_pid_ff_kf_filters_with_the_nominal_sensor_not_the_scenarios():
    from rov_gym.baselines.estimator import NOMINAL_SENSOR, measurement_std

    env = get_scenario("noisy-sensor").make_env()
    agent = make_agent("pid-ff-kf", env)
    assert np.allclose(agent.estimator.std, measurement_std(NOMINAL_SENSOR))


# ---------------------------------------------------------------- LQ and task-cost MPC
def test_lqr_preview_is_the_task_mpc_where_no_constraint_binds():
    env = get_scenario("paper").make_env()
    lqr, mpc = make_agent("lqr-preview", env), make_agent("mpc-task", env, solver="daqp")
    obs, _ = env.reset(seed=3)
    lqr.reset(), mpc.reset()
    for _ in range(80):
        a, _ = lqr.predict(obs)
        b, _ = mpc.predict(obs)
        assert np.allclose(a, b, atol=1e-5)
        obs, *_ = env.step(b)


def test_lqr_preview_gains_reproduce_its_first_move():
    env = get_scenario("paper").make_env()
    lqr = make_agent("lqr-preview", env)
    g = lqr.gains()
    rng = np.random.default_rng(0)
    s0 = rng.normal(size=lqr.qp.h_s.shape[1])
    ref = rng.normal(size=g["K_r"].shape[1])
    u_prev = rng.normal(size=lqr.qp.nu)
    q = lqr.qp.h_s @ s0 - lqr._h_ref @ ref - lqr.qp.h_p @ u_prev + lqr._q_const
    plan, _ = lqr._solve(q, None, s0, u_prev)
    first = scipy_first = plan[: lqr.qp.nu]
    const = np.linalg.solve(lqr.qp.p, -lqr._q_const)[: lqr.qp.nu]
    assert np.allclose(first, -g["K_s"] @ s0 + g["K_r"] @ ref + g["K_u"] @ u_prev + const)
    del scipy_first


def test_on_the_default_suites_heavy_payload_the_constrained_mpc_saturates_without_clipping():
    # the default leaderboard holds a scenario where the thrust limits bind: there the
    # constrained MPC's handling of them shows against the clipping regulator
    (heavy,) = [s for s in resolve_scenarios(["default"]) if s.name == "heavy-payload"]
    env = heavy.make_env()
    cfg = env.config
    mpc = make_agent("mpc-task", env, solver="daqp")
    rec = run_episode(mpc, env, 0)
    saturated = float((np.abs(rec.actions).max(axis=1) >= 0.999).mean())
    assert saturated > 0.05
    assert mpc.stats["clipped"] == 0 and mpc.stats["fallbacks"] == 0
    lqr = make_agent("lqr-preview", env)
    lqr_rec = run_episode(lqr, env, 0)
    assert lqr.stats["clipped"] > 0  # the regulator asks for more than the thrusters have
    # the same cost: handling the limits is what the constrained MPC gains
    assert episode_metrics(rec, cfg).cost < episode_metrics(lqr_rec, cfg).cost


# ---------------------------------------------------------------- fixes
@pytest.mark.parametrize("delay", [0.1, 0.2])
def test_mpc_tracks_the_produced_thrust_through_the_delay_queue(delay):
    env = gym.make("PoseiBoT-Depth-v0", actuation_delay=delay, **QUIET)
    agent = make_agent("mpc", env, solver="daqp")
    blind = make_agent("mpc", env, solver="daqp")
    blind.delay_steps = 0  # the old MPC: the last command taken as already applied
    blind.reset()
    assert agent.delay_steps == round(delay / 0.1)
    obs, _ = env.reset(seed=0)
    agent.reset()
    true_prev, err, blind_err = None, 0.0, 0.0
    for _ in range(80):
        action, _ = agent.predict(obs)
        blind.predict(obs)
        if true_prev is not None:
            err = max(err, float(np.abs(agent._produced - true_prev).max()))
            blind_err = max(blind_err, float(np.abs(blind._produced - true_prev).max()))
        obs, _, _, _, info = env.step(action)
        true_prev = info["thrust"].copy()
    assert err < 1e-9
    assert blind_err > 0.1


@pytest.mark.parametrize("delay", [0.3, 0.5])
def test_mpc_delay_compensation_lowers_the_cost_under_delay(delay):
    # on the model with the drag (damping=True): the propagation through the queue is then
    # as good as the model (with the damping-free model it inherits its drag error)
    env = gym.make("PoseiBoT-Depth-v0", actuation_delay=delay, **QUIET)
    compensated = _cost("mpc", env, solver="daqp", damping=True)[0]
    agent = make_agent("mpc", env, solver="daqp", damping=True)
    agent.delay_steps = 0
    agent.reset()
    blind = episode_metrics(run_episode(agent, env, 0), env.unwrapped.config)
    assert compensated.cost < blind.cost
    assert compensated.rms_trim < blind.rms_trim
    if delay == 0.5:  # beyond what the blind MPC's loop tolerates
        assert blind.cost > 10 * compensated.cost


def test_heave_mpc_takes_the_heave_force_from_the_heave_row_of_the_thrust_map():
    env = gym.make("PoseiBoT-Depth-v0")
    agent = make_agent("mpc", env)
    lmap = agent.config.vehicle.thrust_map
    agent._produced = agent.trim + np.array([0.0, 0.0, 3.0, -1.0])  # pitch loop: T3 != T4
    obs = np.zeros(agent.config.n_obs)
    s = agent._state(obs)
    assert s[agent.model.lag][0] == pytest.approx(lmap[2, 2] * 3.0 - lmap[2, 3] * 1.0)
    pinv = float((np.linalg.pinv(agent.model.allocation) @ np.array([0, 0, 3.0, -1.0]))[0])
    assert abs(pinv - 2.0) > 0.01  # what pinv(alloc) made of it: not the heave force


def test_damping_is_linearized_about_the_cruise_speed():
    env = get_scenario("paper").make_env()
    agent = make_agent("mpc", env, damping=True, thruster_lag=False)
    v = abs(env.config.trajectory.cruise_velocity)
    assert agent.linearization_speed == pytest.approx(v)
    p = agent.config.vehicle
    from rov_gym.baselines.linearize import heave_model

    a, _ = heave_model(p, v, damping=True)
    m33 = p.mass - p.added_mass[2]
    assert a[1, 1] == pytest.approx(-(p.linear_damping[2] + 2 * p.quadratic_damping[2] * v) / m33,
                                    rel=1e-5)  # fmt: skip
    a0, _ = heave_model(p, 0.0, damping=True)
    assert a[1, 1] < a0[1, 1]  # the quadratic slope the old w0 = 0 missed
    assert make_agent("mpc", env).linearization_speed == 0.0  # no damping: no speed


# ---------------------------------------------------------------- innovations
def test_ljung_box_accepts_white_noise_and_rejects_a_correlated_sequence():
    rng = np.random.default_rng(0)
    white = rng.standard_normal(600)
    ar = np.zeros(600)
    for k in range(1, 600):
        ar[k] = -0.45 * ar[k - 1] + white[k]
    threshold = chi2_quantile_95(10)
    assert threshold == pytest.approx(18.307, abs=1e-3)
    assert ljung_box(white) < threshold < ljung_box(ar)
    assert autocorrelation(ar, 1)[0] < -0.3


def test_estimator_reports_nis_and_whiteness_of_its_innovations():
    env = get_scenario("paper").make_env()
    agent = make_agent("mpc-kf", env, solver="daqp")
    run_episode(agent, env, 0)
    stats = agent.estimator.innovation_statistics()
    assert set(stats) == {"depth", "pitch", "w", "q"}
    for channel in ("depth", "pitch", "w", "q"):
        s = stats[channel]
        assert s["n"] > 500
        assert 0.5 < s["nis"] < 2.0  # the tuned filter is near consistent on paper
        assert s["threshold"] == pytest.approx(18.307, abs=1e-3)
        assert s["white"] == (s["ljung_box"] < s["threshold"])


# ---------------------------------------------------------------- tuning protocol
def test_the_tuning_episodes_are_disjoint_from_the_leaderboards():
    from rov_gym.baselines import tune
    from rov_gym.scenarios import SCENARIOS, canonical_json

    assert min(tune.TUNING_SEEDS) >= 1000
    leaderboard = {canonical_json(s.env_kwargs) for s in SCENARIOS.values()}
    for name in tune.TUNING_SCENARIOS:
        for kwargs in tune.scenario_variants(name):
            assert canonical_json(kwargs) not in leaderboard


def test_the_noisy_tuning_scenario_scores_its_calibration_drift_at_both_signs():
    """A drift's sign is unknown to the designer: ``tune-noisy`` is scored at +1 cm and
    -1 cm, and its two variants differ in nothing else."""
    from rov_gym.baselines import tune

    plus, minus = tune.scenario_variants("tune-noisy")
    assert plus["sensor"]["depth_bias"] == -minus["sensor"]["depth_bias"] == 0.01
    minus["sensor"]["depth_bias"] = plus["sensor"]["depth_bias"]
    assert minus == plus
    assert tune.scenario_variants("tune-dive") == [tune.TUNING_SCENARIOS["tune-dive"]]


def test_the_protocol_score_is_scale_free_and_the_filters_stages_use_whiteness():
    from rov_gym.baselines import tune

    a = tune.score({"x": 0.2, "y": 100.0})
    b = tune.score({"x": 0.2 * 1.1, "y": 100.0})
    c = tune.score({"x": 0.2, "y": 100.0 * 1.1})
    assert b == pytest.approx(c) and b == pytest.approx(a * 1.1**0.5)
    assert tune.whiteness([0.5, 2.0]) == pytest.approx(1.0)
    for name in ("mpc-kf", "mpc-offset-free"):
        assert set(tune.SEARCH[name][0]) <= set(tune.FILTER_SETTINGS)
    assert set(tune.SEARCH) >= {"pid-ff", "pid-ff-kf", "lqr-preview", "mpc", "mpc-task"}


def test_tuned_file_holds_every_tuned_agent_and_defaults_file_keeps_the_others():
    import json

    from rov_gym.baselines import tune
    from rov_gym.baselines.tuned import TUNED_FILE

    data = json.loads(TUNED_FILE.read_text())
    assert set(tune.AGENTS) <= set(data["agents"])
    fake = {"seeds": [1000], "scenarios": ["s"],
            "agents": {"mpc": {"settings": {"depth_weight": 1.0}, "score": 2.0,
                               "costs": {"s": 2.0}}}}  # fmt: skip
    merged = tune.defaults_file(fake, data)
    assert merged["agents"]["mpc"]["settings"] == {"depth_weight": 1.0}
    assert merged["agents"]["pid-ff"] == data["agents"]["pid-ff"]


def test_a_filter_stage_takes_the_whitest_setting_within_the_cost_slack():
    from rov_gym.baselines.tune import FILTER_COST_SLACK, choose

    rows = [{"score": 1.0, "whiteness": 3.0}, {"score": 1.0 + FILTER_COST_SLACK / 2, "whiteness": 1.2},
            {"score": 1.5, "whiteness": 0.9}]  # fmt: skip
    assert choose(rows, filters=True) is rows[1]
    assert choose(rows, filters=False) is rows[0]


def test_the_commands_refuse_bad_input_with_one_line(capsys, tmp_path):
    from rov_gym.baselines import constraints, tune

    with pytest.raises(SystemExit) as exc:
        tune.main(["--out", str(tmp_path / "t"), "--agents", "pid-ff,nope"])
    assert exc.value.code == 2
    assert "unknown nope" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        tune.main(["--out", str(tmp_path / "t"), "--seeds", "11"])
    assert exc.value.code == 2
    assert "--seeds must be in [1, 10], got 11" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        constraints.main(["--agents", "nope", "--seeds", "0"])
    assert exc.value.code == 2
    assert "unknown agent 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()  # nothing written on refused input
