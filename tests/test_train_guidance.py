"""What rov-train says at the end of a run: a rounded step count, a best
evaluation worse than PD on the same seeds, and the PD and MPC lines of the learning curve."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from rov_gym.train import plotting


def _config(tmp_path, **kw):
    base = dict(timesteps=200_000, algo="ppo", hyperparams={"n_steps": 256, "n_envs": 64},
                env_id="PoseiBoT-Depth-v0", env_kwargs={"episode_duration": 3.0},
                eval_seeds=(900, 901), plot=True, out=tmp_path)  # fmt: skip
    return SimpleNamespace(**(base | kw))


def test_rounded_timesteps_worse_than_pd_and_the_reference_lines(tmp_path, capsys, monkeypatch):
    pytest.importorskip("rov_gym.baselines.mpc")
    drawn = {}
    monkeypatch.setattr(
        plotting,
        "plot_learning_curve",
        lambda history, path, title="", baselines=None: drawn.update(baselines),
    )
    history = [{"timesteps": 212_992, "cost": 245.0, "mse_z": 1.0}]
    lines = plotting.finish_run(_config(tmp_path), history, history[0], 212_992)
    err = capsys.readouterr().err
    assert "ran 212,992 steps for --timesteps 200,000" in err and "256 x 64" in err
    assert "warning: the best evaluation (task cost 245" in err and "worse than PD's" in err
    assert "900-901" in err
    assert set(drawn) == {"PD", "MPC"} and drawn == lines
    assert lines["MPC"]["cost"] < lines["PD"]["cost"] < 245.0  # the order docs/training.md gives
    # a best below PD, the exact budget and no plot: no message, and MPC is not run
    good = [{"timesteps": 200_000, "cost": 0.01, "mse_z": 1e-5}]
    lines = plotting.finish_run(_config(tmp_path, plot=False), good, good[0], 200_000)
    assert capsys.readouterr().err == "" and set(lines) == {"PD"}


# ------------------------------------------------------------------ talk while training
TINY = ["--algo", "ppo", "--seed", "0", "--timesteps", "150", "--eval-freq", "64",
        "--eval-episodes", "2", "--no-tensorboard", "--no-plot", "--hyperparams", "n_envs=2",
        "n_steps=32", "batch_size=32", "n_epochs=1", "policy_kwargs={net_arch: [8]}",
        "--env-kwargs", '{"episode_duration": 2.0}']  # fmt: skip


def test_planned_timesteps_follow_whole_rollouts_and_train_freq():
    from rov_gym.train.training import planned_timesteps, rollout_unit

    ppo = SimpleNamespace(algo="ppo", timesteps=1_000_000,
                          hyperparams={"n_steps": 256, "n_envs": 64})  # fmt: skip
    assert rollout_unit(ppo) == 16_384 and planned_timesteps(ppo) == 1_015_808
    assert planned_timesteps(ppo, done=16_384 * 10) == 1_015_808  # a resumed run
    sac = SimpleNamespace(algo="sac", timesteps=1000, hyperparams={"n_envs": 16, "train_freq": 8})
    assert planned_timesteps(sac) == 1024
    per_episode = SimpleNamespace(algo="td3", timesteps=1000,
                                  hyperparams={"train_freq": [1, "episode"]})  # fmt: skip
    assert rollout_unit(per_episode) is None and planned_timesteps(per_episode) == 1000


def test_rov_train_prints_a_line_per_evaluation_and_a_summary(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    import json

    from rov_gym.train.cli import main

    out = tmp_path / "run"
    assert main([*TINY, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    history = json.loads((out / "evaluations.json").read_text())
    lines = [line for line in text.splitlines() if ": task cost " in line]
    assert len(lines) == len(history) >= 2
    for line, row in zip(lines, history):  # the step, the cost, the best so far, PD and MPC
        assert f"step {row['timesteps']:,}: task cost {row['cost']:.3g} (best " in line
        assert "PD " in line and "on the same seeds 900-901" in line
    assert "this run takes 192 steps for --timesteps 150" in text  # said before the bar
    best = min(history, key=lambda r: r["cost"])
    summary = [line for line in text.splitlines() if line.startswith("rov-train: done: ")]
    assert len(summary) == 1 and summary[0].startswith("rov-train: done: 192 steps in ")
    assert f"best task cost {best['cost']:.3g} at {best['timesteps']:,} steps (PD " in summary[0]


def test_the_bar_counts_the_steps_run(monkeypatch):
    pytest.importorskip("tqdm")
    from rov_gym.train.callbacks import StepsBar

    bar = StepsBar(total=192, initial=64)
    env = SimpleNamespace(num_envs=2)
    bar.model = SimpleNamespace(get_env=lambda: env)  # what SB3's init_callback sets
    bar._on_training_start()
    for _ in range(70):  # 140 steps: more than planned, the total follows
        bar._on_step()
    assert bar.bar.n == 204 and bar.bar.total == 204
    bar.close()
    assert bar.bar is None
