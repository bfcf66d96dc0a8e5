"""The LSPB reference."""

import numpy as np
import pytest

from rov_gym.errors import ParameterError
from rov_gym.trajectory import LSPB


def test_lspb_endpoints_continuity_and_cruise():
    traj = LSPB(start_depth=1.0, end_depth=3.0, start_time=2.0, duration=20.0, blend_time=5.0)
    t = np.linspace(0, 30, 30001)
    z, zd, zdd = traj(t)
    assert z[0] == 1.0 and z[-1] == pytest.approx(3.0)
    assert np.max(np.abs(np.diff(z))) < 1e-3  # continuous position
    assert np.max(np.abs(np.diff(zd))) < 1e-3  # continuous velocity
    assert zd.max() == pytest.approx(traj.cruise_velocity) == pytest.approx(2.0 / 15.0)
    np.testing.assert_allclose(np.gradient(z, t)[100:-100], zd[100:-100], atol=2e-3)
    assert set(np.round(np.unique(zdd), 9)) <= {0.0, round(2 / 15 / 5, 9), -round(2 / 15 / 5, 9)}


def test_lspb_rising_profile():
    z, zd, _ = LSPB(start_depth=3.0, end_depth=1.0)(np.array([0.0, 25.0, 100.0]))
    assert z[0] == 3.0 and z[2] == pytest.approx(1.0) and zd[1] < 0


@pytest.mark.parametrize("blend", [0.0, -1.0, 20.01])
def test_impossible_blend_is_a_clear_error(blend):
    with pytest.raises(ParameterError, match="blend_time"):
        LSPB(duration=40.0, blend_time=blend)


def test_a_vanishing_blend_is_refused_not_a_nan_reference():
    # found by tests/test_fuzz.py: blend_time = 5e-324 s was accepted, v / t_b overflowed
    # and the reference (and so the observation) was NaN from the first step
    from rov_gym.trajectory import MIN_BLEND

    with pytest.raises(ParameterError, match=r"blend_time .* must lie in \[1e-09"):
        LSPB(blend_time=5e-324)
    profile = LSPB(start_depth=0.0, end_depth=1e3, duration=2 * MIN_BLEND, blend_time=MIN_BLEND)
    z, zd, zdd = profile(np.linspace(0.0, 10.0, 101))
    assert np.all(np.isfinite(z)) and np.all(np.isfinite(zd)) and np.all(np.isfinite(zdd))


def test_dive_parameters_are_the_random_dive_fields_of_the_fixed_dive():
    from rov_gym.config import RANDOM_DIVE_KEYS

    p = LSPB(start_depth=1.0, end_depth=4.0, start_time=2.0, duration=30.0, blend_time=6.0)
    params = p.dive_parameters()
    assert tuple(params) == RANDOM_DIVE_KEYS
    assert params == {"start_depth": 1.0, "end_depth": 4.0, "start_time": 2.0,
                      "duration": 30.0, "blend_fraction": 0.4}  # fmt: skip
