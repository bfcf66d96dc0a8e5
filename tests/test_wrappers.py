"""The learner-side transforms: their arithmetic, one env and many, and inside a saved agent."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym import obs as O  # noqa: N812
from rov_gym.dynamics import hover_trim
from rov_gym.vehicle import DEFAULT_VEHICLE
from rov_gym.wrappers import (
    ActionRate,
    DiscountedTermination,
    RelativeObservation,
    TrimAction,
    Wrapped,
    from_specs,
    vec_wrapped,
)

SPECS = [
    {"name": "TrimAction", "kwargs": {"scale": 20.0}},
    {"name": "RelativeObservation"},
    {"name": "DiscountedTermination", "kwargs": {"gamma": 0.99}},
]


def config(**kwargs):
    return gym.make("PoseiBoT-Depth-v0", **kwargs).unwrapped.config


def test_trim_action_is_about_the_hover_trim():
    t = TrimAction(20.0, config=config())
    trim = hover_trim(DEFAULT_VEHICLE)[2:4]
    np.testing.assert_allclose(t.action(np.zeros(2)), trim / 100.0, rtol=1e-6)
    np.testing.assert_allclose(t.action(np.ones(2)), (trim + 20.0) / 100.0, rtol=1e-6)
    # the observation's last action comes back in the policy's units
    obs = np.zeros(33, np.float32)
    obs[O.last_action(2)] = t.action(np.array([0.5, -0.25]))
    np.testing.assert_allclose(t.observation(obs)[O.last_action(2)], [0.5, -0.25], atol=1e-5)


def test_trim_action_modes_are_common_and_differential_thrust():
    t = TrimAction(10.0, pitch_scale=2.0, config=config())
    trim = hover_trim(DEFAULT_VEHICLE)[2:4]
    np.testing.assert_allclose(t.action(np.array([0.5, 0.0])), (trim + 5.0) / 100.0, rtol=1e-6)
    np.testing.assert_allclose(
        t.action(np.array([[0.0, 1.0]])), [(trim + [2.0, -2.0]) / 100.0], rtol=1e-6
    )
    obs = np.zeros(33, np.float32)
    obs[O.last_action(2)] = t.action(np.array([0.3, -0.7]))
    np.testing.assert_allclose(t.observation(obs)[O.last_action(2)], [0.3, -0.7], atol=1e-5)
    assert from_specs([t.spec()]).transforms[0].pitch_scale == 2.0  # JSON round trip
    with pytest.raises(ValueError, match="pitch_scale"):
        TrimAction(10.0, pitch_scale=0.0, config=config())


def test_relative_observation_keeps_what_the_dynamics_depend_on():
    env = gym.make("PoseiBoT-Depth-v0", preview_steps=3)
    obs, _ = env.reset(seed=0)
    r = RelativeObservation(config=env.unwrapped.config)
    out = r.observation(obs)
    assert out.shape == (r.observation_size(obs.size),) == (6 + 2 + 3,)
    ref = obs[O.preview(2)]
    assert out[0] == pytest.approx(obs[O.DEPTH] - ref[0])
    np.testing.assert_array_equal(out[1:3], obs[O.ROLL : O.PITCH + 1])
    np.testing.assert_allclose(out[-3:], ref[1:] - ref[0], atol=1e-6)
    # the same observation at another depth, with the same errors, looks the same
    deeper = obs.copy()
    deeper[O.DEPTH] += 1.0
    deeper[O.preview(2)] += 1.0
    np.testing.assert_allclose(r.observation(deeper), out, atol=1e-6)


def test_discounted_termination_charges_the_learner_as_it_discounts():
    d = DiscountedTermination(0.99, config=config())
    reward = np.array([-1.0, -1.0 - 100.0 * 500])  # the second terminated at step 100
    out = d.reward(reward, np.array([False, True]), np.array([100, 100]))
    assert out[0] == -1.0
    assert out[1] == pytest.approx(-1.0 - 100.0 * (1 - 0.99**500) / 0.01)
    assert -1.0 - 100.0 / 0.01 <= out[1] < -1.0  # bounded, and leaving still costs


def test_action_rate_charges_thrust_changes_in_newtons_after_every_reset():
    env = Wrapped(
        gym.make("PoseiBoT-Depth-v0"), [{"name": "ActionRate", "kwargs": {"weight": 0.01}}]
    )
    bare = gym.make("PoseiBoT-Depth-v0")
    obs, _ = env.reset(seed=3)
    bare.reset(seed=3)
    last = obs[O.last_action(2)].astype(np.float64)
    for a in ([0.1, 0.1], [0.1, 0.1], [0.3, -0.2]):
        a = np.array(a, np.float32)
        obs, r, *_ = env.step(a)
        _, r_env, *_ = bare.step(a)
        charge = 0.01 * np.sum(((a - last) * 100.0) ** 2)
        assert r == pytest.approx(r_env - charge, rel=1e-9, abs=1e-9)
        last = a.astype(np.float64)
    # a reset forgets the previous episode's action: the reset observation is the reference
    obs, _ = env.reset(seed=3)
    bare.reset(seed=3)
    a = np.array([0.3, -0.2], np.float32)
    _, r, *_ = env.step(a)
    _, r_env, *_ = bare.step(a)
    expected = 0.01 * np.sum(((a - obs[O.last_action(2)]) * 100.0) ** 2)
    assert r == pytest.approx(r_env - expected, rel=1e-9, abs=1e-9)
    # batched: one charge per sub-env; it must read the env's units, so it comes first
    t = ActionRate(0.02, config=config())
    t.observation(np.zeros((3, 33), np.float32))
    t.action(np.array([[0.0, 0.0], [0.1, 0.0], [0.0, -0.2]]))
    np.testing.assert_allclose(t.reward(np.zeros(3), np.zeros(3, bool), np.zeros(3)),
                               [0.0, -0.02 * 100.0, -0.02 * 400.0])  # fmt: skip
    with pytest.raises(ValueError, match="ActionRate must come first"):
        Wrapped(gym.make("PoseiBoT-Depth-v0"), [*SPECS[:1], {"name": "ActionRate"}])
    with pytest.raises(ValueError, match="weight"):
        ActionRate(-1.0, config=config())


def test_specs_round_trip_and_refuse_unknown_names():
    p = from_specs(SPECS, config())
    again = from_specs(p.specs())  # from the JSON alone, no config
    obs = gym.make("PoseiBoT-Depth-v0").reset(seed=1)[0]
    np.testing.assert_array_equal(p.observation(obs), again.observation(obs))
    np.testing.assert_array_equal(
        p.action(np.array([0.1, -0.2])), again.action(np.array([0.1, -0.2]))
    )
    with pytest.raises(ValueError, match="unknown wrapper"):
        from_specs([{"name": "os.system"}])
    with pytest.raises(ValueError, match="unknown wrapper"):
        from_specs([{"evil.TrimAction": {}}])
    with pytest.raises(ValueError, match="TrimAction"):
        from_specs([{"name": "TrimAction", "kwargs": {"scale": "big"}}], config())


def test_one_env_and_the_batched_env_see_the_same_transforms():
    from rov_gym.sb3_vec import PoseiBoTSB3VecEnv

    kwargs = {"episode_duration": 3.0}
    single = Wrapped(gym.make("PoseiBoT-Depth-v0", **kwargs), SPECS)
    venv = PoseiBoTSB3VecEnv(2, full_info=False, **kwargs)
    venv.seed(5)
    wrapped = vec_wrapped(venv, SPECS, single.unwrapped.config)
    obs_v = wrapped.reset()
    obs_s, _ = single.reset(seed=5)
    np.testing.assert_array_equal(obs_v[0], obs_s)
    assert wrapped.observation_space.shape == single.observation_space.shape == (28,)
    rng = np.random.default_rng(0)
    for t in range(40):
        a = rng.uniform(-1, 1, (2, 2)).astype(np.float32)
        if t >= 5:
            a[0] = -1.0  # full upward thrust about trim: surfaces, a termination
        wrapped.step_async(a)
        ov, rv, dv, iv = wrapped.step_wait()
        os_, rs, te, tr, _ = single.step(a[0])
        np.testing.assert_array_equal(ov[0] if not dv[0] else iv[0]["terminal_observation"], os_)
        assert rv[0] == pytest.approx(rs, rel=1e-6) and dv[0] == (te or tr)
        if te or tr:
            assert te and rs > -1.0 - 100.0 / 0.01  # the discounted charge, not 100 per step
            break
    else:
        pytest.fail("the sub-env never surfaced")


def test_yaml_names_the_transforms_as_rov_train_and_rl_zoo_read_them():
    from rov_gym.train.hyperparams import HyperparameterError, load_defaults, validate

    hp = validate("ppo", load_defaults("ppo", "PoseiBoT-Depth-v0"))
    names = [s["name"] for s in hp["env_wrapper"]]
    assert names == ["TrimAction", "RelativeObservation", "DiscountedTermination", "RewardScale",
                     "ThrustLagEstimate", "ErrorIntegral", "HistoryWindow"]  # fmt: skip
    # RL Zoo imports the same entries as Gymnasium wrappers of one env
    import importlib

    raw = load_defaults("ppo", "PoseiBoT-Depth-v0")["env_wrapper"]
    env = gym.make("PoseiBoT-Depth-v0")
    for entry in raw:
        path, kwargs = next(iter(entry.items())) if isinstance(entry, dict) else (entry, {})
        module, _, attr = path.rpartition(".")
        env = getattr(importlib.import_module(module), attr)(env, **kwargs)
    o, _ = env.reset(seed=0)
    assert o.shape == env.observation_space.shape == (from_specs(hp["env_wrapper"], config())
        .observation(gym.make("PoseiBoT-Depth-v0").reset(seed=0)[0]).shape)  # fmt: skip
    with pytest.raises(HyperparameterError, match="unknown env_wrapper"):
        validate("ppo", {**load_defaults("ppo", "PoseiBoT-Depth-v0"), "env_wrapper": ["os.system"]})


# -------------------------------------- wrapper kwargs, specs, envs and actions refused
def _refused(call, needle: str) -> None:
    from rov_gym.errors import ParameterError

    with pytest.raises(ParameterError) as exc:
        call()
    assert needle in str(exc.value) and "\n" not in str(exc.value), str(exc.value)


@pytest.mark.parametrize(
    "name, kwargs, needle",
    [
        ("TrimAction", {"limit": -100}, "TrimAction limit must lie in (0.0"),  # inverted thrust
        ("TrimAction", {"limit": 0}, "TrimAction limit"),  # bang-bang
        ("TrimAction", {"limit": float("nan")}, "TrimAction limit"),
        ("TrimAction", {"limit": float("inf")}, "TrimAction limit"),
        ("TrimAction", {"trim": [float("nan"), 1.0]}, "TrimAction trim must be finite"),
        ("TrimAction", {"trim": [1e308, 1.0]}, "within +-limit"),
        ("TrimAction", {"trim": [1.0, 1.0, 1.0]}, "per active thruster of the env it wraps (2"),
        ("TrimAction", {"trim": [1.0, 1.0, 1.0, 1.0]}, "(2 numbers)"),
        ("TrimAction", {"scale": True}, "TrimAction scale must be a number"),
        ("TrimAction", {"scale": "20"}, "TrimAction scale must be a number"),
        ("DiscountedTermination", {"n_steps": float("inf")}, "n_steps must be an integer"),
        ("DiscountedTermination", {"n_steps": 10**300}, "n_steps must lie in [1, 1000000]"),
        ("DiscountedTermination", {"n_steps": -5}, "n_steps must lie in [1, 1000000]"),
        ("DiscountedTermination", {"depth_weight": -100}, "depth_weight must lie in [0.0"),
        ("DiscountedTermination", {"depth_weight": float("nan")}, "depth_weight"),
        ("DiscountedTermination", {"depth_weight": 1e308}, "depth_weight must lie in"),
        ("RewardScale", {"scale": 1e-320}, "RewardScale scale must lie in [1e-06"),
        ("ActionRate", {"weight": 1e308}, "ActionRate weight must lie in"),
        ("ActionRate", {"limit": float("nan")}, "ActionRate limit"),
        ("ActionRate", {"weight": 1e6, "limit": 1e150}, "so that the charge stays finite"),
        ("RelativeObservation", {"n_act": 4}, "does not match the env it wraps"),
        ("ActionRate", {"n_act": 4}, "does not match the env it wraps"),
        ("RelativeObservation", {"n_act": "2"}, "n_act must be an integer"),
        ("RelativeObservation", {"n_act": 3}, "n_act must be one of [2, 4]"),
    ],
)
def test_every_wrapper_kwarg_is_range_checked_against_the_env_it_wraps(name, kwargs, needle):
    env = gym.make("PoseiBoT-Depth-v0")
    _refused(lambda: Wrapped(env, [{"name": name, "kwargs": kwargs}]), needle)


@pytest.mark.parametrize(
    "specs, needle",
    [
        ([{"name": "TrimAction", "kwargs": [1, 2]}], "kwargs must be a mapping"),
        ([{"name": "TrimAction", "kwargs": 5}], "kwargs must be a mapping"),
        ([{"name": "TrimAction", "kwargs": {"scael": 2}}], "unknown keys ['scael']"),
        ([{"name": "TrimAction", "kwargs": {}, "extra": 1}], "unknown keys ['extra']"),
        ([{"name": 5}], "name must be a string"),
        ("TrimAction", "must be a list of wrapper specs"),
        ([{"name": "RelativeObservation"}, {"name": "TrimAction"}], "must come before"),
    ],
)
def test_bad_specs_are_one_line_refusals(specs, needle):
    _refused(lambda: from_specs(specs, config()), needle)


def test_np_float32_is_a_number_and_accepted_values_give_finite_rewards():
    env = Wrapped(gym.make("PoseiBoT-Depth-v0"), [
        {"name": "TrimAction", "kwargs": {"scale": np.float32(20)}},
        {"name": "DiscountedTermination", "kwargs": {"depth_weight": 1e6}},
        {"name": "RewardScale", "kwargs": {"scale": 1e-6}},
    ])  # fmt: skip
    obs, _ = env.reset(seed=0)
    assert np.all(np.isfinite(obs))
    for _ in range(5):
        obs, r, *_ = env.step(np.ones(2, np.float32))
        assert np.isfinite(r) and np.all(np.isfinite(obs))


def test_only_poseibot_envs_are_wrapped():
    _refused(lambda: Wrapped(gym.make("CartPole-v1"), []), "PoseiBoT-Depth-v0 envs only")


def test_a_wrong_shape_action_is_a_parameter_error_not_a_broadcast_error():
    # found by tests/test_fuzz.py: TrimAction on the 4-thruster env broadcast a (2,) action
    env = Wrapped(gym.make("PoseiBoT-Depth-v0", action_mode="all"), [{"name": "TrimAction"}])
    env.reset(seed=0)
    _refused(lambda: env.step([0.0, 0.0]), "action must be real numbers of shape (4,)")
    _refused(lambda: env.step(["a"] * 4), "action must be real numbers")


def test_messages_quoting_arrays_stay_on_one_line():
    # found by tests/test_fuzz.py: an array's repr spans lines
    _refused(lambda: TrimAction(trim=np.full((2, 2), np.nan), config=config()), "TrimAction trim")
