"""Property-based fuzzing of every public entry point (hypothesis).

Each drawn input must end one of two ways: a one-line refusal by one of rov-gym's own
``ValueError`` subclasses (``ParameterError``, ``AgentFormatError``, ``UsageError``, ...,
or exit status 2 with one line on stderr for a command line), or a run whose
observations, rewards, infos and actions are all finite. Anything else (a traceback, a
bare numpy or Python exception, a NaN or inf accepted) fails.

The entry points: the env's keyword arguments and ``reset``/``step``
(:func:`test_env_kwargs`), the batched env (:func:`test_vector_env`), the wrappers'
specs (:func:`test_wrapper_specs`), agent folders corrupted byte- and JSON-wise
(:func:`test_agent_folders`) and the arguments of every command line, ``rov-leaderboard``,
``rov-train``, ``rov-sweep``, ``rov-sysid`` and ``rov-reproduce``, with their work stubbed
out (:func:`test_cli_arguments`). The default run draws a few dozen inputs per entry point;
``python -m pytest -m slow tests/test_fuzz.py`` draws :data:`SLOW_BUDGET` (more than
20,000 in all) and :func:`test_the_slow_budget_was_drawn` checks the count.

Nothing is written outside the temporary folders the tests name: the commands run with
the working directory in a temporary folder, their output paths are drawn inside it,
and :func:`test_nothing_was_written_outside_the_temporary_folders` compares the
repository's files and the system temporary folder's entries before and after.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections import Counter
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rov_gym  # noqa: F401
from rov_gym.env import PoseiBoTDepthEnv

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "eval" / "agents" / "ppo" / "seed_0"
#: Inputs drawn per entry point in the default run and under ``-m slow``.
FAST_BUDGET = {
    "env": 40,
    "vector": 10,
    "wrappers": 30,
    "agents": 8,
    "leaderboard": 8,
    "train": 6,
    "reproduce": 4,
    "sysid": 4,
    "sweep": 4,
}
SLOW_BUDGET = {
    "env": 12_000,
    "vector": 1_000,
    "wrappers": 4_000,
    "agents": 600,
    "leaderboard": 1_500,
    "train": 1_500,
    "reproduce": 300,
    "sysid": 500,
    "sweep": 500,
}
#: Inputs drawn so far, per entry point (what the last slow test checks).
DRAWN: Counter = Counter()
BUDGETS = [
    pytest.param(FAST_BUDGET, id="fast"),
    pytest.param(SLOW_BUDGET, id="slow", marks=pytest.mark.slow),
]


def _settings(n: int):
    return settings(max_examples=n, deadline=None, database=None, derandomize=True,
                    suppress_health_check=list(HealthCheck))  # fmt: skip


def _own_refusal(e: BaseException) -> None:
    """``e`` must be one of rov-gym's ValueError subclasses, with a one-line message."""
    assert isinstance(e, ValueError), f"{type(e).__name__}: {e}"
    assert type(e).__module__.startswith("rov_gym"), f"not rov-gym's own error: {type(e)}: {e}"
    message = str(e)
    assert message and "\n" not in message, repr(message)


def _finite_info(info: dict) -> None:
    for key, value in info.items():
        arr = np.asarray(value)
        if arr.dtype.kind in "fc":
            assert np.all(np.isfinite(arr)), (key, value)


# ------------------------------------------------------------------------- values
#: Numbers every parameter is tried with: edges, specials, wrong types.
WILD = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(2**70), 2**70),
    st.sampled_from([0, -1, 1, 0.5, 1e-320, 1e-12, 1e6, 1e308, -1e308, 2**63, True, False]),
    st.text(max_size=4),
    st.none(),
    st.lists(st.floats(-10, 10), max_size=3),
    st.just({}),
    st.complex_numbers(max_magnitude=10),
)


def mostly(good, bad, odds: int = 8):
    """``good`` ``odds`` times in ``odds + 1``, else ``bad`` (``one_of`` would give each half)."""
    return st.integers(0, odds).flatmap(lambda i: bad if i == 0 else good)


def near(low: float, high: float):
    """Mostly values in ``[low, high]``, so that many configurations are accepted and run."""
    return mostly(st.floats(low, high), WILD)


def near_int(low: int, high: int):
    return mostly(st.integers(low, high), WILD)


def vectors(n: int, low: float, high: float):
    return mostly(st.lists(st.floats(low, high), min_size=n, max_size=n),
                  st.one_of(st.lists(WILD, max_size=n + 1), WILD))  # fmt: skip


FACTOR_KEYS = ["added_mass", "damping", "buoyancy", "center_of_buoyancy", "thrust_gain"]
VEHICLE = {
    "mass": near(1.0, 500.0),
    "buoyancy": near(0.0, 2000.0),
    "thrust_limit": near(1.0, 1000.0),
    "thruster_time_constant": near(0.0, 2.0),
    "thrust_gain": near(0.1, 10.0),
    "gravity": near(1.0, 20.0),
    "added_mass": vectors(6, -100.0, 0.0),
    "linear_damping": vectors(6, 0.0, 1e8),
    "quadratic_damping": vectors(6, 0.0, 1e8),
    "center_of_buoyancy": vectors(3, -0.1, 0.1),
}
SENSOR = {
    "depth_noise_std": near(0.0, 0.5),
    "depth_bias": near(-0.5, 0.5),
    "max_depth": near(1.0, 50.0),
    "dropout_rate": near(0.0, 1.0),
    "corrupt_rate": near(0.0, 1.0),
    "pitch_bias": near(-0.1, 0.1),
    "attitude_compensation": mostly(st.booleans(), WILD),
}
TRAJECTORY = {
    "start_depth": near(0.0, 6.0),
    "end_depth": near(0.0, 6.0),
    "start_time": near(0.0, 20.0),
    "duration": near(0.1, 60.0),
    "blend_time": near(0.0, 30.0),
}


def sub_mapping(fields: dict):
    return mostly(st.one_of(st.none(), st.fixed_dictionaries({}, optional=fields)), WILD)


ENV_KWARGS = {
    "vehicle": sub_mapping(VEHICLE),
    "sensor": sub_mapping(SENSOR),
    "trajectory": sub_mapping(TRAJECTORY),
    "episode_duration": near(0.1, 120.0),
    "control_period": near(0.01, 1.0),
    "substeps": near_int(1, 20),
    "action_mode": mostly(st.sampled_from(["vertical", "all"]), WILD),
    "preview_steps": near_int(0, 50),
    "depth_weight": near(0.0, 1e6),
    "pitch_weight": near(0.0, 1e6),
    "thrust_weight": near(0.0, 1e6),
    "initial_depth_spread": near(0.0, 1.0),
    "initial_angle_spread": near(0.0, 30.0),
    "pool_depth": near(0.5, 50.0),
    "current": sub_mapping(
        {
            "velocity": vectors(3, -1.0, 1.0),
            "gauss_markov_std": near(0.0, 1.0),
            "gauss_markov_time": near(0.1, 100.0),
        }
    ),  # fmt: skip
    "mismatch": sub_mapping({k: near(0.1, 10.0) for k in FACTOR_KEYS}),
    "randomize": sub_mapping({k: near(0.0, 0.99) for k in FACTOR_KEYS}),
    "actuation_delay": mostly(st.sampled_from([0.0, 0.1, 0.2, 0.5]), WILD),
    "random_dive": sub_mapping(
        {
            k: vectors(2, 0.0, 5.0)
            for k in ["start_depth", "end_depth", "start_time", "duration", "blend_fraction"]
        }
    ),  # fmt: skip
}
#: Keys that are always refused: a misspelt kwarg, the density that was never used.
WRONG_KEYS = {"bogus_kwarg": WILD, "vehicle": st.fixed_dictionaries({"rho": near(900.0, 1100.0)})}
env_kwargs = mostly(
    st.fixed_dictionaries({}, optional=ENV_KWARGS),
    st.fixed_dictionaries({}, optional={**ENV_KWARGS, **WRONG_KEYS}),
    odds=9,
)
seeds = st.one_of(st.none(), st.integers(0, 2**63 - 1), WILD)
actions = st.one_of(
    st.lists(st.floats(-2, 2), min_size=2, max_size=2),
    st.lists(st.floats(-2, 2), min_size=4, max_size=4),
    st.lists(WILD, max_size=5),
    WILD,
)


def _episode(env, seed, acts) -> None:
    """Reset with ``seed`` and step ``acts``; refusals are checked, accepted runs finite."""
    try:
        obs, info = env.reset(seed=seed)
    except Exception as e:  # noqa: BLE001  (the test is what it raised)
        _own_refusal(e)
        return
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    _finite_info(info)
    for a in acts:
        try:
            obs, reward, terminated, truncated, info = env.step(a)
        except Exception as e:  # noqa: BLE001
            _own_refusal(e)
            continue
        assert np.all(np.isfinite(obs)) and np.isfinite(reward), (obs, reward)
        _finite_info(info)
        if terminated or truncated:
            break


# ----------------------------------------------------------------------- the env
@pytest.mark.parametrize("budget", BUDGETS)
def test_env_kwargs(budget):
    @_settings(budget["env"])
    @given(kwargs=env_kwargs, seed=seeds, acts=st.lists(actions, max_size=4))
    def run(kwargs, seed, acts):
        DRAWN["env"] += 1
        try:
            env = PoseiBoTDepthEnv(**kwargs)
        except Exception as e:  # noqa: BLE001
            _own_refusal(e)
            return
        _episode(env, seed, acts)

    run()


@pytest.mark.parametrize("budget", BUDGETS)
def test_vector_env(budget):
    from rov_gym.vector import PoseiBoTDepthVectorEnv

    @_settings(budget["vector"])
    @given(
        n=near_int(1, 4),
        kwargs=env_kwargs,
        mode=st.one_of(st.sampled_from(["next_step", "same_step", "disabled"]), WILD),
        seed=st.one_of(seeds, st.lists(seeds, max_size=4)),
        options=st.one_of(st.none(), WILD, st.fixed_dictionaries(
            {}, optional={"reset_mask": st.one_of(WILD, st.lists(st.booleans(), max_size=4))})),
        steps=st.integers(0, 3),
        scale=st.one_of(st.floats(-2, 2), WILD),
    )  # fmt: skip
    def run(n, kwargs, mode, seed, options, steps, scale):
        DRAWN["vector"] += 1
        try:
            envs = PoseiBoTDepthVectorEnv(n, autoreset_mode=mode, **kwargs)
        except Exception as e:  # noqa: BLE001
            _own_refusal(e)
            return
        try:
            obs, info = envs.reset(seed=seed, options=options)
        except Exception as e:  # noqa: BLE001
            _own_refusal(e)
            obs, info = envs.reset(seed=0)
        assert np.all(np.isfinite(obs))
        _finite_info({k: v for k, v in info.items() if not k.startswith(("_", "final"))})
        for _ in range(steps):
            try:
                a = np.full(envs.action_space.shape, scale)
                obs, reward, *_ = envs.step(a)
            except Exception as e:  # noqa: BLE001
                _own_refusal(e)
                break
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))

    run()


# ----------------------------------------------------------------------- wrappers
WRAPPER_KWARGS = {
    "TrimAction": {"scale": near(0.1, 100.0), "trim": vectors(2, -5.0, 5.0),
                   "limit": near(1.0, 200.0), "pitch_scale": near(0.1, 10.0)},
    "RelativeObservation": {"n_act": st.one_of(st.sampled_from([2, 4]), WILD)},
    "DiscountedTermination": {"gamma": near(0.5, 0.999), "depth_weight": near(0.0, 1e6),
                              "n_steps": near_int(1, 1000)},
    "RewardScale": {"scale": near(1e-3, 1e3)},
    "ActionRate": {"weight": near(0.0, 1.0), "n_act": st.one_of(st.sampled_from([2, 4]), WILD),
                   "limit": near(1.0, 200.0)},
}  # fmt: skip
spec = st.one_of(
    *[
        st.fixed_dictionaries(
            {"name": st.just(name)},
            optional={"kwargs": st.one_of(st.fixed_dictionaries({}, optional=kw), WILD)},
        )
        for name, kw in WRAPPER_KWARGS.items()
    ],
    st.dictionaries(st.sampled_from(["name", "kwargs", "x"]), WILD, max_size=3),
    WILD,
)


@pytest.mark.parametrize("budget", BUDGETS)
def test_wrapper_specs(budget):
    from rov_gym.wrappers import Wrapped

    envs = {mode: gym.make("PoseiBoT-Depth-v0", action_mode=mode, episode_duration=5.0)
            for mode in ("vertical", "all")}  # fmt: skip

    @_settings(budget["wrappers"])
    @given(mode=st.sampled_from(sorted(envs)), specs=st.one_of(st.lists(spec, max_size=4), WILD),
           acts=st.lists(actions, max_size=4), seed=st.integers(0, 1000))  # fmt: skip
    def run(mode, specs, acts, seed):
        DRAWN["wrappers"] += 1
        try:
            env = Wrapped(envs[mode], specs)
        except Exception as e:  # noqa: BLE001
            _own_refusal(e)
            return
        obs, _ = env.reset(seed=seed)
        assert np.all(np.isfinite(obs))
        for a in acts:
            try:
                obs, reward, terminated, truncated, info = env.step(a)
            except Exception as e:  # noqa: BLE001
                _own_refusal(e)
                continue
            assert np.all(np.isfinite(obs)) and np.isfinite(reward), (specs, obs, reward)
            if terminated or truncated:
                break

    run()


# ------------------------------------------------------------------- agent folders
AGENT_FILES = ["metadata.json", "normalization.json", "wrappers.json", "model.safetensors"]


def _json_paths(value, prefix=()):
    """Every path into a JSON value (dict keys and list indices), the value's own first."""
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _json_paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value[:8]):
            yield from _json_paths(v, (*prefix, i))


def _set(doc, path, value):
    if not path:
        return value
    target = doc
    for k in path[:-1]:
        target = target[k]
    if value is _DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return doc


_DELETE = object()
JSON_VALUES = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.integers(-(10**20), 10**20),
    st.sampled_from([0, -1, 1e-320, 1e308, -1e308, 4096, 10**9, "", "ReLU", "os.system",
                     "CartPole-v1", [], {}, [[[]]], None, True, False, _DELETE]),
    st.text(max_size=5),
    st.lists(st.integers(-5, 5000), max_size=14),
)  # fmt: skip


@st.composite
def damage(draw):
    name = draw(st.sampled_from(AGENT_FILES))
    kind = draw(st.sampled_from(["json", "json", "json", "bytes", "truncate", "sparse",
                                 "delete", "symlink", "nesting", "number"]))  # fmt: skip
    return name, kind, draw(st.integers(0, 10**6)), draw(JSON_VALUES)


def _apply(folder: Path, name: str, kind: str, where: int, value) -> None:
    path = folder / name
    if path.stat().st_size > 1 << 24:  # made sparse by an earlier damage: leave it so
        return
    data = path.read_bytes()
    if kind in ("json", "number") and name.endswith(".json"):
        try:  # an earlier damage may have broken the JSON already: leave it so
            doc = json.loads(data)
        except ValueError:
            return
    if kind == "json" and name.endswith(".json"):
        paths = list(_json_paths(doc))
        doc = _set(doc, paths[where % len(paths)], value if (where % len(paths)) else (
            value if value is not _DELETE else None))  # fmt: skip
        path.write_text(json.dumps(doc))
    elif kind == "bytes" and data:
        b = bytearray(data)
        b[where % len(b)] = (b[where % len(b)] + 1 + where // len(b)) % 256
        path.write_bytes(bytes(b))
    elif kind == "truncate":
        path.write_bytes(data[: where % (len(data) + 1)])
    elif kind == "sparse":
        with open(path, "ab") as f:
            f.truncate(2 * 1024**3)
    elif kind == "delete":
        path.unlink()
    elif kind == "symlink":
        path.unlink()
        path.symlink_to(["nowhere", name, "metadata.json"][where % 3])
    elif kind == "nesting":
        path.write_text("[" * (where % 300_000) + "]" * (where % 7))
    elif kind == "number" and name.endswith(".json"):
        text = data.decode()
        i = where % max(1, len(text))
        path.write_text(text[:i] + ["1e400", "-1e400", "NaN", "Infinity", "9" * 5000][where % 5]
                        + text[i:])  # fmt: skip


@pytest.mark.parametrize("budget", BUDGETS)
def test_agent_folders(budget, tmp_path):
    from rov_gym.train.agent_io import load_agent

    env = gym.make("PoseiBoT-Depth-v0")
    observations = [env.reset(seed=s)[0] for s in range(3)]

    @_settings(budget["agents"])
    @given(damages=st.lists(damage(), min_size=1, max_size=3))
    def run(damages):
        DRAWN["agents"] += 1
        folder = Path(tempfile.mkdtemp(dir=tmp_path))
        try:
            shutil.copytree(SHIPPED, folder / "agent")
            for d in damages:
                if (
                    os.path.lexists(folder / "agent" / d[0])
                    and not (folder / "agent" / d[0]).is_symlink()
                ):
                    _apply(folder / "agent", *d)
            try:
                agent = load_agent(folder / "agent")
            except Exception as e:  # noqa: BLE001
                _own_refusal(e)
                return
            for obs in observations:
                action, _ = agent.predict(obs)
                assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1.0), action
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    run()


# --------------------------------------------------------------------- command lines
class _Reached(Exception):
    """The command got past its checks to the work (stubbed out here)."""


def _text_values(tmp: Path):
    return st.one_of(
        st.sampled_from(["", " ", ",", "default,,", "pd", "pd,mpc", "paper", "default", "0",
                         "-1", "1", "3", "0-2", "2-0", "1e3", "100001", str(2**32), "x",
                         os.fsdecode(b"bad\xff"), "/sys/newdir", "/proc/1/x", str(tmp / "o"),
                         str(tmp / "f"), str(tmp / "o" / "deep"), "md,csv", "ray", "local",
                         "mismatch", "prbs", "chirp", "leaderboard-traces", "ppo", "sac", "asha",
                         "median", "none", "1000", "100", "64", "0.1", "nan", "2"]),
        st.text(max_size=6),
    )  # fmt: skip


def _run_cli(main, argv, capsys) -> None:
    try:
        code = main(argv)
    except _Reached:
        capsys.readouterr()
        return
    except SystemExit as e:  # argparse
        code = e.code
    err = capsys.readouterr().err.strip()
    assert code == 2, (argv, code, err)
    assert err and "\n" not in err and "Traceback" not in err, (argv, err)


#: Each command: its ``main``, the options drawn, the functions that would do the work
#: (replaced by a stub that raises :class:`_Reached`) and the arguments always given.
COMMANDS = {
    "leaderboard": (
        "rov_gym.eval.cli",
        ["--agents", "--scenarios", "--seeds", "--episodes", "--workers", "--out", "--format",
         "--video", "--address", "--backend"],
        [("rov_gym.eval.runner", "run_leaderboard")],
        ["--no-progress"],
    ),
    "train": (
        "rov_gym.train.cli",
        ["--algo", "--env", "--seed", "--seeds", "--timesteps", "--out", "--env-kwargs",
         "--scenario", "--config", "--eval-freq", "--eval-episodes", "--checkpoint-freq",
         "--workers", "--threads", "--device", "-v", "--resume"],
        [("rov_gym.train.training", "run"), ("rov_gym.train.training", "run_seeds")],
        ["--no-progress", "--no-tensorboard", "--no-plot"],
    ),
    "sysid": (
        "rov_gym.baselines.sysid.cli",
        ["--scenario", "--episodes", "--excitation", "--out", "--traces",
         "--validation-episodes", "--seed", "--control-period"],
        [("rov_gym.baselines.sysid.cli", "log_episodes"),
         ("rov_gym.baselines.sysid.cli", "find_traces")],
        [],
    ),
    "sweep": (
        "rov_gym.train.sweep.cli",
        ["--algo", "--trials", "--timesteps", "--scenario", "--env-kwargs", "--search-space",
         "--out", "--resume", "--address", "--workers", "--eval-freq", "--eval-episodes",
         "--checkpoint-freq", "--seed", "--scheduler", "--grace-period", "--reduction-factor",
         "--startup-trials", "--max-failures"],
        [("rov_gym.train.sweep.cli", "run_sweep")],
        [],
    ),
    "reproduce": (
        "rov_gym.baselines.reproduce",
        ["--episodes", "--first-seed", "--tune-seeds", "--solver", "--out"],
        [("rov_gym.baselines.reproduce", "paper_protocol")],
        ["--no-plots"],
    ),
}  # fmt: skip


@pytest.mark.parametrize("budget", BUDGETS)
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_cli_arguments(budget, command, tmp_path, monkeypatch, capsys):
    import importlib

    (tmp_path / "f").write_text("a file")
    monkeypatch.chdir(tmp_path)
    module, options, work, base = COMMANDS[command]
    main = importlib.import_module(module).main

    def reached(*a, **k):
        raise _Reached

    for where, name in work:
        monkeypatch.setattr(importlib.import_module(where), name, reached)

    @_settings(budget[command])
    @given(pairs=st.lists(st.tuples(st.sampled_from(options), _text_values(tmp_path)), max_size=4))
    def run(pairs):
        DRAWN[command] += 1
        argv = list(base)
        for option, value in pairs:
            argv += [option, value]
        _run_cli(main, argv, capsys)

    run()


# ------------------------------------------------------------------------ bookkeeping
_CACHES = {".git", "__pycache__", ".pytest_cache", ".ruff_cache", ".hypothesis", ".venv"}


def _repo_files() -> set[str]:
    out = set()
    for root, dirs, files in os.walk(REPO):
        dirs[:] = [d for d in dirs if d not in _CACHES and not d.endswith(".egg-info")]
        out |= {os.path.relpath(os.path.join(root, f), REPO) for f in files}
    return out


BEFORE = _repo_files()


def test_nothing_was_written_outside_the_temporary_folders():
    # the module's commands ran in tmp_path with outputs drawn under it (or under /sys and
    # /proc, which must be refused): the repository holds the files it held at import
    assert _repo_files() == BEFORE


@pytest.mark.slow
def test_the_slow_budget_was_drawn():
    # hypothesis may stop a small search space early; every entry point must have drawn
    # most of its budget, and 20,000 inputs in all
    print(f"\ndrawn inputs: {sum(DRAWN.values())} in all, {dict(DRAWN)}")  # shown with -s
    assert sum(DRAWN.values()) >= 20_000, DRAWN
    for name, n in SLOW_BUDGET.items():
        assert DRAWN[name] >= 0.9 * n, (name, DRAWN[name])
