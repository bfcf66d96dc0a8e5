"""Training CLI: smoke runs of PPO, SAC and TD3, safe reload, resume, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("safetensors")

import importlib.util
import re

import pytest
from child_limits import child_json, limited_python, tree

import rov_gym  # noqa: E402, F401
from rov_gym.cli_args import EXIT_USAGE
from rov_gym.outputs import MARKER, write_marker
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
    # each observation an episode's first step: a pipeline with memory transforms (PPO's
    # thrust-lag estimate, error integral, history window) starts from zero at each reset
    seen, expected = [], []
    for o in obs:
        pipe.reset()
        seen.append(pipe.observation(o))
        act = model.predict(vec_normalize.normalize_obs(seen[-1]), deterministic=True)[0]
        expected.append(pipe.action(act))
    seen, expected = np.array(seen), np.array(expected)
    got = []
    for o in obs:
        agent.reset()
        got.append(agent.predict(o)[0])
    got = np.array(got)
    agent.reset()
    assert got.dtype == np.float32 and got.shape == (len(obs), 2)
    # the agent acts in float64 (train/inference.py): the model's float32 action to rounding
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)
    batch, _ = agent.predict(obs)
    np.testing.assert_array_equal(batch, got)  # a row acts alone, in a batch or not
    assert np.all(np.abs(got) <= 1.0)
    # the observation normalization is really applied: without it the actions change
    raw = []
    for o in seen:
        pipe.reset()
        raw.append(pipe.action(model.predict(o, deterministic=True)[0]))
    raw = np.array(raw)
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
        (["--algo", "ppo", "--timesteps", "0"], "an integer in [1, "),
        (["--algo", "ppo", "--timesteps", "-5"], "an integer in [1, "),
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
    np.testing.assert_allclose(  # the float64 action path: the model's action to rounding
        np.array([agent.predict(o)[0] for o in obs]),
        np.array([model.predict(o, deterministic=True)[0] for o in obs]),
        rtol=0,
        atol=1e-6,
    )
    rc = leaderboard(["--agents", str(tmp_path / "mine"), "--scenarios", "paper", "--seeds",
                      "0", "--no-progress", "--out", str(tmp_path / "board")])  # fmt: skip
    lines = capsys.readouterr().out.splitlines()
    assert rc == 0 and any(line.split()[:1] == ["mine"] for line in lines)


# ------------------------------ overwrites, bad input, devices, unsafe files and resume
# ============================================================================ training
needs_rl = pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None, reason="needs rov-gym[rl]"
)

TINY_ARGV = ["--algo", "ppo", "--timesteps", "64", "--eval-freq", "32", "--eval-episodes", "1",
        "--no-progress", "--no-tensorboard", "--no-plot", "--hyperparams", "n_envs=1",
        "n_steps=32", "batch_size=32", "n_epochs=1", "policy_kwargs={net_arch: [8]}",
        "--env-kwargs", '{"episode_duration": 2.0}']  # fmt: skip


@pytest.fixture
def no_training(monkeypatch):
    import rov_gym.train.training as training

    def never(*args, **kwargs):
        raise AssertionError("training started")

    monkeypatch.setattr(training, "run", never)
    monkeypatch.setattr(training, "_run_one", never)


def train_main(argv, capsys) -> tuple[int, str]:
    from rov_gym.train import cli

    try:
        code = cli.main(argv)
    except SystemExit as e:  # argparse's own errors: status 2 and the usage line
        code = e.code
    return code, capsys.readouterr().err


@needs_rl
def test_rov_train_refuses_to_overwrite_a_previous_run(tmp_path, capsys, no_training):
    # old: rov-train --out DIR on an existing run overwrote it silently
    out = tmp_path / "run"
    (out / "best").mkdir(parents=True)
    write_marker(out, "rov-train")
    (out / "best" / "model.safetensors").write_bytes(b"the previous agent")
    before = tree(out)
    code, err = train_main([*TINY_ARGV, "--out", str(out)], capsys)
    assert code == EXIT_USAGE and "holds a previous run; pass --force" in err and "--resume" in err
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("not a run")
    code, err = train_main([*TINY_ARGV, "--out", str(other), "--force"], capsys)
    assert code == EXIT_USAGE and "not written by rov-gym" in err  # --force deletes no one's files
    assert tree(out) == before and (other / "notes.txt").exists()


@needs_rl
def test_force_on_a_family_leaves_nothing_of_the_previous_run(tmp_path, capsys, monkeypatch):
    # a family with more seeds (or a single run's best/) must not stay beside the new runs
    import rov_gym.train.training as training

    family = tmp_path / "family"
    for k in range(4):
        (family / f"seed_{k}" / "best").mkdir(parents=True)
    (family / "best").mkdir()
    write_marker(family, "rov-train", {"family": [0, 1, 2, 3]})
    trained = []

    def fake_run_one(config, force):
        trained.append(config.seed)
        (config.out / "best").mkdir(parents=True)
        return {"seed": config.seed}

    monkeypatch.setattr(training, "_run_one", fake_run_one)
    code, err = train_main([*TINY_ARGV, "--seeds", "0-1", "--out", str(family), "--force"], capsys)
    assert code == 0, err
    assert trained == [0, 1]
    assert sorted(p.name for p in family.iterdir()) == [MARKER, "seed_0", "seed_1"]
    assert json.loads((family / MARKER).read_text())["family"] == [0, 1]


@needs_rl
@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--hyperparams", "gamma=2"], "gamma must be a number in (0.0, 1.0], got 2"),
        (["--hyperparams", "gamma=true"], "gamma must be a number"),
        (["--hyperparams", "learning_rate=.inf"], "learning_rate must be finite"),
        (["--hyperparams", "learning_rate=lin_inf"], "positive finite number"),
        (["--hyperparams", "ent_coef=.nan"], "ent_coef must be finite"),
        (["--hyperparams", "n_envs=4097"], "n_envs must be an integer in [1, 4096]"),
        (["--device", "banana"], "--device 'banana' is not a device here"),
        (["--seed", "-1"], "--seed '-1': seeds must lie in"),
        (["--seed", str(2**40)], "seeds must lie in [0, 4294967295]"),
        (["--eval-episodes", "101"], "--eval-episodes must be an integer in [1, 100]"),
        (["--threads", "0"], "--threads must be an integer in [1, 1024]"),
        (["--checkpoint-freq", "0"], "--checkpoint-freq must be an integer in [1, 1000000000000], got 0"),
        (["--eval-freq", "1e3"], "--eval-freq must be an integer in [1, 1000000000000], got '1e3'"),
        (["--seeds", "0-1", "--workers", "100000"], "--workers must be an integer in [1, "),
        (["--env-kwargs", '{"episode_duration": "60"}'], "episode_duration must be a number"),
    ],
)  # fmt: skip
def test_bad_training_input_exits_2_before_anything_is_written(argv, needle, tmp_path, capsys,
                                                               no_training):  # fmt: skip
    # old: gamma=2 crashed mid-training with a NaN error leaving files behind; --device
    # banana and --seed -1 gave tracebacks
    out = tmp_path / "run"
    code, err = train_main([*TINY_ARGV, *argv, "--out", str(out)], capsys)
    assert code == EXIT_USAGE and needle in err, err
    assert "Traceback" not in err and not out.exists()


@needs_rl
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_validated_hyperparameters_validate_again_unchanged(algo):
    # --resume validates the hyperparameters a run saved: the normalized env_wrapper specs
    # ({"name", "kwargs"}) of the shipped PPO settings were refused, so no such run resumed
    from rov_gym.train import hyperparams as hpmod

    hp = hpmod.validate(algo, hpmod.load_defaults(algo, ENV_ID))
    saved = json.loads(json.dumps(hp))  # as config.json and state.json hold them
    assert hpmod.validate(algo, saved) == saved


@needs_rl
def test_cuda_on_a_machine_without_cuda_is_refused(tmp_path, capsys, no_training):
    # old: --device cuda on a CPU machine ran on the CPU and recorded "device": "cuda"
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA device")
    code, err = train_main([*TINY_ARGV, "--device", "cuda", "--out", str(tmp_path / "run")], capsys)
    assert code == EXIT_USAGE and "this machine has no CUDA device" in err


TRAIN_CASES = {
    "n_envs=100000": (["--hyperparams", "n_envs=100000"], "n_envs must be an integer in [1, 4096]"),
    "buffer_size=10**10": (
        ["--algo", "sac", "--hyperparams", f"buffer_size={10**10}"], "buffer_size must be an integer in [1, 1e9]"
    ),
    "buffer_size=10**9": (
        ["--algo", "sac", "--hyperparams", f"buffer_size={10**9}"], "buffer_size = 1000000000 needs about"
    ),
    "batch_size=10**9": (
        ["--algo", "td3", "--hyperparams", f"batch_size={10**9}"], "batch_size = 1000000000 needs about"
    ),
    "n_steps=10**7 x 64 envs": (
        ["--hyperparams", f"n_steps={10**7}", "n_envs=64"], "n_steps = 10000000 needs about"
    ),
    "--eval-episodes 10**9": (["--eval-episodes", str(10**9)], "must be an integer in [1, 100]"),
    "--timesteps 10**13": (["--timesteps", str(10**13)], "must be an integer in [1, 1000000000000]"),
    "PoseiBoTSB3VecEnv(10**9)": ("sb3", "num_envs must lie in [1, 1000000]"),
    "PoseiBoTSB3VecEnv(10**6) under 2 GiB": ("sb3", "num_envs = 1000000 needs about"),
}  # fmt: skip

TRAIN_CHILD = """
import contextlib, io, json, sys
import rov_gym.train.training as training
from rov_gym.errors import ParameterError
from rov_gym.train import cli

def never(*a, **k):
    raise RuntimeError("training started")

training.run = training._run_one = never

def attempt(name, argv):
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            if argv == "sb3":
                from rov_gym.sb3_vec import PoseiBoTSB3VecEnv
                PoseiBoTSB3VecEnv(10**9 if "10**9" in name else 10**6)
                return ["accepted", None, ""]
            return ["exit", cli.main(argv), err.getvalue()]
    except SystemExit as e:
        return ["exit", e.code, err.getvalue()]
    except ParameterError as e:
        return ["ParameterError", 2, str(e)]
    except BaseException as e:
        return [type(e).__name__, None, str(e)[:500]]

print(json.dumps({name: attempt(name, argv) for name, argv in CASES.items()}))
"""


@pytest.fixture(scope="module")
def train_child(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("train-child")
    cases = {}
    for name, (extra, _) in TRAIN_CASES.items():
        if extra == "sb3":
            cases[name] = "sb3"
            continue
        argv = [*TINY_ARGV, *extra, "--out", str(folder / "run")]
        if "--algo" in extra:  # the algorithm named by the case, its own hyperparameters
            argv = ["--algo", extra[1], *TINY_ARGV[2:11], *extra[2:], "--out", str(folder / "run")]
        cases[name] = argv
    return child_json(limited_python(f"CASES = {cases!r}\n" + TRAIN_CHILD, folder))


@needs_rl
@pytest.mark.parametrize("case", list(TRAIN_CASES))
def test_memory_heavy_training_values_exit_2_with_their_range(train_child, case):
    # old: n_envs=100000 hung; a replay buffer larger than the machine was allocated
    kind, code, message = train_child[case]
    needle = TRAIN_CASES[case][1]
    assert kind in ("exit", "ParameterError") and code == EXIT_USAGE, (kind, message)
    assert needle in message and "Traceback" not in message
    if "needs about" in needle:
        assert re.search(r"must lie in \[1, \d+\] or so", message), message


def _tiny_model(tmp_path: Path):
    from stable_baselines3 import PPO

    env = gym.make(ENV_ID, episode_duration=2.0)
    return PPO("MlpPolicy", env, n_steps=32, batch_size=32, seed=0, device="cpu",
               policy_kwargs={"net_arch": [8]})  # fmt: skip


class _Payload:
    """A pickle that would create a file when unpickled (weights_only=False)."""

    def __init__(self, flag: Path) -> None:
        self.flag = flag

    def __reduce__(self):
        return (open, (str(self.flag), "w"))


@needs_rl
def test_a_malicious_optimizers_file_is_refused_in_one_line(tmp_path, capsys, no_training):
    # old: refused with an UnpicklingError traceback; torch's hint to re-run with
    # weights_only=False was passed on
    import torch

    from rov_gym.train.training import TrainConfig, save_checkpoint

    run_dir = tmp_path / "run"
    config = TrainConfig(algo="ppo", env_id=ENV_ID, seed=0, timesteps=64, out=run_dir,
                         env_kwargs={"episode_duration": 2.0},
                         hyperparams={"n_envs": 1, "n_steps": 32, "batch_size": 32})  # fmt: skip
    ckpt = save_checkpoint(run_dir / "checkpoints" / "step_32", config, _tiny_model(tmp_path),
                           None, 1.0)  # fmt: skip
    write_marker(run_dir, "rov-train")
    flag = tmp_path / "code-ran"
    torch.save({"policy": _Payload(flag)}, ckpt / "optimizers.pt")
    code, err = train_main(["--resume", str(run_dir), "--timesteps", "96", "--no-progress"], capsys)
    assert code == EXIT_USAGE and "optimizers.pt is not a file rov-train wrote" in err
    assert "nothing in it ran" in err and "weights_only=False" not in err
    assert "Traceback" not in err and not flag.exists()


@needs_rl
def test_a_malicious_model_pt_in_an_agent_dir_is_refused_without_the_unsafe_hint(tmp_path):
    import torch

    from rov_gym.train.agent_io import AgentFormatError, load_agent, save_agent

    agent = save_agent(tmp_path / "agent", algo="ppo", model=_tiny_model(tmp_path),
                       vec_normalize=None, env_id=ENV_ID, env_kwargs={}, hyperparameters={},
                       seed=0, timesteps=0)  # fmt: skip
    (agent / "model.safetensors").unlink()
    flag = tmp_path / "code-ran"
    torch.save({"w": _Payload(flag)}, agent / "model.pt")
    with pytest.raises(AgentFormatError) as info:
        load_agent(agent)
    assert "refused without running anything" in str(info.value)
    assert "weights_only=False" not in str(info.value) and not flag.exists()


@needs_rl
@pytest.mark.slow
def test_resume_adds_no_duplicate_evaluation_and_records_the_device_used(tmp_path, capsys):
    # old: each --resume added a duplicate evaluation; --device cuda recorded "cuda"
    out = tmp_path / "run"
    code, err = train_main([*TINY_ARGV, "--checkpoint-freq", "32", "--out", str(out)], capsys)
    assert code == 0, err
    for total in ("96", "128"):
        code, err = train_main(["--resume", str(out), "--timesteps", total, "--no-progress",
                                "--no-tensorboard", "--no-plot"], capsys)  # fmt: skip
        assert code == 0, err
    steps = [r["timesteps"] for r in json.loads((out / "evaluations.json").read_text())]
    assert steps == [32, 64, 96, 128]
    meta = json.loads((out / "final" / "metadata.json").read_text())
    assert meta["training"]["device"] == "cpu"


# --------------------------------------------------- empty values and bad files refused
@needs_rl
@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--out", ""], "--out must not be empty"),  # trained into the current folder
        (["--out", "run", "--config", ""], "--config must not be empty"),
        (["--out", "run", "--env", ""], "--env must not be empty"),
        (["--out", "run", "--seed", ""], "--seed must not be empty"),
        (["--out", "run", "--config", "bad.yaml"], "bad.yaml line 3 column 9: not valid YAML"),
        (["--out", "run", "--hyperparams", "env_wrapper=[{TrimAction: {limit: -100}}]"],
         "env_wrapper: TrimAction limit must lie in (0.0"),
        (["--out", "run", "--hyperparams", "env_wrapper=[{RelativeObservation: {n_act: 4}}]"],
         "does not match the env it wraps"),
    ],
)  # fmt: skip
def test_empty_values_and_bad_files_exit_2_in_one_line(argv, needle, tmp_path, capsys,
                                                       no_training, monkeypatch):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.yaml").write_text("PoseiBoT-Depth-v0:\n  gamma: [0.9\n  n_envs: 2\n")
    code, err = train_main(["--algo", "ppo", *argv], capsys)
    assert code == EXIT_USAGE and needle in err and err.count("\n") == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]  # nothing written
