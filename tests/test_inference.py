"""The float64 action path of saved MLP policies: the torch policy's action, row by row."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import rov_gym  # noqa: E402, F401
from rov_gym.train.agent_io import load_agent  # noqa: E402
from rov_gym.train.inference import (  # noqa: E402
    ACTIVATION_CODES,
    MLPActor,
    _layers_of,
    mlp_actor,
)

ENV_ID = "PoseiBoT-Depth-v0"
AGENTS = Path(__file__).resolve().parents[1] / "eval" / "agents"
FAMILIES = sorted(p.name for p in AGENTS.iterdir() if p.is_dir())


def _observations(n: int = 40) -> np.ndarray:
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    out = []
    for _ in range(n):
        out.append(obs)
        obs, _, terminated, truncated, _ = env.step(rng.uniform(-0.05, 0.08, 2).astype(np.float32))
        if terminated or truncated:
            obs, _ = env.reset()
    return np.array(out)


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
@pytest.mark.parametrize("activation", ["Tanh", "ReLU", "ELU", "LeakyReLU", "SiLU", "Softplus"])
def test_the_float64_path_gives_the_torch_policys_action(algo, activation, tmp_path):
    import torch.nn as nn
    from stable_baselines3 import PPO, SAC, TD3

    cls = {"ppo": PPO, "sac": SAC, "td3": TD3}[algo]
    kwargs = {"net_arch": [24, 12], "activation_fn": getattr(nn, activation)}
    model = cls("MlpPolicy", gym.make(ENV_ID), policy_kwargs=kwargs, seed=2, device="cpu")
    actor = mlp_actor(algo, model.policy)
    assert actor is not None and actor.n_in == model.observation_space.shape[0]
    x = _observations()
    want = model.policy.predict(x.astype(np.float32), deterministic=True)[0]
    got = actor(x.astype(np.float32))
    assert got.dtype == np.float64
    assert not np.array_equal(got, want.astype(np.float64))  # not the float32 numbers...
    np.testing.assert_allclose(got, want, rtol=0, atol=2e-6)  # ...but the same action
    # saved and loaded, the actor built from the file alone (no torch) is the same one
    from rov_gym.train.agent_io import save_agent

    save_agent(tmp_path, algo=algo, model=model, vec_normalize=None, env_id=ENV_ID,
               env_kwargs={}, hyperparameters={}, seed=2, timesteps=0)  # fmt: skip
    loaded = load_agent(tmp_path)._actor
    for name in ("flat", "dims", "acts", "params", "low", "high", "squash"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(actor, name))


def test_a_row_gets_the_same_action_alone_and_in_any_batch():
    rng = np.random.default_rng(4)
    layers = [
        (rng.normal(size=(33, 28)), rng.normal(size=33), "ReLU", (0.0, 0.0)),
        (rng.normal(size=(17, 33)), rng.normal(size=17), "Tanh", (0.0, 0.0)),
        (rng.normal(size=(2, 17)), rng.normal(size=2), "Identity", (0.0, 0.0)),
    ]
    actor = MLPActor(layers, -np.ones(2), np.ones(2), squash=False)
    x = rng.normal(size=(61, 28))
    alone = np.concatenate([actor(x[i : i + 1]) for i in range(len(x))])
    for k in (2, 7, 61):
        np.testing.assert_array_equal(
            np.concatenate([actor(x[i : i + k]) for i in range(0, 61, k)]), alone
        )
    # the numbers are those of the formula y = act(W x + b), in float64
    h = np.maximum(layers[0][0] @ x.T + layers[0][1][:, None], 0.0)
    h = np.tanh(layers[1][0] @ h + layers[1][1][:, None])
    np.testing.assert_allclose(
        alone, np.clip((layers[2][0] @ h + layers[2][1][:, None]).T, -1, 1), rtol=1e-12
    )


def test_unsupported_policies_fall_back_to_torch():
    import torch.nn as nn
    from stable_baselines3 import SAC

    model = SAC("MlpPolicy", gym.make(ENV_ID), use_sde=True, device="cpu")
    assert mlp_actor("sac", model.policy) is None
    assert mlp_actor("a2c", model.policy) is None
    # torch's tanh approximation of GELU is not the exact GELU the compiled path has
    assert _layers_of([nn.Linear(3, 2), nn.GELU(approximate="tanh")]) is None
    assert _layers_of([nn.Linear(3, 2), nn.GELU()])[0][2] == "GELU" in ACTIVATION_CODES


@pytest.mark.parametrize("family", ["ppo", "sac", "td3"])
def test_shipped_agents_act_the_same_on_one_row_and_on_a_batch(family):
    agent = load_agent(AGENTS / family / "seed_0")
    assert agent._actor is not None
    x = _observations(60)
    # each row an episode's first step (a family with memory transforms carries its
    # history from step to step: its memory starts from zero at every reset)
    agent.reset()
    batch = agent.predict(x)[0]
    rows = []
    for o in x:
        agent.reset()
        rows.append(agent.predict(o)[0])
    np.testing.assert_array_equal(batch, np.array(rows))
    assert batch.dtype == np.float32 and batch.shape == (60, 2)


@pytest.mark.parametrize("family", FAMILIES)
def test_the_actor_read_from_the_weights_file_is_the_torch_policys(family):
    # load_agent builds the actor from the tensors alone; the actor read from the torch
    # policy built from the same file holds the same float64 numbers
    rng = np.random.default_rng(5)
    runs = sorted((AGENTS / family).iterdir())
    assert runs
    for run in runs:
        agent = load_agent(run)
        algo = agent.metadata["algo"]
        torch_actor = mlp_actor(algo, agent.policy)
        mine = agent._actor
        for name in ("flat", "dims", "acts", "params", "low", "high", "squash"):
            np.testing.assert_array_equal(getattr(mine, name), getattr(torch_actor, name))
        # and a fresh SB3 policy holding the file's tensors (safetensors.torch) acts alike
        from safetensors.torch import load_file

        from rov_gym.train.agent_checks import policy_kwargs
        from rov_gym.train.agent_io import _build_policy

        meta = agent.metadata
        kwargs = policy_kwargs(run, algo, meta["policy"]["policy_kwargs"],
                               agent.observation_space.shape[0], agent.action_space.shape[0])  # fmt: skip
        policy = _build_policy(algo, agent.observation_space, agent.action_space, kwargs)
        policy.load_state_dict(load_file(run / "model.safetensors"), strict=False)
        # inputs as the policy sees them (after the agent's transforms and normalization)
        xn = rng.normal(0.0, 1.5, (30, agent.observation_space.shape[0])).astype(np.float32)
        np.testing.assert_array_equal(mine(xn), mlp_actor(algo, policy)(xn))
        # torch computes in float32: over two 256-wide layers its rounding reaches a few
        # 1e-6 of an action in [-1, 1] (the float64 actor above is exact)
        np.testing.assert_allclose(
            mine(xn), policy.predict(xn, deterministic=True)[0], rtol=0, atol=1e-5
        )


def _arch_cases():
    """Policy settings of each algorithm that name their tensors and shapes differently."""
    for algo in ("ppo", "sac", "td3"):
        for net_arch in (None, [], [7], [9, 5, 3], {"pi": [6], "vf": [4, 4], "qf": [5]},
                         {"pi": [], "vf": [3], "qf": [2]}):  # fmt: skip
            for activation in (None, "ELU"):
                kwargs = {} if net_arch is None else {"net_arch": net_arch}
                if activation:
                    kwargs["activation_fn"] = activation
                yield algo, kwargs
    yield "ppo", {"use_sde": True}
    yield "ppo", {"use_sde": True, "full_std": False, "net_arch": [5]}
    yield "ppo", {"net_arch": {"pi": [4]}, "share_features_extractor": False}
    yield "ppo", {"net_arch": {"vf": [4]}, "ortho_init": False, "log_std_init": -1.0}
    yield "sac", {"n_critics": 3, "share_features_extractor": True, "clip_mean": 1.5}
    yield "td3", {"n_critics": 1, "share_features_extractor": False}


@pytest.mark.parametrize("algo, kwargs", list(_arch_cases()))
def test_the_tensors_worked_out_without_torch_are_those_sb3_builds(algo, kwargs):
    from gymnasium import spaces

    from rov_gym.train.agent_checks import acting_tensor_shapes, acts_through_torch
    from rov_gym.train.agent_io import _acting_state_dict, _build_policy

    obs_space = spaces.Box(-1.0, 1.0, (11,), np.float32)
    act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert not acts_through_torch(algo, kwargs)
    policy = _build_policy(algo, obs_space, act_space, kwargs)
    want = {k: tuple(v.shape) for k, v in _acting_state_dict(algo, policy).items()}
    assert acting_tensor_shapes(algo, 11, 2, kwargs) == want
