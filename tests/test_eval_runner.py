"""Leaderboard runs: worker-independence, refused agent directories, failures, files and plots.

The agents here are stand-ins (a proportional depth controller), so that these tests do not
depend on the classical and learned agents, and the episodes are 3 s long.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from rov_gym.eval import report
from rov_gym.eval.runner import run_leaderboard
from rov_gym.eval.specs import AgentSpec, resolve_agents
from rov_gym.metrics import TIMING_METRICS
from rov_gym.scenarios import Scenario, get_scenario


class DepthP:
    """Stand-in agent: thrust proportional to the depth error in the observation."""

    def __init__(self, env, gain: float) -> None:
        self.gain = gain
        self.n = env.action_space.shape[0]
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        error = obs[10 + self.n] - obs[0]
        a = float(np.clip(self.gain * error - obs[6] + 0.02, -1.0, 1.0))
        return np.full(self.n, a, np.float32), state


def soft(env):
    return DepthP(env, 2.0)


def stiff(env):
    return DepthP(env, 8.0)


class Broken:
    def __init__(self, env) -> None:
        pass

    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros(5, np.float32), state  # wrong shape


def broken(env):
    return Broken(env)


AGENTS = [AgentSpec("soft", "factory", factory=soft), AgentSpec("stiff", "factory", factory=stiff)]


def tiny(name: str = "paper") -> Scenario:
    return get_scenario(name).with_overrides(episode_duration=3.0)


def without_timing(doc: dict) -> dict:
    """The document without what a clock or a run's provenance sets."""
    doc = json.loads(json.dumps(doc))
    for key in doc.get("volatile_keys", []):
        doc.pop(key, None)
    for row in doc["rows"]:
        for key in [k for k in row if k.startswith(TIMING_METRICS)]:
            row.pop(key)
        for ep in row.get("per_episode", []):
            ep.pop("step_us"), ep.pop("step_us_p99", None)
        for run in row.get("per_run", []):
            run.pop("step_us"), run.pop("step_us_p99", None)
    return doc


def test_one_and_two_workers_give_identical_json():
    scenarios = [tiny("paper"), tiny("noisy-sensor")]
    one = run_leaderboard(AGENTS, scenarios, [0, 1, 2], workers=1, progress=False)
    two = run_leaderboard(AGENTS, scenarios, [0, 1, 2], workers=2, progress=False)
    a, b = report.json_document(one), report.json_document(two)
    assert len(a["rows"]) == 4
    assert without_timing(a) == without_timing(b)
    # the seeds make a difference, so identity is not trivial
    assert len({r["mse_z"] for r in a["rows"]}) == 4


def test_ranked_by_task_cost_and_episodes_depend_on_the_seed():
    board = run_leaderboard(AGENTS, [tiny()], [0, 1, 2, 3], progress=False)
    rows = board.ranked("paper")
    assert [r.means["cost"] for r in rows] == sorted(r.means["cost"] for r in rows)
    assert {r.agent for r in rows} == {"soft", "stiff"}
    assert all(r.episodes == 4 and r.ci95["mse_z"] is not None for r in rows)
    assert rows[0].ci95["mse_z"][0] < rows[0].ci95["mse_z"][1]
    # first-seed traces for the plots: reset sample plus every step
    trace = board.traces[("soft", "paper")]
    assert len(trace.time) == 31 and trace.time[0] == 0.0


def test_malformed_agent_directory_is_refused_and_the_rest_is_scored(tmp_path):
    pytest.importorskip("rov_gym.train.agent_io")
    bad = tmp_path / "tampered"
    bad.mkdir()
    (bad / "metadata.json").write_text('{"format": "rov-gym-agent", "version": 1,', "utf-8")
    (bad / "model.safetensors").write_bytes(b"not a tensor file")
    (bad / "normalization.json").write_text("{}", "utf-8")
    specs = AGENTS[:1] + resolve_agents([str(bad)])
    board = run_leaderboard(specs, [tiny()], [0, 1], progress=False)
    assert [s.agent for s in board.summaries] == ["soft"]
    why = board.not_scored["tampered"]
    assert why.startswith("refused: ")
    assert "tampered" in why and ".json" in why  # names the directory's file
    assert "tampered" in report.render_markdown(board)


def test_missing_shipped_agent_is_unavailable(monkeypatch, tmp_path):
    import rov_gym.eval.specs as specs

    spec = AgentSpec("ppo", "dir", str(tmp_path / "no-such-agent"))
    board = run_leaderboard([spec, AGENTS[0]], [tiny()], [0], progress=False)
    assert board.not_scored["ppo"].startswith("unavailable: ")
    assert [s.agent for s in board.summaries] == ["soft"]
    assert specs.SHIPPED_DIR.name == "agents"


def test_an_agent_that_fails_is_reported_and_the_rest_is_scored():
    specs = [AgentSpec("broken", "factory", factory=broken), AGENTS[0]]
    board = run_leaderboard(specs, [tiny()], [0, 1], progress=False)
    assert [s.agent for s in board.summaries] == ["soft"]
    assert len(board.failures) == 1 and board.failures[0].startswith("broken on paper: seed 0")
    assert "shape" in board.failures[0]


def test_rerun_gives_identical_files_apart_from_timing(tmp_path):
    outs = []
    for i in range(2):
        board = run_leaderboard(AGENTS, [tiny()], [0, 1], progress=False)
        out = tmp_path / f"run{i}"
        report.write_outputs(board, out, ("md", "csv", "json"))
        outs.append(out)
    a, b = (json.loads((o / "leaderboard.json").read_text("utf-8")) for o in outs)
    assert without_timing(a) == without_timing(b)
    ca, cb = (list(csv.DictReader(io.StringIO((o / "leaderboard.csv").read_text()))) for o in outs)
    timing = {k for k in ca[0] if k.startswith("step_us")}
    assert "mse_z [m^2]" in ca[0] and "saturation [fraction]" in ca[0]  # units in the header
    assert [{k: v for k, v in r.items() if k not in timing} for r in ca] == [
        {k: v for k, v in r.items() if k not in timing} for r in cb
    ]
    ma, mb = ((o / "leaderboard.md").read_text("utf-8").splitlines() for o in outs)
    assert len(ma) == len(mb)
    cols: list[int] = []
    for la, lb in zip(ma, mb, strict=True):
        cells_a, cells_b = la.split("|"), lb.split("|")
        if "step (µs)" in la:
            titles = [c.strip() for c in cells_a]
            cols = [titles.index(t) for t in ("step (µs)", "step p99 (µs)")]
        for col in cols:
            if len(cells_a) > col and la.startswith("| "):
                cells_a[col] = cells_b[col] = ""
        assert cells_a == cells_b


def test_atomic_write_keeps_the_previous_file_on_a_crash(tmp_path, monkeypatch):
    board = run_leaderboard(AGENTS, [tiny()], [0, 1], progress=False)
    path = tmp_path / "leaderboard.json"
    report.write_json(path, board)
    before = path.read_bytes()

    def crash(obj, f, **kwargs):
        f.write('{"rows": [')  # half a document, then the process "dies"
        raise KeyboardInterrupt

    monkeypatch.setattr(report.json, "dump", crash)
    with pytest.raises(KeyboardInterrupt):
        report.write_json(path, board)
    assert path.read_bytes() == before
    assert json.loads(before)["rows"][0]["agent"] in {"soft", "stiff"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["leaderboard.json"]


def test_atomic_text_write_keeps_the_previous_file(tmp_path, monkeypatch):
    path = tmp_path / "leaderboard.md"
    report.atomic_write_text(path, "old\n")

    def fail(f):
        f.write("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        report.atomic_write(path, fail)
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["leaderboard.md"]


def test_plots_are_written(tmp_path):
    pytest.importorskip("matplotlib")
    board = run_leaderboard(AGENTS, [tiny()], [0, 1], progress=False)
    files = report.write_plots(board, tmp_path)
    assert sorted(p.name for p in files) == ["depth_paper.png", "error_effort_paper.png"]
    for p in files:
        assert Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_paper_side_by_side_prints_the_paper_figures():
    sc = tiny()

    def pd_like(env):
        return DepthP(env, 3.0)

    specs = [
        AgentSpec("pd", "factory", factory=pd_like),
        AgentSpec("mpc-pd", "factory", factory=soft),
    ]
    board = run_leaderboard(specs, [sc], [0, 1], progress=False)
    text = report.paper_table(board, sc)
    assert "0.0066" in text and "0.9578" in text and "4.114" in text
    ours = board.ranked("paper")[0]
    assert report.fmt(ours.means["mse_z"]) in text
    assert "Change from PD to MPC+PD" in text


def test_videos_of_the_first_seed(tmp_path):
    pytest.importorskip("rov_gym.eval.video")
    pytest.importorskip("PIL")
    sc = get_scenario("paper").with_overrides(episode_duration=1.0)
    board = run_leaderboard(AGENTS, [sc], [4, 5], progress=False, video=True)
    assert set(board.snapshots) == {("soft", "paper"), ("stiff", "paper")}
    assert len(board.snapshots[("soft", "paper")]) == 11  # reset and 10 steps
    files = report.write_videos(board, tmp_path)
    names = sorted(p.relative_to(tmp_path).as_posix() for p in files)
    assert names == ["paper/side_by_side.gif", "paper/soft.gif", "paper/stiff.gif"]
    for p in files:
        assert p.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_a_saved_learned_agent_is_scored_identically_by_one_and_two_workers(tmp_path):
    """An agent directory written by rov_gym.train.agent_io (an untrained tiny PPO) goes through the
    same path as the shipped agents, in this process and in spawned workers."""
    agent_io = pytest.importorskip("rov_gym.train.agent_io")
    sb3 = pytest.importorskip("stable_baselines3")
    import torch

    torch.set_num_threads(1)
    env = tiny().make_env()
    model = sb3.PPO(
        "MlpPolicy",
        env,
        n_steps=64,
        batch_size=32,
        seed=0,
        policy_kwargs={"net_arch": [8]},
        device="cpu",
    )
    path = agent_io.save_agent(
        tmp_path / "tiny-ppo",
        algo="ppo",
        model=model,
        vec_normalize=None,
        env_id="PoseiBoT-Depth-v0",
        env_kwargs={},
        hyperparameters={},
        seed=0,
        timesteps=0,
    )
    specs = resolve_agents([str(path)]) + AGENTS[:1]
    assert specs[0].name == "tiny-ppo" and specs[0].kind == "dir"
    one = run_leaderboard(specs, [tiny()], [0, 1], workers=1, progress=False)
    two = run_leaderboard(specs, [tiny()], [0, 1], workers=2, progress=False)
    assert {s.agent for s in one.summaries} == {"tiny-ppo", "soft"}
    assert not one.not_scored and not one.failures
    info = one.agent_info["tiny-ppo"]
    assert info["algo"] == "ppo" and info["trained_on"] == "env defaults"
    assert "tiny-ppo: ppo from" in report.render_markdown(one)
    assert without_timing(report.json_document(one)) == without_timing(report.json_document(two))


def test_without_matplotlib_the_tables_are_still_written(tmp_path, monkeypatch, capsys):
    import builtins

    real_import = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name.startswith("matplotlib"):
            raise ImportError("No module named 'matplotlib'")
        return real_import(name, *args, **kwargs)

    board = run_leaderboard(AGENTS[:1], [tiny()], [0], progress=False)
    monkeypatch.setattr(builtins, "__import__", no_matplotlib)
    files = report.write_outputs(board, tmp_path)
    assert sorted(p.name for p in files) == [
        "leaderboard.csv",
        "leaderboard.json",
        "leaderboard.md",
        "verdict.csv",
    ]
    assert "no plots" in capsys.readouterr().err


def test_the_cost_summary_has_each_agent_on_each_scenario_and_marks_the_best():
    scenarios = [tiny("paper"), tiny("noisy-sensor")]
    board = run_leaderboard(AGENTS, scenarios, [0, 1], workers=1, progress=False)
    table = report.cost_summary_table(board)
    lines = table.splitlines()
    assert [c.strip() for c in lines[0].split("|")[1:-1]] == [
        "task cost", "`paper`", "`noisy-sensor`"
    ]  # fmt: skip
    body = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
            for line in lines[2:]}  # fmt: skip
    # the oracle bound's reference row first: these shortened scenarios have none shipped
    ref = body.pop("optimal (reference)")
    assert all(c.startswith("not shipped") for c in ref) and len(ref) == 2
    assert sorted(body) == sorted(a.name for a in AGENTS)
    for j, sc in enumerate(scenarios):
        ranked = board.ranked(sc.name)
        for s in ranked:
            cell = body[s.agent][j]
            assert cell.strip("*") == report.fmt_ci(s.means["cost"], s.ci95["cost"])
            # bold exactly on the scenario's lowest task cost
            assert cell.startswith("**") == (s is ranked[0])
    assert "## Task cost by scenario" in report.render_markdown(board)
