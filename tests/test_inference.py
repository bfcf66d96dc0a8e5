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
def test_the_float64_path_gives_the_torch_policys_action(algo, activation):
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
