"""The plant's parameters reproduce the paper's figures."""

import numpy as np
import pytest

from rov_gym.added_mass import PAPER_M_R, Spheroid, fit_spheroid, spheroid_added_mass
from rov_gym.errors import ParameterError
from rov_gym.vehicle import PAPER_INERTIA, PAPER_L, VehicleParams


def test_thrust_map_built_from_table_i_equals_appendix():
    # L's columns are [d_i; r_i x d_i]; the appendix prints four decimals.
    np.testing.assert_allclose(VehicleParams().thrust_map, np.array(PAPER_L), atol=1e-12)


def test_added_mass_reproduces_appendix_m_r():
    p = VehicleParams()
    m = p.mass_matrix
    np.testing.assert_allclose([m[0, 0], m[2, 2]], PAPER_M_R, rtol=1e-9)
    # the remaining terms come from the same spheroid: Y_vdot = Z_wdot, K_pdot = 0, M_qdot = N_rdot < 0
    xu, yv, zw, kp, mq, nr = p.added_mass
    assert yv == pytest.approx(zw) and kp == 0.0 and mq == pytest.approx(nr) and mq < 0.0


def test_spheroid_fit_is_consistent():
    s = fit_spheroid()
    assert s.a > s.b > 0
    assert 85.0 < s.displaced_mass < 86.0  # slightly buoyant, as the reading notes derive
    again = spheroid_added_mass(Spheroid(s.a, s.b, s.rho))
    assert again[0] == pytest.approx(85.0 - PAPER_M_R[0], rel=1e-9)


def test_mass_matrix_symmetric_positive_definite():
    m = VehicleParams().mass_matrix
    np.testing.assert_allclose(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0
    np.testing.assert_allclose(m[3:, 3:] - m[3:, 3:].T, 0)
    assert m[3, 5] == PAPER_INERTIA[0][2]  # products of inertia carried over


def test_default_vehicle_is_slightly_buoyant_with_cb_above_cg():
    p = VehicleParams()
    assert 0.0 < p.buoyancy - p.weight < 10.0
    assert p.center_of_buoyancy[2] < 0.0  # z_b points down


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"mass": -1.0}, "mass"),
        ({"thrust_limit": 0.0}, "thrust_limit"),
        ({"buoyancy": -5.0}, "buoyancy"),
        ({"added_mass": (1, 0, 0, 0, 0, 0)}, "added_mass"),
        ({"linear_damping": (-1, 0, 0, 0, 0, 0)}, "linear_damping"),
        ({"inertia": ((1, 0, 0), (0, -1, 0), (0, 0, 1))}, "inertia"),
        ({"thruster_positions": ((0, 0, 0),)}, "thruster_positions"),
    ],
)
def test_bad_parameter_names_itself(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        VehicleParams(**kwargs)


def test_unknown_vehicle_key_is_type_error():
    with pytest.raises(TypeError, match="vehicle has unknown keys"):
        VehicleParams.from_mapping({"mas": 80.0})
