"""Gymnasium's SyncVectorEnv over the single env and the native batched env give the same
infos, key by key and dtype by dtype, with the same-step autoreset's
``final_info`` holding the ended episode's own info (docs/clients.md)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import rov_gym  # noqa: F401  (registers PoseiBoT-Depth-v0)

ENV_ID = "PoseiBoT-Depth-v0"


def _policy(o: np.ndarray, k: int) -> np.ndarray:
    """Sub-env 0 pushes up past the limits (clipped, surfaces), sub-env 1 holds depth."""
    a = np.zeros((2, 2), np.float32)
    a[0] = -1.5
    a[1] = np.clip(3 * (o[1, 12] - o[1, 0]), -1, 1)
    return a


def _compare(a: dict, b: dict, where: str) -> None:
    assert sorted(a) == sorted(b), where
    for key in a:
        if isinstance(a[key], dict):
            _compare(a[key], b[key], f"{where}/{key}")
            continue
        x, y = np.asarray(a[key]), np.asarray(b[key])
        assert x.dtype == y.dtype and x.shape == y.shape, (where, key, x.dtype, y.dtype)
        if x.dtype != object:
            np.testing.assert_array_equal(x, y, err_msg=f"{where}/{key}")


def test_sync_vector_env_and_native_vector_env_infos_equal_with_dtypes():
    kwargs = {"episode_duration": 3.0}
    for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        sync = SyncVectorEnv([lambda: gym.make(ENV_ID, **kwargs) for _ in range(2)],
                             autoreset_mode=mode)  # fmt: skip
        native = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                              autoreset_mode=mode, **kwargs)  # fmt: skip
        (o1, i1), (o2, i2) = sync.reset(seed=[3, 4]), native.reset(seed=[3, 4])
        _compare(i1, i2, f"{mode} reset")
        np.testing.assert_array_equal(o1, o2)
        assert i1["action_clipped"].dtype == np.bool_
        ended, finals = False, 0
        for k in range(40):
            a = _policy(o1, k)
            r1, r2 = sync.step(a), native.step(a)
            o1 = r1[0]
            for x, y in zip(r1[:4], r2[:4]):
                np.testing.assert_array_equal(x, y)
            _compare(r1[4], r2[4], f"{mode} step {k}")
            ended |= bool(r1[2].any() or r1[3].any())
            if mode == AutoresetMode.SAME_STEP and r1[2][0]:
                # the info is the reset's; the ended episode's reason is in final_info
                assert r1[4]["termination_reason"][0] == 0
                assert r1[4]["final_info"]["termination_reason"][0] == 1  # surfaced
                finals += 1
        assert ended and (finals > 0) == (mode == AutoresetMode.SAME_STEP)
        sync.close()
        native.close()


def _compare_steps(r1: tuple, r2: tuple, where: str) -> None:
    """Two step (or reset) results: the same arrays and dtypes, the same info keys, dtypes
    and values (the final observations of a same-step autoreset element by element)."""
    for name, x, y in zip(("obs", "reward", "terminated", "truncated"), r1[:-1], r2[:-1]):
        assert x.dtype == y.dtype, (where, name, x.dtype, y.dtype)
        np.testing.assert_array_equal(x, y, err_msg=f"{where} {name}")
    _compare(r1[-1], r2[-1], where)
    if "final_obs" in r1[-1]:
        for x, y in zip(r1[-1]["final_obs"], r2[-1]["final_obs"]):
            assert (x is None and y is None) or np.array_equal(x, y), where


@pytest.mark.parametrize("mode", list(AutoresetMode), ids=lambda m: m.value)
def test_native_vector_env_equals_sync_vector_env_when_an_episode_terminates_on_its_last_step(
    mode,
):
    # 64 sub-envs of 50-step episodes driven at random: some leave the pool on step 50
    # itself; both flags are then True in both envs (the env's rule is TimeLimit's)
    n, steps = 64, 50
    kwargs = {"episode_duration": 5.0}
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **kwargs)  # fmt: skip
    native = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                          autoreset_mode=mode, **kwargs)  # fmt: skip
    assert sync.envs[0].get_wrapper_attr("_max_episode_steps") == steps  # its TimeLimit applies
    _compare_steps(sync.reset(seed=0), native.reset(seed=0), f"{mode} reset")
    rng = np.random.default_rng(1)
    last_step_terminations = 0
    for k in range(steps + 3):
        a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        r1, r2 = sync.step(a), native.step(a)
        _compare_steps(r1, r2, f"{mode} step {k}")
        if mode == AutoresetMode.DISABLED and (r1[2] | r1[3]).any():
            mask = r1[2] | r1[3]
            _compare_steps(sync.reset(options={"reset_mask": mask}),
                           native.reset(options={"reset_mask": mask.copy()}),
                           f"{mode} reset at {k}")  # fmt: skip
        both = r1[2] & r1[3]
        if both.any():
            info = r1[4]["final_info"] if mode == AutoresetMode.SAME_STEP else r1[4]
            assert np.all(info["step"][both] == steps), k  # both flags: the last step only
            last_step_terminations += int(both.sum())
    assert last_step_terminations >= 1  # the case compared did occur
    sync.close()
    native.close()


def test_make_reads_the_class_metadata_rgb_array_list_and_max_episode_steps():
    import pytest

    pytest.importorskip("rov_gym.render")
    env = gym.make(ENV_ID, render_mode="rgb_array_list", episode_duration=0.3)
    assert env.unwrapped.n_steps == env.get_wrapper_attr("_max_episode_steps") == 3
    assert env.spec.max_episode_steps is None  # the registry's
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(2, np.float32))
    frames = env.render()  # RenderCollection: every frame since the reset
    assert isinstance(frames, list) and len(frames) == 4
    assert frames[0].ndim == 3 and frames[0].shape[2] == 3
    env.close()
