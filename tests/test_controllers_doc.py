"""docs/controllers.md holds: its template scores, its geometry is what the env does, and
its worked example beats PD on ``paper``."""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym.eval.runner import run_leaderboard
from rov_gym.eval.specs import resolve_agents
from rov_gym.scenarios import get_scenario

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "controllers.md"
EXAMPLE = ROOT / "docs" / "examples" / "pd_feedforward.py"


def _template() -> str:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text("utf-8"), flags=re.S)
    return next(b for b in blocks if "class MyController" in b)


def test_the_template_is_about_twenty_lines_and_is_scored(tmp_path):
    code = _template()
    assert 15 <= len(code.strip().splitlines()) <= 25
    path = tmp_path / "my_ctrl.py"
    path.write_text(code)
    sc = get_scenario("paper")
    board = run_leaderboard(resolve_agents([f"{path}:MyController?kp=3"]), [sc], [0],
                            progress=False)  # fmt: skip
    assert not board.failures and not board.not_scored
    (s,) = board.summaries
    assert s.early_terminations == 0 and s.means["max_abs_ez"] < 0.5  # it tracks the dive


def _after(action, steps=10):
    env = gym.make("PoseiBoT-Depth-v0", initial_angle_spread=0.0, initial_depth_spread=0.0)
    _, start = env.reset(seed=0)
    for _ in range(steps):
        _, _, _, _, info = env.step(np.asarray(action, np.float32))
    return start, info, env.unwrapped.vehicle


def _bow_stern_depth(info, vehicle):
    """Depths (m) of T4's and T3's mounting points: z of p_cg + R(theta) r (eq. 1)."""
    theta, z = info["state"][4], info["state"][2]
    pos = np.asarray(vehicle.thruster_positions)
    return [z - x * np.sin(theta) + zb * np.cos(theta) for x, _, zb in pos[[3, 2]]]


def test_thruster_geometry_by_experiment():
    _, _, veh = _after([0.0, 0.0], 1)
    assert veh.thruster_positions[2][0] < -0.4 and veh.thruster_positions[3][0] > 0.4  # T3 aft
    start, info, veh = _after([0.3, -0.3])  # T3 pushes down more than T4
    bow, stern = _bow_stern_depth(info, veh)
    assert np.degrees(info["pitch"]) == pytest.approx(51, abs=3) and bow < stern  # nose up
    _, info, veh = _after([-0.3, 0.3])
    bow, stern = _bow_stern_depth(info, veh)
    assert np.degrees(info["pitch"]) == pytest.approx(-51, abs=3) and bow > stern  # nose down
    _, info, _ = _after([0.3, 0.3])
    assert info["depth"] > start["depth"] + 0.1 and abs(np.degrees(info["pitch"])) < 1  # sinks
    # the pitch row of the thrust map the doc prints, and the trim it quotes
    from rov_gym.dynamics import hover_trim

    assert np.round(veh.thrust_map[4][2:], 3).tolist() == [0.467, -0.462]
    assert np.round(hover_trim(veh)[2:] / veh.thrust_limit, 4).tolist() == [0.0214, 0.0216]


def test_the_worked_example_beats_pd_on_paper_on_every_seed():
    board = run_leaderboard(resolve_agents(["pd", f"{EXAMPLE}:PDFeedForward"]),
                            [get_scenario("paper")], [0, 1, 2], progress=False)  # fmt: skip
    assert not board.failures
    ex, pd = (
        next(s for s in board.summaries if s.agent.startswith(n)) for n in (str(EXAMPLE), "pd")
    )
    assert [s.agent for s in board.summaries][0] == ex.agent
    for a, b in zip(ex.per_episode, pd.per_episode, strict=True):
        assert a.seed == b.seed and a.cost < b.cost / 3
    assert ex.means["cost"] == pytest.approx(
        0.185, abs=0.01
    )  # the figure docs/controllers.md quotes
