"""Issue 18, "Never lose, mix or silently falsify a result": a test for each item.

Each test asserts that the failure the item reported does not happen (so it would have
failed on the code the item was found in) and what happens instead: a ParameterError or
exit status 2 whose one-line message gives the range, a refused output folder, a
previous run left whole. Parameters whose old failure was to eat the machine's memory
(substeps, episode_duration, control_period, preview_steps, actuation_delay, the batched
env's num_envs, n_envs, buffer_size, the episode counts) are tried in a child process
under an address-space limit (``RLIMIT_AS`` = 2 GiB), so that a regression fails the test
instead of taking the machine down; one child tries all of a group, and each case is its
own test.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym.cli_args import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE, parse_seeds
from rov_gym.errors import ParameterError, ResetNeeded
from rov_gym.outputs import MARKER, check_output_dir, write_marker

ENV_ID = "PoseiBoT-Depth-v0"
#: The address-space limit of the children that try memory-heavy values.
AS_LIMIT = 2 << 30
PD_ARGS = ["--agents", "pd", "--scenarios", "paper", "--no-progress"]


def limited_python(code: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run ``python -c code`` in ``cwd`` with an address space of :data:`AS_LIMIT` bytes."""
    preamble = (
        f"import resource\nresource.setrlimit(resource.RLIMIT_AS, ({AS_LIMIT}, {AS_LIMIT}))\n"
    )
    return subprocess.run([sys.executable, "-c", preamble + textwrap.dedent(code)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, check=False)  # fmt: skip


def child_json(proc: subprocess.CompletedProcess) -> dict:
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def temporaries(parent: Path, name: str) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{name}.tmp-"))


# ===================================================================== env arguments
# memory-heavy values, each with the range its message must give
ENV_CASES = {
    "substeps=10**9": ("make", {"substeps": 10**9}, "substeps must lie in [1, 1000]"),
    "episode_duration=1e9": (
        "make", {"episode_duration": 1e9}, "episode_duration must lie in [0.1, 10000000.0] s"
    ),
    "episode_duration/control_period=1e9 steps": (
        "make", {"episode_duration": 1e6, "control_period": 1e-3}, "at most 1000000 steps"
    ),
    "control_period=1e-9": (
        "make", {"control_period": 1e-9}, "control_period must lie in [0.001, 10.0] s"
    ),
    "preview_steps=10**9": ("make", {"preview_steps": 10**9}, "preview_steps must lie in [0, 1000]"),
    "actuation_delay=1e5 periods": (
        "make", {"episode_duration": 1e5, "actuation_delay": 1e4}, "at most 1000 control periods"
    ),
    "num_envs=10**9": ("vector", {"num_envs": 10**9}, "num_envs must lie in [1, 1000000]"),
    "num_envs=10**6 under 2 GiB": (
        "vector", {"num_envs": 10**6}, "num_envs = 1000000 needs about"
    ),
    "num_envs=2000 with a drawn dive of 10**6 steps": (
        "vector",
        {"num_envs": 2000, "episode_duration": 1e5, "random_dive": {"end_depth": [1.0, 3.0]}},
        "num_envs = 2000 needs about",
    ),
    "max_episode_steps=10**12": (
        "vector", {"num_envs": 1, "max_episode_steps": 10**12},
        "max_episode_steps must lie in [1, 1000000]",
    ),
    "rov-leaderboard --episodes 10**9": (
        "leaderboard", ["--episodes", str(10**9), *PD_ARGS], "--episodes must be an integer in [1, 100000]"
    ),
    "rov-leaderboard --seeds 0-99999 --traces": (
        "leaderboard", ["--seeds", "0-99999", "--traces", "--out", "board", *PD_ARGS],
        "the number of seeds = 100000 needs about",
    ),
    "rov-reproduce --episodes 10**6": (
        "reproduce", ["--episodes", str(10**6)], "--episodes must be an integer in [1, 1000]"
    ),
}  # fmt: skip

ENV_CHILD = """
import contextlib, importlib.util, io, json, sys
out = {"imported_first": "rov_gym" in sys.modules}
import gymnasium as gym
env = gym.make("rov_gym:PoseiBoT-Depth-v0")  # no `import rov_gym` before
obs, _ = env.reset(seed=0)
out["make"] = [type(env.unwrapped).__name__, list(obs.shape), env.spec.max_episode_steps]
names = ("train", "eval", "baselines", "rov_gym.train", "rov_gym.eval", "rov_gym.baselines")
out["found"] = {n: importlib.util.find_spec(n) is not None for n in names}
from rov_gym.errors import ParameterError
from rov_gym.vector import PoseiBoTDepthVectorEnv

def attempt(kind, args):
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            if kind == "make":
                gym.make("PoseiBoT-Depth-v0", **args)
            elif kind == "vector":
                PoseiBoTDepthVectorEnv(**args)
            elif kind == "leaderboard":
                from rov_gym.eval.cli import main
                return ["exit", main(args), err.getvalue()]
            elif kind == "reproduce":
                from rov_gym.baselines.reproduce import main
                return ["exit", main(args), err.getvalue()]
    except ParameterError as e:
        return ["ParameterError", 2, str(e)]
    except BaseException as e:
        return [type(e).__name__, None, str(e)[:500]]
    return ["accepted", None, ""]

out["cases"] = {name: attempt(kind, args) for name, (kind, args) in CASES.items()}
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def env_child(tmp_path_factory) -> dict:
    """One child under RLIMIT_AS, in a folder outside the checkout: gym.make without
    importing rov_gym first, which names are importable, and every case of ENV_CASES."""
    cases = {name: (kind, args) for name, (kind, args, _) in ENV_CASES.items()}
    code = f"CASES = {cases!r}\n" + ENV_CHILD
    return child_json(limited_python(code, tmp_path_factory.mktemp("env-child")))


@pytest.mark.parametrize("case", list(ENV_CASES))
def test_memory_heavy_values_are_refused_with_their_range(env_child, case):
    # old: substeps=10**9 ate 24 GB, episode_duration=1e9 or control_period=1e-9 tried to
    # allocate 74-447 GiB; the batched env's num_envs and the counts had no memory check
    kind, value, message = env_child["cases"][case]
    needle = ENV_CASES[case][2]
    assert kind in ("ParameterError", "exit") and value == EXIT_USAGE, (kind, message)
    assert needle in message
    if "needs about" in needle:  # the memory estimate, and the largest value that fits here
        assert "GiB" in message or "TiB" in message
        assert re.search(r"must lie in \[1, \d+\] or so", message), message


def test_gym_make_with_the_module_prefix_needs_no_import(env_child):
    # gym.make("rov_gym:PoseiBoT-Depth-v0") imports the package itself
    assert env_child["imported_first"] is False
    assert env_child["make"] == ["PoseiBoTDepthEnv", [33], 600]


def test_the_distribution_installs_no_top_level_train_eval_or_baselines(env_child):
    # old: the package installed top-level modules train, eval and baselines
    found = env_child["found"]
    assert not any(found[n] for n in ("train", "eval", "baselines")), found
    assert all(found[f"rov_gym.{n}"] for n in ("train", "eval", "baselines")), found


def test_an_infinite_episode_duration_is_a_parameter_error():
    # old: episode_duration=inf gave an OverflowError
    with pytest.raises(ParameterError, match=r"episode_duration must lie in \[0.1, 10000000.0\] s"):
        gym.make(ENV_ID, episode_duration=math.inf)


def test_an_infinite_weight_is_refused_and_the_largest_keep_rewards_finite():
    # old: thrust_weight=inf gave NaN rewards
    for name in ("depth_weight", "pitch_weight", "thrust_weight"):
        with pytest.raises(ParameterError, match=rf"{name} must lie in \[0.0, 1000000.0\]"):
            gym.make(ENV_ID, **{name: math.inf})
        with pytest.raises(ParameterError, match=name):
            gym.make(ENV_ID, **{name: math.nan})
    env = gym.make(ENV_ID, depth_weight=1e6, pitch_weight=1e6, thrust_weight=1e6)
    env.reset(seed=0)
    for action in ([1.0, 1.0], [-1.0, 1.0], [1.0, -1.0]):
        _, reward, terminated, truncated, _ = env.step(np.array(action, np.float32))
        assert math.isfinite(reward)
        if terminated or truncated:
            break


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"episode_duration": True}, "episode_duration must be a number in [0.1, 10000000.0] s, got True"),
        ({"episode_duration": "60"}, "episode_duration must be a number in [0.1, 10000000.0] s, got '60'"),
        ({"preview_steps": "20"}, "preview_steps must be an integer in [0, 1000], got '20'"),
        ({"substeps": 2.0}, "substeps must be an integer in [1, 1000], got 2.0"),
        ({"vehicle": {"mass": "85"}}, "mass must be a number in (0.0, 1000000.0] kg, got '85'"),
        ({"vehicle": {"mass": True}}, "mass must be a number"),
        ({"trajectory": {"blend_time": "5"}}, "blend_time (at most duration/2"),
        ({"trajectory": {"start_time": 1e300}}, "start_time must lie in [0.0, 1000000.0] s"),
        ({"sensor": {"max_depth": "5"}}, "max_depth must be a number in (0.0, 10000.0] m"),
        ({"action_mode": ["all"]}, "action_mode must be one of"),
        ({"mismatch": {"buoyancy": "1.1"}}, "mismatch.buoyancy must be a number"),
        ({"current": {"velocity": ["0.1", 0, 0]}}, "must hold numbers"),
        ({"vehicle": [85.0]}, "vehicle parameters must be a mapping"),
    ],
)  # fmt: skip
def test_bools_and_strings_are_never_numbers(kwargs, needle):
    # old: episode_duration=True or "60" were accepted as numbers while preview_steps="20"
    # was rejected, and vehicle={"mass": "85"} gave "TypeError: can't multiply sequence"
    with pytest.raises(ParameterError) as info:
        gym.make(ENV_ID, **kwargs)
    assert needle in str(info.value)


def test_a_reference_deeper_than_the_sensors_reach_is_refused():
    # old: pool_depth=10 with a reference to 8 m was accepted though the fused depth stopped
    # at 4.8 m (the 5 m sensors' range less their 0.2 m mounting depth)
    with pytest.raises(ParameterError, match=r"trajectory.end_depth = 8.0 m .* = 4.8 m"):
        gym.make(ENV_ID, pool_depth=10.0, trajectory={"end_depth": 8.0})
    with pytest.raises(ParameterError, match="random_dive.end_depth"):
        gym.make(ENV_ID, pool_depth=10.0, random_dive={"end_depth": [1.0, 8.0]})
    env = gym.make(ENV_ID)
    with pytest.raises(ParameterError, match=r"options\['trajectory'\].end_depth"):
        env.reset(options={"trajectory": {"end_depth": 4.9}})


def test_the_depth_observation_reaches_a_deep_reference_with_deep_sensors():
    # old: with sensor.max_depth=10 the depth observation stopped at 6.0 m, its fixed bound
    env = gym.make(ENV_ID, pool_depth=10.0, trajectory={"start_depth": 7.5, "end_depth": 8.0},
                   sensor={"max_depth": 10.0, "depth_noise_std": 0.0})  # fmt: skip
    assert env.observation_space.high[0] == pytest.approx(9.8)
    env.reset(seed=0)
    env.unwrapped.set_state([0.0, 0.0, 8.0] + [0.0] * 9)
    obs, *_ = env.step(np.zeros(2, np.float32))
    assert obs[0] == pytest.approx(8.0, abs=0.02)
    assert env.observation_space.contains(obs)


def test_stepping_an_ended_episode_raises_reset_needed():
    # old: stepping after termination kept charging about -58,875 per step with no warning
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    env.unwrapped.set_state([0.0, 0.0, -0.5] + [0.0] * 9)  # above the surface
    _, reward, terminated, _, _ = env.step(np.zeros(2, np.float32))
    assert terminated and reward < -1e4  # the remaining steps charged once
    for _ in range(2):
        with pytest.raises(ResetNeeded, match=r"call reset\(\)"):
            env.step(np.zeros(2, np.float32))
    with pytest.raises(gym.error.ResetNeeded):  # the Gymnasium class too
        env.step(np.zeros(2, np.float32))
    env.reset(seed=1)
    env.step(np.zeros(2, np.float32))  # a reset starts over
    short = gym.make(ENV_ID, episode_duration=0.2)
    short.reset(seed=0)
    assert short.step(np.zeros(2, np.float32))[3] is False
    assert short.step(np.zeros(2, np.float32))[3] is True
    with pytest.raises(ResetNeeded, match="truncated"):
        short.unwrapped.step(np.zeros(2, np.float32))


def test_unknown_reset_options_are_refused():
    # old: reset(options=...) silently ignored unknown options
    env = gym.make(ENV_ID)
    with pytest.raises(ParameterError, match=r"unknown keys \['seed'\]; allowed: \['trajectory'\]"):
        env.reset(options={"seed": 3})
    envs = gym.make_vec(ENV_ID, num_envs=2)
    with pytest.raises(ParameterError, match=r"unknown keys \['mask'\]"):
        envs.reset(options={"mask": [True, False]})
    env.reset(options={"trajectory": None})  # the allowed key, unset


def test_the_batched_env_checks_its_own_arguments():
    from rov_gym.vector import PoseiBoTDepthVectorEnv

    for kwargs, needle in (
        ({"num_envs": True}, "num_envs must be an integer in [1, 1000000], got True"),
        ({"num_envs": "8"}, "num_envs must be an integer"),
        ({"num_envs": 2, "max_episode_steps": 0}, "max_episode_steps must lie in [1, 1000000]"),
        ({"num_envs": 2, "max_episode_steps": 5.0}, "max_episode_steps must be an integer"),
        ({"num_envs": 2, "parallel": "yes"}, "parallel must be None, True or False"),
    ):
        with pytest.raises(ParameterError) as info:
            PoseiBoTDepthVectorEnv(**kwargs)
        assert needle in str(info.value)


def test_the_sb3_adapter_checks_its_arguments():
    pytest.importorskip("stable_baselines3")
    from rov_gym.sb3_vec import PoseiBoTSB3VecEnv

    with pytest.raises(ParameterError, match=r"num_envs must lie in \[1, 1000000\]"):
        PoseiBoTSB3VecEnv(0)
    with pytest.raises(ParameterError, match="full_info must be True or False"):
        PoseiBoTSB3VecEnv(2, full_info="no")
    with pytest.raises(ParameterError, match="substeps"):
        PoseiBoTSB3VecEnv(2, substeps=10**9)


# ================================================================ leaderboard output
@pytest.fixture(scope="module")
def board(tmp_path_factory) -> Path:
    """A leaderboard run of PD on three seeds (md, csv and json): a 'previous run'."""
    from rov_gym.eval.cli import main

    out = tmp_path_factory.mktemp("board") / "board"
    assert main([*PD_ARGS, "--seeds", "0-2", "--out", str(out), "--format", "md,csv,json"]) == 0
    return out


@pytest.fixture
def previous(board, tmp_path) -> Path:
    """A copy of the module's run, to be overwritten (or not) by a test."""
    import shutil

    copy = tmp_path / "board"
    shutil.copytree(board, copy)
    return copy


@pytest.fixture
def no_episodes(monkeypatch):
    """rov-leaderboard's episodes replaced by a failure: the checks must come first."""
    import rov_gym.eval.runner as runner

    def never(*args, **kwargs):
        raise AssertionError("episodes ran before the output check")

    monkeypatch.setattr(runner, "run_leaderboard", never)


@pytest.mark.parametrize("flag", ["--out", "--video"])
def test_leaderboard_onto_a_file_exits_2_before_any_episode(tmp_path, capsys, no_episodes, flag):
    # old: --out (or --video) onto an existing file scored everything, then a traceback
    from rov_gym.eval.cli import main

    (tmp_path / "file").write_text("keep")
    assert main([*PD_ARGS, flag, str(tmp_path / "file")]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert f"{flag} {tmp_path / 'file'}: is a file" in err and "Traceback" not in err
    assert main([*PD_ARGS, flag, str(tmp_path / "file" / "under")]) == EXIT_USAGE
    assert "not writable" in capsys.readouterr().err
    assert (tmp_path / "file").read_text() == "keep"


def _read_only_parent(tmp_path: Path) -> Path:
    """A folder this process cannot write: a chmod 555 folder, or for root (who ignores
    permissions) a read-only file system, if there is one."""
    if os.geteuid() != 0:
        ro = tmp_path / "read-only"
        ro.mkdir()
        ro.chmod(0o555)
        return ro
    for candidate in ("/proc/sys", "/sys"):
        if os.path.isdir(candidate) and not os.access(candidate, os.W_OK):
            return Path(candidate)
    pytest.skip("running as root, which ignores permissions, and no read-only file system")


@pytest.mark.parametrize("flag", ["--out", "--video"])
def test_leaderboard_into_a_read_only_folder_exits_2_before_any_episode(
    tmp_path, capsys, no_episodes, flag
):
    from rov_gym.eval.cli import main

    ro = _read_only_parent(tmp_path)
    try:
        assert main([*PD_ARGS, flag, str(ro / "board")]) == EXIT_USAGE
        err = capsys.readouterr().err
        assert "not writable" in err and "permission denied" in err and "Traceback" not in err
        assert not (ro / "board").exists()
    finally:
        if ro.is_relative_to(tmp_path):
            ro.chmod(0o755)


def test_out_and_video_must_not_nest(tmp_path, capsys, no_episodes):
    # each folder is replaced whole: one inside the other would be deleted or mixed
    from rov_gym.eval.cli import main

    for out, video in (("a", "a"), ("a", "a/videos"), ("b/board", "b")):
        rc = main([*PD_ARGS, "--out", str(tmp_path / out), "--video", str(tmp_path / video)])
        assert rc == EXIT_USAGE and "neither inside the other" in capsys.readouterr().err


def test_a_previous_run_is_refused_and_replaced_whole_with_force(previous, capsys):
    # old: --out over an earlier run mixed them (plots of earlier runs stayed beside a new
    # leaderboard.md)
    from rov_gym.eval.cli import main

    before = tree(previous)
    (previous / "depth_old.png").write_bytes(b"an earlier run's plot")
    assert main([*PD_ARGS, "--seeds", "3", "--out", str(previous)]) == EXIT_USAGE
    assert "holds a previous run; pass --force" in capsys.readouterr().err
    assert tree(previous) == {**before, "depth_old.png": b"an earlier run's plot"}
    assert main([*PD_ARGS, "--seeds", "3", "--out", str(previous), "--format", "md",
                 "--force"]) == 0  # fmt: skip
    assert sorted(tree(previous)) == [MARKER, "index.html", "leaderboard.md"]
    assert "seeds 3 (1 episodes" in (previous / "leaderboard.md").read_text()
    assert temporaries(previous.parent, "board") == []


def test_a_failure_while_writing_leaves_the_previous_run_and_no_temporary(
    previous, capsys, monkeypatch
):
    import rov_gym.eval.report as report
    from rov_gym.eval.cli import main

    before = tree(previous)
    real = report.write_outputs

    def disk_full(board, out_dir, formats, details):
        real(board, out_dir, ("md",), details)  # part of the new run is written, then
        raise OSError(28, "No space left on device", str(Path(out_dir) / "leaderboard.csv"))

    monkeypatch.setattr(report, "write_outputs", disk_full)
    rc = main([*PD_ARGS, "--seeds", "4", "--out", str(previous), "--force"])
    err = capsys.readouterr().err
    assert rc == EXIT_FAILED and "could not write the results (No space left on device" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert tree(previous) == before and temporaries(previous.parent, "board") == []

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "write_outputs", interrupted)
    assert main([*PD_ARGS, "--seeds", "4", "--out", str(previous), "--force"]) == EXIT_INTERRUPTED
    assert "interrupted while writing" in capsys.readouterr().err
    assert tree(previous) == before and temporaries(previous.parent, "board") == []


KILLED_CHILD = """
import os, signal, sys
from pathlib import Path
import rov_gym.eval.report as report
import rov_gym.outputs as outputs
real_write, real_replace = report.write_outputs, os.replace

def write_then_die(board, out_dir, formats, details):
    real_write(board, out_dir, ("md", "csv"), details)  # new md and csv written
    os.kill(os.getpid(), signal.SIGKILL)

def die_between_renames(src, dst, *a, **k):
    if Path(src).name.endswith(f".tmp-{os.getpid()}") and Path(dst).name == "board":
        os.kill(os.getpid(), signal.SIGKILL)  # the previous run moved aside, the new not in
    return real_replace(src, dst, *a, **k)

if MODE == "writing":
    report.write_outputs = write_then_die
else:
    os.replace = die_between_renames
from rov_gym.eval.cli import main
sys.exit(main(ARGS))
"""


@pytest.mark.parametrize("mode", ["writing", "between the renames"])
def test_a_sigkill_while_writing_never_loses_or_mixes_the_previous_run(previous, mode):
    # old: a SIGKILL during the write phase left new md/csv/json beside the previous run's
    # plots and a stray .tmp file that a rerun did not remove
    from rov_gym.eval.cli import main

    before = tree(previous)
    args = [*PD_ARGS, "--seeds", "5", "--out", str(previous), "--force", "--format", "md,csv"]
    code = f"MODE = {mode!r}\nARGS = {args!r}\n" + KILLED_CHILD
    proc = limited_python(code, previous.parent)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    if mode == "writing":
        assert tree(previous) == before  # untouched: the new files are in the temporary
    else:
        assert not previous.exists()  # moved aside as .board.tmp-<pid>.old
    assert temporaries(previous.parent, "board")  # what the killed run left
    # the next start cleans up (and puts the previous run back) before anything else
    assert main([*PD_ARGS, "--seeds", "5", "--out", str(previous)]) == EXIT_USAGE
    assert tree(previous) == before
    assert temporaries(previous.parent, "board") == []


def test_check_output_dir_puts_back_a_run_moved_aside_by_a_killed_command(tmp_path):
    dead = 999_999_999  # no such process
    old = tmp_path / f".board.tmp-{dead}.old"
    old.mkdir()
    write_marker(old, "rov-leaderboard")
    (old / "leaderboard.md").write_text("the previous run")
    (tmp_path / f".board.tmp-{dead}").mkdir()  # the new run, complete or not
    check_output_dir(tmp_path / "board", force=True)
    assert (tmp_path / "board" / "leaderboard.md").read_text() == "the previous run"
    assert temporaries(tmp_path, "board") == []
    # with the folder in place, a leftover .old is only removed
    again = tmp_path / f".board.tmp-{dead}.old"
    again.mkdir()
    write_marker(again, "rov-leaderboard")
    check_output_dir(tmp_path / "board", force=True)
    assert temporaries(tmp_path, "board") == []
    assert (tmp_path / "board" / "leaderboard.md").read_text() == "the previous run"


def test_format_without_out_is_refused(capsys, no_episodes):
    # old: --format csv without --out wrote nothing, silently
    from rov_gym.eval.cli import main

    assert main([*PD_ARGS, "--format", "csv"]) == EXIT_USAGE
    assert "give --out DIR too" in capsys.readouterr().err


def test_workers_are_bounded(capsys, no_episodes):
    from rov_gym.cli_args import max_local_workers
    from rov_gym.eval.cli import main

    for value in ("0", str(max_local_workers() + 1), "2.5", "true"):
        assert main([*PD_ARGS, "--workers", value]) == EXIT_USAGE
        assert f"--workers must be an integer in [1, {max_local_workers()}]" in (
            capsys.readouterr().err
        )


def test_one_seed_syntax(monkeypatch, capsys):
    # old: --seeds 7 meant seeds 0-6 while "7," meant seed 7
    import rov_gym.eval.runner as runner
    from rov_gym.eval.cli import main

    asked = []

    def record(agents, scenarios, seeds, **kwargs):
        asked.append(list(seeds))
        raise KeyboardInterrupt  # no episode needed

    monkeypatch.setattr(runner, "run_leaderboard", record)
    assert main([*PD_ARGS, "--seeds", "7"]) == EXIT_INTERRUPTED
    assert main([*PD_ARGS, "--episodes", "7"]) == EXIT_INTERRUPTED
    assert asked == [[7], list(range(7))]
    assert parse_seeds("7") == [7] and parse_seeds("0-2,9") == [0, 1, 2, 9]
    assert main([*PD_ARGS, "--seeds", "7,"]) == EXIT_USAGE


def test_csv_headers_carry_units_and_saturation_is_a_fraction(board):
    # old: the CSV's saturation is a fraction while the md shows percent, and the CSV
    # headers carried no units
    import csv

    from rov_gym.eval.report import fmt_ci

    head = next(csv.reader((board / "leaderboard.csv").open()))
    for column in ("mse_z [m^2]", "mse_pitch [deg^2]", "rms_t3 [N]", "max_abs_ez [m]",
                   "saturation [fraction]", "saturation_ci95_lo [fraction]", "step_us [us]"):  # fmt: skip
        assert column in head
    assert "saturated" in (board / "leaderboard.md").read_text()
    assert fmt_ci(0.25, (0.1, 0.4), percent=True) == "25 [10, 40] %"


def test_intervals_respect_the_support_of_the_quantity(board):
    # old: 95 % intervals of quantities that cannot be negative had negative lower bounds
    from rov_gym.metrics import METRICS
    from rov_gym.stats import bootstrap_mean_ci

    mean, (lo, hi) = bootstrap_mean_ci([0.0, 0.0, 0.0, 0.0, 10.0])  # a t interval: < 0
    assert mean == 2.0 and 0.0 <= lo <= mean <= hi <= 10.0
    doc = json.loads((board / "leaderboard.json").read_text())
    for row in doc["rows"]:
        for m in METRICS:
            ci = row[f"{m}_ci95"]
            values = [e[m] for e in row["per_episode"]]
            if ci is not None and min(values) >= 0.0:
                assert ci[0] >= 0.0, (m, ci)
            if ci is not None:
                assert min(values) - 1e-12 <= ci[0] <= ci[1] <= max(values) + 1e-12, (m, ci)


def test_the_json_records_provenance_and_every_episode(board):
    # old: the JSON recorded no commit, timestamp or per-episode values
    import time

    doc = json.loads((board / "leaderboard.json").read_text())
    run = doc["run"]
    assert run["rov_gym"] == rov_gym.__version__
    assert run["command"][0] == "rov-leaderboard" and "--seeds" in run["command"]
    time.strptime(run["created"], "%Y-%m-%dT%H:%M:%S%z")
    root = Path(rov_gym.__file__).resolve().parent.parent
    if (root / ".git").exists():
        assert re.fullmatch(r"[0-9a-f]{40}(\+modified)?", run["commit"]), run["commit"]
    [row] = doc["rows"]
    assert [e["seed"] for e in row["per_episode"]] == [0, 1, 2]
    assert row["mse_z"] == pytest.approx(np.mean([e["mse_z"] for e in row["per_episode"]]))


def test_a_user_agent_called_best_is_labelled_with_its_run(tmp_path):
    # old: a user agent showed up as `best`
    from rov_gym.eval.specs import resolve_agents

    for name in ("best", "final"):
        (tmp_path / "my-sac" / name).mkdir(parents=True)
        (tmp_path / "my-sac" / name / "metadata.json").write_text("{}")
    specs = resolve_agents([str(tmp_path / "my-sac" / "best"), str(tmp_path / "my-sac" / "final")])
    assert [s.name for s in specs] == ["my-sac/best", "my-sac/final"]


def test_an_sb3_zip_offered_as_an_agent_says_how_to_convert_it(tmp_path, capsys):
    # old: "unknown agent" without saying why
    from rov_gym.eval.cli import main

    (tmp_path / "model.zip").write_bytes(b"PK\x03\x04")
    assert main(["--agents", str(tmp_path / "model.zip"), "--no-progress"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "pickled" in err and "python -m rov_gym.train.export_sb3" in err
    assert "unknown agent" not in err


# ======================================================================= rov-reproduce
@pytest.fixture
def quick_reproduce(monkeypatch):
    """rov-reproduce with two gains per sweep (the protocol itself is unchanged)."""
    import rov_gym.baselines.reproduce as reproduce

    monkeypatch.setattr(reproduce, "PD_SWEEP", (20.9, 30.0))
    monkeypatch.setattr(reproduce, "MPC_PD_SWEEP", (1e4, 3e4))
    return reproduce


def test_reproduce_writes_nothing_without_out(tmp_path, monkeypatch, capsys, quick_reproduce):
    # old: rov-reproduce wrote into ./docs/figures relative to the current folder
    pytest.importorskip("qpsolvers")
    monkeypatch.chdir(tmp_path)
    assert quick_reproduce.main(["--episodes", "1", "--tune-seeds", "1", "--no-plots"]) == 0
    assert "no --out, no files written" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []


def test_reproduce_checks_out_before_work_and_replaces_it_whole(tmp_path, capsys, monkeypatch,
                                                                quick_reproduce):  # fmt: skip
    pytest.importorskip("qpsolvers")
    out = tmp_path / "repro"
    args = ["--episodes", "1", "--tune-seeds", "1", "--no-plots", "--out", str(out)]
    assert quick_reproduce.main(args) == 0
    assert sorted(tree(out)) == [MARKER, "reproduce.json"]
    doc = json.loads((out / "reproduce.json").read_text())
    assert doc["evaluation_seeds"] == [0] and doc["tuning_seeds"] == [1000]

    def never(*a, **k):
        raise AssertionError("the protocol ran before the output check")

    monkeypatch.setattr(quick_reproduce, "paper_protocol", never)
    before = tree(out)
    assert quick_reproduce.main(args) == EXIT_USAGE
    assert "holds a previous run; pass --force" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert quick_reproduce.main([*args[:-1], str(tmp_path / "file")]) == EXIT_USAGE
    assert "is a file" in capsys.readouterr().err
    assert tree(out) == before


# ============================================================================ training
needs_rl = pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None, reason="needs rov-gym[rl]"
)

TINY = ["--algo", "ppo", "--timesteps", "64", "--eval-freq", "32", "--eval-episodes", "1",
        "--no-progress", "--no-tensorboard", "--no-plot", "--hyperparams", "n_envs=1",
        "n_steps=32", "batch_size=32", "n_epochs=1", "policy_kwargs={net_arch: [8]}",
        "--env-kwargs", '{"episode_duration": 2.0}']  # fmt: skip


@pytest.fixture
def no_training(monkeypatch):
    import rov_gym.train.training as training

    def never(*args, **kwargs):
        raise AssertionError("training started")

    monkeypatch.setattr(training, "run", never)
    monkeypatch.setattr(training, "_run_one", never)


def train_main(argv, capsys) -> tuple[int, str]:
    from rov_gym.train import cli

    try:
        code = cli.main(argv)
    except SystemExit as e:  # argparse's own errors: status 2 and the usage line
        code = e.code
    return code, capsys.readouterr().err


@needs_rl
def test_rov_train_refuses_to_overwrite_a_previous_run(tmp_path, capsys, no_training):
    # old: rov-train --out DIR on an existing run overwrote it silently
    out = tmp_path / "run"
    (out / "best").mkdir(parents=True)
    write_marker(out, "rov-train")
    (out / "best" / "model.safetensors").write_bytes(b"the previous agent")
    before = tree(out)
    code, err = train_main([*TINY, "--out", str(out)], capsys)
    assert code == EXIT_USAGE and "holds a previous run; pass --force" in err and "--resume" in err
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("not a run")
    code, err = train_main([*TINY, "--out", str(other), "--force"], capsys)
    assert code == EXIT_USAGE and "not written by rov-gym" in err  # --force deletes no one's files
    assert tree(out) == before and (other / "notes.txt").exists()


@needs_rl
def test_force_on_a_family_leaves_nothing_of_the_previous_run(tmp_path, capsys, monkeypatch):
    # a family with more seeds (or a single run's best/) must not stay beside the new runs
    import rov_gym.train.training as training

    family = tmp_path / "family"
    for k in range(4):
        (family / f"seed_{k}" / "best").mkdir(parents=True)
    (family / "best").mkdir()
    write_marker(family, "rov-train", {"family": [0, 1, 2, 3]})
    trained = []

    def fake_run_one(config, force):
        trained.append(config.seed)
        (config.out / "best").mkdir(parents=True)
        return {"seed": config.seed}

    monkeypatch.setattr(training, "_run_one", fake_run_one)
    code, err = train_main([*TINY, "--seeds", "0-1", "--out", str(family), "--force"], capsys)
    assert code == 0, err
    assert trained == [0, 1]
    assert sorted(p.name for p in family.iterdir()) == [MARKER, "seed_0", "seed_1"]
    assert json.loads((family / MARKER).read_text())["family"] == [0, 1]


@needs_rl
@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--hyperparams", "gamma=2"], "gamma must be a number in (0.0, 1.0], got 2"),
        (["--hyperparams", "gamma=true"], "gamma must be a number"),
        (["--hyperparams", "learning_rate=.inf"], "learning_rate must be finite"),
        (["--hyperparams", "learning_rate=lin_inf"], "positive finite number"),
        (["--hyperparams", "ent_coef=.nan"], "ent_coef must be finite"),
        (["--hyperparams", "n_envs=4097"], "n_envs must be an integer in [1, 4096]"),
        (["--device", "banana"], "--device 'banana' is not a device here"),
        (["--seed", "-1"], "--seed '-1': seeds must lie in"),
        (["--seed", str(2**40)], "seed must lie in [0, 4294967295]"),
        (["--eval-episodes", "101"], "--eval-episodes: must be an integer in [1, 100]"),
        (["--threads", "0"], "--threads: must be an integer in [1, 1024]"),
        (["--checkpoint-freq", "0"], "--checkpoint-freq: must be a positive integer in [1, 1e12]"),
        (["--eval-freq", "1e3"], "--eval-freq: must be a positive integer in [1, 1e12]"),
        (["--seeds", "0-1", "--workers", "100000"], "--workers must be an integer in [1, "),
        (["--env-kwargs", '{"episode_duration": "60"}'], "episode_duration must be a number"),
    ],
)  # fmt: skip
def test_bad_training_input_exits_2_before_anything_is_written(argv, needle, tmp_path, capsys,
                                                               no_training):  # fmt: skip
    # old: gamma=2 crashed mid-training with a NaN error leaving files behind; --device
    # banana and --seed -1 gave tracebacks
    out = tmp_path / "run"
    code, err = train_main([*TINY, *argv, "--out", str(out)], capsys)
    assert code == EXIT_USAGE and needle in err, err
    assert "Traceback" not in err and not out.exists()


@needs_rl
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_validated_hyperparameters_validate_again_unchanged(algo):
    # --resume validates the hyperparameters a run saved: the normalized env_wrapper specs
    # ({"name", "kwargs"}) of the shipped PPO settings were refused, so no such run resumed
    from rov_gym.train import hyperparams as hpmod

    hp = hpmod.validate(algo, hpmod.load_defaults(algo, ENV_ID))
    saved = json.loads(json.dumps(hp))  # as config.json and state.json hold them
    assert hpmod.validate(algo, saved) == saved


@needs_rl
def test_cuda_on_a_machine_without_cuda_is_refused(tmp_path, capsys, no_training):
    # old: --device cuda on a CPU machine ran on the CPU and recorded "device": "cuda"
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA device")
    code, err = train_main([*TINY, "--device", "cuda", "--out", str(tmp_path / "run")], capsys)
    assert code == EXIT_USAGE and "this machine has no CUDA device" in err


TRAIN_CASES = {
    "n_envs=100000": (["--hyperparams", "n_envs=100000"], "n_envs must be an integer in [1, 4096]"),
    "buffer_size=10**10": (
        ["--algo", "sac", "--hyperparams", f"buffer_size={10**10}"], "buffer_size must be an integer in [1, 1e9]"
    ),
    "buffer_size=10**9": (
        ["--algo", "sac", "--hyperparams", f"buffer_size={10**9}"], "buffer_size = 1000000000 needs about"
    ),
    "batch_size=10**9": (
        ["--algo", "td3", "--hyperparams", f"batch_size={10**9}"], "batch_size = 1000000000 needs about"
    ),
    "n_steps=10**7 x 64 envs": (
        ["--hyperparams", f"n_steps={10**7}", "n_envs=64"], "n_steps = 10000000 needs about"
    ),
    "--eval-episodes 10**9": (["--eval-episodes", str(10**9)], "must be an integer in [1, 100]"),
    "--timesteps 10**13": (["--timesteps", str(10**13)], "must be a positive integer in [1, 1e12]"),
    "PoseiBoTSB3VecEnv(10**9)": ("sb3", "num_envs must lie in [1, 1000000]"),
    "PoseiBoTSB3VecEnv(10**6) under 2 GiB": ("sb3", "num_envs = 1000000 needs about"),
}  # fmt: skip

TRAIN_CHILD = """
import contextlib, io, json, sys
import rov_gym.train.training as training
from rov_gym.errors import ParameterError
from rov_gym.train import cli

def never(*a, **k):
    raise RuntimeError("training started")

training.run = training._run_one = never

def attempt(name, argv):
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            if argv == "sb3":
                from rov_gym.sb3_vec import PoseiBoTSB3VecEnv
                PoseiBoTSB3VecEnv(10**9 if "10**9" in name else 10**6)
                return ["accepted", None, ""]
            return ["exit", cli.main(argv), err.getvalue()]
    except SystemExit as e:
        return ["exit", e.code, err.getvalue()]
    except ParameterError as e:
        return ["ParameterError", 2, str(e)]
    except BaseException as e:
        return [type(e).__name__, None, str(e)[:500]]

print(json.dumps({name: attempt(name, argv) for name, argv in CASES.items()}))
"""


@pytest.fixture(scope="module")
def train_child(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("train-child")
    cases = {}
    for name, (extra, _) in TRAIN_CASES.items():
        if extra == "sb3":
            cases[name] = "sb3"
            continue
        argv = [*TINY, *extra, "--out", str(folder / "run")]
        if "--algo" in extra:  # the algorithm named by the case, its own hyperparameters
            argv = ["--algo", extra[1], *TINY[2:11], *extra[2:], "--out", str(folder / "run")]
        cases[name] = argv
    return child_json(limited_python(f"CASES = {cases!r}\n" + TRAIN_CHILD, folder))


@needs_rl
@pytest.mark.parametrize("case", list(TRAIN_CASES))
def test_memory_heavy_training_values_exit_2_with_their_range(train_child, case):
    # old: n_envs=100000 hung; a replay buffer larger than the machine was allocated
    kind, code, message = train_child[case]
    needle = TRAIN_CASES[case][1]
    assert kind in ("exit", "ParameterError") and code == EXIT_USAGE, (kind, message)
    assert needle in message and "Traceback" not in message
    if "needs about" in needle:
        assert re.search(r"must lie in \[1, \d+\] or so", message), message


def _tiny_model(tmp_path: Path):
    from stable_baselines3 import PPO

    env = gym.make(ENV_ID, episode_duration=2.0)
    return PPO("MlpPolicy", env, n_steps=32, batch_size=32, seed=0, device="cpu",
               policy_kwargs={"net_arch": [8]})  # fmt: skip


class _Payload:
    """A pickle that would create a file when unpickled (weights_only=False)."""

    def __init__(self, flag: Path) -> None:
        self.flag = flag

    def __reduce__(self):
        return (open, (str(self.flag), "w"))


@needs_rl
def test_a_malicious_optimizers_file_is_refused_in_one_line(tmp_path, capsys, no_training):
    # old: refused with an UnpicklingError traceback; torch's hint to re-run with
    # weights_only=False was passed on
    import torch

    from rov_gym.train.training import TrainConfig, save_checkpoint

    run_dir = tmp_path / "run"
    config = TrainConfig(algo="ppo", env_id=ENV_ID, seed=0, timesteps=64, out=run_dir,
                         env_kwargs={"episode_duration": 2.0},
                         hyperparams={"n_envs": 1, "n_steps": 32, "batch_size": 32})  # fmt: skip
    ckpt = save_checkpoint(run_dir / "checkpoints" / "step_32", config, _tiny_model(tmp_path),
                           None, 1.0)  # fmt: skip
    write_marker(run_dir, "rov-train")
    flag = tmp_path / "code-ran"
    torch.save({"policy": _Payload(flag)}, ckpt / "optimizers.pt")
    code, err = train_main(["--resume", str(run_dir), "--timesteps", "96", "--no-progress"], capsys)
    assert code == EXIT_USAGE and "optimizers.pt is not a file rov-train wrote" in err
    assert "nothing in it ran" in err and "weights_only=False" not in err
    assert "Traceback" not in err and not flag.exists()


@needs_rl
def test_a_malicious_model_pt_in_an_agent_dir_is_refused_without_the_unsafe_hint(tmp_path):
    import torch

    from rov_gym.train.agent_io import AgentFormatError, load_agent, save_agent

    agent = save_agent(tmp_path / "agent", algo="ppo", model=_tiny_model(tmp_path),
                       vec_normalize=None, env_id=ENV_ID, env_kwargs={}, hyperparameters={},
                       seed=0, timesteps=0)  # fmt: skip
    (agent / "model.safetensors").unlink()
    flag = tmp_path / "code-ran"
    torch.save({"w": _Payload(flag)}, agent / "model.pt")
    with pytest.raises(AgentFormatError) as info:
        load_agent(agent)
    assert "refused without running anything" in str(info.value)
    assert "weights_only=False" not in str(info.value) and not flag.exists()


@needs_rl
@pytest.mark.slow
def test_resume_adds_no_duplicate_evaluation_and_records_the_device_used(tmp_path, capsys):
    # old: each --resume added a duplicate evaluation; --device cuda recorded "cuda"
    out = tmp_path / "run"
    code, err = train_main([*TINY, "--checkpoint-freq", "32", "--out", str(out)], capsys)
    assert code == 0, err
    for total in ("96", "128"):
        code, err = train_main(["--resume", str(out), "--timesteps", total, "--no-progress",
                                "--no-tensorboard", "--no-plot"], capsys)  # fmt: skip
        assert code == 0, err
    steps = [r["timesteps"] for r in json.loads((out / "evaluations.json").read_text())]
    assert steps == [32, 64, 96, 128]
    meta = json.loads((out / "final" / "metadata.json").read_text())
    assert meta["training"]["device"] == "cpu"


# ====================================================== agents trained elsewhere (SB3)
@needs_rl
def test_an_sb3_model_with_vecnormalize_reaches_the_leaderboard_through_export(tmp_path,
                                                                               capsys):  # fmt: skip
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from rov_gym.eval.cli import main as leaderboard
    from rov_gym.train.agent_io import load_agent
    from rov_gym.train.export_sb3 import main as export

    kwargs = {"episode_duration": 2.0}
    venv = VecNormalize(DummyVecEnv([lambda: gym.make(ENV_ID, **kwargs)]), gamma=0.99)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs={"net_arch": [8]})  # fmt: skip
    model.learn(64)
    model.save(tmp_path / "mine.zip")
    venv.save(tmp_path / "vecnormalize.pkl")
    out = tmp_path / "agents" / "mine"
    argv = [str(tmp_path / "mine.zip"), str(out), "--vecnormalize",
            str(tmp_path / "vecnormalize.pkl"), "--env-kwargs", json.dumps(kwargs)]  # fmt: skip
    assert export(argv) == 0
    agent = load_agent(out)
    assert agent.normalization["norm_obs"] is True and agent.metadata["algo"] == "ppo"
    assert agent.metadata["env_kwargs"] == kwargs
    env = gym.make(ENV_ID, **kwargs)
    obs, _ = env.reset(seed=3)
    for _ in range(5):  # the saved normalization is applied as VecNormalize applies it
        expected = model.predict(venv.normalize_obs(obs), deterministic=True)[0]
        np.testing.assert_array_equal(agent.predict(obs)[0], expected.astype(np.float32))
        obs, *_ = env.step(expected)
    # OUT follows the output-folder rules: refused, then replaced whole with --force
    (out / "stale.txt").write_text("from an earlier export")
    assert export(argv) == EXIT_USAGE
    assert "OUT" in capsys.readouterr().err and (out / "stale.txt").exists()
    assert export([*argv, "--force"]) == 0
    assert not (out / "stale.txt").exists() and temporaries(out.parent, "mine") == []
    capsys.readouterr()
    rc = leaderboard(
        ["--agents", str(out), "--scenarios", "paper", "--seeds", "0", "--no-progress"]
    )
    assert rc == 0 and "| mine " in capsys.readouterr().out


@needs_rl
def test_export_refuses_bad_input_before_writing(tmp_path, capsys):
    from stable_baselines3 import SAC

    from rov_gym.train.agent_io import load_agent
    from rov_gym.train.export_sb3 import main as export

    model = SAC("MlpPolicy", gym.make(ENV_ID, episode_duration=2.0), buffer_size=100, seed=0,
                device="cpu", policy_kwargs={"net_arch": [8]})  # fmt: skip
    model.save(tmp_path / "sac.zip")
    zip_ = str(tmp_path / "sac.zip")
    for argv, needle in (
        ([str(tmp_path / "none.zip"), "out"], "no such file"),
        ([zip_, "out", "--env-kwargs", '{"substeps": 1e9}'], "substeps must be an integer"),
        ([zip_, "out", "--env-kwargs", "[1]"], "--env-kwargs must be a JSON object"),
        ([zip_, "out", "--env-kwargs", '{"preview_steps": 3}'], "the model observes shape (33,)"),
        ([zip_, "out", "--vecnormalize", str(tmp_path / "none.pkl")], "no such file"),
        ([zip_, "out", "--algo", "ppo"], "cannot be loaded as a PPO model"),
    ):
        assert export([*argv[:1], str(tmp_path / argv[1]), *argv[2:]]) == EXIT_USAGE
        assert needle in capsys.readouterr().err
        assert not (tmp_path / "out").exists()
    assert export([zip_, str(tmp_path / "out")]) == 0  # the algorithm found from the file
    assert load_agent(tmp_path / "out").metadata["algo"] == "sac"
