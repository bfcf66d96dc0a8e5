"""The agent directory format: round trip, and every kind of damage refused with a clear error."""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
safetensors_torch = pytest.importorskip("safetensors.torch")

import rov_gym  # noqa: E402, F401
from rov_gym.train.agent_io import AgentFormatError, load_agent, save_agent  # noqa: E402

ENV_ID = "PoseiBoT-Depth-v0"


def _saved(tmp_path: Path, algo: str, normalize: bool = True) -> tuple[Path, object, object]:
    import torch.nn as nn
    from stable_baselines3 import PPO, SAC, TD3
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = DummyVecEnv([lambda: gym.make(ENV_ID)])
    vn = None
    if normalize:
        venv = vn = VecNormalize(venv)
        venv.reset()
        for _ in range(50):  # some statistics that are not the identity
            venv.step(np.array([venv.action_space.sample()]))
    cls = {"ppo": PPO, "sac": SAC, "td3": TD3}[algo]
    kwargs = {"net_arch": [16], "activation_fn": nn.ReLU}
    model = cls("MlpPolicy", venv, policy_kwargs=kwargs, seed=1, device="cpu")
    path = save_agent(
        tmp_path / algo,
        algo=algo,
        model=model,
        vec_normalize=vn,
        env_id=ENV_ID,
        env_kwargs={},
        hyperparameters={"policy_kwargs": {"net_arch": [16]}},
        seed=1,
        timesteps=0,
    )
    return path, model, vn


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
@pytest.mark.parametrize("normalize", [True, False])
def test_round_trip_gives_the_models_actions(tmp_path, algo, normalize):
    path, model, vn = _saved(tmp_path, algo, normalize)
    agent = load_agent(path)
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=5)
    for _ in range(20):
        want = model.predict(vn.normalize_obs(obs) if vn else obs, deterministic=True)[0]
        got, state = agent.predict(obs)
        assert state is None and got.dtype == np.float32
        np.testing.assert_array_equal(got, want.astype(np.float32))
        obs, *_ = env.step(got)
    files = sorted(p.name for p in path.iterdir())
    assert files == ["metadata.json", "model.safetensors", "normalization.json"]
    if algo != "ppo":  # critics are not needed to act and stay out of the shipped file
        names = safetensors_torch.load_file(path / "model.safetensors").keys()
        assert all(n.startswith("actor.") for n in names)


def test_loading_does_not_move_the_global_torch_rng(tmp_path):
    import torch

    path, *_ = _saved(tmp_path, "sac")
    torch.manual_seed(7)
    expected = torch.rand(3)
    torch.manual_seed(7)
    load_agent(path)
    assert torch.equal(torch.rand(3), expected)


def _edit_json(path: Path, edit) -> None:
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))


def _wrong_shape(p: Path) -> None:
    tensors = safetensors_torch.load_file(p / "model.safetensors")
    key = "action_net.weight"
    tensors[key] = tensors[key][:, :5].contiguous()
    safetensors_torch.save_file(tensors, p / "model.safetensors")


def _nan_weight(p: Path) -> None:
    tensors = safetensors_torch.load_file(p / "model.safetensors")
    tensors["action_net.bias"][0] = float("nan")
    safetensors_torch.save_file(tensors, p / "model.safetensors")


def _missing_tensor(p: Path) -> None:
    tensors = safetensors_torch.load_file(p / "model.safetensors")
    del tensors["log_std"]
    safetensors_torch.save_file(tensors, p / "model.safetensors")


def _pickle_weights(p: Path) -> None:
    (p / "model.safetensors").write_bytes(pickle.dumps({"a": 1}, protocol=4))


def _nan_json(p: Path) -> None:
    text = (p / "normalization.json").read_text()
    data = json.loads(text)
    data["obs_mean"][0] = 1.5
    (p / "normalization.json").write_text(json.dumps(data).replace("1.5", "NaN", 1))


TAMPERING = {
    "missing metadata": (lambda p: (p / "metadata.json").unlink(), "metadata.json", "missing"),
    "metadata not JSON": (
        lambda p: (p / "metadata.json").write_text("{not json"),
        "metadata.json",
        "not valid JSON",
    ),
    "metadata missing algo": (
        lambda p: _edit_json(p / "metadata.json", lambda d: d.pop("algo")),
        "metadata.json",
        "'algo'",
    ),
    "unknown algo": (
        lambda p: _edit_json(p / "metadata.json", lambda d: d.update(algo="dqn")),
        "metadata.json",
        "dqn",
    ),
    "code as activation": (
        lambda p: _edit_json(
            p / "metadata.json",
            lambda d: d["policy"]["policy_kwargs"].update(activation_fn="os.system"),
        ),
        "metadata.json",
        "activation_fn",
    ),
    "unknown policy kwarg": (
        lambda p: _edit_json(
            p / "metadata.json",
            lambda d: d["policy"]["policy_kwargs"].update(features_extractor_class="Evil"),
        ),
        "metadata.json",
        "features_extractor_class",
    ),
    "wrong tensor shape": (_wrong_shape, "model.safetensors", "shape"),
    "non-finite weight": (_nan_weight, "model.safetensors", "non-finite"),
    "missing tensor": (_missing_tensor, "model.safetensors", "log_std"),
    "pickle as weights": (_pickle_weights, "model.safetensors", "pickle"),
    "missing weights": (
        lambda p: (p / "model.safetensors").unlink(),
        "model.safetensors",
        "missing",
    ),
    "stray pickle file": (
        lambda p: (p / "vecnormalize.pkl").write_bytes(pickle.dumps([1])),
        "vecnormalize.pkl",
        "pickle",
    ),
    "normalization NaN": (_nan_json, "normalization.json", "not valid JSON"),
    "normalization wrong length": (
        lambda p: _edit_json(p / "normalization.json", lambda d: d["obs_var"].pop()),
        "normalization.json",
        "obs_var",
    ),
    "negative variance": (
        lambda p: _edit_json(p / "normalization.json", lambda d: d["obs_var"].__setitem__(0, -1.0)),
        "normalization.json",
        "non-negative",
    ),
}


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    path, *_ = _saved(tmp_path_factory.mktemp("agent"), "ppo")
    return path


@pytest.mark.parametrize("case", sorted(TAMPERING))
def test_damaged_agent_dirs_are_refused_naming_file_and_problem(pristine, tmp_path, case):
    damage, file_name, needle = TAMPERING[case]
    path = tmp_path / "agent"
    shutil.copytree(pristine, path)
    load_agent(path)  # intact before the damage
    damage(path)
    with pytest.raises(AgentFormatError) as exc:
        load_agent(path)
    message = str(exc.value)
    assert file_name in message and needle in message
    assert isinstance(exc.value, ValueError)


def test_torch_file_read_with_weights_only(pristine, tmp_path):
    import torch

    path = tmp_path / "agent"
    shutil.copytree(pristine, path)
    reference = load_agent(path)
    tensors = safetensors_torch.load_file(path / "model.safetensors")
    (path / "model.safetensors").unlink()
    torch.save(tensors, path / "model.pt")
    obs = gym.make(ENV_ID).reset(seed=2)[0]
    np.testing.assert_array_equal(load_agent(path).predict(obs)[0], reference.predict(obs)[0])

    class Payload:
        def __reduce__(self):
            return (print, ("executed",))

    torch.save({"x": Payload()}, path / "model.pt")
    with pytest.raises(AgentFormatError, match="refused without running anything") as e:
        load_agent(path)
    # torch's own hint (re-run with weights_only=False, which would run the payload) is
    # not passed on to the user
    assert "weights_only=False" not in str(e.value)


SHIPPED = Path(__file__).resolve().parents[1] / "eval" / "agents"


@pytest.mark.parametrize(
    "family, algo",
    [("ppo", "ppo"), ("sac", "sac"), ("td3", "td3"), ("ppo-randomized", "ppo"),
     ("ppo-memory-current", "ppo")],  # fmt: skip
)
def test_shipped_families_load_safely_and_record_their_training(family, algo):
    runs = sorted(p.name for p in (SHIPPED / family).iterdir())
    assert runs == [f"seed_{k}" for k in range(5)]  # five training seeds, nothing else
    for k, name in enumerate(runs):
        agent = load_agent(SHIPPED / family / name)
        meta = agent.metadata
        assert meta["algo"] == algo and meta["env_id"] == ENV_ID
        assert meta["training"]["run_wall_time_s"] > 0
        assert meta["training"]["run_timesteps"] >= meta["timesteps"] > 0
        assert meta["seed"] == k
        assert meta["hyperparameters"]["env_wrapper"]  # trained through the transforms
        assert sorted(meta["test_evaluation"]["seeds"]) == list(range(1000, 1010))
        files = [p for p in (SHIPPED / family / name).iterdir() if p.is_file()]
        assert sum(p.stat().st_size for p in files) < 500_000
        obs, _ = gym.make(ENV_ID).reset(seed=1000)
        action, _ = agent.predict(obs)
        assert action.shape == (2,) and action.dtype == np.float32
        assert np.all(np.abs(action) <= 1.0)


def test_shipped_ppo_tracks_depth_better_than_pd():
    baselines = pytest.importorskip("rov_gym.baselines")
    from rov_gym.train.compare import score_agent

    seeds = (1000, 1001)
    ppo = score_agent(load_agent(SHIPPED / "ppo" / "seed_0"), {}, seeds)
    pd = score_agent(baselines.make_agent("pd", gym.make(ENV_ID)), {}, seeds)
    assert ppo["mse_z"] < pd["mse_z"] and ppo["cost"] < pd["cost"]
    assert ppo["terminations"] == 0
