"""Offset-free MPC (disturbance model, target calculator) and the PID baseline."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym import obs as O  # noqa: N812
from rov_gym.baselines import AGENT_NAMES, make_agent
from rov_gym.baselines.estimator import linear_model
from rov_gym.baselines.linearize import trim_thrust
from rov_gym.baselines.offset_free import TargetCalculator, detectability_rank
from rov_gym.baselines.paper_protocol import run_episode
from rov_gym.scenarios import get_scenario
from rov_gym.vehicle import VehicleParams

NOISE_FREE = {
    "depth_noise_std": 0.0,
    "depth_resolution": 0.0,
    "attitude_noise_std": 0.0,
    "rate_noise_std": 0.0,
    "velocity_noise_std": 0.0,
}


def _linear_closed_loop(agent, env, d: np.ndarray, steps: int, set_point: float = 2.0):
    """The agent on the linear depth-pitch plant (the linearizer's, with the linear damping
    that keeps the pitch mode damped) with the constant input disturbance ``d`` (N, N m),
    fed observations built from the plant's state."""
    cfg = agent.config
    plant = linear_model(cfg.vehicle, cfg.control_period, "depth-pitch", damping=True,
                         disturbance=True)  # fmt: skip
    n = plant.lag.stop
    a, b, g = plant.a[:n, :n], plant.b[:n], plant.a[:n, n:]
    trim = trim_thrust(cfg.vehicle)[2:4]
    x = np.zeros(n)
    x[plant.state_names.index("z")] = set_point - 0.3
    x[plant.lag] = -trim  # the env starts with zero thrust
    obs = np.zeros(cfg.n_obs)
    obs[O.preview(cfg.n_act)] = set_point
    depth = []
    for _ in range(steps):
        obs[[O.DEPTH, O.PITCH, O.W, O.Q]] = x[[0, 1, 2, 3]]
        action, _ = agent.predict(obs)
        obs[O.last_action(cfg.n_act)] = action
        u = np.asarray(action, float) * cfg.thrust_limit - trim
        x = a @ x + b @ u + g @ d
        depth.append(x[0])
    return np.array(depth), x


@pytest.mark.parametrize("damping", [True, False])
def test_offset_free_removes_a_constant_input_disturbance_exactly(damping: bool) -> None:
    # damping=True: the MPC's model is the plant; False: the paper's damping-free model, a
    # model error that vanishes at steady state, as the disturbance's effect must
    env = gym.make("PoseiBoT-Depth-v0", sensor=NOISE_FREE)
    d = np.array([12.0, 0.8])  # 12 N of extra weight, 0.8 N m of pitch moment
    agent = make_agent("mpc-offset-free", env, solver="daqp", damping=damping)
    depth, x = _linear_closed_loop(agent, env, d, 900)
    assert abs(depth[-1] - 2.0) < 1e-6
    assert np.max(np.abs(depth[-100:] - 2.0)) < 1e-6
    assert agent.last_info["disturbance"][0] == pytest.approx(d[0], abs=1e-5)
    assert abs(x[1]) < 5e-5  # the PI pitch loop brings pitch back to zero as well (slowly)
    # the same MPC with the filter alone keeps a standing offset
    plain = make_agent("mpc-kf", env, solver="daqp", damping=damping)
    depth_kf, _ = _linear_closed_loop(plain, env, d, 900)
    assert abs(depth_kf[-1] - 2.0) > 0.01


def test_offset_free_depth_pitch_model_tracks_both_outputs() -> None:
    env = gym.make("PoseiBoT-Depth-v0", sensor=NOISE_FREE)
    d = np.array([-6.0, 0.5])
    agent = make_agent("mpc-offset-free", env, solver="daqp", model="depth-pitch", damping=True)
    assert agent.target.nu == 2
    depth, x = _linear_closed_loop(agent, env, d, 900)
    assert abs(depth[-1] - 2.0) < 1e-6
    assert abs(x[1]) < 1e-6
    np.testing.assert_allclose(agent.last_info["disturbance"], d, atol=1e-5)


def test_input_disturbance_is_detectable_an_output_one_is_not() -> None:
    v = VehicleParams()
    m = linear_model(v, 0.1, "heave", disturbance=True)
    n = m.lag.stop
    a, bd = m.a[:n, :n], m.a[:n, n:]
    c = np.zeros((2, n))
    c[0, 0] = c[1, 1] = 1.0  # depth and heave velocity measured
    assert detectability_rank(a, bd, c, np.zeros((2, 1))) == n + 1
    # an output disturbance on depth: indistinguishable from the depth integrator's state
    cd = np.array([[1.0], [0.0]])
    assert detectability_rank(a, np.zeros((n, 1)), c, cd) < n + 1


def test_target_calculator_unconstrained_and_constrained() -> None:
    v = VehicleParams()
    m = linear_model(v, 0.1, "heave", disturbance=True)
    n = m.lag.stop
    tracked = np.zeros((1, n))
    tracked[0, 0] = 1.0
    target = TargetCalculator(m.a[:n, :n], m.b[:n], m.a[:n, n:], tracked, np.array([-50.0]),
                              np.array([50.0]))  # fmt: skip
    x_s, u_s, status = target(np.array([7.0]), np.array([3.0]))
    assert status == "unconstrained"
    assert u_s[0] == pytest.approx(-7.0)  # the steady input cancels the disturbance
    assert x_s[0] == pytest.approx(3.0) and x_s[1] == pytest.approx(0.0, abs=1e-12)
    x_s, u_s, status = target(np.array([80.0]), np.array([3.0]))
    assert status == "constrained"
    assert u_s[0] == pytest.approx(-50.0, abs=1e-5)  # the box binds


def test_new_agents_are_registered_and_keep_the_agent_shape() -> None:
    env = gym.make("PoseiBoT-Depth-v0")
    assert {"pid", "mpc-kf", "mpc-offset-free"} <= set(AGENT_NAMES)
    for name in ("pid", "mpc-kf", "mpc-offset-free"):
        agent = make_agent(name, env)
        obs, _ = env.reset(seed=0)
        action, state = agent.predict(obs[None], episode_start=np.array([True]))
        assert action.shape == (1, 2) and action.dtype == np.float32 and state is None
        assert agent.stats["steps"] == 1
        assert "thrust_command" in agent.last_info
    with pytest.raises(ValueError, match="disturbance model"):
        make_agent("mpc-offset-free", env, disturbance=False)
    with pytest.raises(ValueError, match="identified.json"):
        make_agent("mpc-kf", env, model="/no/such/identified.json")


def test_offset_free_is_deterministic_and_resets() -> None:
    env = gym.make("PoseiBoT-Depth-v0", episode_duration=5.0)
    agent = make_agent("mpc-offset-free", env, solver="daqp")
    first = run_episode(agent, env, seed=4)
    second = run_episode(agent, env, seed=4)
    np.testing.assert_array_equal(first.depth, second.depth)


def _mismatch_mse(name: str, seeds, duration: float) -> float:
    env = get_scenario("mismatch").make_env(episode_duration=duration)
    agent = make_agent(name, env)
    out = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        agent.reset()
        err = []
        while True:
            action, _ = agent.predict(obs)
            obs, _, term, trunc, info = env.step(action)
            err.append(info["depth"] - info["depth_ref"])
            if term or trunc:
                break
        out.append(np.mean(np.square(err)))
    return float(np.mean(out))


def test_pid_beats_pd_on_mismatch() -> None:
    seeds = (0, 1, 2)
    pd, pid = _mismatch_mse("pd", seeds, 30.0), _mismatch_mse("pid", seeds, 30.0)
    assert pid < 0.5 * pd


def test_pid_anti_windup_holds_the_integral_in_saturation() -> None:
    env = gym.make("PoseiBoT-Depth-v0")
    agent = make_agent("pid", env, derivative="velocity")  # no derivative kick on the jump
    cfg = agent.config
    obs = np.zeros(cfg.n_obs)
    obs[O.preview(cfg.n_act)] = 4.5
    obs[O.DEPTH] = 0.5  # a vehicle that does not move: 4 m of error, the thrusters saturate
    integrals, held = [], []
    for _ in range(300):
        agent.predict(obs)
        integrals.append(agent.integral)
        held.append(agent.last_info["integral_held"])
    assert held[-1]
    first = held.index(True)
    assert integrals[-1] == integrals[first]  # no wind-up while saturated
    assert abs(agent.integral) * agent.ki <= 2.0 * cfg.thrust_limit
    # once past the target the command leaves saturation at once
    obs[O.DEPTH] = 4.6
    agent.predict(obs)
    assert np.max(np.abs(agent.last_info["thrust_command"])) < cfg.thrust_limit
    with pytest.raises(ValueError, match="ki"):
        make_agent("pid", env, ki=-1.0)
    # ki = 0 is the PD exactly
    short = gym.make("PoseiBoT-Depth-v0", episode_duration=10.0)
    pd, pid0 = make_agent("pd", short), make_agent("pid", short, ki=0.0)
    np.testing.assert_array_equal(run_episode(pd, short, seed=1).depth,
                                  run_episode(pid0, short, seed=1).depth)  # fmt: skip
