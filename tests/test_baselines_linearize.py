"""The model linearizer: the appendix's B_r, the sign of its A_r, ZOH discretization, trim."""

from __future__ import annotations

import numpy as np
import pytest

from rov_gym.baselines.linearize import (
    depth_pitch_model,
    discretize,
    heave_allocation,
    jacobians,
    operating_point,
    paper_model,
    pitch_allocation,
    trim_thrust,
    with_thruster_lag,
)
from rov_gym.dynamics import state_derivative
from rov_gym.vehicle import DEFAULT_VEHICLE

#: The appendix's printed matrices.
APPENDIX_B_R = np.array([[0.0088, 0.0], [0.0, 0.0073], [0.0, 0.0], [0.0, 0.0]])
APPENDIX_A_R = np.array(
    [[0.0088, 0, 0, 0], [0, 0.0073, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0]], dtype=float
)


def test_paper_simplifications_reproduce_appendix_b_r() -> None:
    a, b = paper_model(DEFAULT_VEHICLE)
    np.testing.assert_allclose(np.round(b, 4), APPENDIX_B_R, atol=1e-12)
    np.testing.assert_allclose(b[:2, :2], np.diag([1 / 113.0572, 1 / 136.5692]), rtol=1e-4)
    # damping neglected: the velocity block is zero and J_r = I
    np.testing.assert_allclose(a[:2], 0.0, atol=1e-8)
    np.testing.assert_allclose(a[2:, :2], np.eye(2), atol=1e-8)


def test_appendix_a_r_sign_is_negative_damping() -> None:
    """The printed +0.0088, +0.0073 are -M_r^-1 D_r with D_r = -I; real damping gives < 0."""
    _, b = paper_model(DEFAULT_VEHICLE)
    minv = b[:2, :2]
    np.testing.assert_allclose(np.round(-minv @ (-np.eye(2)), 4), APPENDIX_A_R[:2, :2], atol=1e-12)
    a_damped, _ = paper_model(DEFAULT_VEHICLE, w0=0.1, damping=True)
    assert np.all(np.diag(a_damped)[:2] < 0.0)  # dissipative: the opposite sign of the print
    assert np.all(np.linalg.eigvals(a_damped).real <= 1e-9)


def test_jacobian_matches_model_and_does_not_depend_on_the_trajectory_rate() -> None:
    a0, b0 = depth_pitch_model(DEFAULT_VEHICLE, w0=0.0)
    a1, b1 = depth_pitch_model(DEFAULT_VEHICLE, w0=0.1)  # cruise rate of the LSPB
    np.testing.assert_allclose(a0, a1, atol=1e-7)
    np.testing.assert_allclose(b0, b1, atol=1e-9)
    # a first-order check of the Jacobian itself: f(s0 + d) - f(s0) ~ A d
    s0, tau0 = operating_point(DEFAULT_VEHICLE, 0.05)
    a, b = jacobians(DEFAULT_VEHICLE, s0, tau0, damping=True)
    d = np.zeros(12)
    d[[4, 8, 10]] = (1e-4, 2e-4, -1e-4)
    lhs = state_derivative(DEFAULT_VEHICLE, s0 + d, tau0) - state_derivative(
        DEFAULT_VEHICLE, s0, tau0
    )
    np.testing.assert_allclose(lhs, a @ d, rtol=1e-3, atol=1e-7)  # 2nd-order terms ~ |d|^2
    # pitch restoring stiffness W * BG / (I_y - M_qdot), about 2 rad^2/s^2
    assert a0[3, 1] == pytest.approx(
        -DEFAULT_VEHICLE.buoyancy * 0.02 / (8.122 - DEFAULT_VEHICLE.added_mass[4]), rel=1e-4
    )


def test_trim_holds_the_vehicle_and_allocations_decouple() -> None:
    t0 = trim_thrust(DEFAULT_VEHICLE)
    state = np.zeros(12)
    state[2] = 2.0
    sdot = state_derivative(DEFAULT_VEHICLE, state, DEFAULT_VEHICLE.thrust_map @ t0)
    # no heave acceleration; the pitch acceleration left comes from the tiny roll moment of
    # T3, T4 (L[3]) through the products of inertia of I_G
    np.testing.assert_allclose(sdot[[8, 10]], 0.0, atol=1e-6)
    assert t0[2] + t0[3] == pytest.approx(DEFAULT_VEHICLE.buoyancy - DEFAULT_VEHICLE.weight)
    lmap = DEFAULT_VEHICLE.thrust_map[:, 2:]
    np.testing.assert_allclose(
        lmap[[2, 4]] @ heave_allocation(DEFAULT_VEHICLE), [1.0, 0.0], atol=1e-12
    )
    np.testing.assert_allclose(
        lmap[[2, 4]] @ pitch_allocation(DEFAULT_VEHICLE), [0.0, 1.0], atol=1e-12
    )


def test_zoh_discretization_of_double_integrator_with_lag() -> None:
    dt = 0.1
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [2.0]])
    ad, bd = discretize(a, b, dt)
    np.testing.assert_allclose(ad, [[1.0, dt], [0.0, 1.0]], atol=1e-14)
    np.testing.assert_allclose(bd, [[dt * dt], [2 * dt]], atol=1e-14)
    # with a first-order lag: the lag state decays by exp(-dt / tc) per step
    al, bl = with_thruster_lag(a, b, 0.1)
    adl, bdl = discretize(al, bl, dt)
    assert adl[2, 2] == pytest.approx(np.exp(-1.0))
    assert bdl[2, 0] == pytest.approx(1 - np.exp(-1.0))
    with pytest.raises(ValueError, match="dt must be > 0"):
        discretize(a, b, 0.0)
