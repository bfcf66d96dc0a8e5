"""rov-sysid: the log format, the regressor fit, identifiability, bad input, the command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rov_gym.baselines import make_agent
from rov_gym.baselines.sysid import (
    IDENTIFIED_FORMAT,
    SysIdError,
    identify,
    log_meta,
    main,
    nominal_parameters,
    read_trace,
    synthetic_log,
    vehicle_from_identified,
    write_trace,
)
from rov_gym.outputs import MARKER
from rov_gym.rollout import run_episode, write_episode_log
from rov_gym.scenarios import MISMATCH, get_scenario
from rov_gym.vehicle import VehicleParams, perturb

#: A plant with every factor of the mismatch scenario and a longitudinal buoyancy offset.
TRUE_VEHICLE = perturb(VehicleParams(), MISMATCH)
TRUE = {**nominal_parameters(TRUE_VEHICLE), "x_B_B": 0.3, "thrust_gain": MISMATCH["thrust_gain"]}


def _logs(folder: Path, n: int, suffix: str = ".npz", true=TRUE, **kwargs) -> list[Path]:
    paths = []
    for seed in range(n):
        log = synthetic_log(true, seed=seed, **kwargs)
        log["meta"]["scenario"] = "mismatch"
        paths.append(write_trace(folder / f"episode_{seed}{suffix}", log))
    return paths


def test_recovers_known_parameters_exactly_without_noise(tmp_path: Path) -> None:
    paths = _logs(tmp_path, 1, ".npz") + _logs(tmp_path / "json", 1, ".json")
    ident = identify([read_trace(p) for p in paths])
    for name, true in TRUE.items():
        assert ident.values[name] == pytest.approx(true, rel=1e-6, abs=1e-6), name
        assert ident.identifiable[name], name
    for key, factor in MISMATCH.items():
        assert ident.factors[key]["value"] == pytest.approx(factor, rel=1e-6), key


def test_recovers_within_its_standard_errors_with_noise(tmp_path: Path) -> None:
    # equation noise: a random force and moment on the plant each step
    ident = identify([read_trace(p) for p in _logs(tmp_path, 3, noise=(0.5, 0.05))])
    z = {k: (ident.values[k] - TRUE[k]) / ident.se[k] for k in TRUE if k != "thrust_gain"}
    assert max(abs(v) for v in z.values()) < 4.0, z
    assert ident.se["Z_wdot"] > 1e-3  # the errors are real, not zero
    assert ident.values["thrust_gain"] == pytest.approx(TRUE["thrust_gain"], abs=1e-9)


def test_too_little_excitation_names_the_parameters_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    traces = tmp_path / "traces"
    # hovering at rest at trim: no heave or pitch motion
    _logs(traces, 3, true={**TRUE, "x_B_B": 0.0}, excitation=False)
    with pytest.raises(SysIdError, match=r"rank-deficient in .*Z_w.*Z_w\|w\|"):
        identify([read_trace(p) for p in sorted(traces.iterdir())])
    out = tmp_path / "out"
    argv = ["--scenario", "mismatch", "--episodes", "2", "--validation-episodes", "1",
            "--excitation", "leaderboard-traces", "--traces", str(traces), "--out", str(out)]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "too little excitation" in err and "Z_wdot" in err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]  # no leftovers


def test_non_finite_and_truncated_logs_are_refused(tmp_path: Path) -> None:
    log = synthetic_log(TRUE, steps=80)
    log["states"][37, 8] = np.nan
    bad = write_trace(tmp_path / "nan.npz", log)
    with pytest.raises(SysIdError, match=r"nan\.npz: non-finite value in 'states' at step 37"):
        read_trace(bad)
    good = write_trace(tmp_path / "good.npz", synthetic_log(TRUE, steps=80))
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(SysIdError, match=r"cut\.npz: cannot be read"):
        read_trace(cut)
    text = write_trace(tmp_path / "good.json", synthetic_log(TRUE, steps=80)).read_text()
    (tmp_path / "cut.json").write_text(text[: len(text) // 2].replace(", ", ",\n"))
    with pytest.raises(SysIdError, match=r"cut\.json line \d+ column \d+: malformed or truncated"):
        read_trace(tmp_path / "cut.json")
    short = synthetic_log(TRUE, steps=80)
    short["states"] = short["states"][:50]
    with pytest.raises(SysIdError, match=r"short\.npz: truncated at step 49: 'states'"):
        read_trace(write_trace(tmp_path / "short.npz", short))
    foreign = synthetic_log(TRUE, steps=80)
    foreign["meta"]["format"] = "something-else"
    with pytest.raises(SysIdError, match="not an rov-gym episode log"):
        read_trace(write_trace(tmp_path / "foreign.npz", foreign))
    wet = synthetic_log(TRUE, steps=80)
    wet["meta"]["env_kwargs"]["current"] = {"velocity": [0.1, 0.0, 0.0]}
    with pytest.raises(SysIdError, match="moving water"):
        read_trace(write_trace(tmp_path / "wet.npz", wet))


def test_a_different_control_period_is_detected(tmp_path: Path, capsys) -> None:
    traces = tmp_path / "traces"
    _logs(traces, 3, control_period=0.2)
    argv = ["--scenario", "mismatch", "--episodes", "2", "--validation-episodes", "1",
            "--excitation", "leaderboard-traces", "--traces", str(traces),
            "--out", str(tmp_path / "out")]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "control_period 0.2 s, but 0.1 s was asked" in err
    assert main([*argv, "--control-period", "0.2", "--out", str(tmp_path / "out2")]) == 0


def test_command_line_errors_are_one_line_with_status_2(tmp_path: Path, capsys) -> None:
    full = ["--scenario", "mismatch", "--episodes", "1", "--excitation", "prbs"]
    cases = [
        [],
        full,  # no --out
        ["--scenario", "mismatch", "--episodes", "x", "--excitation", "prbs", "--out", "o"],
        ["--scenario", "mismatch", "--episodes", "1", "--excitation", "sine", "--out", "o"],
        ["--scenario", "nope", "--episodes", "1", "--excitation", "prbs", "--out", "o"],
        [*full, "--out", "o", "--episodes", "0"],
        [
            "--scenario",
            "mismatch",
            "--episodes",
            "1",
            "--excitation",
            "leaderboard-traces",
            "--out",
            str(tmp_path / "o"),
        ],  # fmt: skip
        [*full, "--out", str(tmp_path / "o"), "--traces", str(tmp_path)],
        [
            "--scenario",
            "mismatch",
            "--episodes",
            "9",
            "--excitation",
            "leaderboard-traces",
            "--traces",
            str(tmp_path / "missing"),
            "--out",
            str(tmp_path / "o"),
        ],  # fmt: skip
    ]
    for argv in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("rov-sysid: error: ") and err.count("\n") == 1, (argv, err)
        assert "Traceback" not in err


def test_out_folder_is_refused_unless_forced_and_replaced_atomically(tmp_path: Path, capsys):
    traces = tmp_path / "traces"
    _logs(traces, 2)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "keep.txt").write_text("mine")
    argv = ["--scenario", "mismatch", "--episodes", "1", "--validation-episodes", "1",
            "--excitation", "leaderboard-traces", "--traces", str(traces)]  # fmt: skip
    # a folder that rov-gym did not write is refused, with --force too, and kept as it is
    for force in ([], ["--force"]):
        assert main([*argv, "--out", str(mine), *force]) == 2
        err = capsys.readouterr().err
        assert "not written by rov-gym" in err and err.count("\n") == 1, err
        assert sorted(p.name for p in mine.iterdir()) == ["keep.txt"]
        assert (mine / "keep.txt").read_text() == "mine"
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 0
    assert (out / MARKER).is_file()
    first = (out / "identified.json").read_text()
    # a previous run is refused without --force and replaced with it
    assert main([*argv, "--out", str(out)]) == 2
    assert "holds a previous run; pass --force" in capsys.readouterr().err
    (out / "identified.json").write_text("old")
    assert main([*argv, "--out", str(out), "--force"]) == 0
    assert (out / "identified.json").read_text() == first
    doc = json.loads(first)
    assert doc["format"] == IDENTIFIED_FORMAT
    assert set(doc["factors"]) == set(MISMATCH)
    assert {"value", "se", "identifiable"} <= set(doc["factors"]["damping"])
    assert doc["validation"]["episodes"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "out", "traces"]


def test_identify_mismatch_from_excited_episodes_and_control_with_it(tmp_path: Path) -> None:
    out = tmp_path / "sysid"
    argv = ["--scenario", "mismatch", "--episodes", "2", "--validation-episodes", "1",
            "--excitation", "prbs", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    doc = json.loads((out / "identified.json").read_text())
    for key, factor in MISMATCH.items():
        assert doc["factors"][key]["value"] == pytest.approx(factor, rel=0.05), key
    val = doc["validation"]
    assert val["identified"]["depth_rms_ahead"] < 0.1 * val["nominal"]["depth_rms_ahead"]
    assert len(list((out / "logs").glob("*.npz"))) == 3
    # the logs the command wrote are read back as they are
    tr = read_trace(sorted((out / "logs").glob("*.npz"))[0])
    assert tr.steps == 600 and tr.meta["excitation"] == "prbs"
    v = vehicle_from_identified(out)
    assert v.thrust_limit == pytest.approx(85.0, rel=0.01) and v.thrust_gain == 1.0
    env = get_scenario("mismatch").make_env(episode_duration=5.0)
    for agent in (make_agent(f"mpc-sysid:{out}", env, solver="daqp"),
                  make_agent("mpc-offset-free", env, model=out / "identified.json")):  # fmt: skip
        obs, _ = env.reset(seed=0)
        for _ in range(20):
            action, _ = agent.predict(obs)
            obs, *_ = env.step(action)
        assert agent.last_info["status"] == "solved"
        assert agent.model_file == out / "identified.json"
    with pytest.raises(ValueError, match="identified.json"):
        make_agent(f"mpc-sysid:{tmp_path / 'missing'}", env)


def test_rollout_logs_are_the_format_it_reads(tmp_path: Path) -> None:
    sc = get_scenario("mismatch")
    env = sc.make_env(episode_duration=3.0)
    record = run_episode(make_agent("pd", env), env, 3, record="full")
    extra = {**log_meta(env), "agent": "pd", "scenario": "mismatch"}
    path = write_episode_log(tmp_path / "e.npz", record, sc.env_kwargs, extra)
    a = read_trace(path)
    # the same log as JSON, and one without the configuration keys (rov-leaderboard --traces)
    with np.load(path, allow_pickle=False) as data:
        doc = {k: data[k] for k in data.files if k != "meta"}
        doc["meta"] = json.loads(str(data["meta"]))
        assert set(data.files) == {"time", "depth", "depth_ref", "pitch", "thrust", "actions",
                                   "rewards", "observations", "states", "meta"}  # fmt: skip
    b = read_trace(write_trace(tmp_path / "e.json", doc))
    bare = write_episode_log(tmp_path / "bare.npz", record, sc.env_kwargs, {"agent": "pd"})
    c = read_trace(bare)
    for other in (b, c):
        np.testing.assert_array_equal(a.states, other.states)
        np.testing.assert_array_equal(a.thrust, other.thrust)
        np.testing.assert_array_equal(a.commands(), other.commands())
        assert (other.control_period, other.substeps, other.delay_steps) == (
            a.control_period, a.substeps, a.delay_steps)  # fmt: skip
        assert other.time_constant == a.time_constant
    np.testing.assert_array_equal(a.states, record.states)
    np.testing.assert_array_equal(a.thrust[1:], record.thrust)
    assert a.steps == 30 and a.control_period == 0.1 and a.meta["agent"] == "pd"


# ------------------------------------------------- bounds, output names and killed runs
FULL = ["--scenario", "mismatch", "--excitation", "prbs"]


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--episodes", "1", "--seed", "-1"], "--seed must be an integer in [0, 4294967295]"),
        (["--episodes", str(10**9)], "--episodes must be an integer in [1, 1000]"),
        (["--episodes", "600", "--validation-episodes", "600"], "must be at most 1000"),
        (["--episodes", "2", "--seed", str(2**32 - 2)], "seeds must stay in [0, 4294967295]"),
        (["--episodes", "1", "--control-period", "nan"], "--control-period must be a number"),
        (["--episodes", "1", "--out", ""], "--out must not be empty"),
        (["--episodes", "1", "--out", "/proc/1/x"], "--out /proc/1/x: not writable"),
        (["--episodes", "1", "--traces", ""], "--traces must not be empty"),
    ],
)
def test_bounds_and_output_names_are_one_line_refusals(extra, needle, tmp_path, capsys,
                                                       monkeypatch):  # fmt: skip
    # old: --seed -1 ended in a traceback, --episodes had no upper bound, --out '' and
    # /proc/1/x printed a raw exception repr
    monkeypatch.chdir(tmp_path)
    argv = [*FULL, *extra]
    if "--out" not in extra:
        argv += ["--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Error:" not in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_killed_runs_temporary_folder_is_removed_by_the_next_run(tmp_path, capsys,
                                                                   monkeypatch):  # fmt: skip
    # old: a killed run left a 349 MB .sid.tmp-* folder that no later run removed
    import rov_gym.baselines.sysid.cli as cli

    killed = tmp_path / ".sid.tmp-999999999"  # the folder a killed run (pid gone) left
    (killed / "logs").mkdir(parents=True)
    (killed / "logs" / "episode.csv").write_text("big")

    def fails(*a, **k):
        raise SysIdError("the logging failed")

    monkeypatch.setattr(cli, "log_episodes", fails)
    assert main([*FULL, "--episodes", "1", "--out", str(tmp_path / "sid")]) == 2
    assert "the logging failed" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # the stale folder gone, the error left nothing


def test_force_never_replaces_another_commands_run_nor_the_traces_read(tmp_path: Path, capsys):
    # old: rov-sysid --force replaced a rov-leaderboard result folder, though its --help
    # says it replaces only a previous rov-sysid run; --out . ran, then lost everything
    from rov_gym.outputs import write_marker

    board = tmp_path / "board"
    (board / "traces" / "mismatch").mkdir(parents=True)
    (board / "leaderboard.md").write_text("the leaderboard")
    write_marker(board, "rov-leaderboard")
    argv = ["--scenario", "mismatch", "--episodes", "1", "--validation-episodes", "1",
            "--excitation", "prbs"]  # fmt: skip
    assert main([*argv, "--out", str(board), "--force"]) == 2
    err = capsys.readouterr().err
    assert "holds a run of rov-leaderboard, not of rov-sysid" in err and err.count("\n") == 1
    traced = [*argv[:-1], "leaderboard-traces", "--traces", str(board / "traces")]
    assert main([*traced, "--out", str(tmp_path), "--force"]) == 2
    assert "which this run reads" in capsys.readouterr().err
    assert main([*argv, "--out", "."]) == 2
    assert "must name a folder of its own" in capsys.readouterr().err
    assert (board / "leaderboard.md").read_text() == "the leaderboard"
