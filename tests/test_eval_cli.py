"""rov-leaderboard's command line: names, seeds, formats and an end-to-end run."""

from __future__ import annotations

import json

import pytest
from rov_gym.eval.cli import EXIT_USAGE, main, parse_seeds
from rov_gym.eval.runner import BUILTIN_AGENTS, UnknownAgentError, resolve_agents
from rov_gym.eval.scenarios import SCENARIOS, SUITES, UnknownScenarioError, get_scenario


def test_unknown_agent_lists_the_known_ones(capsys):
    assert main(["--agents", "pd,dqn", "--no-progress"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "unknown agent 'dqn'" in err
    for name in BUILTIN_AGENTS:
        assert name in err
    with pytest.raises(UnknownAgentError, match="built-in agents: pd, mpc, mpc-pd"):
        resolve_agents(["ddpg"])
    with pytest.raises(UnknownAgentError, match="does not exist"):
        resolve_agents(["./no/such/agent-dir"])


def test_unknown_scenario_lists_the_known_ones(capsys):
    assert main(["--scenarios", "ocean", "--no-progress"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "unknown scenario 'ocean'" in err
    for name in list(SCENARIOS) + list(SUITES):
        assert name in err
    with pytest.raises(UnknownScenarioError, match="known scenarios: paper, noisy-sensor"):
        get_scenario("calm")


@pytest.mark.parametrize(
    "text, seeds",
    [("3", [0, 1, 2]), ("4,9,2", [4, 9, 2]), ("7,", [7]), ("5:8", [5, 6, 7])],
)
def test_parse_seeds(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["0", "-2", "a", "1,1", "3:3", "-1,2"])
def test_bad_seeds_are_refused(text, capsys):
    with pytest.raises(ValueError, match="--seeds"):
        parse_seeds(text)
    assert main([f"--seeds={text}", "--no-progress"]) == EXIT_USAGE
    assert "--seeds" in capsys.readouterr().err


def test_bad_format_and_workers(capsys):
    assert main(["--format", "md,xls", "--no-progress"]) == EXIT_USAGE
    assert "xls" in capsys.readouterr().err
    assert main(["--workers", "0", "--no-progress"]) == EXIT_USAGE
    assert "--workers" in capsys.readouterr().err


def test_list_names_everything(capsys):
    assert main(["--list"]) == 0
    out = capsys.readouterr().out
    for name in list(SCENARIOS) + list(BUILTIN_AGENTS):
        assert name in out


def test_scenarios_are_versioned_and_documented():
    for name in SCENARIOS:
        sc = SCENARIOS[name]
        assert sc.name == name and isinstance(sc.version, int) and sc.version >= 1
        assert len(sc.description) > 40
    assert get_scenario("pool").paper_figures["mpc-pd"]["rms_t4"] == 75.3926
    assert get_scenario("paper").paper_figures["pd"]["mse_z"] == 0.0066


def test_end_to_end_with_a_classical_agent(tmp_path, capsys):
    baselines = pytest.importorskip("rov_gym.baselines")
    if not hasattr(baselines, "make_agent"):
        pytest.skip("rov_gym.baselines.make_agent is not there yet")

    rc = main(
        [
            "--agents",
            "pd",
            "--scenarios",
            "paper",
            "--seeds",
            "2",
            "--no-progress",
            "--out",
            str(tmp_path),
            "--format",
            "md,json",
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0
    assert "Suite `paper`" in out and "Tables II and III" in out
    doc = json.loads((tmp_path / "leaderboard.json").read_text("utf-8"))
    assert [(r["agent"], r["scenario"], r["episodes"]) for r in doc["rows"]] == [("pd", "paper", 2)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["leaderboard.json", "leaderboard.md"]


def test_paper_scenario_is_the_paper_protocol():
    protocol = pytest.importorskip("rov_gym.baselines.paper_protocol")
    sc = get_scenario("paper")
    assert sc.env_kwargs == protocol.PAPER_ENV_KWARGS
    assert sc.paper_figures["mpc-pd"]["rms_trim"] == protocol.PAPER_TABLES["MPC+PD"]["rms_t3_t4"]


def test_each_robustness_scenario_changes_what_it_says():
    paper = get_scenario("paper").make_env()
    noisy = get_scenario("noisy-sensor").make_env()
    assert (
        noisy.sensor.dropout_rate > 0
        and noisy.sensor.depth_noise_std > paper.sensor.depth_noise_std
    )
    assert noisy.plant == paper.plant and noisy.control_period == paper.control_period
    current = get_scenario("current").make_env()
    assert current.current["velocity"][2] > 0 and current.sensor == paper.sensor
    mismatch = get_scenario("mismatch").make_env()
    assert mismatch.vehicle == paper.vehicle  # the controllers' model stays nominal
    assert mismatch.plant.thrust_gain == pytest.approx(0.85)
    pool = get_scenario("pool").make_env()
    assert (pool.control_period, pool.actuation_delay) == (0.2, 0.2)
    assert pool.sensor.corrupt_rate > 0 and pool.plant.added_mass != paper.plant.added_mass
    randomized = get_scenario("randomized").make_env()
    _, a = randomized.reset(seed=1)
    _, b = randomized.reset(seed=2)
    assert a["plant_factors"] != b["plant_factors"]
    # every scenario keeps the paper's reference
    for env in (noisy, current, mismatch, randomized):
        assert env.trajectory == paper.trajectory


def test_trained_on_names_the_scenario():
    from rov_gym.eval.runner import trained_on

    assert trained_on(json.loads(json.dumps(get_scenario("randomized").env_kwargs))) == (
        "randomized v1"
    )
    paper = dict(get_scenario("paper").env_kwargs)
    assert trained_on({**paper, "episode_duration": 7.0}) == "paper v1 with other episode_duration"
    assert trained_on(None) is None


def test_extra_shipped_agents_are_built_in(tmp_path, monkeypatch):
    import rov_gym.eval.runner as runner

    for name in ("ppo", "ppo-randomized", "td3.new", "Notes"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "metadata.json").write_text("{}")
    (tmp_path / "empty").mkdir()
    monkeypatch.setattr(runner, "SHIPPED_DIR", tmp_path)
    assert runner.builtin_agents() == BUILTIN_AGENTS + ("ppo-randomized",)
    [spec] = resolve_agents(["ppo-randomized"])
    assert spec.kind == "dir" and spec.path == str(tmp_path / "ppo-randomized")


# ------------------------------------------------------------------------ --batched
def _board(tmp_path, name: str, *args: str) -> dict:
    out = tmp_path / name
    assert main([*args, "--no-progress", "--format", "json", "--out", str(out)]) == 0
    doc = json.loads((out / "leaderboard.json").read_text("utf-8"))
    for row in doc["rows"]:
        for key in [k for k in row if k.startswith("step_us")]:
            row.pop(key)  # timing: the batch's predict time, divided among its episodes
    return doc


def test_batched_json_equals_the_per_episode_json_for_classical_agents(tmp_path, capsys):
    args = ("--agents", "pd,mpc-pd", "--scenarios", "paper,pool", "--seeds", "3", "--workers", "1")
    alone = _board(tmp_path, "alone", *args)
    batched = _board(tmp_path, "batched", *args, "--batched")
    assert [(r["agent"], r["scenario"], r["episodes"]) for r in alone["rows"]] == [
        ("mpc-pd", "paper", 3),
        ("pd", "paper", 3),
        ("mpc-pd", "pool", 3),
        ("pd", "pool", 3),
    ]
    assert batched == alone


def test_batched_json_of_a_learned_agent_is_within_float32_rounding(tmp_path, capsys):
    args = ("--agents", "ppo", "--scenarios", "paper", "--seeds", "3", "--workers", "1")
    alone = _board(tmp_path, "alone", *args)
    batched = _board(tmp_path, "batched", *args, "--batched")
    [a], [b] = alone.pop("rows"), batched.pop("rows")
    assert alone == batched  # suite, seeds, scenarios, not_scored
    assert a.keys() == b.keys() and a["episodes"] == 3
    for key, value in a.items():
        if isinstance(value, float):
            # the batched forward pass rounds differently, and the closed loop carries it on
            assert b[key] == pytest.approx(value, rel=1e-5), key
        elif isinstance(value, list):
            assert b[key] == pytest.approx(value, rel=1e-5), key
        else:
            assert b[key] == value, key


def test_batched_json_does_not_depend_on_the_workers(tmp_path, capsys):
    args = ("--agents", "pd,ppo", "--scenarios", "pool", "--seeds", "2", "--batched")
    one = _board(tmp_path, "one", *args, "--workers", "1")
    two = _board(tmp_path, "two", *args, "--workers", "2")
    assert [r["agent"] for r in one["rows"]] == ["ppo", "pd"]
    assert one == two
