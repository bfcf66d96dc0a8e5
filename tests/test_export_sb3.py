"""Agents trained elsewhere with stable-baselines3: export to the agent format (train/export_sb3)."""

from __future__ import annotations

import importlib.util
import json

import gymnasium as gym
import numpy as np
import pytest
from child_limits import temporaries

import rov_gym  # noqa: F401
from rov_gym.cli_args import EXIT_USAGE

ENV_ID = "PoseiBoT-Depth-v0"
needs_rl = pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None, reason="needs rov-gym[rl]"
)


# ====================================================== agents trained elsewhere (SB3)
@needs_rl
def test_an_sb3_model_with_vecnormalize_reaches_the_leaderboard_through_export(tmp_path,
                                                                               capsys):  # fmt: skip
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from rov_gym.eval.cli import main as leaderboard
    from rov_gym.train.agent_io import load_agent
    from rov_gym.train.export_sb3 import main as export

    kwargs = {"episode_duration": 2.0}
    venv = VecNormalize(DummyVecEnv([lambda: gym.make(ENV_ID, **kwargs)]), gamma=0.99)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs={"net_arch": [8]})  # fmt: skip
    model.learn(64)
    model.save(tmp_path / "mine.zip")
    venv.save(tmp_path / "vecnormalize.pkl")
    out = tmp_path / "agents" / "mine"
    argv = [str(tmp_path / "mine.zip"), str(out), "--vecnormalize",
            str(tmp_path / "vecnormalize.pkl"), "--env-kwargs", json.dumps(kwargs)]  # fmt: skip
    assert export(argv) == 0
    agent = load_agent(out)
    assert agent.normalization["norm_obs"] is True and agent.metadata["algo"] == "ppo"
    assert agent.metadata["env_kwargs"] == kwargs
    env = gym.make(ENV_ID, **kwargs)
    obs, _ = env.reset(seed=3)
    for _ in range(5):  # the saved normalization is applied as VecNormalize applies it
        expected = model.predict(venv.normalize_obs(obs), deterministic=True)[0]
        x = agent.normalize_observation(obs)  # the saved weights act as the model does...
        np.testing.assert_array_equal(agent.policy.predict(x, deterministic=True)[0], expected)
        # ...and the agent's float64 action path (train/inference.py) to float32 rounding
        np.testing.assert_allclose(agent.predict(obs)[0], expected, rtol=0, atol=1e-6)
        obs, *_ = env.step(expected)
    # OUT follows the output-folder rules: refused, then replaced whole with --force
    (out / "stale.txt").write_text("from an earlier export")
    assert export(argv) == EXIT_USAGE
    assert "OUT" in capsys.readouterr().err and (out / "stale.txt").exists()
    assert export([*argv, "--force"]) == 0
    assert not (out / "stale.txt").exists() and temporaries(out.parent, "mine") == []
    capsys.readouterr()
    rc = leaderboard(
        ["--agents", str(out), "--scenarios", "paper", "--seeds", "0", "--no-progress",
         "--out", str(tmp_path / "board")]
    )  # fmt: skip
    lines = capsys.readouterr().out.splitlines()
    assert rc == 0 and any(line.split()[:1] == ["mine"] for line in lines)


@needs_rl
def test_export_refuses_bad_input_before_writing(tmp_path, capsys):
    from stable_baselines3 import SAC

    from rov_gym.train.agent_io import load_agent
    from rov_gym.train.export_sb3 import main as export

    model = SAC("MlpPolicy", gym.make(ENV_ID, episode_duration=2.0), buffer_size=100, seed=0,
                device="cpu", policy_kwargs={"net_arch": [8]})  # fmt: skip
    model.save(tmp_path / "sac.zip")
    zip_ = str(tmp_path / "sac.zip")
    for argv, needle in (
        ([str(tmp_path / "none.zip"), "out"], "no such file"),
        ([zip_, "out", "--env-kwargs", '{"substeps": 1e9}'], "substeps must be an integer"),
        ([zip_, "out", "--env-kwargs", "[1]"], "--env-kwargs must be a JSON object"),
        ([zip_, "out", "--env-kwargs", '{"preview_steps": 3}'], "the model observes shape (33,)"),
        ([zip_, "out", "--vecnormalize", str(tmp_path / "none.pkl")], "no such file"),
        ([zip_, "out", "--algo", "ppo"], "cannot be loaded as a PPO model"),
    ):
        assert export([*argv[:1], str(tmp_path / argv[1]), *argv[2:]]) == EXIT_USAGE
        assert needle in capsys.readouterr().err
        assert not (tmp_path / "out").exists()
    assert export([zip_, str(tmp_path / "out")]) == 0  # the algorithm found from the file
    assert load_agent(tmp_path / "out").metadata["algo"] == "sac"
