"""Training CLI: smoke runs of PPO, SAC and TD3, safe reload, resume, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("safetensors")

import rov_gym  # noqa: E402, F401
from rov_gym.train import cli  # noqa: E402
from rov_gym.train import hyperparams as hpmod  # noqa: E402
from rov_gym.train.agent_io import load_agent  # noqa: E402
from rov_gym.train.training import TrainConfig, run  # noqa: E402

ENV_ID = "PoseiBoT-Depth-v0"
TINY = {
    "ppo": {"n_envs": 2, "n_steps": 64, "batch_size": 32, "n_epochs": 2},
    "sac": {"learning_starts": 64, "batch_size": 32, "buffer_size": 1000},
    "td3": {"learning_starts": 64, "batch_size": 32, "buffer_size": 1000},
}


def tiny_config(algo: str, out: Path, timesteps: int = 256, **overrides) -> TrainConfig:
    hp = hpmod.load_defaults(algo, ENV_ID)
    hp.update(TINY[algo])
    hp["policy_kwargs"] = "dict(net_arch=[16])"
    hp.update(overrides)
    return TrainConfig(
        algo=algo,
        env_id=ENV_ID,
        seed=3,
        timesteps=timesteps,
        out=out,
        hyperparams=hpmod.validate(algo, hp),
        eval_freq=10**9,
        eval_seeds=(900,),
        checkpoint_freq=10**9,
        progress_bar=False,
        tensorboard=False,
        plot=False,
    )


def observations(n: int = 40) -> np.ndarray:
    """Observations along a random-action rollout (varied, inside the observation space)."""
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(0)
    out = []
    for _ in range(n):
        out.append(obs)
        obs, *_ = env.step(rng.uniform(-0.3, 0.3, 2).astype(np.float32))
    return np.array(out)


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_smoke_train_save_reload_same_actions(algo, tmp_path):
    model = run(tiny_config(algo, tmp_path / algo))
    assert model.num_timesteps >= 256
    vec_normalize = model.get_vec_normalize_env()
    agent = load_agent(tmp_path / algo / "final")
    assert agent.metadata["algo"] == algo
    assert agent.metadata["timesteps"] == model.num_timesteps
    assert agent.metadata["hyperparameters"]["policy_kwargs"]["net_arch"] == [16]
    obs = observations()
    # the model acts on what the learner saw: the YAML's transforms, then the normalization
    from rov_gym.wrappers import Pipeline

    pipe = agent.pipeline or Pipeline()  # SAC and TD3 have none (their YAML names none)
    seen = np.array([pipe.observation(o) for o in obs])
    expected = np.array(
        [
            pipe.action(model.predict(vec_normalize.normalize_obs(o), deterministic=True)[0])
            for o in seen
        ]
    )
    got = np.array([agent.predict(o)[0] for o in obs])
    assert got.dtype == np.float32 and got.shape == (len(obs), 2)
    np.testing.assert_array_equal(got, expected.astype(np.float32))
    batch, _ = agent.predict(obs)
    np.testing.assert_allclose(batch, got, atol=1e-6)
    assert np.all(np.abs(got) <= 1.0)
    # the observation normalization is really applied: without it the actions change
    raw = np.array([pipe.action(model.predict(o, deterministic=True)[0]) for o in seen])
    assert not np.allclose(raw, expected)


def test_resume_continues_step_count_and_learning_rate_schedule(tmp_path):
    from stable_baselines3.common.callbacks import BaseCallback

    class RecordLR(BaseCallback):
        def __init__(self):
            super().__init__()
            self.rows = []

        def _on_step(self):
            return True

        def _on_rollout_start(self):
            lr = self.model.policy.optimizer.param_groups[0]["lr"]
            self.rows.append((self.num_timesteps, lr))

    overrides = {"n_envs": 1, "learning_rate": "lin_1e-3", "n_epochs": 1}
    full_cfg = tiny_config("ppo", tmp_path / "full", timesteps=512, **overrides)
    full_cfg.checkpoint_freq = 256
    full_rec = RecordLR()
    run(full_cfg, extra_callbacks=[full_rec])
    ckpt = tmp_path / "full" / "checkpoints" / "step_256"
    assert (ckpt / "state.json").is_file()

    args = cli.build_parser().parse_args(
        ["--resume", str(ckpt), "--out", str(tmp_path / "resumed"), "--no-progress"]
        + ["--no-tensorboard", "--no-plot"]
    )
    config, found = cli.config_from_args(args)
    assert found == ckpt and config.timesteps == 512 and config.algo == "ppo"
    rec = RecordLR()
    model = run(config, resume_from=found, extra_callbacks=[rec])
    assert model.num_timesteps == 512
    assert rec.rows[0][0] == 256
    full = dict(full_rec.rows)
    resumed = dict(rec.rows)
    # same step counts after 256 and the same learning rates at them: the schedule goes on
    assert sorted(resumed) == [t for t in sorted(full) if t >= 256]
    for t, lr in resumed.items():
        assert lr == pytest.approx(full[t], rel=1e-12)
        assert lr == pytest.approx(1e-3 * (1 - t / 512), rel=1e-9)
    # a fresh run of the remaining 256 steps would start again from the initial rate
    assert resumed[320] < 1e-3 * (1 - 64 / 256)
    agent = load_agent(tmp_path / "resumed" / "final")
    assert agent.metadata["timesteps"] == 512


def _main_exit(argv, capsys) -> tuple[int, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--algo", "a2c"], "invalid choice"),
        (["--algo", "ppo", "--hyperparams", "learning_rte=0.1"], "learning_rte"),
        (["--algo", "ppo", "--timesteps", "0"], "positive integer"),
        (["--algo", "ppo", "--timesteps", "-5"], "positive integer"),
        (["--algo", "sac", "--env-kwargs", "{preview_steps: 3"], "not valid JSON"),
        (["--algo", "sac", "--env-kwargs", '{"preview_steps": -1}'], "preview_steps"),
        (["--algo", "td3", "--hyperparams", "policy_kwargs=__import__('os')"], "not allowed"),
        (["--algo", "td3", "--hyperparams", "noise_type=pink"], "noise_type"),
        (["--algo", "ppo", "--hyperparams", "learning_rate=fast"], "learning_rate"),
        (["--algo", "ppo", "--env", "NoSuchEnv-v9"], "NoSuchEnv-v9"),
        (["--algo", "ppo", "--scenario", "no-such-scenario"], "no-such-scenario"),
        (["--algo", "ppo", "--hyperparams", "gamma=2"], "gamma"),
        (["--algo", "ppo", "--hyperparams", "n_envs=100000"], "n_envs"),
        (["--algo", "ppo", "--device", "banana"], "banana"),
        (["--algo", "ppo", "--seed", "-1"], "--seed"),
        (["--algo", "ppo", "--hyperparams", "env_wrapper=[os.system]"], "env_wrapper"),
        (["--algo", "ppo", "--workers", "2"], "--seeds"),
    ],
)
def test_bad_input_exits_2_before_training(argv, needle, tmp_path, capsys, monkeypatch):
    import rov_gym.train.training

    def no_training(*a, **k):
        raise AssertionError("training started")

    monkeypatch.setattr(rov_gym.train.training, "run", no_training)
    out = tmp_path / "out"
    code, err = _main_exit([*argv, "--out", str(out)], capsys)
    assert code == 2
    assert needle in err
    assert not out.exists() or not any(out.iterdir())


def test_unwritable_output_folder(tmp_path, capsys, monkeypatch):
    import rov_gym.train.training

    monkeypatch.setattr(
        rov_gym.train.training, "run", lambda *a, **k: pytest.fail("training started")
    )
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    code, err = _main_exit(["--algo", "ppo", "--out", str(blocker / "run")], capsys)
    assert code == 2
    assert "not writable" in err and str(blocker) in err


def test_resume_without_checkpoint_is_an_error(tmp_path, capsys):
    code, err = _main_exit(["--resume", str(tmp_path)], capsys)
    assert code == 2 and "no checkpoint" in err


def test_parse_literal_reads_zoo_strings_and_refuses_code():
    value = hpmod.parse_literal("dict(net_arch=dict(pi=[64, 64], vf=[32]), activation_fn=nn.ReLU)")
    assert value == {"net_arch": {"pi": [64, 64], "vf": [32]}, "activation_fn": "ReLU"}
    assert hpmod.parse_literal("{'norm_obs': True, 'clip_obs': -1e1}") == {
        "norm_obs": True,
        "clip_obs": -10.0,
    }
    for bad in ("os.system('x')", "nn.Module", "[x for x in y]", "open('f')"):
        with pytest.raises(hpmod.HyperparameterError):
            hpmod.parse_literal(bad)


def test_linear_schedule_and_yaml_defaults():
    for algo in hpmod.ALGOS:
        hp = hpmod.validate(algo, hpmod.load_defaults(algo, ENV_ID))
        # observations normalized, rewards not (a fixed scale instead: docs/training.md)
        assert hp["normalize"] == {"norm_obs": True, "norm_reward": False}, algo
        assert isinstance(hp["policy_kwargs"], dict)
    lin = hpmod.schedule_value("learning_rate", "lin_3e-4")
    assert lin(1.0) == pytest.approx(3e-4) and lin(0.25) == pytest.approx(7.5e-5)
    assert hpmod.schedule_value("learning_rate", "1e-3") == 1e-3


def test_cli_run_writes_agents_checkpoints_logs_and_curve(tmp_path):
    out = tmp_path / "run"
    argv = ["--algo", "td3", "--seed", "2", "--timesteps", "192", "--out", str(out)]
    argv += [
        "--eval-freq",
        "96",
        "--eval-episodes",
        "1",
        "--checkpoint-freq",
        "64",
        "--no-progress",
    ]
    argv += [
        "--hyperparams",
        "learning_starts=64",
        "batch_size=16",
        "policy_kwargs={net_arch: [8]}",
    ]
    assert cli.main(argv) == 0
    evaluations = json.loads((out / "evaluations.json").read_text())
    assert [r["timesteps"] for r in evaluations] == [96, 192]
    best = load_agent(out / "best")
    by_step = {r["timesteps"]: r["cost"] for r in evaluations}
    assert by_step[best.metadata["timesteps"]] == min(by_step.values())  # the lowest task cost
    assert best.metadata["training"]["run_timesteps"] == 192
    assert best.metadata["training"]["run_wall_time_s"] > 0
    assert json.loads((out / "checkpoints" / "latest.json").read_text())["num_timesteps"] == 192
    kept = sorted(p.name for p in (out / "checkpoints").iterdir() if p.is_dir())
    assert kept == ["step_128", "step_192"]  # the newest KEEP_CHECKPOINTS, step_64 pruned
    assert (out / "learning_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list((out / "tb").rglob("events.out.tfevents*"))


def test_scenario_supplies_env_kwargs(tmp_path):
    scenarios = pytest.importorskip("rov_gym.scenarios")
    name = next(n for n in ("current", "noisy-sensor", "paper") if n in scenarios.SCENARIOS)
    args = cli.build_parser().parse_args(
        [
            "--algo",
            "sac",
            "--scenario",
            name,
            "--out",
            str(tmp_path),
            "--env-kwargs",
            '{"preview_steps": 5}',
        ]
    )
    config, _ = cli.config_from_args(args)
    expected = dict(scenarios.get_scenario(name).env_kwargs)
    expected["preview_steps"] = 5
    assert config.env_kwargs == expected


def test_resume_to_no_more_steps_is_an_error(tmp_path, capsys):
    cfg = tiny_config("ppo", tmp_path / "run", timesteps=128, n_envs=1)
    run(cfg)
    code, err = _main_exit(["--resume", str(tmp_path / "run"), "--timesteps", "100"], capsys)
    assert code == 2 and "already reaches" in err


# ----------------------------------------------------------------- safety, families, wrappers
TINY_ARGS = ["--algo", "ppo", "--timesteps", "128", "--eval-freq", "64", "--eval-episodes", "1",
             "--no-progress", "--no-tensorboard", "--no-plot", "--hyperparams", "n_envs=2",
             "n_steps=32", "batch_size=32", "n_epochs=1", "policy_kwargs={net_arch: [8]}",
             "--env-kwargs", '{"episode_duration": 2.0}']  # fmt: skip


def test_an_existing_run_is_refused_then_replaced_with_force(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main([*TINY_ARGS, "--out", str(out)]) == 0
    best = (out / "best" / "model.safetensors").read_bytes()
    code, err = _main_exit([*TINY_ARGS, "--out", str(out)], capsys)
    assert code == 2 and "--force" in err and "--resume" in err
    assert (out / "best" / "model.safetensors").read_bytes() == best  # untouched
    (out / "checkpoints" / "step_999999").mkdir()  # a stray folder of the old run
    assert cli.main([*TINY_ARGS, "--out", str(out), "--force", "--seed", "1"]) == 0
    assert not (out / "checkpoints" / "step_999999").exists()  # one run, not a mix
    assert json.loads((out / "config.json").read_text())["seed"] == 1


def test_resumed_learning_curve_has_one_evaluation_per_step(tmp_path):
    out = tmp_path / "run"
    assert cli.main([*TINY_ARGS, "--out", str(out), "--checkpoint-freq", "64"]) == 0
    for total in ("192", "256"):
        assert cli.main(["--resume", str(out), "--timesteps", total, "--no-progress",
                         "--no-tensorboard", "--no-plot"]) == 0  # fmt: skip
    steps = [r["timesteps"] for r in json.loads((out / "evaluations.json").read_text())]
    assert steps == sorted(set(steps)) and steps[-1] == 256  # no zigzag, no repeat


def test_seeds_train_a_family_and_processes_give_the_same_weights(tmp_path):
    from safetensors.torch import load_file

    one = tmp_path / "one"
    two = tmp_path / "two"
    assert cli.main([*TINY_ARGS, "--seeds", "0-1", "--out", str(one)]) == 0
    assert cli.main([*TINY_ARGS, "--seeds", "0-1", "--out", str(two), "--workers", "2"]) == 0
    for k in (0, 1):
        a = load_file(one / f"seed_{k}" / "final" / "model.safetensors")
        b = load_file(two / f"seed_{k}" / "final" / "model.safetensors")
        assert a.keys() == b.keys() and all((a[n] == b[n]).all() for n in a)
    w0 = load_file(one / "seed_0" / "final" / "model.safetensors")
    w1 = load_file(one / "seed_1" / "final" / "model.safetensors")
    assert any((w0[n] != w1[n]).any() for n in w0)  # the seeds differ
    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.eval.specs import resolve_agents
    from rov_gym.scenarios import get_scenario

    [fam] = resolve_agents([str(one)])
    assert fam.kind == "family" and len(fam.members) == 2
    from rov_gym.train.ship import ship_family

    shipped = tmp_path / "agents" / "tiny"
    metas = ship_family(one, shipped, min_episodes=1)
    assert sorted(p.name for p in shipped.iterdir()) == ["seed_0", "seed_1"]
    assert [m["seed"] for m in metas] == [0, 1] and all("test_evaluation" in m for m in metas)
    [shipped_fam] = resolve_agents([str(shipped)])
    assert shipped_fam.kind == "family" and len(shipped_fam.members) == 2
    board = run_leaderboard([fam], [get_scenario("paper").with_overrides(episode_duration=2.0)],
                            [0, 1, 2], progress=False)  # fmt: skip
    stats = board.family(fam.name, "paper")
    assert stats["runs"] == 2 and len(stats["per_run"]) == 2
    lo, hi = stats["iqm_ci95"]["cost"]
    assert lo <= stats["iqm"]["cost"] <= hi


def test_an_agent_trained_through_wrappers_acts_on_the_raw_env(tmp_path):
    out = tmp_path / "run"
    wrappers = ("env_wrapper=[{TrimAction: {scale: 20.0}}, RelativeObservation, "
                "{DiscountedTermination: {gamma: 0.99}}]")  # fmt: skip
    i = TINY_ARGS.index("--env-kwargs")
    assert cli.main([*TINY_ARGS[:i], wrappers, *TINY_ARGS[i:], "--out", str(out)]) == 0
    agent = load_agent(out / "final")
    assert [w["name"] for w in agent.pipeline.specs()] == [
        "TrimAction", "RelativeObservation", "DiscountedTermination"
    ]  # fmt: skip
    assert agent.observation_space.shape == (28,)
    obs = observations(5)
    actions = np.array([agent.predict(o)[0] for o in obs])
    assert actions.shape == (5, 2)
    # the action is the env's: about the 2.15 N trim, within trim +- 20 N
    assert np.all(np.abs(actions * 100.0 - 2.15) <= 20.05)
    np.testing.assert_allclose(agent.predict(obs)[0], actions, atol=1e-6)  # batched too
    from rov_gym.train.ship import ship

    with pytest.raises(ValueError, match="chosen on 1 held-out episodes, fewer than 30"):
        ship(out, tmp_path / "refused")  # best/ must be chosen on 30 episodes to ship
    assert not (tmp_path / "refused").exists()
    ship(out, tmp_path / "shipped", min_episodes=1)  # the wrappers travel with the shipped agent
    again = load_agent(tmp_path / "shipped")
    np.testing.assert_array_equal(np.array([again.predict(o)[0] for o in obs]), actions)


def test_an_sb3_zip_reaches_the_leaderboard_through_export(tmp_path, capsys):
    from stable_baselines3 import PPO

    from rov_gym.eval.cli import main as leaderboard
    from rov_gym.train.export_sb3 import main as export

    model = PPO("MlpPolicy", gym.make(ENV_ID, episode_duration=2.0), n_steps=64, batch_size=32,
                seed=0, policy_kwargs={"net_arch": [8]}, device="cpu")  # fmt: skip
    model.learn(64)
    model.save(tmp_path / "mine.zip")
    assert export([str(tmp_path / "mine.zip"), str(tmp_path / "mine")]) == 0
    agent = load_agent(tmp_path / "mine")
    obs = observations(3)
    np.testing.assert_array_equal(
        np.array([agent.predict(o)[0] for o in obs]),
        np.array([model.predict(o, deterministic=True)[0] for o in obs]).astype(np.float32),
    )
    rc = leaderboard(["--agents", str(tmp_path / "mine"), "--scenarios", "paper", "--seeds",
                      "0", "--no-progress"])  # fmt: skip
    assert rc == 0 and "| mine " in capsys.readouterr().out
