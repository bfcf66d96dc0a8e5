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
    for k in ("x", "y", "difference", "ratio", "poi", "difference_ci95", "ratio_ci95"):
        assert h[k] == ref[k], k
    assert h["seeds_used"] == [0, 1, 2] and "sign of the paired difference" in h["poi_reduces_to"]
    per_seed = np.array(costs["pid-ff-kf"][0]) < np.array(costs["mpc"][0])
    assert h["cheaper_on"] == int(per_seed.sum())
    lo, hi = h["difference_ci95"]
    assert lo <= h["difference"] <= hi and lo < hi


def test_the_command_prints_the_paired_figures(pair, capsys):
    from rov_gym.eval.cli import main
    from rov_gym.eval.verdict import value_ci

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
    assert "no bound for these seeds" in out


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
