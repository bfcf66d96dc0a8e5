"""What rov-train says at the end of a run (issue 25): a rounded step count, a best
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

