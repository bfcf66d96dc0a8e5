"""The parts of the Gymnasium API that RL libraries rely on (docs/clients.md).

What they need: ``TimeAwareObservation`` needs a
``TimeLimit`` or ``spec.max_episode_steps`` (the made env has the first; its spec, like the
registry's, leaves the second ``None``); libraries that build tensors or buffers from
the first info (TorchRL, Tianshou) need every info key at every reset and step with one
type and shape; vector-env users need ``call``, ``get_attr`` and ``set_attr``.
The long runs in the libraries themselves are in ``tests/test_clients.py`` (slow).
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import rov_gym  # noqa: F401  (registers PoseiBoT-Depth-v0)
from rov_gym import obs
from rov_gym.env import PoseiBoTDepthEnv
from rov_gym.errors import ResetNeeded

ENV_ID = "PoseiBoT-Depth-v0"
UP = np.array([-1.0, -1.0], dtype=np.float32)  # full upward thrust: surfaces in ~10 steps

#: The info schema of the single env: key -> (type, shape, dtype).
SCHEMA = {
    "time": (np.float64, (), np.float64),
    "step": (np.int64, (), np.int64),
    "depth": (np.float64, (), np.float64),
    "depth_ref": (np.float64, (), np.float64),
    "pitch": (np.float64, (), np.float64),
    "state": (np.ndarray, (12,), np.float64),
    "thrust": (np.ndarray, (4,), np.float64),
    "current": (np.ndarray, (3,), np.float64),
    "action_clipped": (np.ndarray, (), np.bool_),  # 0-d: SyncVectorEnv and TorchRL
    "termination_reason": (np.int64, (), np.int64),  # rov_gym.TERMINATION_REASONS[code]
    "plant_factors": (np.ndarray, (5,), np.float64),  # in the order of factor_keys
}
PLANT_FACTORS = ("added_mass", "damping", "buoyancy", "center_of_buoyancy", "thrust_gain")


def hold(o: np.ndarray) -> np.ndarray:
    """Proportional depth and pitch control from the observation (one or a batch): keeps
    the vehicle in the pool for a whole default episode."""
    e = o[..., obs.reference_now(2)] - o[..., obs.DEPTH]
    pitch = o[..., obs.PITCH]
    return np.clip(np.stack([3 * e - 2 * pitch, 3 * e + 2 * pitch], -1), -1, 1).astype(np.float32)


# ------------------------------------------------------------------ TimeLimit and spec
def test_time_aware_observation_on_plain_make():
    env = gym.wrappers.TimeAwareObservation(gym.make(ENV_ID), normalize_time=True)
    o, _ = env.reset(seed=0)
    assert env.observation_space.shape == (obs.size(2, 20) + 1,)
    assert o[-1] == 0.0
    for k in range(1, 601):
        o, _, terminated, truncated, info = env.step(hold(o[:-1]))
        assert not terminated
        assert o[-1] == pytest.approx(k / 600)  # the time feature, 1 at the last step
        if truncated:
            break
    assert truncated and info["step"] == 600
    assert o[-1] == 1.0


@pytest.mark.parametrize(
    "duration, period, n_steps",
    [(60.0, 0.1, 600), (5.0, 0.1, 50), (3.0, 0.2, 15), (1.0, 0.05, 20), (2.0, 0.3, 7)],
)
def test_the_episode_length_is_n_steps_and_both_truncations_fall_on_it(duration, period, n_steps):
    kwargs = {"episode_duration": duration, "control_period": period}
    env = gym.make(ENV_ID, **kwargs)
    assert env.unwrapped.n_steps == n_steps == env.get_wrapper_attr("n_steps")
    assert gym.wrappers.TimeAwareObservation(env).max_timesteps == n_steps  # finds the limit
    bare = PoseiBoTDepthEnv(**kwargs)  # the env's own truncation, no TimeLimit
    ends = []
    for e in (env, bare):
        o, _ = e.reset(seed=1)
        steps = 0
        while steps <= n_steps:
            o, _, terminated, truncated, info = e.step(hold(o))
            steps += 1
            assert not terminated
            if truncated:
                break
        ends.append((steps, int(info["step"])))
        with pytest.raises(ResetNeeded):  # the episode did end there, not only the wrapper's
            e.step(hold(o))
    assert ends == [(n_steps, n_steps)] * 2


def test_env_remade_from_its_spec_and_a_shorter_max_episode_steps():
    env = gym.make(ENV_ID, episode_duration=5.0)
    again = gym.make(env.spec)
    assert again.spec == env.spec and again.spec.max_episode_steps is None
    assert again.unwrapped.n_steps == 50
    o, _ = again.reset(seed=0)
    for k in range(1, 51):  # its own length, no second limit added from the spec
        o, _, _, truncated, _ = again.step(hold(o))
        assert truncated == (k == 50)
    short = gym.make(ENV_ID, episode_duration=5.0, max_episode_steps=20)
    assert short.spec.max_episode_steps == 20
    o, _ = short.reset(seed=0)
    truncations = []
    for _ in range(20):
        o, _, _, truncated, info = short.step(hold(o))
        truncations.append(truncated)
    assert truncations == [False] * 19 + [True] and info["step"] == 20


def test_named_scenario_through_make_and_make_vec():
    env = gym.make(ENV_ID, scenario="current")
    assert env.unwrapped.n_steps == 600 and env.spec.kwargs == {"scenario": "current"}
    _, info = env.reset(seed=0)
    assert np.any(info["current"] != 0.0)
    envs = gym.make_vec(ENV_ID, num_envs=2, scenario="current")
    _, vinfo = envs.reset(seed=0)
    np.testing.assert_array_equal(vinfo["current"][0], info["current"])


# ------------------------------------------------------------------------ info schema
def schema_of(info: dict) -> dict:
    out = {}
    for key, value in info.items():
        if isinstance(value, dict):
            out[key] = (dict, schema_of(value))
        else:
            dtype = None if isinstance(value, str) else np.asarray(value).dtype
            out[key] = (type(value), np.shape(value), dtype)
    return out


def test_single_env_info_schema_over_terminated_and_truncated_episodes():
    env = gym.make(ENV_ID, episode_duration=5.0)
    expected = None
    ends = []
    for episode, policy in enumerate([lambda o: UP, hold, lambda o: UP, hold]):
        o, info = env.reset(seed=episode)
        infos = [info]
        for _ in range(100):
            o, _, terminated, truncated, info = env.step(policy(o))
            infos.append(info)
            if terminated or truncated:
                break
        reason = rov_gym.TERMINATION_REASONS[info["termination_reason"]]
        ends.append((terminated, truncated, reason, int(info["step"])))
        for info in infos:
            schema = schema_of(info)
            expected = expected or schema
            assert schema == expected
            assert set(info) == set(SCHEMA)
            for key, (kind, shape, dtype) in SCHEMA.items():
                assert isinstance(info[key], kind), key
                if shape is not None:
                    assert np.shape(info[key]) == shape and (
                        dtype is None or info[key].dtype == dtype
                    ), key
        assert env.unwrapped.factor_keys == PLANT_FACTORS
        assert all(i["termination_reason"] == 0 for i in infos[:-1])
    for terminated, truncated, reason, step in ends[0::2]:  # full upward thrust
        assert terminated and not truncated and reason == "surfaced" and step <= 100
    for terminated, truncated, reason, step in ends[1::2]:
        assert truncated and not terminated and reason == "" and step == 50


def single_schema() -> dict:
    _, info = gym.make(ENV_ID).reset(seed=0)
    return schema_of(info)


def check_batched_info(info: dict, single: dict, n: int, masks: np.ndarray | None = None) -> None:
    """``info`` is a batched info in SyncVectorEnv's layout of the single schema."""
    masks = np.ones(n, dtype=bool) if masks is None else masks
    data = {k for k in info if not k.startswith("_")}
    assert data == set(single)
    assert set(info) == data | {"_" + k for k in data}
    for key, (kind, rest) in ((k, (v[0], v[1:])) for k, v in single.items()):
        assert info["_" + key].dtype == np.bool_
        np.testing.assert_array_equal(info["_" + key], masks)
        if kind is dict:
            check_batched_info(info[key], rest[0], n, masks)
            continue
        shape, dtype = rest
        value = info[key]
        assert isinstance(value, np.ndarray), key
        assert value.shape == (n, *shape), key
        if dtype is None:  # strings: an object array of np.str_, as SyncVectorEnv stores them
            assert all(isinstance(x, np.str_) for x in value[masks]), key
        else:
            assert value.dtype == dtype, key


def layout(info: dict) -> dict:
    """Keys, shapes and the types of the entries present (``info["_" + key]``) of a batched
    info: SyncVectorEnv stores bools in an object array (None where absent) where the batched
    env has a bool array (False where absent); the entries present are np.bool_ in both."""
    out = {}
    for key, value in info.items():
        if isinstance(value, dict):
            out[key] = (dict, layout(value))
        else:
            present = value if key.startswith("_") else value[info["_" + key]]
            out[key] = (value.shape, {type(x) for x in present})
    return out


@pytest.mark.parametrize("mode", ["next_step", "same_step", "disabled"])
def test_batched_env_info_schema_over_terminated_and_truncated_episodes(mode):
    n = 3
    envs = gym.make_vec(ENV_ID, num_envs=n, episode_duration=5.0, autoreset_mode=mode)
    sync = gym.make_vec(
        ENV_ID,
        num_envs=n,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": AutoresetMode(envs.metadata["autoreset_mode"])},
        episode_duration=5.0,
    )
    single = single_schema()
    o, info = envs.reset(seed=0)
    assert layout(info) == layout(sync.reset(seed=0)[1])  # SyncVectorEnv's layout
    check_batched_info(info, single, n)
    seen = {"surfaced": 0, "truncated": 0}
    for _ in range(120):
        action = hold(o)
        action[0] = UP  # sub-env 0 surfaces, the others run to the end of the episode
        o, _, terminated, truncated, info = envs.step(action)
        assert layout(info) == layout(sync.step(action)[-1])
        final = info.pop("final_info", None)
        final_obs = info.pop("final_obs", None)
        done = terminated | truncated
        mask_f, mask_o = info.pop("_final_info", None), info.pop("_final_obs", None)
        check_batched_info(info, single, n)
        if mode == "same_step" and done.any():
            np.testing.assert_array_equal(mask_f, done)
            np.testing.assert_array_equal(mask_o, done)
            check_batched_info(final, single, n, done)
            assert all(final_obs[i].shape == o.shape[1:] for i in np.flatnonzero(done))
            reasons, steps = final["termination_reason"], final["step"]
        else:
            assert final is None and final_obs is None
            reasons, steps = info["termination_reason"], info["step"]
        seen["surfaced"] += int(np.sum(terminated & (reasons == 1)))  # "surfaced"
        seen["truncated"] += int(np.sum(truncated))
        assert np.all(steps[truncated] == 50)
        if mode == "disabled" and done.any():
            o, info = envs.reset(options={"reset_mask": done})
            assert layout(info) == layout(sync.reset(options={"reset_mask": done})[1])
            check_batched_info(info, single, n, done)
    assert seen["surfaced"] >= 2 and seen["truncated"] >= 4


# --------------------------------------------------------- call, get_attr, set_attr
def test_call_render_returns_one_frame_per_sub_env():
    pytest.importorskip("PIL")
    n = 3
    native = gym.make_vec(ENV_ID, num_envs=n, render_mode="rgb_array")
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", render_mode="rgb_array")
    for envs in (native, sync):
        o, _ = envs.reset(seed=0)
        for _ in range(5):
            o = envs.step(hold(o))[0]
    frames = native.call("render")
    assert isinstance(frames, tuple) and len(frames) == n
    for frame, reference in zip(frames, sync.call("render")):
        assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
        np.testing.assert_array_equal(frame, reference)
    native.close()
    sync.close()


def test_call_render_without_render_mode_gives_none_per_sub_env():
    envs = gym.make_vec(ENV_ID, num_envs=2)
    envs.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert envs.call("render") == (None, None)


@pytest.fixture
def native_and_sync():
    kwargs = {"num_envs": 3, "randomize": {"added_mass": 0.2, "buoyancy": 0.01}}
    native = gym.make_vec(ENV_ID, **kwargs)
    sync = gym.make_vec(ENV_ID, vectorization_mode="sync", **kwargs)
    native.reset(seed=5)
    sync.reset(seed=5)
    return native, sync


@pytest.mark.parametrize("name", ["control_period", "n_steps", "render_mode", "plant"])
def test_get_attr_and_call_match_sync_vector_env(native_and_sync, name):
    native, sync = native_and_sync
    for method in ("get_attr", "call"):
        got = getattr(native, method)(name)
        assert isinstance(got, tuple) and len(got) == 3
        assert got == getattr(sync, method)(name)
    if name == "plant":  # randomized at reset: one plant per sub-env
        assert len({p.buoyancy for p in got}) == 3


def test_call_passes_arguments_to_a_callable_attribute(native_and_sync):
    native, sync = native_and_sync
    dive = rov_gym.LSPB(end_depth=2.0)
    assert native.call("check_dive", dive, "dive") == sync.call("check_dive", dive, "dive")
    assert native.call("check_dive", dive) == (None, None, None)
    too_deep = rov_gym.LSPB(end_depth=7.0)  # below the 5 m pool: the arguments reached it
    for envs in (native, sync):
        with pytest.raises(rov_gym.ParameterError, match="deep.end_depth"):
            envs.call("check_dive", too_deep, "deep")


def _same(a, b) -> bool:
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and np.array_equal(a, b)
    if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b):
        return type(a) is type(b) and all(
            _same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    return a == b


@pytest.mark.parametrize(
    "name",
    [
        "plant",
        "np_random_seed",
        "action_space",
        "observation_space",
        "sim_state",
        "trajectory",
        "reference",
    ],
)
def test_get_attr_gives_each_sub_env_its_own_value(name):
    """Gymnasium's get_attr: "the property ... from each parallel environment"."""
    kwargs = {"randomize": {"buoyancy": 0.01}, "random_dive": {"end_depth": [2.0, 4.0]}}
    native = gym.make_vec(ENV_ID, num_envs=3, **kwargs)
    native.reset(seed=5)
    singles = [gym.make(ENV_ID, **kwargs).unwrapped for _ in range(3)]
    for i, env in enumerate(singles):
        env.reset(seed=5 + i)
    assert _same(native.get_attr(name), tuple(getattr(env, name) for env in singles))


def test_set_attr_sets_and_get_attr_reads_back(native_and_sync):
    native, sync = native_and_sync
    for envs in (native, sync):
        envs.set_attr("note", "dive 3")
        assert envs.get_attr("note") == ("dive 3",) * 3
        envs.set_attr("note", ["x", "x", "x"])
        assert envs.call("note") == ("x",) * 3
        with pytest.raises(ValueError):
            envs.set_attr("note", ["x", "x"])  # one value per sub-env, or a single value


def test_set_attr_refuses_what_the_sub_envs_share(native_and_sync):
    native, _ = native_and_sync
    with pytest.raises(AttributeError, match="share one configuration"):
        native.set_attr("control_period", 0.2)
    with pytest.raises(ValueError, match="one value for all sub-envs"):
        native.set_attr("note", ["a", "b", "c"])


# --------------------------------------------------------------- make_vec and wrappers
def test_make_vec_sync_mode_with_wrappers_steps():
    def time_aware(env):
        return gym.wrappers.TimeAwareObservation(env, normalize_time=True)

    # Gymnasium's own rule: no wrappers in the default (vector_entry_point) mode
    with pytest.raises(gym.error.Error, match="vector_entry_point"):
        gym.make_vec(ENV_ID, num_envs=2, wrappers=[time_aware])
    envs = gym.make_vec(
        ENV_ID,
        num_envs=2,
        vectorization_mode="sync",
        wrappers=[time_aware],
        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
        episode_duration=5.0,
    )
    assert envs.single_observation_space.shape == (obs.size(2, 20) + 1,)
    o, _ = envs.reset(seed=0)
    assert o.shape == (2, obs.size(2, 20) + 1)
    for k in range(1, 51):
        o, _, terminated, truncated, info = envs.step(hold(o[:, :-1]))
        assert not terminated.any()
        assert truncated.all() == (k == 50)
    np.testing.assert_allclose([f[-1] for f in info["final_obs"]], 1.0)
    np.testing.assert_array_equal(o[:, -1], 0.0)  # reset within the step


# ----------------------------------------------------------------- frameskip (TorchRL)
def test_frameskip_one_is_accepted_and_changes_nothing():
    # TorchRL's GymEnv passes frameskip=1 to every env whose creator takes keywords
    plain, skipping = gym.make(ENV_ID), gym.make(ENV_ID, frameskip=1)
    venv = gym.make_vec(ENV_ID, num_envs=2, frameskip=1)
    o1, _ = plain.reset(seed=4)
    o2, _ = skipping.reset(seed=4)
    o3, _ = venv.reset(seed=4)
    a = np.array([0.3, -0.2], dtype=np.float32)
    for _ in range(3):
        o1, o2, o3 = plain.step(a)[0], skipping.step(a)[0], venv.step(np.stack([a, a]))[0]
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(o1, o3[0])


@pytest.mark.parametrize("value", [2, 0, True, 1.0, (2, 5)])
def test_other_frameskips_are_refused_as_an_unexpected_keyword(value):
    # the TypeError text is what TorchRL reads to repeat actions in its own wrapper
    for make in (lambda: PoseiBoTDepthEnv(frameskip=value),
                 lambda: gym.make_vec(ENV_ID, num_envs=2, frameskip=value)):  # fmt: skip
        with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'"):
            make()


def test_unknown_keywords_other_than_frameskip_are_still_refused():
    with pytest.raises(TypeError, match=r"unknown keys \['frame_skip'\]"):
        gym.make(ENV_ID, frame_skip=1)


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"episode_duration": 120.0}, {"episode_duration": 5.0, "control_period": 0.2},
     {"scenario": "randomized-loop"}],
)  # fmt: skip
def test_the_registry_and_the_made_env_agree_on_max_episode_steps(kwargs):
    # the registry cannot know the length before the kwargs: both say None, and the
    # length itself is the env's n_steps
    env = gym.make(ENV_ID, **kwargs)
    assert env.spec.max_episode_steps == gym.spec(ENV_ID).max_episode_steps
    assert gym.spec(ENV_ID).max_episode_steps is None
    assert gym.make(env.spec).spec.max_episode_steps == gym.spec(ENV_ID).max_episode_steps
    duration = kwargs.get("episode_duration", 60.0)
    assert env.unwrapped.n_steps == round(duration / kwargs.get("control_period", 0.1))


def test_a_wrapper_reading_only_the_spec_is_given_the_length_as_docs_say():
    wrappers = pytest.importorskip("sb3_contrib.common.wrappers")
    base = gym.make(ENV_ID, episode_duration=3.0)
    env = wrappers.TimeFeatureWrapper(base, max_steps=base.unwrapped.n_steps)
    o, _ = env.reset(seed=0)
    for _ in range(30):
        o, _, terminated, truncated, _ = env.step(hold(o[:-1]))
    assert truncated and not terminated and o[-1] == 0.0  # the feature ends at 0 on the end


def test_an_episode_longer_than_the_default_runs_to_its_own_end():
    # why the registry leaves max_episode_steps unset: a fixed 600 there would add a
    # TimeLimit of 600 steps over every made env and cut this 1200-step episode short
    assert gym.spec(ENV_ID).max_episode_steps is None
    env = gym.make(ENV_ID, episode_duration=120.0)
    assert env.unwrapped.n_steps == 1200
    o, _ = env.reset(seed=2)
    for k in range(1, 1201):
        o, _, terminated, truncated, info = env.step(hold(o))
        assert not terminated and truncated == (k == 1200), k
