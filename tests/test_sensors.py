"""The depth sensor: geometry, saturation, quantisation, faults and the median fusion."""

import math

import numpy as np
import pytest

from rov_gym.errors import ParameterError
from rov_gym.sensors import DepthSensorArray, SensorParams, fuse_depth, sensor_depths

QUIET = {"depth_noise_std": 0.0, "depth_resolution": 0.0}


def test_pitch_shifts_the_four_readings_apart():
    pos = SensorParams().depth_positions
    level = sensor_depths(pos, 2.0, 0.0, 0.0)
    assert np.allclose(level, 2.2)
    pitched = sensor_depths(pos, 2.0, 0.0, math.radians(5))
    # nose up: the forward sensors (x > 0) rise, the aft ones sink
    assert pitched[0] < 2.2 < pitched[2]


def test_noise_free_level_estimate_is_exact():
    s = DepthSensorArray(SensorParams(**QUIET))
    assert s.read(1.234, 0.0, 0.0, [0.0] * 4) == pytest.approx(1.234)


def test_readings_saturate_at_calibrated_range():
    s = DepthSensorArray(SensorParams(**QUIET))
    s.read(4.95, 0.0, 0.0, [0.0] * 4)
    assert max(s.readings) == 5.0  # sensors sit 0.2 m below the CG: 5.15 m saturates
    assert s.read(-1.0, 0.0, 0.0, [0.0] * 4) == pytest.approx(-0.2)  # reads 0 above the surface


def test_quantisation_to_resolution():
    s = DepthSensorArray(SensorParams(depth_noise_std=0.0, depth_resolution=0.01))
    s.read(1.2345, 0.0, 0.0, [0.0] * 4)
    assert all(abs(r / 0.01 - round(r / 0.01)) < 1e-9 for r in s.readings)


def test_median_fusion_rejects_one_corrupt_sensor():
    assert fuse_depth([1.0, 1.02, 4.9, 0.98], [0.0] * 4) == pytest.approx(1.01)


def test_dropout_holds_the_last_reading():
    s = DepthSensorArray(SensorParams(dropout_rate=1.0, **QUIET))
    s.reset(1.0, 0.0, 0.0)
    assert s.read(3.0, 0.0, 0.0, [0.0] * 4, [0.0] * 8) == pytest.approx(1.0)


def test_corrupt_readings_are_uniform_over_range():
    s = DepthSensorArray(SensorParams(corrupt_rate=1.0, **QUIET))
    s.read(1.0, 0.0, 0.0, [0.0] * 4, [0.5, 0.5, 0.5, 0.5, 0.1, 0.3, 0.5, 0.9])
    np.testing.assert_allclose(s.readings, [0.5, 1.5, 2.5, 4.5])


def test_noise_level_of_estimate():
    s = DepthSensorArray(SensorParams(depth_noise_std=0.02, depth_resolution=0.0))
    rng = np.random.default_rng(1)
    est = [s.read(2.0, 0.0, 0.0, rng.standard_normal(4).tolist()) for _ in range(4000)]
    # mean of the two middle order statistics of four: std about 0.55 sigma
    assert 0.008 < np.std(est) < 0.014
    assert abs(np.mean(est) - 2.0) < 0.002


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"depth_noise_std": -0.1}, "depth_noise_std"),
        ({"dropout_rate": 1.5}, "dropout_rate"),
        ({"max_depth": 0.0}, "max_depth"),
        ({"depth_positions": [[0, 0, 0]]}, "depth_positions"),
    ],
)
def test_bad_sensor_parameter_names_itself(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        SensorParams(**kwargs)
