"""The compiled kernel against the matrix-form specification, and its random draws against numpy."""

import math

import numpy as np
import pytest

from rov_gym import dynamics, kernel
from rov_gym.vehicle import VehicleParams, perturb

NOMINAL = VehicleParams()
PLANTS = {
    "nominal": NOMINAL,
    "offset centre of buoyancy": NOMINAL.replace(center_of_buoyancy=(0.01, -0.004, -0.02)),
    "mismatch": perturb(
        NOMINAL,
        {
            "added_mass": 1.3,
            "damping": 0.7,
            "buoyancy": 1.01,
            "center_of_buoyancy": 1.5,
            "thrust_gain": 0.8,
        },
    ),  # fmt: skip
    "no damping": NOMINAL.replace(linear_damping=(0.0,) * 6, quadratic_damping=(0.0,) * 6),
}


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        s = rng.normal(size=12)
        s[3:5] = rng.uniform(-1.2, 1.2, 2)  # clear of the theta = 90 deg singularity
        yield s, rng.normal(size=6) * 20, rng.normal(size=3) * 0.3


def kernel_derivative(params, s, tau, current):
    c = kernel.plant_vector(params)
    return np.array(kernel.derivative(c, *s[3:], *tau, *current))


@pytest.mark.parametrize("plant", sorted(PLANTS))
@pytest.mark.parametrize("with_current", [False, True])
def test_derivative_equals_the_matrix_form(plant, with_current):
    params = PLANTS[plant]
    for s, tau, cur in random_states(60):
        current = cur if with_current else np.zeros(3)
        expected = dynamics.state_derivative(params, s, tau, current if with_current else None)
        got = kernel_derivative(params, s, tau, current)
        np.testing.assert_allclose(got, expected, rtol=1e-11, atol=1e-11 * np.abs(expected).max())


def relative_form_derivative(params, s, tau, current):
    """An independent implementation of the current's full form (Fossen 2011, sec. 10.3).

    For a current constant in the earth frame, ``M_RB nu_dot + C_RB(nu) nu`` equals
    ``M_RB nu_r_dot + C_RB'(nu_r) nu_r`` with the parameterization of ``C_RB`` that does
    not depend on the linear velocity, ``C_RB'(nu) = [[m S(nu_2), 0], [0, -S(I nu_2)]]``
    (origin at the CG). The equations of motion are then written in ``nu_r`` alone:
    ``M nu_r_dot + C_RB'(nu_r) nu_r + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau``, and
    ``nu_dot = nu_r_dot + nu_c_dot`` with ``nu_c_dot = [-omega x nu_c1; 0]``.
    """
    eta, nu = s[:6], s[6:]
    r = dynamics.rotation_matrix(*eta[3:6])
    nu_c = np.concatenate([r.T @ current, np.zeros(3)])
    nu_r = nu - nu_c
    c_rb = np.zeros((6, 6))
    c_rb[:3, :3] = params.mass * dynamics.skew(nu_r[3:])
    c_rb[3:, 3:] = -dynamics.skew(np.asarray(params.inertia) @ nu_r[3:])
    rhs = (
        tau
        - c_rb @ nu_r
        - dynamics.added_mass_coriolis(params, nu_r) @ nu_r
        - dynamics.damping_matrix(params, nu_r) @ nu_r
        - dynamics.restoring_forces(params, eta)
    )
    nu_r_dot = np.linalg.solve(params.mass_matrix, rhs)
    nu_c_dot = np.concatenate([-np.cross(nu[3:], nu_c[:3]), np.zeros(3)])
    return np.concatenate([dynamics.kinematics(eta) @ nu, nu_r_dot + nu_c_dot])


@pytest.mark.parametrize("plant", sorted(PLANTS))
def test_current_form_equals_an_independent_relative_velocity_form(plant):
    params = PLANTS[plant]
    for s, tau, cur in random_states(60, seed=1):
        expected = relative_form_derivative(params, s, tau, cur)
        got = kernel_derivative(params, s, tau, cur)
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())
        spec = dynamics.state_derivative(params, s, tau, cur)
        np.testing.assert_allclose(spec, expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())


def test_the_added_mass_current_term_is_not_negligible():
    # M_A nu_c_dot: what the model before the full form dropped (tens of newtons here)
    worst = 0.0
    for s, _, cur in random_states(200, seed=2):
        nu_c_dot = dynamics.current_acceleration_body(s[:6], s[6:], cur)
        worst = max(worst, float(np.abs(NOMINAL.added_mass_matrix @ nu_c_dot).max()))
    assert 5.0 < worst < 200.0


def test_still_water_is_exactly_no_current():
    c = kernel.plant_vector(NOMINAL)
    for s, tau, _ in random_states(20, seed=3):
        a = kernel.derivative(c, *s[3:], *tau, 0.0, 0.0, 0.0)
        # a vanishing current takes the other branch: the same numbers to the last bit
        b = kernel.derivative(c, *s[3:], *tau, 1e-300, 0.0, 0.0)
        assert np.allclose(a, b, rtol=0, atol=1e-290)


def test_rk4_step_is_the_classical_update_of_four_stage_derivatives():
    from conftest import rk4_period

    params = PLANTS["offset centre of buoyancy"]
    c = kernel.plant_vector(params)
    rng = np.random.default_rng(3)
    h = 0.05
    e = [math.exp(-t / params.thruster_time_constant) for t in (0.0, 0.5 * h, h)]
    for cur in ((0.0, 0.0, 0.0), (0.1, -0.2, 0.05)):
        s = tuple(rng.normal(size=12) * 0.3)
        thrust0 = np.zeros(4)
        command = np.zeros(4)
        thrust0[2:], command[2:] = rng.normal(size=2) * 30, rng.normal(size=2) * 30
        gl = c[kernel.P_GL : kernel.P_GL + 24].reshape(6, 4)
        tc, dt = gl @ command, gl @ (thrust0 - command)

        def f(x, ei, cur=cur, tc=tc, dt=dt):
            tau = tc + ei * dt
            return np.array(kernel.derivative(c, *x[3:], *tau, *cur))

        x = np.array(s)
        k1 = f(x, e[0])
        k2 = f(x + 0.5 * h * k1, e[1])
        k3 = f(x + 0.5 * h * k2, e[1])
        k4 = f(x + h * k3, e[2])
        expected = x + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
        got, _ = rk4_period(params, h, 1, s, thrust0, command, cur)
        np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-15)


def test_thruster_lag_is_exact_first_order():
    from conftest import rk4_period

    _, t = rk4_period(NOMINAL, 0.1, 1, (0.0, 0.0, 1.0) + (0.0,) * 9, command=(0, 0, 10, -10))
    e = math.exp(-0.1 / NOMINAL.thruster_time_constant)
    assert t[2] == pytest.approx(10.0 * (1 - e)) and t[3] == pytest.approx(-10.0 * (1 - e))


@pytest.mark.parametrize("seed", [0, 1, 12345, 2**40])
def test_draws_are_numpys_to_the_bit(seed):
    ours, theirs = np.random.default_rng(seed), np.random.default_rng(seed)
    g = kernel.generator_row(ours)
    for shape in ((64, 13), (64, 16), (7, 3)):
        normals, uniforms = np.zeros(shape), np.zeros((shape[0], 8))
        kernel.draw_block(g, normals, uniforms, True)
        assert np.array_equal(normals, theirs.standard_normal(shape))
        assert np.array_equal(uniforms, theirs.random((shape[0], 8)))
    # the generator moved on exactly as numpy's would have
    assert ours.random() == theirs.random()
    assert np.array_equal(ours.standard_normal(1000), theirs.standard_normal(1000))


def test_draws_cover_the_ziggurat_tail():
    # about 1 draw in 400 takes the wedge or tail branches: a long block exercises them
    ours, theirs = np.random.default_rng(99), np.random.default_rng(99)
    normals = np.zeros((4000, 13))
    kernel.draw_block(kernel.generator_row(ours), normals, np.zeros((1, 8)), False)
    assert np.array_equal(normals, theirs.standard_normal((4000, 13)))
    assert np.abs(normals).max() > 3.65  # beyond the ziggurat's base, r = 3.654


def test_sensor_fusion_is_the_median_of_four():
    assert kernel.median_of_four(1.0, 1.02, 4.9, 0.98) == pytest.approx(1.01)
    assert kernel.median_of_four(4.0, 3.0, 2.0, 1.0) == pytest.approx(2.5)
    assert kernel.quantise(1.2345, 0.01, 5.0) == pytest.approx(1.23)
    assert kernel.quantise(-0.3, 0.01, 5.0) == 0.0 and kernel.quantise(7.0, 0.0, 5.0) == 5.0


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"current": {"velocity": [0.1, 0.0, 0.05], "gauss_markov_std": 0.05}},
        {"actuation_delay": 0.2, "sensor": {"dropout_rate": 0.1, "corrupt_rate": 0.05}},
    ],
)
def test_kernel_reset_equals_the_python_reset(kwargs, monkeypatch):
    # the kernel's own reset (fresh_reset) draws and writes what Simulation.reset's
    # general path does: the same state, observation and generator state, bit for bit
    from rov_gym.config import TaskConfig
    from rov_gym.simulation import Simulation

    config = TaskConfig.from_kwargs(**kwargs)
    runs = []
    for fast in (True, False):
        sim = Simulation(config, 3)
        rngs = [np.random.default_rng(10 + i) for i in range(3)]
        sim.reset(np.arange(3), rngs)  # first reset: new generators, the general path
        actions = np.full((3, config.n_act), 0.3)
        for _ in range(70):  # past a draw block, then start again
            sim.step(actions)
        if not fast:
            monkeypatch.setattr(Simulation, "fresh_resets_ok", lambda self, idx, rngs=None: False)
        assert sim.fresh_resets_ok(np.arange(3), rngs) is fast
        sim.reset(np.array([0, 2]), [rngs[0], rngs[2]])
        monkeypatch.undo()
        runs.append((sim.sim.copy(), sim.obs.copy(), sim.k.copy(), [r.random() for r in rngs]))
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a, b)
    assert runs[0][2].tolist() == [0, 70, 0]


def test_randomized_or_given_dives_take_the_python_reset():
    from rov_gym.config import TaskConfig
    from rov_gym.simulation import Simulation

    rngs = [np.random.default_rng(0)]
    for kwargs in ({"randomize": {"added_mass": 0.2}}, {"random_dive": {}}):
        sim = Simulation(TaskConfig.from_kwargs(**kwargs), 1)
        sim.reset(np.arange(1), rngs)
        assert not sim.fresh_resets_ok(np.arange(1), rngs)
    sim = Simulation(TaskConfig.from_kwargs(), 1)
    assert not sim.fresh_resets_ok(np.arange(1), rngs)  # no generator yet
    sim.reset(np.arange(1), rngs)
    assert sim.fresh_resets_ok(np.arange(1), rngs)
    assert not sim.fresh_resets_ok(np.arange(1), [np.random.default_rng(0)])  # another one
