"""The agent directory format: round trip, and every kind of damage refused with a clear error."""

from __future__ import annotations

import json
import os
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
        # the saved weights in torch give the model's action bit for bit; the agent acts
        # through the float64 path (train/inference.py), the same action to float32 rounding
        x = agent.normalize_observation(obs)
        np.testing.assert_array_equal(agent.policy.predict(x, deterministic=True)[0], want)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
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
    "family, algo, n_runs",
    [("ppo", "ppo", 5), ("sac", "sac", 5), ("td3", "td3", 5), ("ppo-randomized", "ppo", 5),
     ("ppo-residual", "ppo", 3), ("ppo-generalist", "ppo", 5)],
)  # fmt: skip
def test_shipped_families_load_safely_and_record_their_training(family, algo, n_runs):
    runs = sorted(p.name for p in (SHIPPED / family).iterdir())
    assert runs == [f"seed_{k}" for k in range(n_runs)]  # the training seeds, nothing else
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


# ----------------------------------- hostile agent folders and bad observations refused
SHIPPED_PPO = SHIPPED / "ppo" / "seed_0"
GIB2 = 2 * 1024**3


def _sparse(p: Path, name: str) -> None:
    with open(p / name, "ab") as f:  # 2 GB that take no disk: nothing may read them whole
        f.truncate(GIB2)


def _wrappers(p: Path, edit) -> None:
    _edit_json(p / "wrappers.json", edit)


def _float64_tensor(p: Path) -> None:
    import torch

    tensors = safetensors_torch.load_file(p / "model.safetensors")
    key = "action_net.bias"
    tensors[key] = tensors[key].to(torch.float64)
    tensors[key][0] = 1e300  # finite in float64, inf in the float32 the policy holds
    safetensors_torch.save_file(tensors, p / "model.safetensors")


def _big_arch(p: Path) -> None:
    _edit_json(
        p / "metadata.json",
        lambda d: d["policy"]["policy_kwargs"].update(net_arch={"pi": [4096] * 12, "vf": [64]}),
    )


def _symlink(p: Path, target: str) -> None:
    (p / "wrappers.json").unlink()
    (p / "wrappers.json").symlink_to(target)


HARDENING = {
    "metadata nested 200,000 deep": (
        lambda p: (p / "metadata.json").write_text("[" * 200_000), "metadata.json", "levels deep"
    ),
    "wrappers with 1e400": (
        lambda p: (p / "wrappers.json").write_text('[{"name": "RewardScale", "kwargs": '
                                                   '{"scale": 1e400}}]'),
        "wrappers.json", "does not fit a float64",
    ),
    "sparse 2 GB metadata": (lambda p: _sparse(p, "metadata.json"), "metadata.json", "bytes, more"),
    "sparse 2 GB wrappers": (lambda p: _sparse(p, "wrappers.json"), "wrappers.json", "bytes, more"),
    "sparse 2 GB weights": (
        lambda p: _sparse(p, "model.safetensors"), "model.safetensors", "bytes, more"
    ),
    "wrapper kwargs a list": (
        lambda p: _wrappers(p, lambda d: d[0].update(kwargs=[1, 2])), "wrappers.json",
        "kwargs must be a mapping",
    ),
    "wrapper limit 0": (
        lambda p: _wrappers(p, lambda d: d[0]["kwargs"].update(limit=0)), "wrappers.json",
        "TrimAction limit",
    ),
    "wrapper limit -100": (
        lambda p: _wrappers(p, lambda d: d[0]["kwargs"].update(limit=-100)), "wrappers.json",
        "TrimAction limit",
    ),
    "wrapper trim 1e308": (
        lambda p: _wrappers(p, lambda d: d[0]["kwargs"].update(trim=[1e308, 1.0])),
        "wrappers.json", "within +-limit",
    ),
    "wrapper n_act 4": (
        lambda p: _wrappers(p, lambda d: d[1]["kwargs"].update(n_act=4)), "wrappers.json",
        "does not match the env",
    ),
    "wrappers in an order Wrapped refuses": (
        lambda p: _wrappers(p, lambda d: d.reverse()), "wrappers.json", "must come",
    ),
    "float64 weight inf in float32": (_float64_tensor, "model.safetensors", "non-finite values in float32"),
    "env_kwargs mass -1": (
        lambda p: _edit_json(p / "metadata.json", lambda d: d["env_kwargs"].update(vehicle={"mass": -1})),
        "metadata.json", "env_kwargs are refused by PoseiBoT-Depth-v0: mass must lie in",
    ),
    "env_kwargs unknown key": (
        lambda p: _edit_json(p / "metadata.json", lambda d: d["env_kwargs"].update(mass=-1)),
        "metadata.json", "unknown keys ['mass']",
    ),
    "env_id CartPole": (
        lambda p: _edit_json(p / "metadata.json", lambda d: d.update(env_id="CartPole-v1")),
        "metadata.json", "'env_id' must be one of ['PoseiBoT-Depth-v0']",
    ),
    "epsilon 1e-320": (
        lambda p: _edit_json(p / "normalization.json", lambda d: d.update(epsilon=1e-320)),
        "normalization.json", "'epsilon' must be a number in [1e-12, 1]",
    ),
    "obs_mean 1e308": (
        lambda p: _edit_json(p / "normalization.json", lambda d: d["obs_mean"].__setitem__(0, 1e308)),
        "normalization.json", "inside the observation space",
    ),
    "obs_var 1e308": (
        lambda p: _edit_json(p / "normalization.json", lambda d: d["obs_var"].__setitem__(0, 1e308)),
        "normalization.json", "'obs_var'[0]",
    ),
    "dangling wrappers symlink": (lambda p: _symlink(p, "nowhere.json"), "wrappers.json", "symbolic link"),
    "looping wrappers symlink": (lambda p: _symlink(p, "wrappers.json"), "wrappers.json", "symbolic link"),
    "symlink to a good file": (
        lambda p: (shutil.copy(p / "wrappers.json", p / "w.json"), _symlink(p, "w.json")),
        "wrappers.json", "symbolic link",
    ),
    "FIFO as metadata": (
        lambda p: ((p / "metadata.json").unlink(), os.mkfifo(p / "metadata.json")),
        "metadata.json", "not a regular file",
    ),
    "12 x 4096 layers": (_big_arch, "metadata.json", "it was not built"),
    "policy spaces unlike the env's": (
        lambda p: _edit_json(p / "metadata.json", lambda d: d["env_kwargs"].update(preview_steps=3)),
        "metadata.json", "do not match the env of env_kwargs",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(HARDENING))
def test_hostile_agent_dirs_are_refused_in_one_line_before_any_policy_is_built(
    tmp_path, case, monkeypatch
):
    import rov_gym.train.agent_io as agent_io

    damage, file_name, needle = HARDENING[case]
    path = tmp_path / "agent"
    shutil.copytree(SHIPPED_PPO, path)
    load_agent(path)  # intact before the damage
    damage(path)

    def never(*a, **k):
        raise AssertionError("a policy was built")

    monkeypatch.setattr(agent_io, "_build_policy", never)
    with pytest.raises(AgentFormatError) as exc:
        load_agent(path)
    message = str(exc.value)
    assert file_name in message and needle in message, message
    assert "\n" not in message and isinstance(exc.value, ValueError)


@pytest.mark.parametrize("observation", [["a"] * 28, np.zeros((2, 2, 28)), [[0.0], [0.0, 1.0]]])
def test_predict_refuses_what_is_not_an_observation_in_one_line(observation):
    from rov_gym.errors import ParameterError

    agent = load_agent(SHIPPED_PPO)
    with pytest.raises(ParameterError, match="observation must be real numbers"):
        agent.predict(observation)


# ------------------------------------------------ the JSON depth check, linear in the text
def _depth_reference(text: str) -> int:
    """The nesting depth of ``text`` by a plain character loop (strings skipped)."""
    depth = deepest = 0
    inside = escaped = False
    for ch in text:
        if inside:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                inside = False
        elif ch == '"':
            inside = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


@pytest.mark.parametrize("chunk", [1, 2, 3, 7, 1 << 20])
def test_json_depth_skips_strings_and_escapes_across_chunks(chunk):
    import json
    import random

    from rov_gym.train.agent_checks import json_depth

    rng = random.Random(chunk)
    texts = ['{"a": "[[[", "b": ["\\\\", "\\"[", [1, {"c": "\\\\\\"{"}]]}', '"[[[\\\\"]', "[]"]
    for _ in range(200):  # random documents whose strings hold brackets, quotes, backslashes

        def value(level):
            kind = rng.random()
            if level > 5 or kind < 0.3:
                return "".join(rng.choice('[]{}"\\ab') for _ in range(rng.randint(0, 6)))
            if kind < 0.65:
                return [value(level + 1) for _ in range(rng.randint(0, 3))]
            return {str(i): value(level + 1) for i in range(rng.randint(0, 3))}

        texts.append(json.dumps(value(0)))
    for text in texts:
        assert json_depth(text.encode(), chunk) == _depth_reference(text), text


def test_json_depth_of_a_16_mib_string_needs_memory_in_proportion_to_it(tmp_path):
    # old: the regular expression of the check took about 1.95 GB for this file
    code = """
import json, resource
from pathlib import Path
from rov_gym.train.agent_checks import MAX_JSON_BYTES, json_depth
data = b'{"notes": "' + b"x" * (MAX_JSON_BYTES - 64) + b'"}'
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
depth = json_depth(data)
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"depth": depth, "grew": after - before, "size": len(data)}))
"""
    from child_limits import child_json, limited_python

    got = child_json(limited_python(code, tmp_path))
    assert got["depth"] == 1
    assert got["grew"] < got["size"]  # a few MiB of chunk arrays beyond the text itself


@pytest.mark.parametrize("dtype", ["float16", "bfloat16", "float64"])
def test_weights_of_any_float_dtype_act_as_torch_reads_them(tmp_path, dtype):
    import torch

    from rov_gym.train.agent_checks import policy_kwargs
    from rov_gym.train.agent_io import _build_policy
    from rov_gym.train.inference import mlp_actor

    path = tmp_path / "agent"
    shutil.copytree(SHIPPED_PPO, path)
    tensors = safetensors_torch.load_file(path / "model.safetensors")
    stored = {k: v.to(getattr(torch, dtype)) for k, v in tensors.items()}
    safetensors_torch.save_file(stored, path / "model.safetensors")
    agent = load_agent(path)  # read with numpy (bfloat16 widened bit by bit)
    meta = agent.metadata
    kwargs = policy_kwargs(path, "ppo", meta["policy"]["policy_kwargs"],
                           agent.observation_space.shape[0], 2)  # fmt: skip
    policy = _build_policy("ppo", agent.observation_space, agent.action_space, kwargs)
    policy.load_state_dict({k: v.float() for k, v in stored.items()})  # torch's float32
    reference = mlp_actor("ppo", policy)
    np.testing.assert_array_equal(agent._actor.flat, reference.flat)
    if dtype != "float64":  # a narrower dtype changed the numbers: the test can tell
        assert not np.array_equal(agent._actor.flat, load_agent(SHIPPED_PPO)._actor.flat)


def test_integer_weights_are_refused_as_not_floating_point(tmp_path):
    import torch

    path = tmp_path / "agent"
    shutil.copytree(SHIPPED_PPO, path)
    tensors = safetensors_torch.load_file(path / "model.safetensors")
    tensors["log_std"] = torch.zeros(2, dtype=torch.int32)
    safetensors_torch.save_file(tensors, path / "model.safetensors")
    with pytest.raises(AgentFormatError, match="tensor 'log_std' must be floating point"):
        load_agent(path)


def test_a_policy_that_acts_only_through_torch_loads_with_its_torch_policy(tmp_path):
    from stable_baselines3 import SAC

    model = SAC("MlpPolicy", gym.make(ENV_ID), use_sde=True, policy_kwargs={"net_arch": [8]},
                seed=3, device="cpu")  # fmt: skip
    path = save_agent(tmp_path / "sde", algo="sac", model=model, vec_normalize=None,
                      env_id=ENV_ID, env_kwargs={}, hyperparameters={}, seed=3, timesteps=0)  # fmt: skip
    agent = load_agent(path)
    assert agent._actor is None  # gSDE's clipped mean: no float64 path
    obs, _ = gym.make(ENV_ID).reset(seed=4)
    want = model.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(agent.predict(obs)[0], want)
