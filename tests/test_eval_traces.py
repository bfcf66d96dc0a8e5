"""rov-leaderboard --traces and --video: file names that never collide."""

from __future__ import annotations

import shutil
from pathlib import Path

from rov_gym.eval.filenames import clean, unique_names
from rov_gym.eval.runner import run_leaderboard
from rov_gym.eval.specs import resolve_agents
from rov_gym.eval.traces import write_traces
from rov_gym.scenarios import get_scenario

SHIPPED = Path(__file__).resolve().parents[1] / "eval" / "agents" / "sac"

CONTROLLER = """
import numpy as np


class C:
    def __init__(self, env, **params):
        self.n = env.action_space.shape

    def reset(self):
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.full(self.n, VALUE), state
"""


def test_unique_names_are_injective_and_keep_clean_names():
    names = ["pd", "x y.py:C", "x_y.py:C", "a/b", "a_b", "side_by_side", "", "../..", "é"]
    stems = unique_names(names)
    assert len(set(stems.values())) == len(names)
    assert stems["pd"] == "pd" and stems["a_b"] != "a_b"  # a_b: "a/b" cleans up to it
    assert all(clean(s) == s for s in stems.values())  # every stem is a safe file name


def test_a_familys_runs_and_two_agents_that_clean_up_alike_get_their_own_trace_files(tmp_path):
    # old: F/seed_0/best and F/seed_1/best both wrote best_seed_N.npz, and x y.py / x_y.py
    # shared one file
    family = tmp_path / "F"
    for k in (0, 1):
        shutil.copytree(SHIPPED / f"seed_{k}", family / f"seed_{k}" / "best")
    for name, value in (("x y.py", 0.1), ("x_y.py", -0.1)):
        (tmp_path / name).write_text(CONTROLLER.replace("VALUE", str(value)))
    agents = resolve_agents([str(family), f"{tmp_path / 'x y.py'}:C", f"{tmp_path / 'x_y.py'}:C"])
    assert agents[0].kind == "family" and len(agents[0].runs()) == 2
    scenario = get_scenario("paper").with_overrides(episode_duration=2.0)
    board = run_leaderboard(agents, [scenario], [0, 1], progress=False, keep_records=True)
    assert not board.failures
    written = write_traces(board, tmp_path / "traces")
    assert len(board.records) == 2 * 2 + 2 * 2  # (2 runs + 2 controllers) x 2 seeds
    assert len(written) == len(set(written)) == len(board.records)
    assert all(p.is_file() for p in written)
    import numpy as np

    firsts = [p for p in written if "x_y" in str(p.parent.name)]
    actions = {float(np.load(p, allow_pickle=False)["actions"][0, 0]) for p in firsts}
    assert len(actions) == 2  # the two controllers' own episodes, not one overwritten
