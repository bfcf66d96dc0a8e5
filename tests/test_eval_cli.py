"""rov-leaderboard's command line: names, seeds, formats and an end-to-end run."""

from __future__ import annotations

import json
import os
import re
import signal
from pathlib import Path

import numpy as np
import pytest
from child_limits import limited_python, temporaries, tree

import rov_gym  # noqa: F401
from rov_gym.cli_args import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE, UsageError, parse_seeds
from rov_gym.eval.cli import main
from rov_gym.eval.specs import UnknownAgentError, builtin_agents, resolve_agents
from rov_gym.outputs import MARKER, check_output_dir
from rov_gym.scenarios import SCENARIOS, SUITES, UnknownScenarioError, get_scenario

PD_ARGS = ["--agents", "pd", "--scenarios", "paper", "--no-progress"]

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
    md = (tmp_path / "leaderboard.md").read_text("utf-8")  # the wide tables: in the files
    assert "Suite `paper`" in md and "Tables II and III" in md
    assert "Tables II and III" not in out and out.splitlines()[-1] == str(tmp_path / "index.html")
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
    import rov_gym.eval.names as names
    import rov_gym.eval.specs as specs

    for name in ("ppo", "ppo-randomized", "td3.new", "Notes"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "metadata.json").write_text("{}")
    for seed in (1, 0):
        (tmp_path / "sac-family" / f"seed_{seed}").mkdir(parents=True)
        (tmp_path / "sac-family" / f"seed_{seed}" / "metadata.json").write_text("{}")
    (tmp_path / "empty").mkdir()
    monkeypatch.setattr(names, "SHIPPED_DIR", tmp_path)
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
    assert sorted(p.name for p in out.iterdir()) == [
        ".rov-gym-run.json",
        "index.html",
        "leaderboard.md",
    ]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".board.tmp")]


def test_a_killed_runs_temporary_folder_is_removed_on_the_next_start(tmp_path):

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
            ep.pop("step_us"), ep.pop("step_us_p99", None)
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
    alone = _board(tmp_path, "alone", *args, "--no-batched")
    batched = _board(tmp_path, "batched", *args)  # the default
    assert [(r["agent"], r["scenario"], r["episodes"]) for r in alone["rows"]] == [
        ("mpc-pd", "paper", 3),
        ("pd", "paper", 3),
        ("mpc-pd", "pool", 3),
        ("pd", "pool", 3),
    ]
    assert batched == alone


def test_batched_json_of_learned_agents_equals_the_per_episode_json(tmp_path, capsys):
    # a family (ppo: its five training runs) and single agent directories of SAC and TD3,
    # on two scenarios: the float64 action path acts on each observation alone
    shipped = Path(__file__).resolve().parents[1] / "eval" / "agents"
    agents = ",".join(["ppo", str(shipped / "sac" / "seed_0"), str(shipped / "td3" / "seed_1")])
    args = ("--agents", agents, "--scenarios", "paper,current", "--episodes", "3",
            "--workers", "1")  # fmt: skip
    alone = _board(tmp_path, "alone", *args, "--no-batched")
    batched = _board(tmp_path, "batched", *args, "--batched")
    assert len(alone["rows"]) == 6 and alone["rows"][0]["episodes"] in (3, 15)
    assert batched == alone


def test_batched_json_does_not_depend_on_the_workers(tmp_path, capsys):
    args = ("--agents", "pd,ppo", "--scenarios", "pool", "--episodes", "2", "--batched")
    one = _board(tmp_path, "one", *args, "--workers", "1")
    two = _board(tmp_path, "two", *args, "--workers", "2")
    assert [r["agent"] for r in one["rows"]] == ["ppo", "pd"]
    assert one == two


# ------------------------ output folders, formats, workers, seeds, units and provenance
# ================================================================ leaderboard output
@pytest.fixture(scope="module")
def board(tmp_path_factory) -> Path:
    """A leaderboard run of PD on three seeds (md, csv and json): a 'previous run'."""
    from rov_gym.eval.cli import main

    out = tmp_path_factory.mktemp("board") / "board"
    assert main([*PD_ARGS, "--seeds", "0-2", "--out", str(out), "--format", "md,csv,json"]) == 0
    return out


@pytest.fixture
def previous(board, tmp_path) -> Path:
    """A copy of the module's run, to be overwritten (or not) by a test."""
    import shutil

    copy = tmp_path / "board"
    shutil.copytree(board, copy)
    return copy


@pytest.fixture
def no_episodes(monkeypatch):
    """rov-leaderboard's episodes replaced by a failure: the checks must come first."""
    import rov_gym.eval.runner as runner

    def never(*args, **kwargs):
        raise AssertionError("episodes ran before the output check")

    monkeypatch.setattr(runner, "run_leaderboard", never)


@pytest.mark.parametrize("flag", ["--out", "--video"])
def test_leaderboard_onto_a_file_exits_2_before_any_episode(tmp_path, capsys, no_episodes, flag):
    # old: --out (or --video) onto an existing file scored everything, then a traceback
    from rov_gym.eval.cli import main

    (tmp_path / "file").write_text("keep")
    assert main([*PD_ARGS, flag, str(tmp_path / "file")]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert f"{flag} {tmp_path / 'file'}: is a file" in err and "Traceback" not in err
    assert main([*PD_ARGS, flag, str(tmp_path / "file" / "under")]) == EXIT_USAGE
    assert "not writable" in capsys.readouterr().err
    assert (tmp_path / "file").read_text() == "keep"


def _read_only_parent(tmp_path: Path) -> Path:
    """A folder this process cannot write: a chmod 555 folder, or for root (who ignores
    permissions) a read-only file system, if there is one."""
    if os.geteuid() != 0:
        ro = tmp_path / "read-only"
        ro.mkdir()
        ro.chmod(0o555)
        return ro
    for candidate in ("/proc/sys", "/sys"):
        if os.path.isdir(candidate) and not os.access(candidate, os.W_OK):
            return Path(candidate)
    pytest.skip("running as root, which ignores permissions, and no read-only file system")


@pytest.mark.parametrize("flag", ["--out", "--video"])
def test_leaderboard_into_a_read_only_folder_exits_2_before_any_episode(
    tmp_path, capsys, no_episodes, flag
):
    from rov_gym.eval.cli import main

    ro = _read_only_parent(tmp_path)
    try:
        assert main([*PD_ARGS, flag, str(ro / "board")]) == EXIT_USAGE
        err = capsys.readouterr().err
        assert "not writable" in err and "permission denied" in err and "Traceback" not in err
        assert not (ro / "board").exists()
    finally:
        if ro.is_relative_to(tmp_path):
            ro.chmod(0o755)


def test_out_and_video_must_not_nest(tmp_path, capsys, no_episodes):
    # each folder is replaced whole: one inside the other would be deleted or mixed
    from rov_gym.eval.cli import main

    for out, video in (("a", "a"), ("a", "a/videos"), ("b/board", "b")):
        rc = main([*PD_ARGS, "--out", str(tmp_path / out), "--video", str(tmp_path / video)])
        assert rc == EXIT_USAGE and "neither inside the other" in capsys.readouterr().err


def test_a_previous_run_is_refused_and_replaced_whole_with_force(previous, capsys):
    # old: --out over an earlier run mixed them (plots of earlier runs stayed beside a new
    # leaderboard.md)
    from rov_gym.eval.cli import main

    before = tree(previous)
    (previous / "depth_old.png").write_bytes(b"an earlier run's plot")
    assert main([*PD_ARGS, "--seeds", "3", "--out", str(previous)]) == EXIT_USAGE
    assert "holds a previous run; pass --force" in capsys.readouterr().err
    assert tree(previous) == {**before, "depth_old.png": b"an earlier run's plot"}
    assert main([*PD_ARGS, "--seeds", "3", "--out", str(previous), "--format", "md",
                 "--force"]) == 0  # fmt: skip
    assert sorted(tree(previous)) == [MARKER, "index.html", "leaderboard.md"]
    assert "seeds 3 (1 episodes" in (previous / "leaderboard.md").read_text()
    assert temporaries(previous.parent, "board") == []


def test_a_failure_while_writing_leaves_the_previous_run_and_no_temporary(
    previous, capsys, monkeypatch
):
    import rov_gym.eval.report as report
    from rov_gym.eval.cli import main

    before = tree(previous)
    real = report.write_outputs

    def disk_full(board, out_dir, formats, details):
        real(board, out_dir, ("md",), details)  # part of the new run is written, then
        raise OSError(28, "No space left on device", str(Path(out_dir) / "leaderboard.csv"))

    monkeypatch.setattr(report, "write_outputs", disk_full)
    rc = main([*PD_ARGS, "--seeds", "4", "--out", str(previous), "--force"])
    err = capsys.readouterr().err
    assert rc == EXIT_FAILED and "could not write the results (No space left on device" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert tree(previous) == before and temporaries(previous.parent, "board") == []

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "write_outputs", interrupted)
    assert main([*PD_ARGS, "--seeds", "4", "--out", str(previous), "--force"]) == EXIT_INTERRUPTED
    assert "interrupted while writing" in capsys.readouterr().err
    assert tree(previous) == before and temporaries(previous.parent, "board") == []


KILLED_CHILD = """
import os, signal, sys
from pathlib import Path
import rov_gym.eval.report as report
import rov_gym.outputs as outputs
real_write, real_replace = report.write_outputs, os.replace

def write_then_die(board, out_dir, formats, details):
    real_write(board, out_dir, ("md", "csv"), details)  # new md and csv written
    os.kill(os.getpid(), signal.SIGKILL)

def die_between_renames(src, dst, *a, **k):
    if Path(src).name.endswith(f".tmp-{os.getpid()}") and Path(dst).name == "board":
        os.kill(os.getpid(), signal.SIGKILL)  # the previous run moved aside, the new not in
    return real_replace(src, dst, *a, **k)

if MODE == "writing":
    report.write_outputs = write_then_die
else:
    os.replace = die_between_renames
from rov_gym.eval.cli import main
sys.exit(main(ARGS))
"""


@pytest.mark.parametrize("mode", ["writing", "between the renames"])
def test_a_sigkill_while_writing_never_loses_or_mixes_the_previous_run(previous, mode):
    # old: a SIGKILL during the write phase left new md/csv/json beside the previous run's
    # plots and a stray .tmp file that a rerun did not remove
    from rov_gym.eval.cli import main

    before = tree(previous)
    args = [*PD_ARGS, "--seeds", "5", "--out", str(previous), "--force", "--format", "md,csv"]
    code = f"MODE = {mode!r}\nARGS = {args!r}\n" + KILLED_CHILD
    proc = limited_python(code, previous.parent)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    if mode == "writing":
        assert tree(previous) == before  # untouched: the new files are in the temporary
    else:
        assert not previous.exists()  # moved aside as .board.tmp-<pid>.old
    assert temporaries(previous.parent, "board")  # what the killed run left
    # the next start cleans up (and puts the previous run back) before anything else
    assert main([*PD_ARGS, "--seeds", "5", "--out", str(previous)]) == EXIT_USAGE
    assert tree(previous) == before
    assert temporaries(previous.parent, "board") == []


def test_format_without_out_is_refused(capsys, no_episodes):
    # old: --format csv without --out wrote nothing, silently
    from rov_gym.eval.cli import main

    assert main([*PD_ARGS, "--format", "csv"]) == EXIT_USAGE
    assert "give --out DIR too" in capsys.readouterr().err


def test_workers_are_bounded(capsys, no_episodes):
    from rov_gym.cli_args import max_local_workers
    from rov_gym.eval.cli import main

    for value in ("0", str(max_local_workers() + 1), "2.5", "true"):
        assert main([*PD_ARGS, "--workers", value]) == EXIT_USAGE
        assert f"--workers must be an integer in [1, {max_local_workers()}]" in (
            capsys.readouterr().err
        )


def test_one_seed_syntax(monkeypatch, capsys):
    # old: --seeds 7 meant seeds 0-6 while "7," meant seed 7
    import rov_gym.eval.runner as runner
    from rov_gym.eval.cli import main

    asked = []

    def record(agents, scenarios, seeds, **kwargs):
        asked.append(list(seeds))
        raise KeyboardInterrupt  # no episode needed

    monkeypatch.setattr(runner, "run_leaderboard", record)
    assert main([*PD_ARGS, "--seeds", "7"]) == EXIT_INTERRUPTED
    assert main([*PD_ARGS, "--episodes", "7"]) == EXIT_INTERRUPTED
    assert asked == [[7], list(range(7))]
    assert parse_seeds("7") == [7] and parse_seeds("0-2,9") == [0, 1, 2, 9]
    assert main([*PD_ARGS, "--seeds", "7,"]) == EXIT_USAGE


def test_csv_headers_carry_units_and_saturation_is_a_fraction(board):
    # old: the CSV's saturation is a fraction while the md shows percent, and the CSV
    # headers carried no units
    import csv

    from rov_gym.eval.report import fmt_ci

    head = next(csv.reader((board / "leaderboard.csv").open()))
    for column in ("mse_z [m^2]", "mse_pitch [deg^2]", "rms_t3 [N]", "max_abs_ez [m]",
                   "saturation [fraction]", "saturation_ci95_lo [fraction]", "step_us [us]"):  # fmt: skip
        assert column in head
    assert "saturated" in (board / "leaderboard.md").read_text()
    assert fmt_ci(0.25, (0.1, 0.4), percent=True) == "25 [10, 40] %"


def test_intervals_respect_the_support_of_the_quantity(board):
    # old: 95 % intervals of quantities that cannot be negative had negative lower bounds
    from rov_gym.metrics import METRICS
    from rov_gym.stats import bootstrap_mean_ci

    mean, (lo, hi) = bootstrap_mean_ci([0.0, 0.0, 0.0, 0.0, 10.0])  # a t interval: < 0
    assert mean == 2.0 and 0.0 <= lo <= mean <= hi <= 10.0
    doc = json.loads((board / "leaderboard.json").read_text())
    for row in doc["rows"]:
        for m in METRICS:
            ci = row[f"{m}_ci95"]
            values = [e[m] for e in row["per_episode"]]
            if ci is not None and min(values) >= 0.0:
                assert ci[0] >= 0.0, (m, ci)
            if ci is not None:
                assert min(values) - 1e-12 <= ci[0] <= ci[1] <= max(values) + 1e-12, (m, ci)


def test_the_json_records_provenance_and_every_episode(board):
    # old: the JSON recorded no commit, timestamp or per-episode values
    import time

    doc = json.loads((board / "leaderboard.json").read_text())
    run = doc["run"]
    assert run["rov_gym"] == rov_gym.__version__
    assert run["command"][0] == "rov-leaderboard" and "--seeds" in run["command"]
    time.strptime(run["created"], "%Y-%m-%dT%H:%M:%S%z")
    root = Path(rov_gym.__file__).resolve().parent.parent
    if (root / ".git").exists():
        assert re.fullmatch(r"[0-9a-f]{40}(\+modified)?", run["commit"]), run["commit"]
    [row] = doc["rows"]
    assert [e["seed"] for e in row["per_episode"]] == [0, 1, 2]
    assert row["mse_z"] == pytest.approx(np.mean([e["mse_z"] for e in row["per_episode"]]))


def test_a_user_agent_called_best_is_labelled_with_its_run(tmp_path):
    # old: a user agent showed up as `best`
    from rov_gym.eval.specs import resolve_agents

    for name in ("best", "final"):
        (tmp_path / "my-sac" / name).mkdir(parents=True)
        (tmp_path / "my-sac" / name / "metadata.json").write_text("{}")
    specs = resolve_agents([str(tmp_path / "my-sac" / "best"), str(tmp_path / "my-sac" / "final")])
    assert [s.name for s in specs] == ["my-sac/best", "my-sac/final"]


def test_an_sb3_zip_offered_as_an_agent_says_how_to_convert_it(tmp_path, capsys):
    # old: "unknown agent" without saying why
    from rov_gym.eval.cli import main

    (tmp_path / "model.zip").write_bytes(b"PK\x03\x04")
    assert main(["--agents", str(tmp_path / "model.zip"), "--no-progress"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "pickled" in err and "python -m rov_gym.train.export_sb3" in err
    assert "unknown agent" not in err


# -------------------------------------------------- empty and unwritable values refused
@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--out", os.fsdecode(b"results\xff")], "not valid UTF-8"),  # died in json.dump
        (["--out", ""], "--out must not be empty"),  # ran, then could not write
        (["--out", "/sys/newdir"], "not writable"),
        (["--video", ""], "--video must not be empty"),
        (["--episodes", ""], "--episodes must be an integer"),  # ran the defaults
        (["--agents", ""], "--agents '' holds an empty name"),
        (["--scenarios", ""], "--scenarios '' holds an empty name"),
        (["--scenarios", ","], "holds an empty name"),
        (["--scenarios", "default,,"], "holds an empty name"),
        (["--format", ""], "--format '' holds an empty name"),
        (["--seeds", ""], "--seeds '' is not valid"),
        (["--episodes", "3", "--backend", "ray", "--address", ""], "--address must not be empty"),
    ],
)
def test_empty_and_unwritable_values_exit_2_before_any_episode(argv, needle, tmp_path, capsys,
                                                               no_episodes, monkeypatch):  # fmt: skip
    from rov_gym.eval.cli import main

    monkeypatch.chdir(tmp_path)
    args = [*argv, "--no-progress"]
    if "--agents" not in argv:
        args += ["--agents", "pd"]
    assert main(args) == EXIT_USAGE
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []  # nothing written, not even in the current folder


# ------------------------------------------- --out as a transaction, checked before work
@pytest.mark.parametrize("given", [".", "new/..", "sub/.."])
def test_the_working_folder_as_out_exits_2_before_any_episode(given, tmp_path, capsys,
                                                               no_episodes, monkeypatch):  # fmt: skip
    # old: the whole evaluation ran, then the rename failed and every result was lost
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path)
    assert main([*PD_ARGS, "--out", given, "--force"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "must name a folder of its own" in err and err.count("\n") == 1


def test_force_never_replaces_a_rov_train_run(tmp_path, capsys, no_episodes):
    from rov_gym.outputs import write_marker

    run = tmp_path / "run"
    (run / "best").mkdir(parents=True)
    (run / "best" / "model.safetensors").write_bytes(b"trained")
    write_marker(run, "rov-train")
    before = tree(run)
    assert main([*PD_ARGS, "--out", str(run), "--force"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "holds a run of rov-train, not of rov-leaderboard; --force replaces only" in err
    assert tree(run) == before


def test_force_help_says_what_it_replaces(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "replace a previous rov-leaderboard run in --out or --video (never another" in text


def test_an_out_holding_the_agent_being_scored_exits_2_before_any_episode(tmp_path, capsys,
                                                                          no_episodes):  # fmt: skip
    import shutil

    from rov_gym.outputs import write_marker

    shipped = Path(__file__).resolve().parents[1] / "eval" / "agents" / "sac" / "seed_0"
    agent = tmp_path / "board" / "agent"
    shutil.copytree(shipped, agent)
    write_marker(agent.parent, "rov-leaderboard")  # even a leaderboard folder
    before = tree(tmp_path)
    for out in (agent, agent.parent):
        rc = main(["--agents", str(agent), "--scenarios", "paper", "--out", str(out), "--force"])
        err = capsys.readouterr().err
        assert rc == EXIT_USAGE and "which this run reads" in err, err
    assert tree(tmp_path) == before


def test_a_file_written_into_out_during_the_run_is_kept_and_so_are_the_results(
    tmp_path, capsys, monkeypatch
):
    # old: the folder was checked once at the start and replaced at the end, unseen
    import rov_gym.eval.report as report

    out = tmp_path / "board"
    real = report.write_outputs

    def someone_writes_meanwhile(board, out_dir, formats, details):
        out.mkdir()
        (out / "notes.txt").write_text("not rov-gym's")
        return real(board, out_dir, formats, details)

    monkeypatch.setattr(report, "write_outputs", someone_writes_meanwhile)
    rc = main([*PD_ARGS, "--seeds", "0", "--out", str(out), "--format", "md"])
    err = capsys.readouterr().err
    assert rc == EXIT_FAILED and "nothing there was changed" in err, err
    assert sorted(os.listdir(out)) == ["notes.txt"]
    kept = Path(re.search(r"kept complete in (\S+)", err).group(1))
    assert kept.parent == tmp_path and (kept / "leaderboard.md").is_file()
    assert temporaries(tmp_path, "board") == []
