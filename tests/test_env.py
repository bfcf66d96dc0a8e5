"""PoseiBoT-Depth-v0 as a Gymnasium environment."""

import math
import pickle
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from child_limits import child_json, limited_python
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import rov_gym
from rov_gym import TERMINATION_REASONS, ParameterError, PoseiBoTDepthEnv
from rov_gym.cli_args import EXIT_USAGE
from rov_gym.errors import ResetNeeded

ENV_ID = "PoseiBoT-Depth-v0"
PD_ARGS = ["--agents", "pd", "--scenarios", "paper", "--no-progress"]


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


# ---------------------------- bad scenarios, seeds, options, actions and kwargs refused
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
    assert list(params) == [*ENV_KWARGS, "render_mode", "frameskip"]


# ------------------ memory-heavy and non-finite values, deep references, ended episodes
# ===================================================================== env arguments
# memory-heavy values, each with the range its message must give
ENV_CASES = {
    "substeps=10**9": ("make", {"substeps": 10**9}, "substeps must lie in [1, 1000]"),
    "episode_duration=1e9": (
        "make", {"episode_duration": 1e9}, "episode_duration must lie in [0.1, 10000000.0] s"
    ),
    "episode_duration/control_period=1e9 steps": (
        "make", {"episode_duration": 1e6, "control_period": 1e-3}, "at most 1000000 steps"
    ),
    "control_period=1e-9": (
        "make", {"control_period": 1e-9}, "control_period must lie in [0.001, 10.0] s"
    ),
    "preview_steps=10**9": ("make", {"preview_steps": 10**9}, "preview_steps must lie in [0, 1000]"),
    "actuation_delay=1e5 periods": (
        "make", {"episode_duration": 1e5, "actuation_delay": 1e4}, "at most 1000 control periods"
    ),
    "num_envs=10**9": ("vector", {"num_envs": 10**9}, "num_envs must lie in [1, 1000000]"),
    "num_envs=10**6 under 2 GiB": (
        "vector", {"num_envs": 10**6}, "num_envs = 1000000 needs about"
    ),
    "num_envs=2000 with a drawn dive of 10**6 steps": (
        "vector",
        {"num_envs": 2000, "episode_duration": 1e5, "random_dive": {"end_depth": [1.0, 3.0]}},
        "num_envs = 2000 needs about",
    ),
    "max_episode_steps=10**12": (
        "vector", {"num_envs": 1, "max_episode_steps": 10**12},
        "max_episode_steps must lie in [1, 1000000]",
    ),
    "rov-leaderboard --episodes 10**9": (
        "leaderboard", ["--episodes", str(10**9), *PD_ARGS], "--episodes must be an integer in [1, 100000]"
    ),
    "rov-leaderboard --seeds 0-99999 --traces": (
        "leaderboard", ["--seeds", "0-99999", "--traces", "--out", "board", *PD_ARGS],
        "the number of seeds = 100000 needs about",
    ),
    "rov-reproduce --episodes 10**6": (
        "reproduce", ["--episodes", str(10**6)], "--episodes must be an integer in [1, 1000]"
    ),
}  # fmt: skip

ENV_CHILD = """
import contextlib, importlib.util, io, json, sys
out = {"imported_first": "rov_gym" in sys.modules}
import gymnasium as gym
env = gym.make("rov_gym:PoseiBoT-Depth-v0")  # no `import rov_gym` before
obs, _ = env.reset(seed=0)
out["make"] = [type(env.unwrapped).__name__, list(obs.shape), env.unwrapped.n_steps]
names = ("train", "eval", "baselines", "rov_gym.train", "rov_gym.eval", "rov_gym.baselines")
out["found"] = {n: importlib.util.find_spec(n) is not None for n in names}
from rov_gym.errors import ParameterError
from rov_gym.vector import PoseiBoTDepthVectorEnv

def attempt(kind, args):
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            if kind == "make":
                gym.make("PoseiBoT-Depth-v0", **args)
            elif kind == "vector":
                PoseiBoTDepthVectorEnv(**args)
            elif kind == "leaderboard":
                from rov_gym.eval.cli import main
                return ["exit", main(args), err.getvalue()]
            elif kind == "reproduce":
                from rov_gym.baselines.reproduce import main
                return ["exit", main(args), err.getvalue()]
    except ParameterError as e:
        return ["ParameterError", 2, str(e)]
    except BaseException as e:
        return [type(e).__name__, None, str(e)[:500]]
    return ["accepted", None, ""]

out["cases"] = {name: attempt(kind, args) for name, (kind, args) in CASES.items()}
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def env_child(tmp_path_factory) -> dict:
    """One child under RLIMIT_AS, in a folder outside the checkout: gym.make without
    importing rov_gym first, which names are importable, and every case of ENV_CASES."""
    cases = {name: (kind, args) for name, (kind, args, _) in ENV_CASES.items()}
    code = f"CASES = {cases!r}\n" + ENV_CHILD
    return child_json(limited_python(code, tmp_path_factory.mktemp("env-child")))


@pytest.mark.parametrize("case", list(ENV_CASES))
def test_memory_heavy_values_are_refused_with_their_range(env_child, case):
    # old: substeps=10**9 ate 24 GB, episode_duration=1e9 or control_period=1e-9 tried to
    # allocate 74-447 GiB; the batched env's num_envs and the counts had no memory check
    kind, value, message = env_child["cases"][case]
    needle = ENV_CASES[case][2]
    assert kind in ("ParameterError", "exit") and value == EXIT_USAGE, (kind, message)
    assert needle in message
    if "needs about" in needle:  # the memory estimate, and the largest value that fits here
        assert "GiB" in message or "TiB" in message
        assert re.search(r"must lie in \[1, \d+\] or so", message), message


def test_gym_make_with_the_module_prefix_needs_no_import(env_child):
    # gym.make("rov_gym:PoseiBoT-Depth-v0") imports the package itself
    assert env_child["imported_first"] is False
    assert env_child["make"] == ["PoseiBoTDepthEnv", [33], 600]


def test_the_distribution_installs_no_top_level_train_eval_or_baselines(env_child):
    # old: the package installed top-level modules train, eval and baselines
    found = env_child["found"]
    assert not any(found[n] for n in ("train", "eval", "baselines")), found
    assert all(found[f"rov_gym.{n}"] for n in ("train", "eval", "baselines")), found


def test_an_infinite_episode_duration_is_a_parameter_error():
    # old: episode_duration=inf gave an OverflowError
    with pytest.raises(ParameterError, match=r"episode_duration must lie in \[0.1, 10000000.0\] s"):
        gym.make(ENV_ID, episode_duration=math.inf)


def test_an_infinite_weight_is_refused_and_the_largest_keep_rewards_finite():
    # old: thrust_weight=inf gave NaN rewards
    for name in ("depth_weight", "pitch_weight", "thrust_weight"):
        with pytest.raises(ParameterError, match=rf"{name} must lie in \[0.0, 1000000.0\]"):
            gym.make(ENV_ID, **{name: math.inf})
        with pytest.raises(ParameterError, match=name):
            gym.make(ENV_ID, **{name: math.nan})
    env = gym.make(ENV_ID, depth_weight=1e6, pitch_weight=1e6, thrust_weight=1e6)
    env.reset(seed=0)
    for action in ([1.0, 1.0], [-1.0, 1.0], [1.0, -1.0]):
        _, reward, terminated, truncated, _ = env.step(np.array(action, np.float32))
        assert math.isfinite(reward)
        if terminated or truncated:
            break


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"episode_duration": True}, "episode_duration must be a number in [0.1, 10000000.0] s, got True"),
        ({"episode_duration": "60"}, "episode_duration must be a number in [0.1, 10000000.0] s, got '60'"),
        ({"preview_steps": "20"}, "preview_steps must be an integer in [0, 1000], got '20'"),
        ({"substeps": 2.0}, "substeps must be an integer in [1, 1000], got 2.0"),
        ({"vehicle": {"mass": "85"}}, "mass must be a number in (0.0, 1000000.0] kg, got '85'"),
        ({"vehicle": {"mass": True}}, "mass must be a number"),
        ({"trajectory": {"blend_time": "5"}}, "blend_time (at most duration/2"),
        ({"trajectory": {"start_time": 1e300}}, "start_time must lie in [0.0, 1000000.0] s"),
        ({"sensor": {"max_depth": "5"}}, "max_depth must be a number in (0.0, 10000.0] m"),
        ({"action_mode": ["all"]}, "action_mode must be one of"),
        ({"mismatch": {"buoyancy": "1.1"}}, "mismatch.buoyancy must be a number"),
        ({"current": {"velocity": ["0.1", 0, 0]}}, "must hold numbers"),
        ({"vehicle": [85.0]}, "vehicle parameters must be a mapping"),
    ],
)  # fmt: skip
def test_bools_and_strings_are_never_numbers(kwargs, needle):
    # old: episode_duration=True or "60" were accepted as numbers while preview_steps="20"
    # was rejected, and vehicle={"mass": "85"} gave "TypeError: can't multiply sequence"
    with pytest.raises(ParameterError) as info:
        gym.make(ENV_ID, **kwargs)
    assert needle in str(info.value)


def test_a_reference_deeper_than_the_sensors_reach_is_refused():
    # old: pool_depth=10 with a reference to 8 m was accepted though the fused depth stopped
    # at 4.8 m (the 5 m sensors' range less their 0.2 m mounting depth)
    with pytest.raises(ParameterError, match=r"trajectory.end_depth = 8.0 m .* = 4.8 m"):
        gym.make(ENV_ID, pool_depth=10.0, trajectory={"end_depth": 8.0})
    with pytest.raises(ParameterError, match="random_dive.end_depth"):
        gym.make(ENV_ID, pool_depth=10.0, random_dive={"end_depth": [1.0, 8.0]})
    env = gym.make(ENV_ID)
    with pytest.raises(ParameterError, match=r"options\['trajectory'\].end_depth"):
        env.reset(options={"trajectory": {"end_depth": 4.9}})


def test_the_depth_observation_reaches_a_deep_reference_with_deep_sensors():
    # old: with sensor.max_depth=10 the depth observation stopped at 6.0 m, its fixed bound
    env = gym.make(ENV_ID, pool_depth=10.0, trajectory={"start_depth": 7.5, "end_depth": 8.0},
                   sensor={"max_depth": 10.0, "depth_noise_std": 0.0})  # fmt: skip
    assert env.observation_space.high[0] == pytest.approx(9.8)
    env.reset(seed=0)
    env.unwrapped.set_state([0.0, 0.0, 8.0] + [0.0] * 9)
    obs, *_ = env.step(np.zeros(2, np.float32))
    assert obs[0] == pytest.approx(8.0, abs=0.02)
    assert env.observation_space.contains(obs)


def test_stepping_an_ended_episode_raises_reset_needed():
    # old: stepping after termination kept charging about -58,875 per step with no warning
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    env.unwrapped.set_state([0.0, 0.0, -0.5] + [0.0] * 9)  # above the surface
    _, reward, terminated, _, _ = env.step(np.zeros(2, np.float32))
    assert terminated and reward < -1e4  # the remaining steps charged once
    for _ in range(2):
        with pytest.raises(ResetNeeded, match=r"call reset\(\)"):
            env.step(np.zeros(2, np.float32))
    with pytest.raises(gym.error.ResetNeeded):  # the Gymnasium class too
        env.step(np.zeros(2, np.float32))
    env.reset(seed=1)
    env.step(np.zeros(2, np.float32))  # a reset starts over
    short = gym.make(ENV_ID, episode_duration=0.2)
    short.reset(seed=0)
    assert short.step(np.zeros(2, np.float32))[3] is False
    assert short.step(np.zeros(2, np.float32))[3] is True
    with pytest.raises(ResetNeeded, match="truncated"):
        short.unwrapped.step(np.zeros(2, np.float32))


def test_unknown_reset_options_are_refused():
    # old: reset(options=...) silently ignored unknown options
    env = gym.make(ENV_ID)
    with pytest.raises(ParameterError, match=r"unknown keys \['seed'\]; allowed: \['trajectory'\]"):
        env.reset(options={"seed": 3})
    envs = gym.make_vec(ENV_ID, num_envs=2)
    with pytest.raises(ParameterError, match=r"unknown keys \['mask'\]"):
        envs.reset(options={"mask": [True, False]})
    env.reset(options={"trajectory": None})  # the allowed key, unset
