"""Leaderboard workers that die are reported, never waited for; SIGTERM leaves nothing behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from child_limits import temporaries

from rov_gym.cli_args import EXIT_FAILED
from rov_gym.eval.specs import resolve_agents
from rov_gym.outputs import pid_alive
from rov_gym.scenarios import get_scenario

#: A short paper dive, so that each episode takes a fraction of a second.
SHORT = [get_scenario("paper").with_overrides(episode_duration=3.0)]

CONTROLLER = """
import os, signal, sys, time
from pathlib import Path

import numpy as np


class Dies:
    def __init__(self, env, **params):
        self.n = env.action_space.shape
        if "PIDS_DIR" in os.environ:  # the SIGTERM tests look for the worker's pid there
            Path(os.environ["PIDS_DIR"]).joinpath(f"worker-{{os.getpid()}}").touch()

    def reset(self):
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        {how}
        return np.zeros(self.n), state
"""

DEATHS = {
    "sys.exit": "sys.exit(3)",
    "KeyboardInterrupt": "raise KeyboardInterrupt",
    "os._exit": "os._exit(7)",
    "segfault": "os.kill(os.getpid(), signal.SIGSEGV)",
}


def _controller(tmp_path: Path, how: str) -> str:
    path = tmp_path / "dies.py"
    path.write_text(CONTROLLER.format(how=how))
    return f"{path}:Dies"


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("death", sorted(DEATHS))
def test_a_dying_agent_fails_its_episodes_and_the_others_are_scored(tmp_path, death, workers):
    # old: --workers 2 waited forever for the lost task; --workers 1 ended with status 3
    from rov_gym.eval.runner import run_leaderboard

    agents = resolve_agents(["pd", _controller(tmp_path, DEATHS[death]), "pid"])
    t0 = time.perf_counter()
    board = run_leaderboard(agents, SHORT, [0], workers=workers, progress=False)
    assert time.perf_counter() - t0 < 120  # (a hang fails here instead of never)
    assert sorted(s.agent for s in board.summaries) == ["pd", "pid"]
    (failure,) = board.failures
    assert failure.startswith(f"{agents[1].name} on paper: seed 0: ") and "\n" not in failure
    expected = {
        "sys.exit": "sys.exit(3)",
        "KeyboardInterrupt": "KeyboardInterrupt",
        "os._exit": "exited with status 7",
        "segfault": "killed by SIGSEGV",
    }[death]
    assert expected in failure


def test_a_dying_agent_makes_the_exit_status_say_some_failed(tmp_path, capsys):
    from rov_gym.eval.cli import main

    agent = _controller(tmp_path, DEATHS["os._exit"])
    rc = main(["--agents", f"pd,{agent}", "--scenarios", "paper", "--episodes", "1",
               "--workers", "2", "--no-progress", "--out", str(tmp_path / "out")])  # fmt: skip
    captured = capsys.readouterr()
    assert rc == EXIT_FAILED
    assert "died (it exited with status 7" in (tmp_path / "out" / "leaderboard.md").read_text()
    # the other agent was scored: its row in the compact summary
    assert any(line.split()[:1] == ["pd"] for line in captured.out.splitlines())


def test_sys_exit_in_a_registered_agent_fails_only_its_episodes_in_process():
    import numpy as np

    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.eval.specs import AgentSpec

    class Quits:
        def __init__(self, env, **params):
            self.n = env.action_space.shape

        def reset(self):
            pass

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            sys.exit(4)
            return np.zeros(self.n), state

    specs = [*resolve_agents(["pd"]), AgentSpec("quits", "factory", factory=Quits)]
    board = run_leaderboard(specs, SHORT, [0, 1], workers=1, progress=False)
    assert [s.agent for s in board.summaries] == ["pd"]
    [failure] = board.failures
    assert failure.startswith("quits on paper: seed 0: SystemExit: the agent called sys.exit(4)")
    # where in the agent's code it quit, then the count of the other failed episodes
    assert f"(at {__file__}:" in failure
    assert failure.endswith(", in predict) (and 1 more episode(s))")


SIGTERM_CHILD = """
import sys
from rov_gym.eval.cli import main
sys.exit(main(ARGS))
"""


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True)
    return [int(x) for x in out.stdout.split()]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_sigterm_ends_the_workers_and_leaves_no_temporary(tmp_path, sig):
    # old: SIGTERM ended the leaderboard and left its pool's workers running, adopted by init
    # (a SIGKILL cannot be handled: the workers ask the kernel to end them with it)
    agent = _controller(tmp_path, "time.sleep(3600)")
    pids = tmp_path / "pids"
    pids.mkdir()
    args = ["--agents", f"{agent},pd", "--scenarios", "paper", "--episodes", "1",
            "--workers", "2", "--no-progress", "--out", str(tmp_path / "out")]  # fmt: skip
    code = f"ARGS = {args!r}\n" + SIGTERM_CHILD
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], cwd=tmp_path,
                            env={**os.environ, "PIDS_DIR": str(pids)},
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while not [p for p in pids.iterdir() if p.name != f"worker-{proc.pid}"]:
            # (until the sleeping agent is built in a worker, which is then busy)
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
            time.sleep(0.1)
        workers = _children(proc.pid)
        assert workers  # (the spawned workers, and multiprocessing's tracker)
        proc.send_signal(sig)
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = proc.stderr.read()
    if sig == signal.SIGTERM:
        assert rc == 143 and "terminated; no file was written or changed" in err, err
    deadline = time.monotonic() + 10
    while [p for p in workers if pid_alive(p) and _is_not_zombie(p)]:
        assert time.monotonic() < deadline, "workers left running"
        time.sleep(0.1)
    assert not (tmp_path / "out").exists() and temporaries(tmp_path, "out") == []


def _is_not_zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


SIGTERM_WHILE_WRITING = """
import os, signal, sys
import rov_gym.eval.report as report
real = report.write_outputs

def write_then_terminated(board, out_dir, formats, details):
    real(board, out_dir, ("md",), details)
    os.kill(os.getpid(), signal.SIGTERM)

report.write_outputs = write_then_terminated
from rov_gym.eval.cli import main
sys.exit(main(ARGS))
"""


def test_sigterm_while_writing_removes_the_temporary_folder(tmp_path):
    args = ["--agents", "pd", "--scenarios", "paper", "--episodes", "1", "--workers", "1",
            "--no-progress", "--out", str(tmp_path / "out")]  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", f"ARGS = {args!r}\n" + SIGTERM_WHILE_WRITING],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 143, proc.stderr[-2000:]
    assert "terminated while writing" in proc.stderr
    assert not (tmp_path / "out").exists() and temporaries(tmp_path, "out") == []
