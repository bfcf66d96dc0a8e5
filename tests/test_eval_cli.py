"""rov-leaderboard's command line: names, seeds, formats and an end-to-end run."""

from __future__ import annotations

import json

import pytest

from rov_gym.cli_args import EXIT_USAGE, UsageError, parse_seeds
from rov_gym.eval.cli import main
from rov_gym.eval.specs import UnknownAgentError, builtin_agents, resolve_agents
from rov_gym.scenarios import SCENARIOS, SUITES, UnknownScenarioError, get_scenario

BUILTIN_AGENTS = builtin_agents()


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
    [("7", [7]), ("0-4", [0, 1, 2, 3, 4]), ("4,9,2", [4, 9, 2]), ("0-2,9", [0, 1, 2, 9])],
)
def test_parse_seeds_is_one_syntax(text, seeds):
    # a bare number is that seed (it once meant "seeds 0..N-1"): a count is --episodes N
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["-2", "a", "1,1", "3-1", "-1,2", "7,", "", "2-"])
def test_bad_seeds_are_refused(text, capsys):
    with pytest.raises(UsageError, match="--seeds"):
        parse_seeds(text)
    assert main([f"--seeds={text}", "--no-progress"]) == EXIT_USAGE
    assert "--seeds" in capsys.readouterr().err


def test_episodes_counts_the_seeds(tmp_path, capsys):
    rc = main(["--agents", "pd", "--scenarios", "paper", "--episodes", "2", "--no-progress",
               "--out", str(tmp_path / "out"), "--format", "json"])  # fmt: skip
    doc = json.loads((tmp_path / "out" / "leaderboard.json").read_text())
    assert rc == 0 and doc["seeds"] == [0, 1]
    assert main(["--episodes", "0", "--no-progress"]) == EXIT_USAGE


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
            "0,1",
            "--no-progress",
            "--out",
            str(tmp_path / "board"),
            "--format",
            "md,json",
        ]
    )
    tmp_path = tmp_path / "board"
    out = capsys.readouterr().out
    assert rc == 0
    assert "Suite `paper`" in out and "Tables II and III" in out
    doc = json.loads((tmp_path / "leaderboard.json").read_text("utf-8"))
    assert [(r["agent"], r["scenario"], r["episodes"]) for r in doc["rows"]] == [("pd", "paper", 2)]
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        ".rov-gym-run.json",
        "index.html",  # always: the page to browse (eval/html.py)
        "leaderboard.json",
        "leaderboard.md",
    ]
    assert doc["run"]["command"][0] == "rov-leaderboard" and doc["run"]["rov_gym"]
    assert [e["seed"] for e in doc["rows"][0]["per_episode"]] == [0, 1]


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
    assert (a["plant_factors"] != b["plant_factors"]).any()
    # every scenario keeps the paper's reference
    for env in (noisy, current, mismatch, randomized):
        assert env.trajectory == paper.trajectory
    unseen = get_scenario("unseen-dive").make_env()
    assert unseen.trajectory.end_depth < unseen.trajectory.start_depth  # an ascent
    assert unseen.plant == paper.plant and unseen.sensor == paper.sensor


def test_trained_on_names_the_scenario():
    from rov_gym.eval.specs import trained_on

    assert trained_on(json.loads(json.dumps(get_scenario("randomized").env_kwargs))) == (
        "randomized v1"
    )
    paper = dict(get_scenario("paper").env_kwargs)
    assert trained_on({**paper, "episode_duration": 7.0}) == "paper v1 with other episode_duration"
    assert trained_on(None) is None


def test_extra_shipped_agents_and_families_are_built_in(tmp_path, monkeypatch):
    import rov_gym.eval.specs as specs

    for name in ("ppo", "ppo-randomized", "td3.new", "Notes"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "metadata.json").write_text("{}")
    for seed in (1, 0):
        (tmp_path / "sac-family" / f"seed_{seed}").mkdir(parents=True)
        (tmp_path / "sac-family" / f"seed_{seed}" / "metadata.json").write_text("{}")
    (tmp_path / "empty").mkdir()
    monkeypatch.setattr(specs, "SHIPPED_DIR", tmp_path)
    classical = specs.classical_agents()
    assert specs.builtin_agents() == classical + ("ppo", "sac", "td3", "ppo-randomized",
                                                  "sac-family")  # fmt: skip
    [spec] = resolve_agents(["ppo-randomized"])
    assert spec.kind == "dir" and spec.path == str(tmp_path / "ppo-randomized")
    [fam] = resolve_agents(["sac-family"])
    assert fam.kind == "family" and [r.path for r in fam.runs()] == [
        str(tmp_path / "sac-family" / "seed_0"),
        str(tmp_path / "sac-family" / "seed_1"),
    ]


def test_an_sb3_zip_is_refused_with_the_way_to_convert_it(tmp_path, capsys):
    z = tmp_path / "sb3_model.zip"
    z.write_bytes(b"PK")
    assert main(["--agents", str(z), "--no-progress"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "pickled" in err and "export_sb3" in err


def test_output_folders_are_checked_before_any_episode(tmp_path, capsys, monkeypatch):
    import rov_gym.eval.runner as runner

    def never(*args, **kwargs):
        raise AssertionError("episodes ran before the output check")

    monkeypatch.setattr(runner, "run_leaderboard", never)
    (tmp_path / "file").write_text("x")
    assert main(["--out", str(tmp_path / "file"), "--no-progress"]) == EXIT_USAGE
    assert "is a file" in capsys.readouterr().err
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main(["--out", str(other), "--no-progress"]) == EXIT_USAGE
    assert "not empty" in capsys.readouterr().err and (other / "notes.txt").exists()
    assert main(["--format", "csv", "--no-progress"]) == EXIT_USAGE  # csv to nowhere
    assert "--out" in capsys.readouterr().err


def test_a_previous_run_is_replaced_whole_only_with_force(tmp_path, capsys):
    out = tmp_path / "board"
    args = ["--agents", "pd", "--scenarios", "paper", "--seeds", "0", "--no-progress"]
    assert main([*args, "--out", str(out)]) == 0
    (out / "depth_old.png").write_bytes(b"an earlier run's plot")
    assert main([*args, "--out", str(out)]) == EXIT_USAGE
    assert "--force" in capsys.readouterr().err
    assert main([*args, "--out", str(out), "--format", "md", "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".rov-gym-run.json", "index.html", "leaderboard.md"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".board.tmp")]


def test_a_killed_runs_temporary_folder_is_removed_on_the_next_start(tmp_path):
    from rov_gym.outputs import check_output_dir

    stale = tmp_path / ".board.tmp-999999999"  # no such process
    stale.mkdir()
    (stale / "leaderboard.md").write_text("half")
    check_output_dir(tmp_path / "board")
    assert not stale.exists()


# ------------------------------------------------------------------------ --batched
def _board(tmp_path, name: str, *args: str) -> dict:
    out = tmp_path / name
    assert main([*args, "--no-progress", "--format", "json", "--out", str(out)]) == 0
    doc = json.loads((out / "leaderboard.json").read_text("utf-8"))
    doc.pop("run")  # provenance: the command line and the clock
    for row in doc["rows"]:
        for key in [k for k in row if k.startswith("step_us")]:
            row.pop(key)  # timing: the batch's predict time, divided among its episodes
        for ep in row["per_episode"] + row.get("per_run", []):
            ep.pop("step_us")
    return doc


def test_batched_json_equals_the_per_episode_json_for_classical_agents(tmp_path, capsys):
    args = (
        "--agents",
        "pd,mpc-pd",
        "--scenarios",
        "paper,pool",
        "--episodes",
        "3",
        "--workers",
        "1",
    )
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
    args = ("--agents", "ppo", "--scenarios", "paper", "--episodes", "3", "--workers", "1")
    alone = _board(tmp_path, "alone", *args)
    batched = _board(tmp_path, "batched", *args, "--batched")
    [a], [b] = alone.pop("rows"), batched.pop("rows")
    [va], [vb] = alone.pop("verdict")["rows"], batched.pop("verdict")["rows"]
    assert vb["learned_cost"] == pytest.approx(va["learned_cost"], rel=1e-4)
    assert alone == batched  # suite, seeds, scenarios, not_scored
    # the shipped ppo is a family: each of its training runs on each of the 3 seeds
    assert a.keys() == b.keys() and a["episodes"] == 3 * a.get("runs", 1)
    # float32 rounding of the batched forward pass, carried on by the closed loop over 600
    # steps: up to about 1e-4 relative on one episode's depth MSE of 8e-5 m^2 (the PPO
    # family), less on the means over episodes
    REL, REL_EPISODE = 1e-4, 1e-3  # noqa: N806
    for key, value in a.items():
        if isinstance(value, float):
            # the batched forward pass rounds differently, and the closed loop carries it on
            assert b[key] == pytest.approx(value, rel=REL), key
        elif key == "worst_run":
            assert {k: pytest.approx(v, rel=REL) if isinstance(v, float) else v
                    for k, v in value.items()} == b[key]  # fmt: skip
        elif key in ("per_episode", "per_run"):
            for ea, eb in zip(value, b[key], strict=True):
                assert {k: pytest.approx(v, rel=REL_EPISODE) if isinstance(v, float) else v
                        for k, v in ea.items()} == eb  # fmt: skip
        elif isinstance(value, list):
            assert b[key] == pytest.approx(value, rel=REL), key
        else:
            assert b[key] == value, key


def test_batched_json_does_not_depend_on_the_workers(tmp_path, capsys):
    args = ("--agents", "pd,ppo", "--scenarios", "pool", "--episodes", "2", "--batched")
    one = _board(tmp_path, "one", *args, "--workers", "1")
    two = _board(tmp_path, "two", *args, "--workers", "2")
    assert [r["agent"] for r in one["rows"]] == ["ppo", "pd"]
    assert one == two
