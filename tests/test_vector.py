"""The batched PoseiBoT-Depth-v0 (rov_gym.vector) against the single env and SyncVectorEnv."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import rov_gym  # noqa: F401  (registers the env)
from rov_gym import PoseiBoTDepthEnv
from rov_gym.errors import ParameterError
from rov_gym.vector import PoseiBoTDepthVectorEnv

SCENARIOS = {
    "nominal": {},
    "sensor faults": {"sensor": {"dropout_rate": 0.2, "corrupt_rate": 0.1, "pitch_bias": 0.01}},
    "gauss-markov current": {
        "current": {
            "velocity": [0.1, -0.05, 0.02],
            "gauss_markov_std": 0.05,
            "gauss_markov_time": 5,
        }
    },
    "constant current, offset buoyancy": {
        "current": {"velocity": [0.0, 0.2, 0.0]},
        "vehicle": {"center_of_buoyancy": [0.01, -0.005, -0.02]},
    },
    "mismatch": {
        "mismatch": {
            "added_mass": 1.3,
            "damping": 0.7,
            "buoyancy": 1.01,
            "center_of_buoyancy": 1.5,
            "thrust_gain": 0.8,
        }
    },
    "randomize": {
        "randomize": {"added_mass": 0.3, "damping": 0.3, "buoyancy": 0.01, "thrust_gain": 0.2},
        "mismatch": {"damping": 1.2},
    },
    "actuation delay": {"actuation_delay": 0.3},
    "randomized loop": {
        "episode_duration": 3.0,
        "randomize_loop": {"control_period": [0.1, 0.25], "actuation_delay": [0.0, 0.3]},
        "randomize": {"thrust_gain": 0.2},
        "sensor": {"dropout_rate": 0.1},
    },
    "all thrusters, substeps": {"action_mode": "all", "substeps": 2, "preview_steps": 3},
    "saturated depth reading": {
        "pool_depth": 8.0,
        "sensor": {"max_depth": 8.0},
        "trajectory": {"start_depth": 6.5, "end_depth": 7.0},
    },
    "non-finite state": {"vehicle": {"thrust_limit": 1e150}, "action_mode": "all"},
}


def assert_info_equal(batched: dict, single: dict, i: int) -> None:
    """Sub-env i of a batched info holds exactly the single env's info."""
    for key, value in single.items():
        assert batched["_" + key][i], key
        if isinstance(value, dict):
            assert_info_equal(batched[key], value, i)
        else:
            assert np.array_equal(batched[key][i], value), (key, batched[key][i], value)
    for key in batched:
        if not key.startswith("_") and batched["_" + key][i]:
            assert key in single, f"extra info key {key!r} for sub-env {i}"


def actions(t: int, n: int, n_act: int, rng: np.random.Generator) -> np.ndarray:
    """Random commands, some out of range; every 3rd sub-env at full upward thrust from
    step 5 on, which surfaces it (termination, then autoreset)."""
    a = rng.uniform(-1.2, 1.2, (n, n_act))
    if t >= 5:
        a[::3] = -1.0
    return a.astype(np.float32)


def run_against_single(kwargs: dict, n: int, seed: int, steps: int, **venv_kwargs) -> int:
    """Step the batch and n single envs side by side (next-step autoreset); return resets."""
    venv = PoseiBoTDepthVectorEnv(n, **venv_kwargs, **kwargs)
    envs = [PoseiBoTDepthEnv(**kwargs) for _ in range(n)]
    obs, info = venv.reset(seed=seed)
    for i, env in enumerate(envs):
        o, inf = env.reset(seed=seed + i)
        assert np.array_equal(obs[i], o)
        assert_info_equal(info, inf, i)
    rng = np.random.default_rng(seed)
    done = np.zeros(n, dtype=bool)
    resets = 0
    for t in range(steps):
        a = actions(t, n, venv.single_action_space.shape[0], rng)
        obs, reward, term, trunc, info = venv.step(a)
        for i, env in enumerate(envs):
            if done[i]:
                o, inf = env.reset()
                r, te, tr = 0.0, False, False
                resets += 1
            else:
                o, r, te, tr, inf = env.step(a[i])
            assert np.array_equal(obs[i], o), (t, i, obs[i] - o)
            assert reward[i] == r and term[i] == te and trunc[i] == tr, (t, i)
            assert_info_equal(info, inf, i)
            done[i] = te or tr
    return resets


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_batched_equals_single_env(scenario):
    resets = run_against_single(SCENARIOS[scenario], n=5, seed=11, steps=70)
    assert resets >= 3  # the surfacing sub-envs came back through autoreset


@pytest.mark.parametrize("seed", [0, 1234])
def test_batched_equals_single_env_over_episodes(seed):
    # short episodes: truncations and terminations, sub-envs out of phase, a new draw
    # block every 64 observations
    kwargs = {"episode_duration": 3.0, "sensor": {"dropout_rate": 0.3}, "preview_steps": 0}
    assert run_against_single(kwargs, n=4, seed=seed, steps=160) >= 8


def test_threaded_step_equals_single_env():
    # the same kernel on numba's threads (prange): each sub-env's numbers do not change
    kwargs = SCENARIOS["randomize"] | SCENARIOS["sensor faults"]
    assert run_against_single(kwargs, n=6, seed=5, steps=70, parallel=True) >= 1


def assert_same_infos(a: dict, b: dict) -> None:
    """The same keys and masks, and the same values where a sub-env has the key (what
    SyncVectorEnv leaves in absent entries, None or 0, depends on the value's type)."""
    assert set(a) == set(b), set(a) ^ set(b)
    for key, value in b.items():
        if isinstance(value, dict):
            assert_same_infos(a[key], value)
        elif key == "final_obs":
            for x, y in zip(a[key], value):
                assert (x is None and y is None) or np.array_equal(x, y)
        elif key.startswith("_"):
            assert np.array_equal(a[key], value), key
        else:
            present = b["_" + key]
            assert np.array_equal(a[key][present], value[present]), key


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP])
def test_autoreset_modes_match_sync_vector_env(mode):
    kwargs = {"episode_duration": 2.0, "sensor": {"corrupt_rate": 0.1}}
    n = 4
    venv = PoseiBoTDepthVectorEnv(n, autoreset_mode=mode, **kwargs)
    sync = SyncVectorEnv([lambda: PoseiBoTDepthEnv(**kwargs)] * n, autoreset_mode=mode)
    assert venv.metadata["autoreset_mode"] == mode
    (o1, i1), (o2, i2) = venv.reset(seed=3), sync.reset(seed=3)
    assert np.array_equal(o1, o2)
    assert_same_infos(i1, i2)
    rng = np.random.default_rng(0)
    finals = restarts = terminations = truncations = 0
    ended = np.zeros(n, dtype=bool)
    for t in range(50):
        a = actions(t, n, 2, rng)
        r1, r2 = venv.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            assert np.array_equal(x, y), t
        assert_same_infos(r1[4], r2[4])
        finals += int("final_obs" in r1[4])
        if mode == AutoresetMode.NEXT_STEP and ended.any():
            # the step after an episode's end is its reset: no reward, no end, the time at 0
            restarts += 1
            assert np.all(r1[1][ended] == 0.0) and not np.any(r1[2][ended] | r1[3][ended])
            assert np.all(r1[4]["time"][ended] == 0.0)
        ended = r1[2] | r1[3]
        terminations += int(r1[2].sum())
        truncations += int(r1[3].sum())
    # episodes end both ways in the 50 steps compared, more than once each: surfaced
    # (terminated; every 3rd sub-env is driven up) and at the end of their 20 steps
    # (truncated), so both kinds of reset were compared (same-step: the final observations;
    # next-step: the reset steps)
    assert terminations >= 2 and truncations >= 2, (terminations, truncations)
    if mode == AutoresetMode.SAME_STEP:
        assert finals >= 2
    else:
        assert finals == 0 and restarts >= 2


def test_disabled_autoreset_and_reset_mask():
    n = 3
    venv = PoseiBoTDepthVectorEnv(n, autoreset_mode="disabled", episode_duration=0.5)
    sync = SyncVectorEnv(
        [lambda: PoseiBoTDepthEnv(episode_duration=0.5)] * n, autoreset_mode=AutoresetMode.DISABLED
    )
    venv.reset(seed=1), sync.reset(seed=1)
    a = np.zeros((n, 2), dtype=np.float32)
    for _ in range(5):
        r1, r2 = venv.step(a), sync.step(a)
    assert r1[3].all() and np.array_equal(r1[0], r2[0])
    with pytest.raises(RuntimeError, match="reset_mask"):
        venv.step(a)
    mask = np.array([True, False, True])
    (o1, i1), (o2, i2) = (
        venv.reset(options={"reset_mask": mask}),
        sync.reset(options={"reset_mask": mask.copy()}),
    )
    assert np.array_equal(o1, o2)
    assert_same_infos(i1, i2)


def test_make_vec_returns_the_batched_env_and_seeds_like_sync():
    envs = gym.make_vec("PoseiBoT-Depth-v0", num_envs=20, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, PoseiBoTDepthVectorEnv)
    assert isinstance(gym.make_vec("PoseiBoT-Depth-v0", 2).unwrapped, PoseiBoTDepthVectorEnv)
    sync = gym.make_vec("PoseiBoT-Depth-v0", num_envs=20, vectorization_mode="sync")
    (o1, _), (o2, _) = envs.reset(seed=[7] * 20), sync.reset(seed=[7] * 20)
    assert np.array_equal(o1, o2) and np.array_equal(o1[0], o1[19])  # list seeds per sub-env
    (o1, _), (o2, _) = envs.reset(seed=9), sync.reset(seed=9)
    assert np.array_equal(o1, o2) and len(set(o1[:, 0].tolist())) == 20


def test_kwargs_reach_every_sub_env_and_are_validated():
    envs = gym.make_vec("PoseiBoT-Depth-v0", num_envs=2, action_mode="all", preview_steps=4)
    assert envs.single_action_space.shape == (4,)
    assert envs.observation_space.shape == (2, 10 + 4 + 5)
    with pytest.raises(rov_gym.ParameterError, match="preview_steps"):
        PoseiBoTDepthVectorEnv(2, preview_steps=-1)
    with pytest.raises(rov_gym.ParameterError, match="num_envs"):
        PoseiBoTDepthVectorEnv(0)
    with pytest.raises(rov_gym.ParameterError, match="autoreset_mode"):
        PoseiBoTDepthVectorEnv(2, autoreset_mode="sometimes")


def test_bad_actions_raise_value_error():
    venv = PoseiBoTDepthVectorEnv(3)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3, 2\)"):
        venv.step(np.zeros((3, 4)))
    with pytest.raises(ValueError, match=r"shape \(3, 2\)"):
        venv.step(np.zeros(2))
    bad = np.zeros((3, 2))
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        venv.step(bad)
    obs, *_, info = venv.step(np.array([[2.0, 0.0], [0.0, 0.0], [0.0, -3.0]]))
    assert info["action_clipped"].tolist() == [True, False, True]
    assert obs[0, 10] == 1.0 and obs[2, 11] == -1.0


# Gymnasium 1.4 has no checker for a VectorEnv (gymnasium.utils.env_checker.check_env takes
# a single Env, which tests/test_env.py runs): the tests above compare against
# SyncVectorEnv, the one below checks spaces, dtypes and the reset-before-step rule.
def test_spaces_contain_what_the_env_returns():
    venv = PoseiBoTDepthVectorEnv(8, sensor={"corrupt_rate": 0.2})
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    for _ in range(30):
        obs, reward, term, trunc, _ = venv.step(venv.action_space.sample())
        assert venv.observation_space.contains(obs)
        assert reward.dtype == np.float64 and term.dtype == np.bool_ and trunc.dtype == np.bool_
    with pytest.raises(gym.error.ResetNeeded):
        PoseiBoTDepthVectorEnv(2).step(np.zeros((2, 2)))


def test_max_episode_steps_truncates_like_time_limit():
    venv = PoseiBoTDepthVectorEnv(2, max_episode_steps=7)
    single = gym.make("PoseiBoT-Depth-v0", max_episode_steps=7)
    venv.reset(seed=0), single.reset(seed=0)
    for _ in range(7):
        _, _, _, trunc, _ = venv.step(np.zeros((2, 2)))
        _, _, _, tr, _ = single.step(np.zeros(2, dtype=np.float32))
    assert trunc.all() and tr


def test_plants_follow_randomization():
    venv = PoseiBoTDepthVectorEnv(3, randomize={"thrust_gain": 0.5})
    _, info = venv.reset(seed=2)
    for i in range(3):
        env = PoseiBoTDepthEnv(randomize={"thrust_gain": 0.5})
        env.reset(seed=2 + i)
        assert venv.plant(i) == env.plant
        gain = info["plant_factors"][i, env.factor_keys.index("thrust_gain")]
        assert gain == env.plant.thrust_gain


def test_sb3_adapter_matches_batched_env_and_dummy_vec_env():
    from stable_baselines3.common.vec_env import DummyVecEnv

    from rov_gym.sb3_vec import PoseiBoTSB3VecEnv

    kwargs = {"episode_duration": 1.5, "sensor": {"dropout_rate": 0.1}}
    ours = PoseiBoTSB3VecEnv(3, **kwargs)
    dummy = DummyVecEnv([lambda: PoseiBoTDepthEnv(**kwargs)] * 3)
    batched = PoseiBoTDepthVectorEnv(3, autoreset_mode="same_step", **kwargs)
    ours.seed(4), dummy.seed(4)
    o1, o2, (o3, _) = ours.reset(), dummy.reset(), batched.reset(seed=4)
    assert np.array_equal(o1, o2) and np.array_equal(o1, o3)
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(40):
        a = actions(t, 3, 2, rng)
        ours.step_async(a), dummy.step_async(a)
        (obs1, r1, d1, i1), (obs2, r2, d2, i2) = ours.step_wait(), dummy.step_wait()
        obs3, r3, *_ = batched.step(a)
        assert np.array_equal(obs1, obs2) and np.array_equal(obs1, obs3)
        assert np.array_equal(r1, r2) and np.array_equal(d1, d2) and r1.dtype == r2.dtype
        for x, y in zip(i1, i2):
            assert set(x) == set(y)
            for key in y:
                assert np.array_equal(x[key], y[key]), key
        ends += int(d1.sum())
    assert ends >= 6  # surfacings and time limits, with terminal observations compared


def test_sb3_ppo_learns_on_the_adapter():
    import torch
    from stable_baselines3 import PPO

    from rov_gym.sb3_vec import PoseiBoTSB3VecEnv

    torch.set_num_threads(1)
    env = PoseiBoTSB3VecEnv(4, full_info=False)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=32,
        batch_size=64,
        n_epochs=1,
        seed=0,
        policy_kwargs={"net_arch": [16]},
        device="cpu",
    )
    model.learn(256)
    assert model.num_timesteps == 256
    action, _ = model.predict(env.reset(), deterministic=True)
    assert action.shape == (4, 2)


def test_render_draws_each_sub_env_as_the_single_env():
    pytest.importorskip("PIL")
    venv = PoseiBoTDepthVectorEnv(2, render_mode="rgb_array")
    singles = [PoseiBoTDepthEnv(render_mode="rgb_array") for _ in range(2)]
    venv.reset(seed=3)
    for i, env in enumerate(singles):
        env.reset(seed=3 + i)
    a = np.array([[0.3, -0.2], [-0.5, 0.1]], dtype=np.float32)
    venv.step(a)
    for i, env in enumerate(singles):
        env.step(a[i])
    frames = venv.render()
    assert len(frames) == 2 and not np.array_equal(frames[0], frames[1])
    for frame, env in zip(frames, singles):
        assert np.array_equal(frame, env.render())
    venv.close()


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_long_runs_out_of_phase_match_sync_vector_env(mode):
    # episodes longer than a block of draws (64 steps) and sub-envs reset at different
    # times: each sub-env draws its blocks at its own steps, by all reset paths
    kwargs = {"episode_duration": 9.0, "sensor": {"dropout_rate": 0.1}}
    n = 16
    venv = PoseiBoTDepthVectorEnv(n, autoreset_mode=mode, **kwargs)
    sync = SyncVectorEnv([lambda: PoseiBoTDepthEnv(**kwargs)] * n, autoreset_mode=mode)
    (o1, _), (o2, _) = venv.reset(seed=21), sync.reset(seed=21)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(1)
    resets = 0
    for t in range(220):
        a = rng.uniform(-0.2, 0.2, (n, 2)).astype(np.float32)
        a[t % n] = -1.0  # one sub-env at a time heads for the surface
        r1, r2 = venv.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            assert np.array_equal(x, y), t
        assert_same_infos(r1[4], r2[4])
        done = r1[2] | r1[3]
        if mode == AutoresetMode.DISABLED and done.any():
            (o1, i1), (o2, i2) = (
                venv.reset(options={"reset_mask": done}),
                sync.reset(options={"reset_mask": done.copy()}),
            )
            assert np.array_equal(o1, o2), t
            assert_same_infos(i1, i2)
        resets += int(done.sum())
    assert resets >= 20


# -------------------------- bad seeds, options and actions refused as in the single env
@pytest.mark.parametrize(
    "seed, needle",
    [(True, "reset(seed=...) must be None, an int or a list"), (-1, "reset(seed=...)"),
     (1.5, "reset(seed=...) must be None"), ("abc", "reset(seed=...) must be None"),
     ([0, 1], "a list of length 2"), ([0, -1, 2], "reset(seed=...)[1]"),
     (2**63 - 2, "reset(seed=...)")],
)  # fmt: skip
def test_bad_seeds_are_parameter_errors_as_in_the_single_env(seed, needle):
    from rov_gym.errors import ParameterError

    envs = PoseiBoTDepthVectorEnv(3)
    with pytest.raises(ParameterError) as exc:
        envs.reset(seed=seed)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize("options", [5, "reset_mask", {"bogus": 1}, {"reset_mask": [1, 0, 1]}])
def test_bad_reset_options_are_parameter_errors_as_in_the_single_env(options):
    from rov_gym.errors import ParameterError

    envs = PoseiBoTDepthVectorEnv(3)
    with pytest.raises(ParameterError, match=r"reset\(options=...\)|reset_mask"):
        envs.reset(options=options)


@pytest.mark.parametrize(
    "actions", [np.zeros((3, 2), complex), [["a", "b"]] * 3, [[0.0], [0.0, 0.0], [0.0, 0.0]],
                np.zeros((3, 4)), np.zeros((3, 2), bool)],
)  # fmt: skip
def test_bad_actions_are_parameter_errors_naming_the_shape(actions):
    from rov_gym.errors import ParameterError

    envs = PoseiBoTDepthVectorEnv(3)
    envs.reset(seed=0)
    with pytest.raises(ParameterError, match=r"actions must be real numbers of shape \(3, 2\)"):
        envs.step(actions)


def test_the_batched_env_refuses_what_the_single_env_refuses_at_construction():
    from rov_gym.errors import ParameterError

    with pytest.raises(ParameterError, match="randomize.thrust_gain"):
        PoseiBoTDepthVectorEnv(2, vehicle={"thrust_gain": 10.0}, randomize={"thrust_gain": 0.5})
    with pytest.raises(ParameterError, match="unknown keys"):
        PoseiBoTDepthVectorEnv(2, preview_step=3)
    with pytest.raises(ParameterError, match="unknown scenario"):
        PoseiBoTDepthVectorEnv(2, scenario="bogus")


# ------------------------------------------------------ the batched env's own arguments
def test_the_batched_env_checks_its_own_arguments():
    from rov_gym.vector import PoseiBoTDepthVectorEnv

    for kwargs, needle in (
        ({"num_envs": True}, "num_envs must be an integer in [1, 1000000], got True"),
        ({"num_envs": "8"}, "num_envs must be an integer"),
        ({"num_envs": 2, "max_episode_steps": 0}, "max_episode_steps must lie in [1, 1000000]"),
        ({"num_envs": 2, "max_episode_steps": 5.0}, "max_episode_steps must be an integer"),
        ({"num_envs": 2, "parallel": "yes"}, "parallel must be None, True or False"),
    ):
        with pytest.raises(ParameterError) as info:
            PoseiBoTDepthVectorEnv(**kwargs)
        assert needle in str(info.value)
