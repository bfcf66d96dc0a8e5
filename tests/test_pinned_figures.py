"""The printed figures of the leaderboard and of the paper protocol, pinned.

``tests/data/pinned_figures.json`` holds them for the classical agents on every robustness
scenario (2 seeds). A refactoring must not move them to printing precision (4 significant
digits); a change of the physics or of an agent that is meant to move them rewrites the
file with ``python tests/test_pinned_figures.py --write`` (and says so in its commit).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data" / "pinned_figures.json"
AGENTS = ("pd", "mpc", "mpc-pd", "penalty-mpc")
SCENARIOS = ("paper", "noisy-sensor", "current", "mismatch", "pool")
SEEDS = (0, 1)


def compute() -> dict:
    from rov_gym.baselines.paper_protocol import PAPER_ENV_KWARGS, evaluate, pooled
    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.eval.specs import resolve_agents
    from rov_gym.scenarios import get_scenario

    board = run_leaderboard(
        resolve_agents(list(AGENTS)), [get_scenario(n) for n in SCENARIOS], SEEDS, progress=False
    )
    out: dict = {"leaderboard": {}, "paper_protocol": {}}
    for s in board.summaries:
        out["leaderboard"][f"{s.agent}@{s.scenario}"] = {
            k: v for k, v in s.means.items() if k not in ("step_us", "step_us_p99")
        }
    for name in ("pd", "mpc-pd"):
        out["paper_protocol"][name] = pooled(evaluate(name, PAPER_ENV_KWARGS, SEEDS))
    return out


def printed(x: float) -> str:
    return f"{x:.4g}"


def test_printed_figures_have_not_moved():
    pinned = json.loads(DATA.read_text())
    now = compute()
    for section in ("leaderboard", "paper_protocol"):
        assert set(now[section]) == set(pinned[section]), section
        for key, figures in pinned[section].items():
            for metric, value in figures.items():
                assert printed(now[section][key][metric]) == printed(value), (key, metric)


if __name__ == "__main__" and "--write" in sys.argv:
    DATA.write_text(json.dumps(compute(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {DATA}")
elif __name__ == "__main__":
    pytest.main([__file__, "-q"])
