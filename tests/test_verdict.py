"""The verdict: probability of improvement, training distributions, family figures, final/.

The statistics are checked on hand-built cases whose values are worked out by hand; the
leaderboard parts on a hand-built board (no episode runs) or on 3 s stand-in episodes.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from rov_gym.eval import report
from rov_gym.eval.ranges import compare, scenarios_inside
from rov_gym.eval.runner import Leaderboard, family_statistics
from rov_gym.eval.specs import AgentSpec, resolve_agents
from rov_gym.eval.verdict import training_ranges, verdict_csv, verdict_rows
from rov_gym.metrics import EpisodeMetrics, summarize
from rov_gym.scenarios import get_scenario
from rov_gym.stats import performance_profile, probability_of_improvement

SHIPPED = Path(__file__).resolve().parent.parent / "eval" / "agents"


# ----------------------------------------------------------------------- statistics
def test_probability_of_improvement_is_over_runs():
    # run means: 5/3, 5/3 against 2.0: both runs cheaper, whatever single seeds say
    x = [[1.0, 1.0, 3.0], [1.0, 2.0, 2.0]]
    y = [[2.0, 2.0, 2.0]]
    poi, ci = probability_of_improvement(x, y)
    assert poi == 1.0
    assert ci[0] <= poi <= ci[1]
    assert probability_of_improvement(x, y) == (poi, ci)  # bit for bit
    # three runs, one cheaper than the deterministic agent: 1/3
    three = [[1.0, 1.0], [3.0, 3.0], [2.5, 2.5]]
    poi, (lo, hi) = probability_of_improvement(three, [[2.0, 2.0]])
    assert poi == pytest.approx(1 / 3) and lo < poi < hi
    _, wide = probability_of_improvement(three, [[2.0, 2.0]], level=0.99)
    assert wide[0] <= lo and hi <= wide[1]


def test_a_dominated_agent_has_probability_one_or_zero():
    better = [[0.1, 0.2, 0.3], [0.15, 0.25, 0.35]]
    worse = [[1.0, 2.0, 3.0]]
    assert probability_of_improvement(better, worse) == (1.0, (1.0, 1.0))
    assert probability_of_improvement(worse, better) == (0.0, (0.0, 0.0))
    assert probability_of_improvement([[1.0]], [[1.0]]) == (0.5, None)


def test_the_comparison_is_paired_by_seed():
    # x is cheaper on each seed (1 < 2, 10 < 11); resampling the seeds jointly keeps that:
    # every resample's x mean is below y's
    assert probability_of_improvement([[1.0, 10.0]], [[2.0, 11.0]]) == (1.0, (1.0, 1.0))


def test_probability_of_improvement_refuses_tables_on_different_seeds():
    with pytest.raises(ValueError, match="same seeds"):
        probability_of_improvement([[1.0, 2.0]], [[1.0, 2.0, 3.0]])
    with pytest.raises(ValueError, match="finite"):
        probability_of_improvement([[np.nan, 2.0]], [[1.0, 2.0]])


def test_performance_profile_counts_scores_at_or_below_each_threshold():
    got = performance_profile([0.5, 1.0, 2.0, 4.0], [0.4, 1.0, 3.0, 4.0])
    assert got.tolist() == [0.0, 0.5, 0.75, 1.0]


# ------------------------------------------------------------- a hand-built board
def _episodes(costs, seeds=(0, 1, 2)):
    return [
        EpisodeMetrics(s, 10, float(c), 0.0, 0.0, 1.0, 1.0, 0.5, 0.1, 0.0, False, "", 1.0, -c)
        for s, c in zip(seeds, costs, strict=True)
    ]


def _randomized_plant() -> dict:
    """``randomized``'s plant factors on random dives, nothing else drawn: what the first
    ``ppo-randomized`` family trained on."""
    from rov_gym.scenarios import RANDOM_DIVE, merge_kwargs

    return merge_kwargs(get_scenario("randomized").env_kwargs, {"random_dive": RANDOM_DIVE})


def hand_board() -> Leaderboard:
    """``mpc`` (classical) 1.0 on every seed, ``pd`` 2.0; a family ``fam`` of three runs
    (costs per seed below) and a single learned agent ``one`` at 3.0."""
    sc = get_scenario("paper")
    board = Leaderboard("custom", [sc], [0, 1, 2], ["mpc", "pd", "fam", "one"])
    runs = {
        "r0": _episodes([0.5, 0.5, 2.0]),  # mean 1.0
        "r1": _episodes([0.8, 1.0, 0.9]),  # mean 0.9
        "r2": _episodes([4.0, 4.0, 4.0]),  # mean 4.0: the worst run
    }
    pooled = [e for r in runs.values() for e in r]
    board.summaries = [
        summarize("fam", "paper", 1, pooled),
        summarize("mpc", "paper", 1, _episodes([1.0, 1.0, 1.0])),
        summarize("pd", "paper", 1, _episodes([2.0, 2.0, 2.0])),
        summarize("one", "paper", 1, _episodes([3.0, 3.0, 3.0])),
    ]
    board.families[("fam", "paper")] = family_statistics(runs)
    board.agent_info = {
        "mpc": {"kind": "classical"},
        "pd": {"kind": "classical"},
        "fam": {"kind": "family", "runs": 3, "env_kwargs": _randomized_plant()},
        "one": {"kind": "dir", "env_kwargs": {}},
    }
    return board


def test_verdict_of_a_hand_built_board(monkeypatch):
    from rov_gym.baselines import optimal

    monkeypatch.setattr(optimal, "shipped_bounds", lambda path=None: {})  # no bound here
    [row] = verdict_rows(hand_board())
    # seeds 0, 1, 2: the best are picked on seed 0, the figures are on seeds 1 and 2
    assert row["selection_seeds"] == [0] and row["reported_seeds"] == [1, 2]
    assert row["best_classical"] == "mpc" and row["classical_cost"] == 1.0
    # on seed 0 fam's runs cost 0.5, 0.8, 4.0 (IQM of three: their mean) and one 3.0
    assert row["best_learned"] == "fam" and row["learned_runs"] == 3
    assert row["learned_cost_selection"] == pytest.approx((0.5 + 0.8 + 4.0) / 3)
    # on seeds 1-2 the runs' means are 1.25, 0.95, 4.0
    assert row["learned_cost"] == pytest.approx((1.25 + 0.95 + 4.0) / 3)
    assert row["ratio"] == pytest.approx((1.25 + 0.95 + 4.0) / 3)
    assert row["difference"] == pytest.approx((1.25 + 0.95 + 4.0) / 3 - 1.0)
    lo, hi = row["ratio_ci95"]
    assert lo <= row["ratio"] <= hi
    # one of the three runs (0.95) is cheaper than mpc's 1.0
    assert row["poi"] == pytest.approx(1 / 3) and "3 runs cheaper than mpc" in row["poi_reduces_to"]
    lo, hi = row["poi_ci95"]
    assert lo <= row["poi"] <= hi and row["paired_seeds"] == 2
    assert row["yours"] == [] and row["learned_excess"] is None  # no bound shipped here


def test_the_seed_paired_probability_is_in_every_verdict_format(tmp_path):
    from rov_gym.eval.html import render_page
    from rov_gym.eval.verdict import VERDICT_HEADER

    board = hand_board()
    # reported seeds 1 and 2: fam's runs cost 0.5, 1.0, 4.0 then 2.0, 0.9, 4.0 against
    # mpc's 1.0: cheaper in 1 + 1/2 (a tie) of 3 pairs, then in 1 of 3: (1/2 + 1/3) / 2
    truth = (0.5 + 1 / 3) / 2
    [row] = report.json_document(board)["verdict"]["rows"]
    assert row["poi"] == pytest.approx(1 / 3)  # over runs: one run of three
    assert row["poi_seed_paired"] == pytest.approx(truth)
    lo, hi = row["poi_seed_paired_ci95"]
    assert 0.0 <= lo < truth < hi <= 1.0
    text = f"{truth:.2f} [{lo:.2f}, {hi:.2f}]"
    [line] = list(csv.DictReader(io.StringIO(verdict_csv(board))))
    assert float(line["poi_seed_paired"]) == pytest.approx(truth)
    assert float(line["poi_seed_paired_ci95_lo"]) == pytest.approx(lo)
    assert float(line["poi_seed_paired_ci95_hi"]) == pytest.approx(hi)
    title = "P(learned < classical on a seed) [95 %]"
    assert title in VERDICT_HEADER
    md = report.render_markdown(board)
    table = md.partition("## Verdict")[2]
    head, _, first = table.strip().splitlines()[:3]
    cells = [c.strip() for c in first.strip("|").split("|")]
    titles = [c.strip() for c in head.strip("|").split("|")]
    assert cells[titles.index(title)] == text
    page = render_page(board, tmp_path)
    verdict = page.partition('<section id="verdict">')[2].partition("</section>")[0]
    assert f"<th>{title.replace('<', '&lt;')}</th>" in verdict and f"<td>{text}</td>" in verdict
    assert "on a random reported seed and for a random pair of runs" in verdict


def test_selection_and_reported_seeds_differ_so_a_lucky_seed_does_not_pick():
    board = hand_board()
    # pd is the cheaper on seed 0 only; mpc on the reported seeds 1 and 2
    pd_eps = _episodes([0.1, 5.0, 5.0])
    board.summaries[2] = summarize("pd", "paper", 1, pd_eps)
    [row] = verdict_rows(board)
    assert row["best_classical"] == "pd" and row["classical_cost_selection"] == pytest.approx(0.1)
    assert row["classical_cost"] == pytest.approx(5.0)  # its figure on seeds 1-2
    md = report.render_markdown(board)
    assert "picked on seeds 0 (selection), figures on seeds 1, 2 (reported)" in md


def test_family_rows_carry_mean_iqm_and_worst_run():
    board = hand_board()
    doc = report.json_document(board)
    fam = next(r for r in doc["rows"] if r["agent"] == "fam")
    assert fam["cost_mean"] == pytest.approx((1.0 + 0.9 + 4.0) / 3)
    assert fam["cost_iqm"] == pytest.approx((1.0 + 0.9 + 4.0) / 3)
    assert fam["worst_run"]["run"] == "r2" and fam["worst_run"]["cost"] == 4.0
    assert "final" not in fam  # no final/ was scored
    md = report.render_markdown(board)
    assert "## Verdict" in md and "### Families over their runs" in md
    assert "4 (r2)" in md  # the worst run and its name
    assert doc["verdict"]["rows"][0]["poi"] == pytest.approx(1 / 3)


def test_verdict_csv_has_one_line_per_scenario():
    rows = list(csv.DictReader(io.StringIO(verdict_csv(hand_board()))))
    assert len(rows) == 1
    assert rows[0]["best_classical"] == "mpc" and rows[0]["best_learned"] == "fam"
    assert float(rows[0]["poi"]) == pytest.approx(1 / 3)
    assert float(rows[0]["poi_ci95_lo"]) <= 1 / 3 <= float(rows[0]["poi_ci95_hi"])
    assert (
        float(rows[0]["ratio_ci95_lo"])
        <= float(rows[0]["ratio"])
        <= float(rows[0]["ratio_ci95_hi"])
    )


def test_performance_profile_normalises_by_the_best_classical_agent(tmp_path):
    pytest.importorskip("matplotlib")
    from rov_gym.eval.profile import normalised_scores, profile_curves, write_profile

    board = hand_board()
    scores = normalised_scores(board)
    assert scores["mpc"][0].tolist() == [1.0] and scores["pd"][0].tolist() == [2.0]
    assert scores["fam"][0].tolist() == pytest.approx([1.0, 0.9, 4.0])
    curves = profile_curves(board, np.array([0.95, 1.0, 3.0]))
    assert curves["fam"]["fraction"].tolist() == pytest.approx([1 / 3, 2 / 3, 2 / 3])
    assert curves["mpc"]["fraction"].tolist() == [0.0, 1.0, 1.0] and "lo" not in curves["mpc"]
    assert np.all(curves["fam"]["lo"] <= curves["fam"]["fraction"])
    assert np.all(curves["fam"]["fraction"] <= curves["fam"]["hi"])
    png = write_profile(board, tmp_path / "p.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ------------------------------------------------------------- training ranges
def _kwargs(family: str) -> dict:
    return json.loads((SHIPPED / family / "seed_0" / "metadata.json").read_text())["env_kwargs"]


def test_mismatch_lies_inside_a_randomized_plant_box_and_pool_does_not():
    default = [get_scenario(n) for n in
               ("paper", "noisy-sensor", "current", "mismatch", "pool", "unseen-dive")]  # fmt: skip
    r = scenarios_inside(_randomized_plant(), default)
    assert r["inside"] == ["paper", "mismatch", "unseen-dive"]
    assert r["plant"]["added_mass"] == pytest.approx([0.7, 1.3])
    assert r["dive"]["start_depth"] == [0.5, 4.0]
    assert any(x.startswith("control_period 0.2") for x in r["outside"]["pool"])
    assert any(x.startswith("actuation_delay 0.2") for x in r["outside"]["pool"])
    assert not any("damping" in x for x in r["outside"]["pool"])  # 1.5: the box's edge
    assert any(x.startswith("current.velocity") for x in r["outside"]["current"])
    # the nominal-plant families: mismatch is outside them
    ppo = scenarios_inside(_kwargs("ppo"), default)
    assert ppo["inside"] == ["paper", "unseen-dive"]
    assert "added mass x1.3 not in x1" in ppo["outside"]["mismatch"]


def test_a_dive_outside_the_drawn_ranges_and_a_longer_episode_are_outside():
    train = _kwargs("ppo")
    paper = dict(get_scenario("paper").env_kwargs)
    assert compare(train, paper) == []
    deep = {**paper, "trajectory": {**paper["trajectory"], "end_depth": 4.5}}
    assert compare(train, deep) == ["dive end depth 4.5 m not in [0.5, 4] m"]
    assert compare(train, {**paper, "episode_duration": 30.0}) == []  # a prefix
    assert compare(train, {**paper, "episode_duration": 90.0}) == [
        "episode_duration 90 (trained: 60)"
    ]


def test_training_ranges_of_the_board_name_each_learned_agent():
    ranges = training_ranges(hand_board())
    assert set(ranges) == {"fam", "one"}
    assert "mismatch" not in ranges["fam"]["inside"]  # the board holds paper only
    assert ranges["fam"]["inside"] == ["paper"]
    assert "unknown" not in ranges["one"]
    assert "nothing drawn" in ranges["one"]["text"]


# ------------------------------------------------------------- run folders, final/
def _dir(path: Path) -> Path:
    path.mkdir(parents=True)
    (path / "metadata.json").write_text("{}")
    return path


def test_a_run_folder_is_one_agent_and_a_folder_of_them_a_family(tmp_path):
    run = tmp_path / "ppo-small"
    _dir(run / "best")
    _dir(run / "final")
    [spec] = resolve_agents([str(run)])
    assert spec.kind == "dir" and spec.path == str(run / "best")
    assert spec.finals == (str(run / "final"),) and len(spec.runs()) == 1
    [spec] = resolve_agents([str(run)], final=True)
    assert spec.kind == "dir" and spec.path == str(run / "final") and spec.finals == ()
    fam = tmp_path / "fam"
    for k in (0, 1):
        _dir(fam / f"seed_{k}" / "best")
    _dir(fam / "seed_0" / "final")  # seed_1 stopped before its end
    [spec] = resolve_agents([str(fam)])
    assert spec.kind == "family"
    assert spec.members == (str(fam / "seed_0" / "best"), str(fam / "seed_1" / "best"))
    assert spec.finals == (str(fam / "seed_0" / "final"),)
    [spec] = resolve_agents([str(fam)], final=True)
    assert spec.members == (str(fam / "seed_0" / "final"),)


def test_final_without_a_final_agent_is_a_clear_error(tmp_path):
    from rov_gym.eval.specs import UnknownAgentError

    run = tmp_path / "cut"
    _dir(run / "best")
    with pytest.raises(UnknownAgentError, match="no final/ agent"):
        resolve_agents([str(run)], final=True)


def _tiny_agent(path: Path, seed: int) -> Path:
    agent_io = pytest.importorskip("rov_gym.train.agent_io")
    sb3 = pytest.importorskip("stable_baselines3")
    import torch

    torch.set_num_threads(1)
    env = get_scenario("paper").with_overrides(episode_duration=3.0).make_env()
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=32, seed=seed,
                    policy_kwargs={"net_arch": [8]}, device="cpu")  # fmt: skip
    return agent_io.save_agent(path, algo="ppo", model=model, vec_normalize=None,
                               env_id="PoseiBoT-Depth-v0", env_kwargs={}, hyperparameters={},
                               seed=seed, timesteps=0)  # fmt: skip


def test_final_agents_are_scored_beside_best_and_not_ranked(tmp_path):
    from rov_gym.eval.runner import run_leaderboard

    run = tmp_path / "run"
    _tiny_agent(run / "best", 0)
    _tiny_agent(run / "final", 1)
    fam = tmp_path / "fam"
    for k in (0, 1):
        _tiny_agent(fam / f"seed_{k}" / "best", 10 + k)
        _tiny_agent(fam / f"seed_{k}" / "final", 20 + k)
    sc = get_scenario("paper").with_overrides(episode_duration=3.0)
    specs = resolve_agents([str(run), str(fam)])
    board = run_leaderboard(specs, [sc], [0, 1], progress=False)
    assert [s.agent for s in board.ranked("paper")] != []
    assert {s.agent for s in board.ranked("paper")} == {"run", "fam"}  # final/ not ranked
    doc = report.json_document(board)
    rows = {r["agent"]: r for r in doc["rows"]}
    assert rows["run"]["final"]["episodes"] == 2 and "runs" not in rows["run"]
    assert rows["fam"]["final"]["runs"] == 2 and len(rows["fam"]["final"]["per_run"]) == 2
    # the final/ figures are those of the final/ agent scored on its own
    alone = run_leaderboard(resolve_agents([str(run / "final")]), [sc], [0, 1], progress=False)
    final = board.final("run", "paper")["summary"].means
    assert {k: v for k, v in final.items() if k not in ("step_us", "step_us_p99")} == {
        k: v for k, v in alone.summaries[0].means.items() if k not in ("step_us", "step_us_p99")
    }
    assert rows["run"]["final"]["cost"] == pytest.approx(
        alone.summaries[0].means["cost"], rel=1e-9
    )  # fmt: skip (10 digits)
    assert rows["run"]["cost"] != rows["run"]["final"]["cost"]  # best/ is another policy
    assert "final/ IQM [95 %]" in report.render_markdown(board)


def test_your_agents_are_their_own_side_with_a_head_to_head_line():
    board = hand_board()
    board.agent_info["mpc"] = {"kind": "factory"}  # register_agent's kind
    board.agent_info["one"] = {"kind": "user"}  # a path or module:Class
    [row] = verdict_rows(board)
    assert row["best_classical"] == "pd" and row["best_learned"] == "fam"
    yours = {y["agent"]: y for y in row["yours"]}
    assert set(yours) == {"mpc", "one"}
    h = yours["mpc"]["vs_classical"]
    assert h["against"] == "pd" and h["x"] == 1.0 and h["y"] == 2.0
    assert h["difference"] == -1.0 and h["ratio"] == 0.5 and h["poi"] == 1.0
    assert yours["mpc"]["vs_learned"]["against"] == "fam"
    # mpc's 1.0 against fam's runs 1.25, 0.95, 4.0 on seeds 1-2: cheaper than two of three
    assert yours["mpc"]["vs_learned"]["poi"] == pytest.approx(2 / 3)
    md = report.render_markdown(board)
    assert "### Your agents" in md and "best classical: pd" in md and "best learned: fam" in md
    lines = list(csv.DictReader(io.StringIO(verdict_csv(board))))
    mine = [r for r in lines if r["agent"] == "mpc"]
    assert {r["best_classical"] or r["best_learned"] for r in mine} == {"pd", "fam"}
    vs_pd = next(r for r in mine if r["best_classical"] == "pd")
    assert float(vs_pd["your_cost"]) == 1.0 and float(vs_pd["classical_cost"]) == 2.0


def test_without_a_classical_agent_the_verdict_says_so():
    board = hand_board()
    for name in ("mpc", "pd"):
        board.agent_info[name] = {"kind": "factory"}
    [row] = verdict_rows(board)
    assert row["best_classical"] is None and row["poi"] is None and row["ratio"] is None
    assert "## Verdict" not in report.render_markdown(board)


def test_specs_keep_the_kind_for_a_plain_agent_directory(tmp_path):
    one = _dir(tmp_path / "agent")
    [spec] = resolve_agents([str(one)])
    assert spec == AgentSpec("agent", "dir", str(one))


def test_the_command_scores_a_run_folder_as_one_row_with_final_beside_it(tmp_path, capsys):
    from rov_gym.eval.cli import main

    run = tmp_path / "ppo-small"
    _tiny_agent(run / "best", 0)
    _tiny_agent(run / "final", 1)
    args = ["--agents", f"pd,{run}", "--scenarios", "paper", "--seeds", "0,1", "--workers", "1",
            "--no-progress"]  # fmt: skip
    assert main([*args, "--out", str(tmp_path / "a"), "--format", "json,csv"]) == 0
    doc = json.loads((tmp_path / "a" / "leaderboard.json").read_text())
    rows = {r["agent"]: r for r in doc["rows"]}
    assert set(rows) == {"pd", "ppo-small"} and "runs" not in rows["ppo-small"]
    assert rows["ppo-small"]["episodes"] == 2 and rows["ppo-small"]["final"]["episodes"] == 2
    assert doc["agents"]["ppo-small"]["path"].endswith("ppo-small/best")
    [v] = list(csv.DictReader((tmp_path / "a" / "verdict.csv").open()))
    assert v["best_classical"] == "pd" and v["best_learned"] == "ppo-small"
    assert v["learned_runs"] == "1" and v["paired_seeds"] == "1"  # seed 1: seed 0 picked them
    # --final: the final/ agent is the row, and its figures are the ones reported beside
    assert main([*args, "--final", "--out", str(tmp_path / "b"), "--format", "json"]) == 0
    other = json.loads((tmp_path / "b" / "leaderboard.json").read_text())
    row = next(r for r in other["rows"] if r["agent"] == "ppo-small")
    assert row["cost"] == rows["ppo-small"]["final"]["cost"] and "final" not in row
    capsys.readouterr()


def test_a_loop_drawn_per_episode_holds_the_pool_loop_and_a_fixed_one_does_not():
    from types import SimpleNamespace

    from rov_gym.eval.ranges import loop_reasons

    fixed = SimpleNamespace(control_period=0.1, actuation_delay=0.0, randomize_loop=None)
    drawn = SimpleNamespace(control_period=0.1, actuation_delay=0.0,
                            randomize_loop={"control_period": [0.1, 0.25],
                                            "actuation_delay": [0.0, 0.3]})  # fmt: skip
    pool = SimpleNamespace(control_period=0.2, actuation_delay=0.2)
    assert loop_reasons(drawn, pool) == []
    assert loop_reasons(fixed, pool) == [
        "control_period 0.2 s not in 0.1 s",
        "actuation_delay 0.2 s not in 0 s",
    ]
    slow = SimpleNamespace(control_period=0.5, actuation_delay=0.0)
    assert loop_reasons(drawn, slow) == ["control_period 0.5 s not in [0.1, 0.25] s"]


def test_a_shipped_family_s_recorded_final_figures_are_in_the_json(tmp_path):
    from rov_gym.eval.specs import check_agent

    fam = tmp_path / "fam"
    for k in (0, 1):
        path = _tiny_agent(fam / f"seed_{k}", k)
        meta = json.loads((path / "metadata.json").read_text())
        meta["test_evaluation"] = {"cost": 0.2 + k, "seeds": [1000]}
        if k == 0:  # seed_1's run stopped before its end: no final agent
            meta["final_evaluation"] = {"timesteps": 64, "test": {"cost": 0.5, "seeds": [1000]}}
        (path / "metadata.json").write_text(json.dumps(meta))
    [spec] = resolve_agents([str(fam)])
    info = check_agent(spec)
    rec = info["recorded_evaluations"]
    assert [r["seed"] for r in rec] == [0, 1]
    assert rec[0]["final"]["test"]["cost"] == 0.5 and rec[1]["final"] is None
    assert [r["best"]["cost"] for r in rec] == [0.2, 1.2]
    plain = _tiny_agent(tmp_path / "plain", 3)  # nothing recorded: no key
    assert "recorded_evaluations" not in check_agent(resolve_agents([str(plain)])[0])
