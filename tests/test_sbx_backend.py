"""``rov-train --impl sbx``: the flax actor exported into the SB3 agent format, checkpoints.

Skipped where sbx-rl (the optional extra ``rov-gym[jax]``) is not installed; the
implementation checks that need no JAX run everywhere.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from rov_gym.train.sbx_backend import ImplementationError, check_impl

KWARGS = {"episode_duration": 4.0}


def test_implementations_are_checked_before_anything_runs():
    with pytest.raises(ImplementationError, match="--impl sbx trains sac and td3, not ppo"):
        check_impl("sbx", "ppo")
    with pytest.raises(ImplementationError, match="--impl must be one of"):
        check_impl("jax", "sac")
    check_impl("sb3", "ppo")


def _config(tmp_path, algo, **extra):
    from rov_gym.train import hyperparams as hpmod
    from rov_gym.train.training import TrainConfig

    hp = hpmod.load_defaults(algo, "PoseiBoT-Depth-v0")
    hp.update(n_envs=2, learning_starts=64, batch_size=32, buffer_size=2000,
              gradient_steps=2, policy_kwargs={"net_arch": [16, 16]}, **extra)  # fmt: skip
    hp = hpmod.validate(algo, hp)
    return TrainConfig(algo=algo, env_id="PoseiBoT-Depth-v0", seed=1, timesteps=256,
                       out=tmp_path / algo, env_kwargs=KWARGS, hyperparams=hp,
                       eval_freq=128, eval_seeds=(900, 901), checkpoint_freq=128,
                       progress_bar=False, tensorboard=False, plot=False, impl="sbx")  # fmt: skip


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_the_exported_agent_acts_as_the_jax_model(tmp_path, algo):
    pytest.importorskip("sbx")
    from rov_gym.train.agent_io import load_agent
    from rov_gym.train.evaluation import predictor as _predictor
    from rov_gym.train.training import evaluate, run
    from rov_gym.wrappers import from_specs

    config = _config(tmp_path, algo)
    model = run(config)
    agent = load_agent(config.out / "final")  # torch only: the SB3-named safetensors
    meta = agent.metadata
    assert meta["training"]["implementation"] == "sbx"
    assert set(meta["training"]["implementation_versions"]) == {"sbx", "jax", "flax"}
    # the same actions for the same raw observations, through normalization and transforms
    vec_normalize = model.get_env()
    pipeline = from_specs(config.wrappers, config.task_config())
    jax_predict = _predictor(model, vec_normalize, pipeline)
    rng = np.random.default_rng(0)
    import gymnasium as gym

    env = gym.make("PoseiBoT-Depth-v0", **KWARGS)
    obs, _ = env.reset(seed=5)
    for _ in range(20):
        a_jax, a_torch = jax_predict(obs), agent.predict(obs)[0]
        np.testing.assert_allclose(a_torch, a_jax, atol=2e-6)
        obs = env.step(rng.uniform(-1, 1, 2).astype(np.float32))[0]
    # and the same task cost over episodes (the JAX model's against the loaded agent's)
    jax_cost = evaluate(jax_predict, "PoseiBoT-Depth-v0", KWARGS, [902, 903])["cost"]
    torch_cost = evaluate(lambda o: agent.predict(o)[0], "PoseiBoT-Depth-v0", KWARGS,
                          [902, 903], reset=agent.reset)["cost"]  # fmt: skip
    assert torch_cost == pytest.approx(jax_cost, rel=1e-4)
    assert json.loads((config.out / "config.json").read_text())["impl"] == "sbx"


@pytest.mark.slow
def test_a_checkpoint_restores_the_learner_state(tmp_path):
    pytest.importorskip("sbx")
    import jax

    from rov_gym.train.sbx_backend import load_state
    from rov_gym.train.training import build, find_checkpoint, run

    config = _config(tmp_path, "sac")
    model = run(config)
    ckpt = find_checkpoint(config.out)
    assert (ckpt / "jax_state.npz").is_file() and not (ckpt / "optimizers.pt").exists()
    fresh, env, _ = build(config)
    load_state(ckpt, fresh)
    for a, b in zip(jax.tree_util.tree_leaves(model.policy.qf_state),
                    jax.tree_util.tree_leaves(fresh.policy.qf_state)):  # fmt: skip
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))  # optimizers included
    np.testing.assert_array_equal(np.asarray(model.key), np.asarray(fresh.key))
    env.close()


def test_rov_train_refuses_sbx_for_ppo_in_one_line(tmp_path, capsys):
    from rov_gym.train.cli import main

    assert main(["--algo", "ppo", "--impl", "sbx", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--impl sbx trains sac and td3, not ppo" in err[0]


def test_the_sb3_path_imports_no_jax():
    import subprocess
    import sys

    code = ("import sys; import rov_gym.train.training, rov_gym.train.sbx_backend, "
            "rov_gym.train.checkpoints, rov_gym.train.callbacks; "
            "print(sorted(m for m in ('jax', 'sbx', 'flax') if m in sys.modules))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
