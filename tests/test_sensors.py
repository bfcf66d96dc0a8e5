"""The depth sensor: geometry, saturation, quantisation, faults, the median fusion and attitude."""

import math

import numpy as np
import pytest

from rov_gym import kernel
from rov_gym.config import TaskConfig
from rov_gym.errors import ParameterError
from rov_gym.sensors import SensorParams, fused_depth_range, measurable_depth
from rov_gym.simulation import Simulation

QUIET = {"depth_noise_std": 0.0, "depth_resolution": 0.0, "attitude_noise_std": 0.0}


def read(sensor, z, phi=0.0, theta=0.0, noise=(0.0,) * 4, uniforms=None, memory=None):
    """The fused depth (m, float32 as observed) and the four raw readings for a pose,
    through the kernel's observation with the draws given."""
    sim = Simulation(TaskConfig.from_kwargs(sensor=sensor), 1)
    s = sim.sim[0]
    s[kernel.S_X + 2], s[kernel.S_X + 3], s[kernel.S_X + 4] = z, phi, theta
    if memory is not None:
        s[kernel.S_READINGS : kernel.S_READINGS + 4] = memory
    sim.k[0] = 1  # row 1 of the block: no new block is drawn
    sim.normals[0, 1, :4] = noise
    if uniforms is not None:
        sim.uniforms[0, 1] = uniforms
    kernel.observe(0, sim.sim, sim.k, sim.normals, sim.uniforms, sim.gens, sim.ref, sim.cfg,
                   sim.obs)  # fmt: skip
    return float(sim.obs[0, 0]), s[kernel.S_READINGS : kernel.S_READINGS + 4].copy()


def test_noise_free_level_estimate_is_exact():
    assert read(QUIET, 1.234)[0] == pytest.approx(1.234, abs=1e-6)


def test_pitch_shifts_the_four_readings_apart():
    _, level = read(QUIET, 2.0)
    assert np.allclose(level, 2.2)
    _, pitched = read(QUIET, 2.0, theta=math.radians(5))
    # nose up: the forward sensors (x > 0) rise, the aft ones sink
    assert pitched[0] < 2.2 < pitched[2]


def test_readings_saturate_at_calibrated_range():
    _, readings = read(QUIET, 4.95)
    assert readings.max() == 5.0  # sensors sit 0.2 m below the CG: 5.15 m saturates
    assert read(QUIET, -1.0)[0] == pytest.approx(-0.2, abs=1e-6)  # reads 0 above the surface


def test_quantisation_to_resolution():
    _, readings = read({**QUIET, "depth_resolution": 0.01}, 1.2345)
    assert np.allclose(readings / 0.01, np.round(readings / 0.01), atol=1e-9)


def test_median_fusion_rejects_one_corrupt_sensor():
    fused, _ = read(
        {**QUIET, "corrupt_rate": 0.5}, 1.0, uniforms=[0.9, 0.9, 0.7, 0.9, 0, 0, 0.98, 0]
    )
    # sensor 2 reads 4.9 m (uniform 0.98 of the range) and is rejected
    assert fused == pytest.approx(1.0, abs=1e-6)


def test_dropout_holds_the_last_reading():
    memory = [1.2, 1.2, 1.2, 1.2]
    fused, readings = read({**QUIET, "dropout_rate": 1.0}, 3.0, uniforms=[0.0] * 8, memory=memory)
    assert np.array_equal(readings, memory) and fused == pytest.approx(1.0, abs=1e-6)


def test_corrupt_readings_are_uniform_over_range():
    u = [0.5, 0.5, 0.5, 0.5, 0.1, 0.3, 0.5, 0.9]
    _, readings = read({**QUIET, "corrupt_rate": 1.0}, 1.0, uniforms=u)
    np.testing.assert_allclose(readings, [0.5, 1.5, 2.5, 4.5])


def test_noise_level_of_estimate():
    rng = np.random.default_rng(1)
    sensor = {"depth_noise_std": 0.02, "depth_resolution": 0.0}
    est = [read(sensor, 2.0, noise=rng.standard_normal(4))[0] for _ in range(2000)]
    # mean of the two middle order statistics of four: std about 0.55 sigma
    assert 0.008 < np.std(est) < 0.014
    assert abs(np.mean(est) - 2.0) < 0.002


@pytest.mark.parametrize("degrees, bias", [(10.0, -0.0030), (20.0, -0.0121)])
def test_paper_fusion_bias_at_attitude(degrees, bias):
    # removing the offsets as if level leaves z_i (cos(theta) cos(phi) - 1) (sensors.py)
    a = math.radians(degrees)
    for phi, theta in ((0.0, a), (a, 0.0)):
        fused, _ = read(QUIET, 2.0, phi=phi, theta=theta)
        assert fused - 2.0 == pytest.approx(0.2 * (math.cos(phi) * math.cos(theta) - 1), abs=2e-6)
        assert fused - 2.0 == pytest.approx(bias, abs=1e-4)
        compensated, _ = read({**QUIET, "attitude_compensation": True}, 2.0, phi=phi, theta=theta)
        assert compensated == pytest.approx(2.0, abs=1e-6)


def test_measurable_range_follows_the_sensors():
    p = SensorParams()
    assert measurable_depth(p) == pytest.approx(4.8)
    assert fused_depth_range(p) == pytest.approx((-0.2, 4.8))
    assert measurable_depth(SensorParams(max_depth=10.0)) == pytest.approx(9.8)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"depth_noise_std": -0.1}, "depth_noise_std"),
        ({"dropout_rate": 1.5}, "dropout_rate"),
        ({"max_depth": 0.0}, "max_depth"),
        ({"depth_positions": [[0, 0, 0]]}, "depth_positions"),
        ({"depth_noise_std": "0.1"}, "depth_noise_std"),
        ({"attitude_compensation": "yes"}, "attitude_compensation"),
    ],
)
def test_bad_sensor_parameter_names_itself(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        SensorParams(**kwargs)
