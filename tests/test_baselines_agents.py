"""The classical agents: set-point holding, hard limits, recorded fallbacks, determinism, API."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym.baselines import AGENT_NAMES, Agent, make_agent
from rov_gym.baselines.paper_protocol import run_episode

SET_POINT = {"start_depth": 2.0, "end_depth": 2.0, "start_time": 0.0, "duration": 10.0,
             "blend_time": 5.0}  # fmt: skip
#: A dive of 4 m in 2 s: far beyond what 100 N per thruster can follow.
VIOLENT_DIVE = {"start_depth": 0.5, "end_depth": 4.5, "start_time": 1.0, "duration": 2.0,
                "blend_time": 1.0}  # fmt: skip


def _fast(name: str) -> dict:
    return {"solver": "daqp"} if name in ("mpc", "mpc-pd") else {}


def test_make_agent_names_and_errors() -> None:
    env = gym.make("PoseiBoT-Depth-v0")
    assert AGENT_NAMES[:4] == ("pd", "mpc", "mpc-pd", "penalty-mpc")  # the paper's, first
    for name in AGENT_NAMES:
        agent = make_agent(name, env)
        assert isinstance(agent, Agent)
        assert {"solves", "failures", "fallbacks", "solve_time_median"} <= set(agent.stats)
    with pytest.raises(ValueError, match="known: pd, mpc, mpc-pd, penalty-mpc"):  # and the rest
        make_agent("lqr", env)
    with pytest.raises(TypeError, match="unrecognized keywords"):
        make_agent("pd", env, kq=1.0)
    with pytest.raises(ValueError, match="available"):
        make_agent("mpc", env, solver="no-such-solver")
    with pytest.raises(ValueError, match="control_horizon"):
        make_agent("mpc", env, control_horizon=50)
    stats = make_agent("mpc", env, solver="daqp").stats
    stats.solves, stats.solve_times = 3, [1e-4, 2e-4, 3e-4]
    assert stats["solve_time_median"] == pytest.approx(2e-4)
    assert json.loads(json.dumps(stats.as_dict()))["solves"] == 3
    stats.clear()
    assert stats["solves"] == 0 and stats["solve_times"] == []
    with pytest.raises(ValueError, match="'daqp' only"):
        make_agent("mpc", env, solver="clarabel", interface="direct")


@pytest.mark.parametrize(
    ("name", "extra"),
    [(n, {}) for n in AGENT_NAMES] + [("mpc", {"model": "depth-pitch", "solver": "daqp"})],
)
def test_constant_set_point_is_held_within_10_cm(name: str, extra: dict) -> None:
    env = gym.make("PoseiBoT-Depth-v0", trajectory=SET_POINT, episode_duration=20.0)
    episode = run_episode(make_agent(name, env, **{**_fast(name), **extra}), env, seed=3)
    assert not episode.terminated
    assert np.max(np.abs(episode.depth - 2.0)) < 0.1
    assert np.max(np.abs(np.degrees(episode.pitch))) < 2.0


def test_hard_mpc_never_exceeds_thrust_limits_while_penalty_mpc_does() -> None:
    env = gym.make("PoseiBoT-Depth-v0", trajectory=VIOLENT_DIVE, episode_duration=6.0)
    limit = env.unwrapped.vehicle.thrust_limit
    for solver, interface in (("clarabel", "qpsolvers"), ("daqp", "qpsolvers"), ("daqp", "direct")):
        agent = make_agent("mpc", env, solver=solver, interface=interface)
        obs, _ = env.reset(seed=0)
        agent.reset()
        peak = 0.0
        for _ in range(60):
            action, _ = agent.predict(obs)
            command = agent.last_info["thrust_command"]
            assert np.all(np.abs(command) <= limit + 1e-6), command
            peak = max(peak, float(np.max(np.abs(command))))
            obs, _, _, _, info = env.step(action)
            assert not info["action_clipped"]
        assert peak > 0.9 * limit  # the limits were active, not just respected by chance
        assert agent.stats["clipped"] == 0 and agent.stats["failures"] == 0
    penalty = make_agent("penalty-mpc", env)
    run_episode(penalty, env, seed=0)
    assert penalty.stats["clipped"] > 0 and penalty.stats["max_violation"] > 1.0


def test_infeasible_constraints_fall_back_to_pd_and_are_recorded() -> None:
    env = gym.make("PoseiBoT-Depth-v0", episode_duration=3.0)  # starts near 0.5 m
    agent = make_agent("mpc", env, output_bounds={"z": (0.0, 0.2)})  # unreachable in 2 s
    episode = run_episode(agent, env, seed=0)
    assert not episode.terminated
    assert agent.stats["failures"] == agent.stats["solves"] == 30
    assert agent.stats["fallbacks_pd"] == 30
    assert agent.last_info["fallback"] == "pd" and agent.last_info["status"] != "solved"
    # the PD fallback still holds depth
    assert np.max(np.abs(episode.depth - episode.depth_ref)) < 0.1


def test_solver_failure_mid_episode_uses_shifted_plan_then_pd() -> None:
    env = gym.make("PoseiBoT-Depth-v0")
    agent = make_agent("mpc", env, control_horizon=4)
    obs, _ = env.reset(seed=1)
    agent.reset()
    for _ in range(5):
        obs, *_ = env.step(agent.predict(obs)[0])
    plan = agent.last_info["plan"]
    agent.solver_options = {"max_iter": 1}  # Clarabel stops before convergence
    fallbacks = []
    for _ in range(5):
        action, _ = agent.predict(obs)
        fallbacks.append(agent.last_info["fallback"])
        obs, *_ = env.step(action)
    assert fallbacks == ["shifted", "shifted", "shifted", "pd", "pd"]
    assert agent.stats["fallbacks_shifted"] == 3 and agent.stats["fallbacks_pd"] == 2
    assert agent.stats["failures"] == 5
    assert plan is not None and plan.shape == (4,)


@pytest.mark.parametrize("name", AGENT_NAMES)
def test_agents_are_deterministic_for_a_seed(name: str) -> None:
    env = gym.make("PoseiBoT-Depth-v0", episode_duration=5.0)
    actions = []
    for _ in range(2):
        agent = make_agent(name, env, **_fast(name))
        obs, _ = env.reset(seed=7)
        run = []
        for k in range(50):
            action, state = agent.predict(obs, episode_start=k == 0)
            assert state is None and action.dtype == np.float32 and action.shape == (2,)
            run.append(action)
            obs, *_ = env.step(action)
        actions.append(np.array(run))
    np.testing.assert_array_equal(actions[0], actions[1])
    assert np.ptp(actions[0]) > 0.0  # the agent did act


def test_observation_checks_batches_and_action_mode_all() -> None:
    env = gym.make("PoseiBoT-Depth-v0", action_mode="all")
    for name in AGENT_NAMES:
        agent = make_agent(name, env, **_fast(name))
        obs, _ = env.reset(seed=0)
        action, _ = agent.predict(obs)
        assert action.shape == (4,) and action[0] == 0.0 and action[1] == 0.0
        agent.reset()
        batch, _ = agent.predict(obs[None, :])
        np.testing.assert_array_equal(batch, action[None])
        with pytest.raises(ValueError, match=r"observation must have shape \(35,\)"):
            agent.predict(obs[:-1])
        with pytest.raises(ValueError, match="finite"):
            agent.predict(np.full_like(obs, np.nan))


def test_every_solver_path_gives_the_same_plan() -> None:
    env = gym.make("PoseiBoT-Depth-v0", episode_duration=4.0)
    configs = [{"solver": s} for s in ("clarabel", "daqp", "osqp")] + [
        {"solver": "daqp", "interface": "direct"}
    ]
    agents = [make_agent("mpc", env, **c) for c in configs]
    obs, _ = env.reset(seed=4)
    for k in range(40):
        actions = [a.predict(obs, episode_start=k == 0)[0] for a in agents]
        for other in actions[1:]:
            np.testing.assert_allclose(other, actions[0], atol=2e-4)
        obs, *_ = env.step(actions[0])
    assert all(a.stats["failures"] == 0 and a.stats["solves"] == 40 for a in agents)


def test_penalty_mpc_is_the_same_controller_when_no_limit_is_near() -> None:
    env = gym.make("PoseiBoT-Depth-v0", episode_duration=10.0)
    hard = make_agent("mpc", env, solver="daqp")
    soft = make_agent("penalty-mpc", env, penalty_weight=1e-6)
    obs, _ = env.reset(seed=2)
    for k in range(100):
        a_hard, _ = hard.predict(obs, episode_start=k == 0)
        a_soft, _ = soft.predict(obs, episode_start=k == 0)
        np.testing.assert_allclose(a_soft, a_hard, atol=1e-4)
        obs, *_ = env.step(a_hard)
    assert soft.stats["solves"] == 100 and soft.stats["failures"] == 0


def test_stable_baselines3_evaluate_policy_scores_an_agent() -> None:
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    quiet = {"depth_noise_std": 0.0, "attitude_noise_std": 0.0, "rate_noise_std": 0.0,
             "velocity_noise_std": 0.0}  # fmt: skip
    kwargs = dict(sensor=quiet, initial_depth_spread=0.0, initial_angle_spread=0.0)
    env = Monitor(gym.make("PoseiBoT-Depth-v0", episode_duration=5.0, **kwargs))
    mean, _ = evaluate_policy(make_agent("mpc", env, solver="daqp"), env, n_eval_episodes=1)
    ours = run_episode(make_agent("mpc", env, solver="daqp"), env, seed=0)  # noise-free: any seed
    assert mean == pytest.approx(ours.rewards.sum(), rel=1e-6)  # Monitor rounds


def _moves(agent, env, steps: int = 80) -> np.ndarray:
    obs, _ = env.reset(seed=5)
    agent.reset()
    inputs = []
    for _ in range(steps):
        action, _ = agent.predict(obs)
        inputs.append(agent.last_info["plan"][: agent.qp.nu].copy())
        obs, *_ = env.step(action)
    return np.abs(np.diff(np.array(inputs), axis=0))


def test_rate_and_output_constraints_hard_and_as_penalties() -> None:
    env = gym.make("PoseiBoT-Depth-v0", trajectory=VIOLENT_DIVE, episode_duration=8.0)
    free = _moves(make_agent("mpc", env, solver="daqp"), env)
    hard = _moves(make_agent("mpc", env, solver="daqp", rate_limit=2.0), env)
    assert free.max() > 10.0  # the dive asks for fast moves ...
    assert hard.max() <= 2.0 + 1e-6  # ... which the rate constraint (eq. 10) forbids
    soft = _moves(make_agent("penalty-mpc", env, rate_limit=2.0, penalty_weight=1e5), env)
    loose = _moves(make_agent("penalty-mpc", env, rate_limit=2.0, penalty_weight=1e-3), env)
    assert soft.max() < 0.5 * loose.max()  # a heavier penalty shrinks the moves
    # a depth bound on the prediction keeps the dive above 3 m
    env = gym.make("PoseiBoT-Depth-v0", trajectory=VIOLENT_DIVE, episode_duration=8.0)
    bounded = make_agent("mpc", env, solver="daqp", output_bounds={"z": (0.1, 3.0)})
    episode = run_episode(bounded, env, seed=0)
    assert episode.depth.max() < 3.1 and episode.depth.max() > 2.5
    # the model's missing drag lets the vehicle pass 3 m by centimetres: those steps' QPs are
    # infeasible (hard output bounds), and each is a recorded fallback, not an exception
    assert bounded.stats["failures"] == bounded.stats["fallbacks"]
    with pytest.raises(ValueError, match="two-sided finite"):
        make_agent("penalty-mpc", env, output_bounds={"z": (-np.inf, 3.0)})
    with pytest.raises(ValueError, match="not an output"):
        make_agent("mpc", env, output_bounds={"x": (0.0, 1.0)})
