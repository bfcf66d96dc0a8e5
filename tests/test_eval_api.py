"""rov_gym.eval.run checks every argument as rov-leaderboard checks its options, before work."""

from __future__ import annotations

import pytest

import rov_gym.eval.api as api
from rov_gym.cli_args import MAX_SEED, UsageError
from rov_gym.eval import run
from rov_gym.eval.validate import check_scenario_name
from rov_gym.scenarios import get_scenario


@pytest.fixture
def no_episodes(monkeypatch):
    def never(*args, **kwargs):
        raise AssertionError("episodes ran before the arguments were checked")

    monkeypatch.setattr(api, "run_board", never)


@pytest.mark.parametrize(
    "seeds, needle",
    [
        ([1.9], "integers only, got 1.9"),  # ran seed 1
        ("12", "must be a list of integers"),  # ran seeds 1 and 2
        ([True], "integers only, got True"),  # ran seed 1
        ([-1], "seeds must lie in"),  # accepted, then every episode failed
        ([2**40], "seeds must lie in"),
        ([MAX_SEED + 1], "seeds must lie in"),
        ([], "at least one seed"),
        ([3, 3], "must be distinct"),
        (["1"], "integers only"),
        (7, "must be a list of integers"),
    ],
)
def test_seeds_are_checked_as_on_the_command_line(seeds, needle, no_episodes):
    with pytest.raises(UsageError, match=needle) as info:
        run(["pd"], scenarios=["paper"], seeds=seeds)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "workers, needle",
    [("2", "got '2'"), (2.5, "got 2.5"), (0, "got 0"), (True, "got True"), (10**6, "got 1000000")],
)
def test_workers_are_checked_as_on_the_command_line(workers, needle, no_episodes):
    # old: workers="2" raised TypeError, workers=2.5 was accepted
    with pytest.raises(UsageError, match=f"workers must be an integer in \\[1, .*{needle}"):
        run(["pd"], scenarios=["paper"], episodes=1, workers=workers)


@pytest.mark.parametrize("episodes", [0, 2.0, "3", True, 10**9])
def test_episodes_are_checked(episodes, no_episodes):
    with pytest.raises(UsageError, match="episodes must be an integer in"):
        run(["pd"], scenarios=["paper"], episodes=episodes)


def test_flags_must_be_booleans(no_episodes):
    with pytest.raises(UsageError, match="force must be True or False, got 'no'"):
        run(["pd"], scenarios=["paper"], episodes=1, force="no")


def test_accepted_values_reach_the_run_as_plain_ints(monkeypatch):
    import numpy as np

    seen = {}

    def capture(specs, scs, seeds, **kwargs):
        seen.update(seeds=seeds, workers=kwargs["workers"], scenarios=[s.name for s in scs])
        raise RuntimeError("stop")

    monkeypatch.setattr(api, "run_board", capture)
    with pytest.raises(RuntimeError, match="stop"):
        run("pd,pid", scenarios="paper,current", seeds=np.array([4, 2]), workers=np.int64(2))
    assert seen == {"seeds": [4, 2], "workers": 2, "scenarios": ["paper", "current"]}
    assert all(type(s) is int for s in seen["seeds"])


@pytest.mark.parametrize(
    "name",
    ["../../../x", 'x" onerror="alert(1)', "<img src=x>", "a|b", "", "a b", ".hidden", "x" * 65],
)
def test_scenario_objects_with_unsafe_names_are_refused(name, no_episodes, tmp_path):
    # old: the name went unescaped into an <img src> attribute, and ../../../x wrote PNGs
    # outside the output folder
    from dataclasses import replace

    sc = replace(get_scenario("paper"), name=name)
    with pytest.raises(UsageError, match="is not allowed: a scenario's name is 1 to 64"):
        run(["pd"], scenarios=[sc], episodes=1, out=tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_the_runner_refuses_unsafe_scenario_names_too():
    from dataclasses import replace

    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.eval.specs import resolve_agents

    sc = replace(get_scenario("paper"), name="../x")
    with pytest.raises(UsageError, match="not allowed"):
        run_leaderboard(resolve_agents(["pd"]), [sc], [0], progress=False)
    with pytest.raises(UsageError, match="integers only"):
        run_leaderboard(resolve_agents(["pd"]), [get_scenario("paper")], [0.5], progress=False)


def test_every_built_in_scenario_name_is_safe():
    from rov_gym.scenarios import SCENARIOS

    assert [check_scenario_name(n) for n in SCENARIOS] == list(SCENARIOS)


def test_the_api_the_command_line_and_the_runner_share_one_batched_default(monkeypatch):
    import inspect

    from rov_gym.eval import cli, runner
    from rov_gym.eval.runner import DEFAULT_BATCHED

    assert inspect.signature(api.run).parameters["batched"].default is DEFAULT_BATCHED
    assert (
        inspect.signature(runner.run_leaderboard).parameters["batched"].default is DEFAULT_BATCHED
    )
    assert cli.build_parser().parse_args([]).batched is DEFAULT_BATCHED
    seen = {}

    def board(*args, **kwargs):
        seen.update(kwargs)
        raise KeyboardInterrupt  # the arguments seen, no episode run

    monkeypatch.setattr(api, "run_board", board)
    with pytest.raises(KeyboardInterrupt):
        api.run(["pd"], scenarios=["paper"], episodes=1)
    assert seen["batched"] is DEFAULT_BATCHED


def test_the_api_imports_nothing_from_the_command_line():
    from test_layers import FOLDERS, imports_of

    imports = imports_of(FOLDERS["eval"] / "api.py", type_only=True)
    assert not [m for m in imports if m.startswith("rov_gym.eval.cli")], imports


def test_a_request_is_checked_whole_and_frozen(tmp_path):
    import dataclasses

    from rov_gym.eval.request import Request, make_request

    request = make_request("pd", scenarios="paper", seeds=[3, 1], out=tmp_path / "out")
    assert isinstance(request, Request)
    assert [a.name for a in request.agents] == ["pd"]
    assert [s.name for s in request.scenarios] == ["paper"] and request.suite == "paper"
    assert request.seeds == (3, 1) and request.out == tmp_path / "out"
    assert request.command == ("rov_gym.eval.run", "agents=['pd']", "scenarios=['paper']",
                               "seeds=[3, 1]")  # fmt: skip
    with pytest.raises(dataclasses.FrozenInstanceError):
        request.seeds = (0,)  # type: ignore[misc]
    assert not (tmp_path / "out").exists()  # checked, not yet written


def test_an_unknown_optimal_mode_is_refused_before_any_episode(no_episodes):
    # old: every episode ran, then the mode was refused
    with pytest.raises(UsageError, match="optimal 'best': choose from shipped, compute, off"):
        run(["pd"], scenarios=["paper"], episodes=1, optimal="best")


def test_the_api_and_the_command_line_ask_the_runner_for_the_same_run(monkeypatch, tmp_path):
    import rov_gym.eval.runner as runner
    from rov_gym.eval.cli import main

    asked = []

    def record(agents, scenarios, seeds, **kwargs):
        asked.append(([a.name for a in agents], [s.name for s in scenarios], seeds, kwargs))
        raise KeyboardInterrupt  # the arguments seen, no episode run

    monkeypatch.setattr(runner, "run_leaderboard", record)
    with pytest.raises(KeyboardInterrupt):
        run(["pd", "pid"], scenarios=["paper"], seeds=[2, 5], out=tmp_path / "a", workers=1)
    argv = ["--agents", "pd,pid", "--scenarios", "paper", "--seeds", "2,5", "--workers", "1",
            "--out", str(tmp_path / "b"), "--no-progress"]  # fmt: skip
    assert main(argv) == 130
    assert len(asked) == 2 and asked[0] == asked[1], asked


@pytest.mark.parametrize(
    "argv, kwargs, cli_message, api_message",
    [
        (["--traces"], {"traces": True},
         "--traces writes into --out DIR/traces; give --out DIR too",
         "traces are written into out/traces; give out too"),
        (["--address", "auto"], {"address": "auto"},
         "--address joins a Ray cluster; give --backend ray too",
         "address joins a Ray cluster; give backend='ray' too"),
        (["--out", "same", "--video", "same"], {"out": "same", "video": "same"},
         "--video and --out must be different folders, neither inside the other (each is "
         "replaced whole)",
         "video and out must be different folders, neither inside the other"),
        (["--out", "o", "--format", "csv,bogus"], {"out": "o", "formats": "csv,bogus"},
         "--format 'csv,bogus': unknown ['bogus']; choose from md, csv, json, plots",
         "formats ['csv', 'bogus']: unknown ['bogus']; choose from md, csv, json, plots"),
    ],
)  # fmt: skip
def test_one_check_is_worded_as_each_surface_names_its_arguments(
    argv, kwargs, cli_message, api_message, tmp_path, monkeypatch, capsys, no_episodes
):
    import rov_gym.eval.runner as runner
    from rov_gym.eval.cli import main

    def never(*args, **kw):
        raise AssertionError("episodes ran before the arguments were checked")

    monkeypatch.setattr(runner, "run_leaderboard", never)
    monkeypatch.chdir(tmp_path)
    assert main(["--agents", "pd", "--scenarios", "paper", "--no-progress", *argv]) == 2
    assert capsys.readouterr().err == f"rov-leaderboard: error: {cli_message}\n"
    with pytest.raises(UsageError) as info:
        run(["pd"], scenarios=["paper"], episodes=1, **kwargs)
    assert str(info.value) == api_message
    assert list(tmp_path.iterdir()) == []
