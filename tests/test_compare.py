"""Any two agents head to head (``rov-leaderboard --compare A,B``, ``rov_gym.eval.compare``),
and the oracle bound's reference row and excess (on a bound file written by the test)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rov_gym.scenarios import get_scenario
from rov_gym.stats import paired_comparison


def write_bounds(tmp_path, monkeypatch, bounds: dict) -> None:
    """A bound file ``{scenario name: {seed: cost or failure reason}}`` for the scenarios'
    own arguments, read in place of the shipped one."""
    from rov_gym.baselines import optimal

    scenarios = {}
    for name, seeds in bounds.items():
        sc = get_scenario(name)
        recs = {}
        for seed, v in seeds.items():
            if isinstance(v, str):
                recs[str(seed)] = {"status": "failed", "cost": None, "depth_share": None,
                                   "pitch_share": None, "thrust_share": None, "reason": v}  # fmt: skip
            else:
                recs[str(seed)] = {"status": "solved", "cost": v, "depth_share": 0.1 * v,
                                   "pitch_share": 0.0, "thrust_share": 0.9 * v, "reason": ""}  # fmt: skip
        scenarios[name] = {"version": sc.version, "kwargs_hash": sc.kwargs_hash, "seeds": recs}
    path = tmp_path / "optimal.json"
    path.write_text(json.dumps({"what": "test bounds", "scenarios": scenarios}))
    original = optimal.shipped_bounds
    monkeypatch.setattr(optimal, "DATA_PATH", path)
    monkeypatch.setattr(optimal, "shipped_bounds", lambda p=path: original(p))


@pytest.fixture(scope="module")
def pair():
    """pid-ff-kf against mpc on paper, seeds 0-2, by the Python API."""
    from rov_gym.eval import compare

    return compare("pid-ff-kf", "mpc", ["paper"], episodes=3)


def test_the_python_api_gives_the_paired_figures(pair):
    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.eval.specs import resolve_agents

    [h] = pair
    board = run_leaderboard(resolve_agents(["pid-ff-kf", "mpc"]), [get_scenario("paper")],
                            [0, 1, 2], progress=False)  # fmt: skip
    costs = {s.agent: [[e.cost for e in sorted(s.per_episode, key=lambda e: e.seed)]]
             for s in board.summaries}  # fmt: skip
    ref = paired_comparison(costs["pid-ff-kf"], costs["mpc"])
    for k in ("x", "y", "difference", "ratio", "poi", "difference_ci95", "ratio_ci95",
              "poi_seed_paired", "poi_seed_paired_ci95"):  # fmt: skip
        assert h[k] == ref[k], k
    assert h["seeds_used"] == [0, 1, 2] and "sign of the paired difference" in h["poi_reduces_to"]
    per_seed = np.array(costs["pid-ff-kf"][0]) < np.array(costs["mpc"][0])
    assert h["cheaper_on"] == int(per_seed.sum())
    # two single runs: the seed-paired probability is the fraction of seeds x is cheaper on
    assert h["poi_seed_paired"] == pytest.approx(per_seed.mean())
    lo, hi = h["difference_ci95"]
    assert lo <= h["difference"] <= hi and lo < hi


def test_the_command_prints_the_paired_figures(pair, capsys):
    from rov_gym.eval.cli import main
    from rov_gym.eval.verdict import poi_text, value_ci

    [h] = pair
    args = ["--compare", "pid-ff-kf,mpc", "--scenarios", "paper", "--episodes", "3",
            "--no-progress", "--workers", "1"]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "pid-ff-kf against mpc on paper, seeds 0-2 (paired by seed)" in out
    assert (
        f"difference pid-ff-kf - mpc: {value_ci(h['difference'], h['difference_ci95'], sign=True)}"
        in out
    )
    assert f"ratio pid-ff-kf / mpc: {value_ci(h['ratio'], h['ratio_ci95'], 4)}" in out
    assert "P(pid-ff-kf < mpc): " in out and f"cheaper on {h['cheaper_on']} of 3 seeds" in out
    seed_paired = poi_text(h["poi_seed_paired"], h["poi_seed_paired_ci95"], "pid-ff-kf", "mpc")
    assert f"P(pid-ff-kf < mpc on a seed, a random pair of runs): {seed_paired}" in out
    # the paper's bounds are shipped for seeds 0-9: the excess of both, paired the same way
    assert "excess over optimal (3 seeds): pid-ff-kf " in out and ", mpc " in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--compare", "pd"], "give two agents as A,B"),
        (["--compare", "pd,pd"], "must differ"),
        (["--compare", "pd,mpc", "--agents", "pd"], "leave out --agents"),
        (["--compare", "pd,nonesuch"], "nonesuch"),
    ],
)
def test_a_bad_pair_is_a_one_line_usage_error(argv, message, capsys):
    from rov_gym.eval.cli import main

    assert main([*argv, "--scenarios", "paper", "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_the_excess_over_a_bound_file(tmp_path, monkeypatch, capsys):
    from rov_gym.eval.cli import main

    write_bounds(tmp_path, monkeypatch, {"paper": {0: 0.15, 1: 0.16, 2: 0.155}})
    args = ["--compare", "pid-ff-kf,mpc", "--scenarios", "paper", "--episodes", "3",
            "--no-progress", "--workers", "1"]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "excess over optimal (3 seeds): pid-ff-kf " in out
    from rov_gym.eval import compare

    [h] = compare("pid-ff-kf", "mpc", ["paper"], episodes=3)
    bound = (0.15 + 0.16 + 0.155) / 3
    assert h["x_excess"] == pytest.approx(h["x"] - bound, rel=1e-12)
    assert h["y_excess"] == pytest.approx(h["y"] - bound, rel=1e-12)
    assert h["excess_ratio"] == pytest.approx((h["x"] - bound) / (h["y"] - bound), rel=1e-12)
    assert main([*args, "--optimal", "off"]) == 0
    assert "no bound for these seeds" in capsys.readouterr().out


# ------------------------------------------------- the reference row on a hand-built board
def _episodes(costs):
    from rov_gym.metrics import EpisodeMetrics

    return [EpisodeMetrics(s, 10, float(c), 0.0, 0.0, 1.0, 1.0, 0.5, 0.1, 0.0, False, "", 1.0, -c)
            for s, c in enumerate(costs)]  # fmt: skip


def _board(mode: str = "shipped"):
    """``mpc`` 1.0 on seeds 0-3, ``pd`` 2.0, a family ``fam`` of two runs (0.75 and 1.25
    on every seed), your ``mine`` at 0.9; paper."""
    from rov_gym.eval.runner import Leaderboard, family_statistics
    from rov_gym.metrics import summarize

    board = Leaderboard("custom", [get_scenario("paper")], [0, 1, 2, 3], [])
    runs = {"r0": _episodes([0.75] * 4), "r1": _episodes([1.25] * 4)}
    board.summaries = [
        summarize("fam", "paper", 1, [e for r in runs.values() for e in r]),
        summarize("mine", "paper", 1, _episodes([0.9] * 4)),
        summarize("mpc", "paper", 1, _episodes([1.0] * 4)),
        summarize("pd", "paper", 1, _episodes([2.0] * 4)),
    ]
    board.summaries.sort(key=lambda s: s.means["cost"])
    board.families[("fam", "paper")] = family_statistics(runs)
    board.agent_info = {"mpc": {"kind": "classical"}, "pd": {"kind": "classical"},
                        "fam": {"kind": "family", "runs": 2}, "mine": {"kind": "user"}}  # fmt: skip
    board.optimal_mode = mode
    return board


def test_every_table_has_the_reference_row_and_the_excess(tmp_path, monkeypatch):
    import csv
    import io

    from rov_gym.eval import report
    from rov_gym.eval.verdict import verdict_rows

    write_bounds(tmp_path, monkeypatch, {"paper": {0: 0.5, 1: 0.5, 2: 0.5, 3: 0.5}})
    board = _board()
    md = report.render_markdown(board)
    table = md[md.index("| rank") :]
    cells = [c.strip() for c in table.splitlines()[2].split("|")[1:4]]
    assert cells == ["ref", "optimal", "0.5 [0.5, 0.5]"]
    assert "excess over optimal" in table.splitlines()[0]
    doc = report.json_document(board)
    rows = {r["agent"]: r for r in doc["rows"]}
    assert "optimal" not in rows and [r["rank"] for r in doc["rows"]] == [1, 2, 3, 4]
    assert rows["mpc"]["excess"] == 0.5 and rows["pd"]["excess"] == 1.5
    assert rows["fam"]["excess"] == pytest.approx(0.5) and rows["fam"]["excess_seeds"] == 4
    ref = doc["optimal"]["scenarios"]["paper"]
    assert ref["status"] == "solved" and ref["cost"] == 0.5 and doc["optimal"]["mode"] == "shipped"
    lines = list(csv.DictReader(io.StringIO(report.csv_text(board))))
    assert lines[0]["agent"] == "optimal" and lines[0]["rank"] == "reference"
    assert lines[0]["optimal_status"] == "solved" and float(lines[0]["cost [1]"]) == 0.5
    assert float(next(r for r in lines if r["agent"] == "pd")["excess [1]"]) == 1.5
    [v] = verdict_rows(board)
    assert v["best_classical"] == "mpc" and v["classical_excess"] == 0.5
    assert v["learned_excess"] == pytest.approx(0.5) and v["excess_ratio"] == pytest.approx(1.0)
    assert [y["agent"] for y in v["yours"]] == ["mine"]
    assert v["yours"][0]["vs_classical"]["x_excess"] == pytest.approx(0.4)


def test_aggregates_normalize_the_excess_by_pds(tmp_path, monkeypatch):
    from rov_gym.eval import report
    from rov_gym.eval.aggregates import aggregates

    write_bounds(tmp_path, monkeypatch, {"paper": {0: 0.5, 1: 0.5, 2: 0.5, 3: 0.5}})
    agg = aggregates(_board())
    a = agg["agents"]
    assert a["pd"]["iqm"] == 1.0 and a["pd"]["iqm_ci95"] == [1.0, 1.0]
    assert a["mpc"]["iqm"] == pytest.approx(1 / 3)  # (1 - 0.5) / (2 - 0.5)
    assert a["mine"]["mean"] == pytest.approx(0.4 / 1.5)
    # fam's runs: (0.75 - 0.5) / 1.5 and (1.25 - 0.5) / 1.5; one of two is below mpc's 1/3
    assert a["fam"]["mean"] == pytest.approx((0.25 + 0.75) / 2 / 1.5)
    assert agg["against"] == "mpc" and a["fam"]["poi"] == 0.5
    lo, hi = a["fam"]["poi_ci95"]
    assert lo <= 0.5 <= hi and lo < hi  # the runs are resampled
    assert agg["normalization"] == {
        "paper": "(excess over optimal) / (pd's excess over optimal), same seeds: 0 optimal, 1 pd"
    }
    doc = report.json_document(_board())
    assert doc["aggregates"]["agents"]["mpc"]["iqm"] == pytest.approx(1 / 3)
    assert "## Aggregates across scenarios" in report.render_markdown(_board())


def test_a_missing_or_failed_bound_is_said_never_blank(tmp_path, monkeypatch):
    from rov_gym.eval import report

    write_bounds(tmp_path, monkeypatch, {})  # no bound for these arguments
    board = _board()
    md = report.render_markdown(board)
    ref = next(line for line in md.splitlines() if line.startswith("| ref"))
    assert "| optimal" in ref and "not shipped for these scenario arguments" in ref
    assert "no bound" in md
    write_bounds(tmp_path, monkeypatch, {"paper": {0: 0.5, 1: "IPOPT: infeasible", 2: 0.5, 3: 0.5}})
    doc = report.json_document(_board())
    ref = doc["optimal"]["scenarios"]["paper"]
    assert ref["status"] == "partial" and "failed on seed 1: IPOPT: infeasible" in ref["text"]
    assert next(r for r in doc["rows"] if r["agent"] == "pd")["excess_seeds"] == 3
    off = _board("off")
    md = report.render_markdown(off)
    header = next(line for line in md.splitlines() if line.startswith("| rank"))
    assert "excess" not in header and not any(x.startswith("| ref ") for x in md.splitlines())
    assert report.json_document(off)["optimal"]["scenarios"]["paper"]["status"] == "off"


def test_the_normalized_profile_is_drawn(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    from rov_gym.eval.profile import STYLES, line_style, write_normalized_profile

    write_bounds(tmp_path, monkeypatch, {"paper": {0: 0.5, 1: 0.5, 2: 0.5, 3: 0.5}})
    board = _board()
    png = write_normalized_profile(board, tmp_path / "n.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert line_style(board, "mine") == STYLES["yours"] != line_style(board, "fam")
