"""Robustness options of the env: currents, model mismatch, randomization, sensor faults, delay."""

import math

import numpy as np
import pytest

from rov_gym import ParameterError, PoseiBoTDepthEnv


def run(env, seed=0, steps=100, action=(0.05, 0.03)):
    obs, info = env.reset(seed=seed)
    trace = [obs]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(np.array(action, dtype=np.float32))
        trace.append(np.concatenate([obs, [r], info["state"], info["thrust"]]))
        if term or trunc:
            break
    return np.array(trace[1:]), info


def test_zero_current_is_bit_identical_to_no_current():
    a, _ = run(PoseiBoTDepthEnv())
    b, _ = run(PoseiBoTDepthEnv(current={"velocity": [0.0, 0.0, 0.0]}))
    assert np.array_equal(a, b)


def test_constant_current_carries_a_neutral_vehicle_at_its_velocity():
    neutral = {"buoyancy": 85.0 * 9.81}
    env = PoseiBoTDepthEnv(
        vehicle=neutral,
        current={"velocity": [0.2, -0.1, 0.0]},
        episode_duration=120.0,
        initial_angle_spread=0.0,
        action_mode="all",
    )
    _, info = run(env, steps=1200, action=(0.0, 0.0, 0.0, 0.0))
    u, v = info["state"][6], info["state"][7]
    psi = info["state"][5]
    # at level attitude the ground velocity is R(psi) [u, v]; it matches the current
    vn = math.cos(psi) * u - math.sin(psi) * v
    ve = math.sin(psi) * u + math.cos(psi) * v
    assert vn == pytest.approx(0.2, abs=2e-3) and ve == pytest.approx(-0.1, abs=2e-3)
    assert info["state"][0] > 15.0  # drifted north by most of 0.2 m/s * 120 s


def test_gauss_markov_current_has_the_stationary_spread():
    env = PoseiBoTDepthEnv(
        current={"gauss_markov_std": 0.05, "gauss_markov_time": 2.0}, episode_duration=600.0
    )
    env.reset(seed=0)
    samples = []
    for _ in range(6000):
        _, _, terminated, _, info = env.step(np.array([0.0215, 0.0215]))  # at hover trim
        samples.append(info["current"])
        if terminated:  # the vehicle drifts with the water; the current's law goes on
            env.reset()
    samples = np.array(samples)
    assert np.std(samples[:, 0]) == pytest.approx(0.05, rel=0.15)
    lag = int(2.0 / env.control_period)  # correlation e^-1 after one correlation time
    c = np.corrcoef(samples[:-lag, 1], samples[lag:, 1])[0, 1]
    assert 0.2 < c < 0.55


def test_mismatch_factor_one_is_bit_identical_to_nominal():
    ones = dict.fromkeys(
        ["added_mass", "damping", "buoyancy", "center_of_buoyancy", "thrust_gain"], 1.0
    )
    a, _ = run(PoseiBoTDepthEnv())
    b, _ = run(PoseiBoTDepthEnv(mismatch=ones))
    assert np.array_equal(a, b)


def test_mismatch_changes_the_plant_not_the_controllers_model():
    env = PoseiBoTDepthEnv(mismatch={"added_mass": 1.5, "thrust_gain": 0.5})
    assert env.vehicle.added_mass == PoseiBoTDepthEnv().vehicle.added_mass
    assert env.plant.added_mass[2] == pytest.approx(1.5 * env.vehicle.added_mass[2])
    _, info = run(env, steps=30)
    _, nominal = run(PoseiBoTDepthEnv(), steps=30)
    np.testing.assert_allclose(info["thrust"], 0.5 * nominal["thrust"])


def test_buoyancy_mismatch_makes_the_vehicle_rise_faster():
    deep = {"start_depth": 3.0, "end_depth": 3.5}
    _, nominal = run(PoseiBoTDepthEnv(trajectory=deep), steps=80, action=(0.0, 0.0))
    light_env = PoseiBoTDepthEnv(trajectory=deep, mismatch={"buoyancy": 1.01})
    _, light = run(light_env, steps=80, action=(0.0, 0.0))
    assert light["depth"] < nominal["depth"] - 0.1


def test_randomization_draws_factors_per_episode_from_the_seed():
    env = PoseiBoTDepthEnv(randomize={"added_mass": 0.3, "damping": 0.5})
    f0 = env.reset(seed=0)[1]["plant_factors"]
    f1 = env.reset(seed=1)[1]["plant_factors"]
    again = PoseiBoTDepthEnv(randomize={"damping": 0.5, "added_mass": 0.3}).reset(seed=0)[1]
    assert (f0 == again["plant_factors"]).all() and (f0 != f1).any()
    keys = env.factor_keys
    for f in (f0, f1):
        f = dict(zip(keys, f, strict=True))
        assert 0.7 <= f["added_mass"] <= 1.3 and 0.5 <= f["damping"] <= 1.5
        assert f["buoyancy"] == 1.0
    assert env.vehicle == PoseiBoTDepthEnv().vehicle


def test_actuation_delay_holds_commands_back():
    env = PoseiBoTDepthEnv(actuation_delay=0.3)
    env.reset(seed=0)
    thrust = [env.step(np.array([0.5, 0.5]))[4]["thrust"][2] for _ in range(5)]
    assert thrust[:3] == [0.0, 0.0, 0.0] and thrust[3] > 0.0


def test_sensor_bias_and_pitch_bias_shift_the_observation():
    quiet = {"depth_noise_std": 0.0, "attitude_noise_std": 0.0, "depth_resolution": 0.0}
    env = PoseiBoTDepthEnv(
        sensor=quiet | {"depth_bias": 0.3, "pitch_bias": 0.05}, initial_angle_spread=0.0
    )
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.array([0.0, 0.0]))
    assert obs[0] == pytest.approx(env.sim_state.depth + 0.3, abs=1e-5)
    assert obs[2] == pytest.approx(env.sim_state.pitch + 0.05, abs=1e-6)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"sensor": {"depth_noise_std": -0.01}}, "depth_noise_std"),
        ({"sensor": {"attitude_noise_std": -1.0}}, "attitude_noise_std"),
        ({"actuation_delay": 61.0}, "actuation_delay"),
        ({"actuation_delay": 0.15}, "actuation_delay"),
        ({"actuation_delay": -0.1}, "actuation_delay"),
        ({"mismatch": {"added_mass": 0.0}}, "mismatch.added_mass"),
        ({"mismatch": {"mass": 1.1}}, "mismatch"),
        ({"randomize": {"damping": 1.0}}, "randomize.damping"),
        ({"current": {"velocity": [0.1, 0.2]}}, "current.velocity"),
        ({"current": {"gauss_markov_std": -0.1}}, "current.gauss_markov_std"),
        ({"current": {"speed": 1.0}}, "current"),
    ],
)
def test_bad_option_values_name_the_option(kwargs, name):
    with pytest.raises(ParameterError, match=name.replace(".", r"\.")):
        PoseiBoTDepthEnv(**kwargs)
