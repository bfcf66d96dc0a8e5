"""rov-sweep's command line: its settings checked against each other before Ray starts."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

from rov_gym.train.sweep import cli  # noqa: E402

BASE = ["--algo", "ppo", "--trials", "2", "--env-kwargs", '{"episode_duration": 2.0}']


@pytest.fixture
def no_ray(monkeypatch):
    """The sweep's work replaced by a failure: every check must come before it."""

    def never(*a, **k):
        raise AssertionError("the sweep started")

    monkeypatch.setattr(cli, "run_sweep", never)


@pytest.mark.parametrize(
    "argv, needle",
    [
        # the scheduler failed after Ray had started, leaving a marker and sweep.json
        (["--timesteps", "100", "--eval-freq", "1000"], "--timesteps 100 must be at least --eval-freq 1000"),
        (["--timesteps", "1000", "--eval-freq", "100", "--grace-period", "5000"],
         "--grace-period 5000 must be at most --timesteps 1000"),
        (["--timesteps", "1000", "--eval-freq", "100", "--startup-trials", "3"],
         "--startup-trials 3 must be at most --trials 2"),
        (["--timesteps", "1000", "--out", ""], "--out must not be empty"),
        (["--timesteps", "1000", "--search-space", ""], "--search-space must not be empty"),
        (["--timesteps", "1000", "--scenario", ""], "--scenario must not be empty"),
        (["--timesteps", "1000", "--eval-freq", "100", "--search-space", "bad.yaml"],
         "bad.yaml line 2 column 2: not valid YAML"),
        (["--timesteps", "1000", "--eval-freq", "100", "--mix", "random-heavy:1.5"],
         "--mix 'random-heavy:1.5': the share must lie in (0, 1), got 1.5"),
    ],
)  # fmt: skip
def test_settings_that_disagree_exit_2_before_ray_starts(argv, needle, tmp_path, capsys,
                                                         monkeypatch, no_ray):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.yaml").write_text("a: [1\nb: 2\n")
    if "--out" not in argv:
        argv = [*argv, "--out", "sw"]
    assert cli.main([*BASE, *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and err.startswith("rov-sweep: error: "), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]  # no marker, no sweep.json


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--timesteps", "1000", "--reduction-factor", "1"], "--reduction-factor must be an integer in [2, 100]"),
        (["--timesteps", "1000", "--eval-episodes", "101"], "--eval-episodes must be an integer in [1, 100]"),
        (["--timesteps", "1000", "--seed", "-1"], "--seed must be an integer in [0, 4294967295]"),
        (["--timesteps", "0"], "--timesteps must be an integer in [1, "),
        (["--timesteps", "1000", "--max-failures", "-1"], "--max-failures must be an integer in [0, 100]"),
    ],
)  # fmt: skip
def test_out_of_range_values_are_rov_sweeps_own_one_line_errors(argv, needle, tmp_path, capsys,
                                                                no_ray):  # fmt: skip
    # old: --eval-episodes 101 was refused as "rov-train: error: ..."
    with pytest.raises(SystemExit) as exc:
        cli.main([*BASE, *argv, "--out", str(tmp_path / "sw")])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.startswith("rov-sweep: error: ") and needle in err, err
    assert err.count("\n") == 1 and not (tmp_path / "sw").exists()


def test_the_trials_template_refuses_as_rov_sweep(tmp_path):
    # what reaches rov-train's parser through the sweep is refused under rov-sweep's name
    settings = {"algo": "ppo", "seed": 0, "timesteps": 1000, "eval_freq": 100,
                "eval_episodes": 101, "checkpoint_freq": 100, "scenario": None,
                "env_kwargs": None}  # fmt: skip
    with pytest.raises(cli.SweepError, match="--eval-episodes must be an integer in"):
        cli._template(settings, tmp_path)


def test_every_trial_trains_on_the_sweeps_mixture(tmp_path):
    settings = {"algo": "ppo", "seed": 0, "timesteps": 1000, "eval_freq": 100,
                "eval_episodes": 5, "checkpoint_freq": 100, "scenario": "random-dive",
                "env_kwargs": None, "mix": ["random-heavy:0.25"]}  # fmt: skip
    (component,) = cli._template(settings, tmp_path).mixture
    assert (component.scenario, component.share) == ("random-heavy", 0.25)
    assert component.env_kwargs["vehicle"] == {"mass": 97.0}
    # a sweep recorded before the option existed trains on its own env alone
    del settings["mix"]
    assert cli._template(settings, tmp_path).mixture == ()
