"""PoseiBoT-Depth-v0 as a Gymnasium environment."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import rov_gym
from rov_gym import TERMINATION_REASONS, ParameterError, PoseiBoTDepthEnv


def rollout(env, seed, steps=200, action_seed=0):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    out = [obs]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-0.1, 0.1, env.action_space.shape))
        out.append(np.concatenate([obs, [r], info["state"]]))
        if term or trunc:
            break
    return out


def test_gymnasium_check_env_passes_without_warnings():
    env = gym.make("PoseiBoT-Depth-v0").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


def test_sb3_check_env_passes_without_warnings():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(PoseiBoTDepthEnv(action_mode="all"), warn=True)


def test_same_seed_bit_identical_rollouts():
    a = rollout(PoseiBoTDepthEnv(sensor={"dropout_rate": 0.1, "corrupt_rate": 0.05}), 7)
    b = rollout(PoseiBoTDepthEnv(sensor={"dropout_rate": 0.1, "corrupt_rate": 0.05}), 7)
    c = rollout(PoseiBoTDepthEnv(sensor={"dropout_rate": 0.1, "corrupt_rate": 0.05}), 8)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[1], c[1])


def test_pickled_env_continues_identically():
    env = PoseiBoTDepthEnv()
    env.reset(seed=3)
    for _ in range(37):  # mid-way through a block of random draws
        env.step(np.array([0.05, 0.04]))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(100):
        a, b = env.step(np.array([0.03, -0.02])), clone.step(np.array([0.03, -0.02]))
        assert np.array_equal(a[0], b[0]) and a[1] == b[1]


def test_make_vec_works():
    envs = gym.make_vec("PoseiBoT-Depth-v0", num_envs=4)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (4, envs.single_observation_space.shape[0])
    obs, r, *_ = envs.step(np.zeros((4, 2), dtype=np.float32))
    assert r.shape == (4,) and len(set(obs[:, 0].tolist())) == 4  # seeded differently


def test_observation_layout_and_preview():
    env = PoseiBoTDepthEnv(preview_steps=5)
    obs, info = env.reset(seed=0)
    assert obs.shape == (10 + 2 + 6,)
    np.testing.assert_allclose(obs[12:], env.reference[:6], rtol=1e-6)
    obs, *_ = env.step(np.array([0.5, -0.25]))
    np.testing.assert_allclose(obs[10:12], [0.5, -0.25])
    np.testing.assert_allclose(obs[12:], env.reference[1:7], rtol=1e-6)
    assert abs(obs[0] - env.unwrapped.sim_state.depth) < 0.1  # depth estimate near the true depth


def test_reward_formula_matches_info():
    env = PoseiBoTDepthEnv()
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.array([0.1, 0.1]))
    e = info["depth"] - info["depth_ref"]
    expected = -(
        100 * e**2 + 0.04 * np.degrees(info["pitch"]) ** 2 + 0.01 * np.sum(info["thrust"] ** 2)
    )
    assert r == pytest.approx(expected, rel=1e-12)


def test_truncates_at_episode_end():
    env = PoseiBoTDepthEnv(episode_duration=2.0)
    env.reset(seed=0)
    flags = [env.step(np.array([0.02, 0.02]))[2:4] for _ in range(20)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])


def test_stepping_past_the_episode_end_asks_for_reset():
    env = PoseiBoTDepthEnv(episode_duration=0.3)
    env.reset(seed=0)
    assert [env.step(np.zeros(2))[3] for _ in range(3)] == [False, False, True]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    assert not env.step(np.zeros(2))[3]


def test_terminates_on_surfacing_with_reason_and_penalty():
    env = PoseiBoTDepthEnv()
    env.reset(seed=0)
    steps = 0
    term = False
    while not term and steps < 600:
        _, r, term, _, info = env.step(np.array([-1.0, -1.0]))  # full thrust upward
        steps += 1
    assert term and TERMINATION_REASONS[info["termination_reason"]] == "surfaced"
    assert r < -100.0 * (env.n_steps - steps)


@pytest.mark.parametrize("action", [[0.1], [0.1, 0.2, 0.3], [[0.1, 0.2]]])
def test_wrong_action_shape_is_value_error(action):
    env = PoseiBoTDepthEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step(np.array(action))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_is_value_error(bad):
    env = PoseiBoTDepthEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, bad]))


def test_out_of_range_action_is_clipped_and_reported():
    env = PoseiBoTDepthEnv()
    env.reset(seed=0)
    obs, _, _, _, info = env.step(np.array([3.0, -0.5]))
    assert info["action_clipped"] and obs[10] == 1.0
    assert not env.step(np.array([0.5, -0.5]))[4]["action_clipped"]


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"control_period": 0.0}, "control_period"),
        ({"substeps": 0}, "substeps"),
        ({"action_mode": "horizontal"}, "action_mode"),
        ({"vehicle": {"mass": -3.0}}, "mass"),
        ({"trajectory": {"blend_time": 30.0}}, "blend_time"),
        ({"trajectory": {"end_depth": 6.0}}, "end_depth"),
        ({"preview_steps": -1}, "preview_steps"),
    ],
)
def test_invalid_parameters_raise_at_construction(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        gym.make("PoseiBoT-Depth-v0", **kwargs)


def test_all_four_thrusters_mode():
    env = PoseiBoTDepthEnv(action_mode="all")
    env.reset(seed=0)
    for _ in range(20):
        _, _, _, _, info = env.step(np.array([1.0, 1.0, 0.0, 0.0]))
    assert info["state"][6] > 0.1  # T1 and T2 drive the vehicle forward
    assert info["thrust"][0] > 50.0


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), faults=st.booleans())
def test_random_actions_never_produce_non_finite_values(seed, faults):
    sensor = {"dropout_rate": 0.2, "corrupt_rate": 0.1} if faults else None
    env = PoseiBoTDepthEnv(sensor=sensor, action_mode="all")
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    for _ in range(3_000):  # 10 examples: 30,000 steps, some 280 episodes in all
        obs, r, term, trunc, _ = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        assert env.observation_space.contains(obs)
        if term or trunc:
            obs, _ = env.reset()


def test_registered_on_import():
    assert rov_gym.ENV_ID in gym.registry


# ------------------------------------------------ refusals (issue 27's reproducers)
def _one_line_refusal(call) -> str:
    """``call()`` must raise a one-line ParameterError; its message."""
    with pytest.raises(ParameterError) as exc:
        call()
    message = str(exc.value)
    assert message and "\n" not in message
    return message


def test_an_unknown_scenario_is_a_parameter_error_and_still_a_key_error():
    from rov_gym.scenarios import UnknownScenarioError

    with pytest.raises(ParameterError, match="unknown scenario 'bogus'; known scenarios"):
        gym.make("PoseiBoT-Depth-v0", scenario="bogus")
    assert issubclass(UnknownScenarioError, KeyError) and issubclass(
        UnknownScenarioError, ValueError
    )
    try:
        rov_gym.scenarios.get_scenario("bogus")
    except KeyError as e:  # code that catches KeyError still does
        assert str(e).startswith("unknown scenario 'bogus'")  # printed unquoted


@pytest.mark.parametrize(
    "kwargs, needle, inside",
    [
        # 4 of 10 resets used to fail with "thrust_gain must lie in (0.0, 10.0], got 14.49"
        ({"vehicle": {"thrust_gain": 9.0}, "randomize": {"thrust_gain": 0.5}},
         "randomize.thrust_gain = 0.5", {"thrust_gain": 0.11}),
        ({"mismatch": {"thrust_gain": 8.0}, "randomize": {"thrust_gain": 0.3}},
         "randomize.thrust_gain = 0.3 (times mismatch 8.0)", {"thrust_gain": 0.25}),
        ({"vehicle": {"linear_damping": [9e7] * 6}, "randomize": {"damping": 0.5}},
         "randomize.damping = 0.5", {"damping": 0.11}),
    ],
)  # fmt: skip
def test_randomization_is_checked_at_its_extremes_when_the_env_is_built(kwargs, needle, inside):
    message = _one_line_refusal(lambda: PoseiBoTDepthEnv(**kwargs))
    assert needle in message and "at the high end of its range" in message
    env = PoseiBoTDepthEnv(**{**kwargs, "randomize": inside})  # just inside: every reset works
    for seed in range(20):
        env.reset(seed=seed)


def test_the_water_density_is_no_longer_a_silent_parameter():
    # vehicle={"rho": ...} was validated, then never used: it is refused by name now
    message = _one_line_refusal(lambda: PoseiBoTDepthEnv(vehicle={"rho": 1025.0}))
    assert "unknown keys ['rho']" in message


@pytest.mark.parametrize("seed", [-1, 1.5, "abc", True, 2**63, np.float64(3.0)])
def test_bad_reset_seeds_are_parameter_errors(seed):
    env = gym.make("PoseiBoT-Depth-v0")
    assert "reset(seed=...)" in _one_line_refusal(lambda: env.reset(seed=seed))
    env.reset(seed=np.int64(3))  # numpy integers are integers


@pytest.mark.parametrize("options", [5, "trajectory", [1], {"bogus": 1}])
def test_bad_reset_options_are_parameter_errors(options):
    env = gym.make("PoseiBoT-Depth-v0")
    assert "reset(options=...)" in _one_line_refusal(lambda: env.reset(options=options))


@pytest.mark.parametrize(
    "action", [[0.1 + 1j, 0.0], ["a", "b"], [[0.1], [0.1, 0.2]], [True, False], [0.0, 0.0, 0.0],
               None, {"a": 1}],
)  # fmt: skip
def test_actions_must_be_real_numbers_of_the_action_shape(action):
    env = gym.make("PoseiBoT-Depth-v0")
    env.reset(seed=0)
    before = env.unwrapped.sim_state.state.copy()
    message = _one_line_refusal(lambda: env.step(action))
    assert "action must be real numbers of shape (2,)" in message
    np.testing.assert_array_equal(env.unwrapped.sim_state.state, before)  # nothing moved


def test_unknown_env_kwargs_are_refused_naming_the_allowed_ones():
    message = _one_line_refusal(lambda: PoseiBoTDepthEnv(preview_step=3))
    assert "unknown keys ['preview_step']" in message and "'preview_steps'" in message
    import inspect

    # the env's signature is the one declaration, TaskConfig.from_kwargs's
    from rov_gym.config import ENV_KWARGS

    params = inspect.signature(PoseiBoTDepthEnv).parameters
    assert list(params) == [*ENV_KWARGS, "render_mode"]
