"""leaderboard.md and index.html: no agent name or message can break a table or the page."""

from __future__ import annotations

import re
from dataclasses import replace

import pytest

from rov_gym.eval.report import markdown_table, md_cell, md_item, render_markdown
from rov_gym.eval.runner import run_leaderboard
from rov_gym.eval.specs import resolve_agents
from rov_gym.scenarios import get_scenario

NAME = 'pd?tag=a|b <img src=x onerror="alert(1)">'


def _cells(line: str) -> list[str]:
    """A Markdown table row's cells, split at the pipes that are not escaped."""
    return re.split(r"(?<!\\)\|", line.strip())[1:-1]


@pytest.fixture(scope="module")
def board():
    pd = resolve_agents(["pd"])[0]
    odd = replace(pd, name=NAME, target="pd")  # the classical PD under a hostile name
    scenarios = [get_scenario(n).with_overrides(episode_duration=2.0) for n in ("paper", "current")]
    b = run_leaderboard([pd, odd], scenarios, [0], progress=False)
    b.failures.append("odd on paper: seed 3: ValueError: line one\nline | two")
    b.not_scored["x|y"] = "refused: " + "long " * 500
    return b


def test_a_pipe_in_an_agent_name_keeps_every_markdown_row_in_its_columns(board):
    # old: with ?tag=a|b the task-cost cell showed b and every metric moved one column right
    text = render_markdown(board)
    tables = 0
    for block in re.split(r"\n\s*\n", text):
        lines = [ln for ln in block.splitlines() if ln.startswith("|")]
        if not lines:
            continue
        tables += 1
        widths = {len(_cells(ln)) for ln in lines}
        assert len(widths) == 1, block
    assert tables >= 3  # the summary, two scenarios' tables
    assert "a\\|b" in text


def test_messages_in_markdown_lists_are_one_line_and_bounded(board):
    text = render_markdown(board)
    (fail,) = [ln for ln in text.splitlines() if ln.startswith("- odd on paper")]
    assert "line one line | two" in fail
    (refused,) = [ln for ln in text.splitlines() if ln.startswith("- x|y")]
    assert len(refused) <= 2 + 500 and refused.endswith("...")


def test_markdown_cells_are_escaped():
    assert md_cell("a|b\nc") == "a\\|b c"
    table = markdown_table(["h|1", "h2"], [["x|y", "z"]])
    assert all(len(_cells(ln)) == 2 for ln in table.splitlines() if not ln.startswith("|-"))
    assert md_item("x" * 1000, 50) == "x" * 47 + "..."


def test_the_page_escapes_every_name(board, tmp_path):
    from rov_gym.eval.html import render_page

    page = render_page(board, tmp_path, {})
    assert "<img src=x" not in page and 'onerror="alert' not in page
    assert "&lt;img src=x onerror=&quot;alert(1)&quot;&gt;" in page
