"""Physics of the plant: structure of the matrices and behaviour over time."""

import math

import numpy as np
import pytest
from conftest import rk4_period

from rov_gym import dynamics
from rov_gym.vehicle import VehicleParams

NOMINAL = VehicleParams()


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        s = rng.normal(size=12)
        s[3:5] = rng.uniform(-1.2, 1.2, 2)  # stay clear of the theta = 90 deg singularity
        yield s, rng.normal(size=6) * 20, rng.normal(size=3) * 0.3


def test_coriolis_does_no_work():
    for s, _, _ in random_states(50):
        nu = s[6:]
        for c in (
            dynamics.coriolis_matrix(NOMINAL, nu),
            dynamics.rigid_body_coriolis(NOMINAL, nu),
            dynamics.added_mass_coriolis(NOMINAL, nu),
        ):
            np.testing.assert_allclose(c, -c.T, atol=1e-12)
            assert abs(nu @ c @ nu) < 1e-10


def free_run(params, nu0, seconds, h=0.01):
    s = (0.0, 0.0, 2.0, 0.0, 0.0, 0.0, *nu0)
    energies = []
    for _ in range(int(round(seconds / h))):
        s, _ = rk4_period(params, h, 1, s)
        energies.append(dynamics.kinetic_energy(params, np.array(s[6:])))
    return s, np.array(energies)


def test_kinetic_energy_conserved_without_damping_restoring_and_thrust():
    params = NOMINAL.replace(
        linear_damping=(0,) * 6,
        quadratic_damping=(0,) * 6,
        buoyancy=NOMINAL.weight,
        center_of_buoyancy=(0, 0, 0),
    )
    nu0 = [0.3, -0.2, 0.1, 0.4, -0.3, 0.5]
    e0 = dynamics.kinetic_energy(params, np.array(nu0))
    _, e = free_run(params, nu0, 100.0)
    # RK4 at h = 0.01 s: the relative drift over 100 s stays below 1e-8
    assert np.max(np.abs(e - e0)) / e0 < 1e-8


def test_kinetic_energy_decays_with_damping():
    params = NOMINAL.replace(buoyancy=NOMINAL.weight, center_of_buoyancy=(0, 0, 0))
    nu0 = [0.3, -0.2, 0.1, 0.4, -0.3, 0.5]
    _, e = free_run(params, nu0, 20.0)
    assert np.all(np.diff(e) <= 1e-12)
    assert e[-1] < 0.1 * e[0]


def test_buoyant_vehicle_rises_at_analytic_terminal_velocity():
    p = NOMINAL
    s, _ = free_run(p, [0.0] * 6, 200.0, h=0.05)
    net = p.buoyancy - p.weight
    dl, dq = p.linear_damping[2], p.quadratic_damping[2]
    v = (-dl + math.sqrt(dl * dl + 4 * dq * net)) / (2 * dq)  # (dl + dq v) v = B - W
    assert s[8] < 0.0  # w < 0: rising
    assert s[8] == pytest.approx(-v, rel=1e-6)
    assert s[2] < 2.0 - 20.0  # it rose (the model has no surface)


def test_thrust_on_t3_alone_pitches_nose_up_and_pushes_down():
    # Table I: T3 sits aft (x = -0.4673 m) and pushes along +z_b, so M = +0.4673 T3 > 0.
    s = (0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    thrust = (0.0,) * 4
    command = (0.0, 0.0, 20.0, 0.0)
    for _ in range(10):
        s, thrust = rk4_period(NOMINAL, 0.1, 1, s, thrust, command)
    assert s[4] > math.radians(1.0)  # pitch up by over a degree in one second
    assert s[3] > 0.0  # y = +0.0373 m: a small positive roll moment too
    assert s[2] > 2.0  # and the vehicle is pushed down


def test_one_substep_is_accurate_against_fine_integration():
    """The default physics step (one RK4 step per 0.1 s) against 50 substeps, under thrust."""
    s1 = s2 = (0.0, 0.0, 1.0, 0.02, -0.03, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    t = (0.0,) * 4
    rng = np.random.default_rng(0)
    for _ in range(600):
        cmd = (0.0, 0.0, *(rng.uniform(-30, 30, 2).tolist()))
        s2, _ = rk4_period(NOMINAL, 0.1, 50, s2, t, cmd)
        s1, t = rk4_period(NOMINAL, 0.1, 1, s1, t, cmd)
    assert abs(s1[2] - s2[2]) < 1e-3  # depth (m)
    assert abs(s1[4] - s2[4]) < 1e-3  # pitch (rad)
