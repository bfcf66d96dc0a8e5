"""The memory transforms: the MPC's thrust-lag estimate, the error integral, the history window.

Their arithmetic against the env's own state, one env against the batched env across
autoresets (terminal observations included), their validation, and the loaded agent
forgetting at each episode start.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym import obs as O  # noqa: N812
from rov_gym.wrappers import (
    ErrorIntegral,
    HistoryWindow,
    ThrustLagEstimate,
    Wrapped,
    from_specs,
    vec_wrapped,
    with_gamma,
)

MEMORY = [
    {"name": "TrimAction", "kwargs": {"scale": 20.0}},
    {"name": "RelativeObservation"},
    {"name": "DiscountedTermination", "kwargs": {"gamma": 0.99}},
    {"name": "ThrustLagEstimate"},
    {"name": "ErrorIntegral", "kwargs": {"bound": 0.5}},
    {"name": "HistoryWindow", "kwargs": {"horizon": 3, "size": 8}},
]


def test_thrust_lag_estimate_is_the_thrust_the_env_produces():
    # nominal plant, no delay: the MPC's recurrence over the observed commands is the env's
    # own first-order lag, exactly (T_hat(k) = d T_hat(k-1) + (1 - d) u(k-1))
    env = gym.make("PoseiBoT-Depth-v0")
    cfg = env.unwrapped.config
    lag = ThrustLagEstimate(config=cfg)
    assert lag.decay == pytest.approx(math.exp(-0.1 / 0.1))
    obs, _ = env.reset(seed=3)
    first = lag.append(obs, obs[:0])
    np.testing.assert_allclose(first * 10.0 + lag.trim, 0.0, atol=1e-6)  # zero thrust at start
    rng = np.random.default_rng(0)
    for _ in range(30):
        obs, _, _, _, info = env.step(rng.uniform(-0.1, 0.1, 2).astype(np.float32))
        estimate = lag.append(obs, obs[:0]) * lag.scale + lag.trim
        np.testing.assert_allclose(estimate, info["thrust"][2:4], rtol=1e-6, atol=1e-6)


def test_error_integral_sums_the_depth_error_and_clips_it():
    t = ErrorIntegral(bound=0.3, scale=2.0, dt=0.1, n_act=2)
    obs = np.zeros(O.size(2, 2))
    obs[O.DEPTH], obs[O.reference_now(2)] = 1.5, 0.5  # 1 m too deep
    values = [float(t.append(obs, obs[:0])[0]) for _ in range(5)]
    assert values == pytest.approx([0.05, 0.1, 0.15, 0.15, 0.15])  # 0.1 m s a step, clip 0.3
    t.reset()
    assert float(t.append(obs, obs[:0])[0]) == pytest.approx(0.05)


def test_history_window_appends_the_previous_frames_oldest_first():
    h = HistoryWindow(horizon=2, size=2)
    frames = [np.array([k, 10.0 * k, -1.0]) for k in (1, 2, 3)]
    out = [h.append(f, f) for f in frames]
    np.testing.assert_array_equal(out[0][3:], [0, 0, 0, 0])  # zeros before the start
    np.testing.assert_array_equal(out[1][3:], [0, 0, 1, 10])
    np.testing.assert_array_equal(out[2][3:], [1, 10, 2, 20])
    assert h.observation_size(3) == 3 + 4


def test_batched_reset_clears_only_the_masked_rows():
    h = HistoryWindow(horizon=1)
    batch = np.array([[1.0, 2.0], [3.0, 4.0]])
    h.append(batch, batch)
    h.reset(np.array([True, False]))
    out = h.append(batch, batch)
    np.testing.assert_array_equal(out[:, 2:], [[0.0, 0.0], [3.0, 4.0]])


def test_one_env_and_the_batched_env_remember_the_same_across_autoresets():
    from rov_gym.sb3_vec import PoseiBoTSB3VecEnv

    kwargs = {"episode_duration": 2.0, "randomize": {"thrust_gain": 0.1}}
    venv = PoseiBoTSB3VecEnv(3, full_info=False, **kwargs)
    venv.seed([11, 12, 13])
    cfg = gym.make("PoseiBoT-Depth-v0", **kwargs).unwrapped.config
    wrapped = vec_wrapped(venv, MEMORY, cfg)
    singles = [Wrapped(gym.make("PoseiBoT-Depth-v0", **kwargs), MEMORY) for _ in range(3)]
    obs_v = wrapped.reset()
    obs_s = [s.reset(seed=k)[0] for s, k in zip(singles, (11, 12, 13))]
    assert wrapped.observation_space.shape == singles[0].observation_space.shape
    np.testing.assert_array_equal(obs_v, np.stack(obs_s))
    rng = np.random.default_rng(1)
    resets = 0
    for _ in range(45):  # 20 steps an episode: two autoresets of every sub-env
        a = rng.uniform(-0.3, 0.3, (3, 2)).astype(np.float32)
        wrapped.step_async(a)
        ov, _, dv, iv = wrapped.step_wait()
        for i, s in enumerate(singles):
            o, _, te, tr, _ = s.step(a[i])
            if te or tr:
                assert dv[i]
                np.testing.assert_allclose(iv[i]["terminal_observation"], o, atol=1e-6)
                o, _ = s.reset()  # the single env continues from its own generator
                resets += 1
            np.testing.assert_allclose(ov[i], o, atol=1e-6)
    assert resets == 6


def test_memory_parameters_are_checked():
    with pytest.raises(ValueError, match="decay must be a number in"):
        ThrustLagEstimate(decay=1.0, trim=[2.0, 2.0], limit=100.0)
    with pytest.raises(ValueError, match="scale must be a finite number"):
        ThrustLagEstimate(scale=float("nan"), decay=0.3, trim=[2.0, 2.0], limit=100.0)
    with pytest.raises(ValueError, match="bound must be a finite number"):
        ErrorIntegral(bound=-1.0, dt=0.1, n_act=2)
    with pytest.raises(ValueError, match="needs n_act 2 or 4"):
        ErrorIntegral(dt=0.1, n_act=3)
    with pytest.raises(ValueError, match="horizon must be an integer in"):
        HistoryWindow(horizon=0)
    with pytest.raises(ValueError, match="RelativeObservation must come before ThrustLagEstimate"):
        Wrapped(gym.make("PoseiBoT-Depth-v0"), [{"name": "ThrustLagEstimate"},
                                                {"name": "RelativeObservation"}])  # fmt: skip


def test_specs_rebuild_the_memory_transforms_from_json_alone():
    cfg = gym.make("PoseiBoT-Depth-v0").unwrapped.config
    pipeline = from_specs(MEMORY, cfg)
    rebuilt = from_specs(pipeline.specs())  # no config: every number is in the JSON
    assert rebuilt.specs() == pipeline.specs()
    env = gym.make("PoseiBoT-Depth-v0")
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        np.testing.assert_array_equal(pipeline.observation(obs), rebuilt.observation(obs))
        obs = env.step(np.zeros(2, np.float32))[0]


def test_discounted_termination_follows_the_learners_gamma():
    specs = with_gamma([{"name": "TrimAction"}, {"name": "DiscountedTermination"}], 0.97)
    assert specs[1] == {"name": "DiscountedTermination", "kwargs": {"gamma": 0.97}}
    assert with_gamma([{"DiscountedTermination": {"gamma": 0.97}}], 0.97)[0][
        "DiscountedTermination"
    ]
    with pytest.raises(ValueError, match="differs from the algorithm's gamma 0.99"):
        with_gamma([{"name": "DiscountedTermination", "kwargs": {"gamma": 0.95}}], 0.99)


def test_a_loaded_agent_forgets_at_each_episode_start(tmp_path):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from rov_gym.train.agent_io import load_agent, save_agent

    env = Wrapped(gym.make("PoseiBoT-Depth-v0"), MEMORY)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=0)
    specs = env.pipeline.specs()
    save_agent(tmp_path, algo="ppo", model=model, vec_normalize=None,
               env_id="PoseiBoT-Depth-v0", env_kwargs={}, hyperparameters={}, seed=0,
               timesteps=0, wrappers=specs)  # fmt: skip
    agent = load_agent(tmp_path)
    raw = gym.make("PoseiBoT-Depth-v0")
    obs, _ = raw.reset(seed=4)
    first = agent.predict(obs)[0]
    later = obs
    for _ in range(10):
        later = raw.step(agent.predict(later)[0])[0]
    assert not np.array_equal(agent.predict(obs)[0], first)  # remembers the episode so far
    agent.reset()
    np.testing.assert_array_equal(agent.predict(obs)[0], first)


def test_yaml_files_name_the_memory_transforms_as_rl_zoo_does():
    pytest.importorskip("yaml")
    from rov_gym.train import hyperparams as hpmod

    hp = hpmod.validate("ppo", {"env_wrapper": [
        "rov_gym.wrappers.RelativeObservationWrapper",
        "rov_gym.wrappers.ThrustLagEstimateWrapper",
        {"rov_gym.wrappers.ErrorIntegralWrapper": {"bound": 2.0}},
        {"HistoryWindow": {"horizon": 2, "size": 8}},
    ]})  # fmt: skip
    names = [w["name"] for w in hp["env_wrapper"]]
    assert names == ["RelativeObservation", "ThrustLagEstimate", "ErrorIntegral", "HistoryWindow"]
    env = Wrapped(gym.make("PoseiBoT-Depth-v0"), hp["env_wrapper"])
    assert env.observation_space.shape == (6 + 2 + 20 + 2 + 1 + 16,)


def test_the_task_observation_is_the_scoring_envs_trim_and_thrust_weight():
    from rov_gym.scenarios import get_scenario
    from rov_gym.transform import active_trim
    from rov_gym.wrappers import from_specs

    specs = [{"name": "TaskObservation", "kwargs": {}}]
    seen = {}
    for name in ("paper", "heavy-payload"):
        env = gym.make("PoseiBoT-Depth-v0", **get_scenario(name).env_kwargs)
        config = env.unwrapped.config
        obs, _ = env.reset(seed=0)
        pipeline = from_specs(specs, config)
        out = pipeline.observation(obs)
        assert out.shape == (obs.shape[0] + 2,)
        np.testing.assert_array_equal(out[:-2], obs)
        seen[name] = out[-2:]
        trim = float(np.mean(active_trim(config))) / float(config.vehicle.thrust_limit)
        assert out[-2] == pytest.approx(trim, rel=1e-6)
        # recorded values are data: rebuilt for another env, the transform takes that env's
        other = from_specs(pipeline.specs(), gym.make("PoseiBoT-Depth-v0").unwrapped.config)
        assert other.observation(obs)[-1] == 0.0
        env.close()
    assert seen["paper"][1] == 0.0 and seen["heavy-payload"][1] == pytest.approx(-1.0)
    assert seen["paper"][0] > 0.0 > seen["heavy-payload"][0]  # 2 N down, 71 N up


def test_a_task_observation_without_a_config_needs_both_numbers():
    from rov_gym.memory_transforms import TaskObservation

    with pytest.raises(ValueError, match="trim_fraction and thrust_weight"):
        TaskObservation(trim_fraction=0.1)
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        TaskObservation(trim_fraction=1.5, thrust_weight=0.01)
    batch = TaskObservation(trim_fraction=-0.5, thrust_weight=0.001)
    out = batch.append(np.zeros((3, 4)), np.zeros((3, 4)))
    np.testing.assert_allclose(out[:, -2:], [[-0.5, -1.0]] * 3)
