"""The benchmark scripts still run against the code they measure (their figures are in docs)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


def test_mpc_speed_reports_hard_limits_for_mpc_and_soft_ones_for_the_penalty_mpc():
    pytest.importorskip("qpsolvers")
    out = subprocess.run(
        [sys.executable, str(BENCH / "mpc_speed.py"), "--episodes", "1"],
        capture_output=True, text=True, timeout=600, check=True,
    ).stdout  # fmt: skip
    over = dict(re.findall(r"^\s+(\S+(?: \S+)*?)\s+steps over the limit\s+(\d+)", out, re.M))
    assert int(over["mpc clarabel"]) == 0  # the hard-constrained MPC never asks past 100 N
    assert int(over["penalty-mpc"]) > 0  # the penalty MPC's limits are soft
    assert re.search(r"qpsolvers clarabel\s+\d+\.\d", out)  # a per-step time for the default
