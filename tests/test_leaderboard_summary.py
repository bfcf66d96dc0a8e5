"""What ``rov-leaderboard`` leaves and prints: a results folder by default, a compact
summary no wider than 120 columns ending with the path of ``index.html``; the result's
short ``repr`` and its flat records."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from rov_gym.eval.cli import DEFAULT_OUT, default_out, main
from rov_gym.eval.runner import Leaderboard
from rov_gym.eval.summary import compact_lines, to_records
from rov_gym.metrics import METRICS, Summary
from rov_gym.scenarios import SCENARIOS

PD = ["--agents", "pd", "--scenarios", "paper", "--episodes", "2", "--no-progress"]


def test_without_out_the_results_go_to_a_new_folder_and_the_last_line_is_its_page(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    assert main(PD) == 0
    out = capsys.readouterr().out.splitlines()
    assert all(len(line) <= 120 for line in out), max(out, key=len)
    page = Path(out[-1])
    assert page.name == "index.html" and page.is_file() and page.parent.parent == DEFAULT_OUT
    assert any(line.split()[:1] == ["pd"] for line in out)  # the compact table's row
    md = (page.parent / "leaderboard.md").read_text("utf-8")
    assert "Beside the paper" in md and not any("Beside the paper" in line for line in out)
    # a second run gets its own folder; the first one is left as it was
    before = page.read_bytes()
    assert main(PD) == 0
    second = Path(capsys.readouterr().out.splitlines()[-1])
    assert second != page and second.is_file() and page.read_bytes() == before


def test_default_out_never_reuses_a_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = default_out(now=0.0)
    first.mkdir(parents=True)
    again = default_out(now=0.0)
    assert again != first and again.name == f"{first.name}-2"


def _board(agents: list[str], scenarios: list) -> Leaderboard:
    board = Leaderboard("custom", scenarios, [0, 1, 2], agents)
    for j, sc in enumerate(scenarios):
        for i, agent in enumerate(agents):  # ranked: cost grows with i
            means = dict.fromkeys(METRICS, 0.5)
            means["cost"] = 0.1 * (i + 1) + 0.001 * j
            ci = {m: (means[m] - 0.01, means[m] + 0.01) for m in METRICS}
            board.summaries.append(Summary(agent, sc.name, 1, 3, (0, 1, 2), means, ci, 0))
    return board


def test_compact_summary_fits_120_columns_whatever_the_number_of_scenarios():
    scenarios = list(SCENARIOS.values())
    agents = ["pd", "mpc-pd", "a-rather-long-agent-name-from-a-folder-of-training-runs"]
    board = _board(agents, scenarios)
    board.not_scored["broken"] = "refused: " + "x" * 300
    lines = compact_lines(board)
    assert all(len(line) <= 120 for line in lines), max(lines, key=len)
    heads = [line for line in lines if line.startswith("agent")]
    shown = [name for head in heads for name in head.split()[1:]]
    assert shown == [sc.name for sc in scenarios]  # every scenario once, in order
    assert len(heads) > 1  # more columns than one line holds: a further block
    pd_cells = [line.split()[1:] for line in lines if line.split()[:1] == ["pd"]]
    assert all(c.endswith("*") for row in pd_cells for c in row)  # pd is the lowest
    assert any(line.startswith("not scored: broken: refused") for line in lines)
    assert "x" * 300 in "".join(line.strip() for line in lines)  # wrapped, never cut


def test_repr_is_short_and_records_carry_every_metric():
    scenarios = [SCENARIOS["paper"], SCENARIOS["current"]]
    board = _board(["pd", "mpc-pd"], scenarios)
    text = repr(board)
    assert len(text) < 400 and text.startswith("Leaderboard(") and "paper: pd 0.100" in text
    records = to_records(board)
    assert [(r["agent"], r["scenario"], r["rank"]) for r in records] == [
        ("pd", "paper", 1), ("mpc-pd", "paper", 2), ("pd", "current", 1), ("mpc-pd", "current", 2)
    ]  # fmt: skip
    for r, s in zip(records, board.summaries):
        for m in METRICS:
            assert r[m] == s.means[m] and r[f"{m}_ci95_low"] == s.ci95[m][0]
    assert records == board.to_records()
    pd = pytest.importorskip("pandas")
    frame = board.to_dataframe()
    assert isinstance(frame, pd.DataFrame) and len(frame) == 4
    assert math.isclose(frame["cost"].iloc[1], 0.2)
