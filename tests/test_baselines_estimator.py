"""The agents' state estimator: noise model, model consistency, convergence, gating, last_info."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym.baselines import make_agent
from rov_gym.baselines.base import EnvConfig
from rov_gym.baselines.estimator import (
    MIDDLE_TWO_OF_FOUR_STD,
    ExtendedKalmanFilter,
    HeavePitchEstimator,
    KalmanFilter,
    fused_depth_std,
    linear_model,
    nonlinear_forces,
)
from rov_gym.baselines.mpc import build_model
from rov_gym.sensors import SensorParams
from rov_gym.vehicle import VehicleParams

NOISE_FREE = {
    "depth_noise_std": 0.0,
    "depth_resolution": 0.0,
    "attitude_noise_std": 0.0,
    "rate_noise_std": 0.0,
    "velocity_noise_std": 0.0,
}


def test_every_agent_built_for_one_vehicle_shares_one_read_only_model() -> None:
    # agents are built once per episode; the models they share are built once and cannot
    # be changed through any of them
    cfg = EnvConfig.of(gym.make("PoseiBoT-Depth-v0").unwrapped)
    a = linear_model(cfg.vehicle, cfg.control_period, "depth-pitch", disturbance=True)
    b = linear_model(cfg.vehicle, cfg.control_period, "depth-pitch", disturbance=True)
    assert a is b
    assert linear_model(VehicleParams(mass=90.0), cfg.control_period, "depth-pitch") is not a
    mpc = build_model(cfg, "heave", False, True)
    assert mpc is build_model(cfg, "heave", False, True)
    for m in (a, mpc):
        assert not (m.a.flags.writeable or m.b.flags.writeable)
    # the sensor's fused noise, a Monte Carlo, is drawn once and is the same number again
    sensor = SensorParams(depth_noise_std=0.03, corrupt_rate=0.02)
    assert fused_depth_std(sensor) == fused_depth_std(
        SensorParams(depth_noise_std=0.03, corrupt_rate=0.02)
    )
    assert fused_depth_std(sensor) != fused_depth_std(sensor, seed=1)


def test_fused_depth_noise_from_the_sensor_model() -> None:
    plain = SensorParams(depth_noise_std=0.05, depth_resolution=0.0)
    assert fused_depth_std(plain) == pytest.approx(MIDDLE_TWO_OF_FOUR_STD * 0.05, rel=0.02)
    # faults widen it; a fixed-seed Monte Carlo: the same seed gives the same number, another
    # seed another draw of the same law
    faulty = SensorParams(depth_noise_std=0.05, dropout_rate=0.05, corrupt_rate=0.1)
    a, b = fused_depth_std(faulty, seed=0), fused_depth_std(faulty, seed=1)
    assert fused_depth_std(faulty, seed=0) == a and a != b
    assert a == pytest.approx(b, rel=0.02)
    assert a > fused_depth_std(plain)
    # the law its docstring states, drawn here independently: four readings, one corrupted
    # with probability corrupt_rate into a uniform value over the range, the mean of the two
    # middle ones (np.median of four), the samples with two or more corrupted left out
    rng = np.random.default_rng(12345)
    n, top = 200_000, faulty.max_depth
    z = rng.uniform(0.3 * top, 0.7 * top, n)
    readings = z[:, None] + 0.05 * rng.standard_normal((n, 4))
    bad = rng.random((n, 4)) < faulty.corrupt_rate
    readings = np.where(bad, rng.uniform(0.0, top, (n, 4)), readings)
    keep = bad.sum(axis=1) <= 1
    expected = np.sqrt(np.mean((np.median(readings, axis=1) - z)[keep] ** 2))
    assert a == pytest.approx(expected, rel=0.02)
    assert expected > 1.08 * fused_depth_std(plain)  # the faults' share is well above the tolerance
    coarse = SensorParams(depth_noise_std=0.0, depth_resolution=0.01)
    assert fused_depth_std(coarse) == pytest.approx(0.01 / np.sqrt(12.0))


@pytest.mark.parametrize("channel", ["heave", "depth-pitch"])
@pytest.mark.parametrize("damping", [False, True])
def test_the_filters_and_the_mpcs_constructions_give_one_model(channel: str, damping: bool) -> None:
    env = gym.make("PoseiBoT-Depth-v0")
    cfg = EnvConfig.from_env(env)
    pm = build_model(cfg, channel, damping, True)
    lm = linear_model(cfg.vehicle, cfg.control_period, channel, damping=damping)
    np.testing.assert_allclose(lm.a, pm.a, atol=1e-13)
    np.testing.assert_allclose(lm.b, pm.b, atol=1e-13)
    aug = linear_model(cfg.vehicle, cfg.control_period, channel, damping=damping, disturbance=True)
    n = pm.a.shape[0]
    np.testing.assert_allclose(aug.a[:n, :n], pm.a, atol=1e-13)
    nd = aug.n - n
    np.testing.assert_array_equal(aug.a[n:, n:], np.eye(nd))  # d+ = d
    # a constant disturbance force acts as the same produced force would: over one step
    # from rest, the disturbance column equals the input column of a lag-free model
    free = linear_model(cfg.vehicle, cfg.control_period, channel, damping=damping, lag=False)
    np.testing.assert_allclose(aug.g[: free.n_base], free.g, atol=1e-13)


def _simulate_and_filter(kf: KalmanFilter, a, b, c, x0, steps: int, plant_step=None):
    rng = np.random.default_rng(0)
    x = np.array(x0, float)
    errors = []
    for k in range(steps):
        u = rng.uniform(-20.0, 20.0, b.shape[1]) if k % 7 < 4 else np.zeros(b.shape[1])
        x = plant_step(x, u) if plant_step else a @ x + b @ u
        kf.predict(u)
        kf.update(c @ x)
        errors.append(np.max(np.abs(kf.x - x)))
    return np.array(errors)


@pytest.mark.parametrize("disturbance", [False, True])
def test_estimate_error_goes_to_zero_on_a_noise_free_linear_plant(disturbance: bool) -> None:
    env = gym.make("PoseiBoT-Depth-v0", sensor=NOISE_FREE)
    cfg = EnvConfig.from_env(env)
    est = HeavePitchEstimator(cfg, env.unwrapped.config.sensor, disturbance=disturbance)
    m, kf = est.model, est.filter
    x0 = np.zeros(m.n)
    x0[m.state_names.index("z")] = 2.0
    if disturbance:
        x0[m.disturbance] = [6.0, -0.4]  # unknown constant disturbance: N, N m
    kf.reset(np.zeros(m.n) + 0.1, np.diag(np.full(m.n, 25.0)))
    errors = _simulate_and_filter(kf, m.a, m.b, kf.c, x0, 400)
    assert errors[0] > 1e-2
    assert errors[-1] < 1e-6
    assert np.all(np.linalg.eigvalsh(kf.p) > -1e-12)


def test_ekf_converges_on_its_noise_free_nonlinear_model() -> None:
    env = gym.make("PoseiBoT-Depth-v0", sensor=NOISE_FREE)
    cfg = EnvConfig.from_env(env)
    est = HeavePitchEstimator(cfg, env.unwrapped.config.sensor, kind="ekf")
    kf = est.filter
    assert isinstance(kf, ExtendedKalmanFilter)
    m = est.model
    force = nonlinear_forces(cfg.vehicle, m, damping_in_model=False)

    def plant(x, u):
        f, _ = force(x)
        return m.a @ x + m.b @ u + m.g @ f

    x0 = np.zeros(m.n)
    x0[m.state_names.index("z")], x0[m.state_names.index("theta")] = 2.0, 0.2
    kf.reset(np.zeros(m.n), np.diag(np.full(m.n, 25.0)))
    errors = _simulate_and_filter(kf, m.a, m.b, kf.c, x0, 300, plant)
    assert errors[-1] < 1e-6


def test_gross_depth_outlier_is_gated_and_counted() -> None:
    env = gym.make("PoseiBoT-Depth-v0")
    agent = make_agent("mpc-kf", env, solver="daqp")
    obs, _ = env.reset(seed=1)
    for _ in range(30):
        action, _ = agent.predict(obs)
        obs, *_ = env.step(action)
    before = agent.estimator.value("z")
    bad = obs.copy()
    bad[0] += 2.0  # two corrupted readings out of four pass the median
    agent.predict(bad)
    assert agent.last_info["depth_rejected"]
    assert agent.last_info["depth_rejections"] == 1
    assert abs(agent.estimator.value("z") - before) < 0.05


@pytest.mark.parametrize("name", ["mpc-kf", "mpc-offset-free"])
def test_last_info_exposes_estimate_and_covariance(name: str) -> None:
    env = gym.make("PoseiBoT-Depth-v0")
    agent = make_agent(name, env, solver="daqp")
    obs, info = env.reset(seed=0)
    for _ in range(20):
        action, _ = agent.predict(obs)
        obs, _, _, _, info = env.step(action)
    li = agent.last_info
    names = li["state_names"]
    p = li["covariance"]
    assert p.shape == (len(names), len(names))
    np.testing.assert_allclose(p, p.T)
    assert np.min(np.linalg.eigvalsh(p)) > -1e-12
    assert set(li["estimate"]) == set(names)
    assert abs(li["estimate"]["z"] - info["depth"]) < 0.02
    assert li["status"] == "solved" and li["fallback"] is None
    if name == "mpc-offset-free":
        assert {"Z_d", "M_d"} <= set(names)
        assert li["target_status"] == "unconstrained"
        assert li["target_input"].shape == (1,)
    # a reset forgets the episode
    agent.reset()
    obs, _ = env.reset(seed=0)
    agent.predict(obs)
    assert agent.last_info["estimate"]["z"] == pytest.approx(obs[0])


def test_noise_covariances_come_from_the_nominal_spec_unless_the_oracle_is_asked() -> None:
    quiet = make_agent("mpc-kf", gym.make("PoseiBoT-Depth-v0"), solver="daqp")
    nominal = make_agent(
        "mpc-kf", gym.make("PoseiBoT-Depth-v0", scenario="noisy-sensor"), solver="daqp"
    )
    assert np.array_equal(nominal.estimator.std, quiet.estimator.std)  # designed once
    noisy = make_agent(
        "mpc-kf", gym.make("PoseiBoT-Depth-v0", scenario="noisy-sensor"), solver="daqp",
        sensor_model="scenario",
    )  # fmt: skip
    assert noisy.estimator.std[0] > 2.0 * quiet.estimator.std[0]
    assert noisy.estimator.std[1] == pytest.approx(0.0087)
    # the biases are only removed on request (a known calibration)
    assert noisy.estimator.offsets[0] == 0.0
    cal = make_agent(
        "mpc-kf", gym.make("PoseiBoT-Depth-v0", scenario="noisy-sensor"), calibrated=True
    )
    assert cal.estimator.offsets[0] == pytest.approx(0.02)


def test_actuation_delay_is_modelled() -> None:
    env = gym.make("PoseiBoT-Depth-v0", actuation_delay=0.2)
    agent = make_agent("mpc-kf", env, solver="daqp")
    assert agent.estimator.delay_steps == 2


def test_bad_estimator_arguments_are_refused() -> None:
    env = gym.make("PoseiBoT-Depth-v0")
    with pytest.raises(ValueError, match="estimator must be one of"):
        make_agent("mpc-kf", env, estimator="ukf")
    with pytest.raises(ValueError, match="force_noise"):
        make_agent("mpc-kf", env, force_noise=-1.0)
    with pytest.raises(ValueError, match="shapes do not agree"):
        KalmanFilter(np.eye(2), np.zeros((2, 1)), np.eye(1, 2), np.eye(3), np.ones(1))
    assert VehicleParams()  # the nominal model is untouched by the agents
