"""Ray: the leaderboard, rov-train --seeds and rov-sweep beyond one process (docs/scale.md).

The default run keeps to what takes seconds: Ray hidden (the commands stop with exit 2
naming the extra), search-space files, the trials tables, and on one local Ray (started
once for the module) the leaderboard's JSON against the local run's, with and without a
worker killed mid-run, and a seed family trained as Ray tasks. The two-node
``ray.cluster_utils.Cluster`` runs and the sweeps themselves are ``slow``.
"""

from __future__ import annotations

import functools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")
ray = pytest.importorskip("ray")
pytest.importorskip("ray.tune")
pytest.importorskip("optuna")

from rov_gym.eval import report  # noqa: E402
from rov_gym.eval.runner import run_leaderboard  # noqa: E402
from rov_gym.eval.specs import AgentSpec  # noqa: E402
from rov_gym.metrics import TIMING_METRICS  # noqa: E402
from rov_gym.scenarios import get_scenario  # noqa: E402
from rov_gym.train import cli as train_cli  # noqa: E402
from rov_gym.train import sweep  # noqa: E402

# factory agents defined here travel to Ray workers by value (tests/ is not importable there)
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])

TINY_TRAIN = ["--algo", "ppo", "--timesteps", "128", "--eval-freq", "64", "--eval-episodes", "1",
              "--no-progress", "--no-tensorboard", "--no-plot", "--hyperparams", "n_envs=2",
              "n_steps=32", "batch_size=32", "n_epochs=1", "policy_kwargs={net_arch: [8]}",
              "--env-kwargs", '{"episode_duration": 2.0}']  # fmt: skip
TINY_SPACE = {
    "PoseiBoT-Depth-v0": {
        "fixed": {
            "n_envs": 2,
            "n_steps": 32,
            "batch_size": 32,
            "n_epochs": 1,
            "policy_kwargs": {"net_arch": [8]},
        },  # fmt: skip
        "space": {
            "learning_rate": {"loguniform": [1.0e-4, 1.0e-3]},
            "gamma": {"choice": [0.95, 0.99]},
        },
    }
}
TINY_SWEEP = ["--algo", "ppo", "--timesteps", "128", "--eval-freq", "64", "--eval-episodes", "1",
              "--env-kwargs", '{"episode_duration": 2.0}']  # fmt: skip


# ----------------------------------------------------------------------- agents
class DepthP:
    """Stand-in agent: thrust proportional to the depth error in the observation."""

    def __init__(self, env, gain: float) -> None:
        self.gain = gain
        self.n = env.action_space.shape[0]

    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        error = obs[10 + self.n] - obs[0]
        a = float(np.clip(self.gain * error - obs[6] + 0.02, -1.0, 1.0))
        return np.full(self.n, a, np.float32), state


def soft(env):
    return DepthP(env, 2.0)


def stiff(env):
    return DepthP(env, 8.0)


def kill_once(guard: str, env):
    """Kill this worker process the first time any process builds the agent (the guard
    file says it happened), then act as ``stiff``: the retried task must succeed."""
    try:
        fd = os.open(guard, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return stiff(env)
    os.close(fd)
    os.kill(os.getpid(), signal.SIGKILL)
    raise AssertionError("unreachable")


def always_kill(env):
    os.kill(os.getpid(), signal.SIGKILL)


def tiny(name: str = "paper"):
    return get_scenario(name).with_overrides(episode_duration=3.0)


def without_timing(doc: dict) -> dict:
    """The leaderboard document without what a clock or a run's provenance sets."""
    doc = json.loads(json.dumps(doc))
    doc.pop("run", None)
    for key in doc.get("volatile_keys", []) + doc.get("timing_keys", []):
        doc.pop(key, None)
    for row in doc["rows"]:
        for key in [k for k in row if k.startswith(TIMING_METRICS)]:
            row.pop(key)
        for ep in row.get("per_episode", []):
            ep.pop("step_us", None), ep.pop("step_us_p99", None)
        for run in row.get("per_run", []):
            run.pop("step_us", None), run.pop("step_us_p99", None)
    return doc


# ----------------------------------------------------------------------- Ray sessions
_SESSION: dict = {"kind": None}


def _shutdown() -> None:
    if ray.is_initialized():
        ray.shutdown()
    cluster = _SESSION.pop("cluster", None)
    if cluster is not None:
        cluster.shutdown()
    _SESSION["kind"] = None


@pytest.fixture(scope="module", autouse=True)
def _ray_teardown():
    yield
    _shutdown()


@pytest.fixture
def local_ray():
    """One local Ray of 2 CPUs, started once and shared by the tests that ask for it."""
    if _SESSION["kind"] != "local":
        _shutdown()
        ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
        _SESSION["kind"] = "local"
    return ray


@pytest.fixture
def two_nodes():
    """A simulated two-node cluster (``ray.cluster_utils.Cluster``), one CPU per node."""
    from ray.cluster_utils import Cluster

    _shutdown()
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1,
                                                            "include_dashboard": False})  # fmt: skip
    cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    ray.init(address=cluster.address, log_to_driver=False)
    _SESSION.update(kind="cluster", cluster=cluster)
    yield cluster
    _shutdown()


# ----------------------------------------------------------------------- no Ray
@pytest.fixture
def no_ray(monkeypatch):
    for name in [m for m in sys.modules if m == "ray" or m.startswith("ray.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError


def test_without_ray_every_ray_path_exits_2_naming_the_extra(no_ray, tmp_path, capsys):
    from rov_gym.eval.cli import main as leaderboard

    assert leaderboard(["--agents", "pd", "--scenarios", "paper", "--seeds", "0",
                        "--backend", "ray"]) == 2  # fmt: skip
    assert "rov-gym[scale]" in capsys.readouterr().err
    out = tmp_path / "fam"
    assert train_cli.main([*TINY_TRAIN, "--seeds", "0-1", "--backend", "ray",
                           "--out", str(out)]) == 2  # fmt: skip
    assert "rov-gym[scale]" in capsys.readouterr().err
    assert not out.exists()
    assert sweep.main([*TINY_SWEEP, "--trials", "2", "--out", str(tmp_path / "sw")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rov-sweep: error:" in err and "rov-gym[scale]" in err
    assert not (tmp_path / "sw").exists()


# ----------------------------------------------------------------------- search spaces
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_shipped_search_spaces_load_and_their_start_is_the_shipped_settings(algo):
    from rov_gym.train import hyperparams as hpmod

    space = sweep.load_search_space(algo)
    assert space.params and len(space.start) == 1
    hp = space.hyperparameters(space.points()[0], 1000)
    shipped = hpmod.validate(algo, hpmod.load_defaults(algo, "PoseiBoT-Depth-v0"))
    got = hpmod.validate(algo, hp)
    for key in ("learning_rate", "batch_size", "gamma", "ent_coef"):
        assert got.get(key) == shipped.get(key)
    # the start point sees the task through the shipped transforms and normalization
    import gymnasium as gym

    from rov_gym.wrappers import from_specs

    config = gym.make("PoseiBoT-Depth-v0").unwrapped.config
    assert (
        from_specs(got.get("env_wrapper"), config).specs()
        == from_specs(shipped.get("env_wrapper"), config).specs()
    )
    assert got.get("normalize") == shipped.get("normalize")
    names = {p.name for p in space.params}
    assert "env_wrapper" in names
    if algo != "ppo":
        assert "train_freq,gradient_steps" in names
    if algo == "td3":
        assert "noise_std" in names


@pytest.mark.parametrize(
    "entry, message",
    [
        ({"space": {"learning_rat": {"loguniform": [1e-4, 1e-3]}}}, "space.learning_rat"),
        ({"space": {"learning_rate": {"loguniform": [0, 1e-3]}}}, "loguniform needs"),
        ({"space": {"learning_rate": {"normal": [0, 1]}}}, "unknown distribution 'normal'"),
        ({"space": {"batch_size": {"choice": []}}}, "choice needs a non-empty list"),
        ({"space": {"batch_size": {"choice": [64, 0]}}}, "space.batch_size: the value 0"),
        ({"space": {"train_freq,gradient_steps": {"choice": [[1, 1], [8]]}}}, "list 2 values"),
        ({"space": {"gamma.x": {"choice": [1]}}}, "take a dotted key"),
        ({"space": {"n_timesteps": {"int": [1, 5]}}}, "set by the sweep"),
        ({"space": {}}, "space must be a non-empty mapping"),
        ({"space": {"gamma": {"choice": [0.9]}}, "extra": 1}, "unknown key(s) ['extra']"),
        ({"fixed": {"gamma": 0.9}, "space": {"gamma": {"choice": [0.9]}}}, "also in fixed"),
        (
            {"space": {"gamma": {"choice": [0.9, 0.99]}}, "start": [{"gamma": 0.5}]},
            "start[0].gamma",
        ),  # fmt: skip
        (
            {
                "space": {"gamma": {"choice": [0.9]}, "tau": {"choice": [0.1]}},
                "start": [{"gamma": 0.9}],
            },
            "missing ['tau']",
        ),  # fmt: skip
    ],
)
def test_a_bad_search_space_is_refused_naming_the_key(tmp_path, entry, message):
    path = tmp_path / "space.yaml"
    path.write_text(yaml.safe_dump({"PoseiBoT-Depth-v0": entry}))
    with pytest.raises(sweep.SweepError) as e:
        sweep.load_search_space("sac", path=path)
    assert message in str(e.value) and str(path) in str(e.value)


def test_grouped_and_dotted_entries_set_the_hyperparameters(tmp_path):
    path = tmp_path / "space.yaml"
    path.write_text(yaml.safe_dump({"PoseiBoT-Depth-v0": {"space": {
        "train_freq,gradient_steps": {"choice": [[8, 2]]},
        "policy_kwargs.net_arch": {"choice": [[32, 32]]},
        "normalize": {"choice": [{"norm_obs": True, "norm_reward": False}]},
        "learning_starts": {"int": [100, 200]},
    }}}))  # fmt: skip
    space = sweep.load_search_space("sac", path=path)
    sampled = {p.name: p.encode(p.examples()[0]) for p in space.params}
    assert all(isinstance(v, (int, float, str)) for v in sampled.values())  # Optuna-safe
    hp = space.hyperparameters(sampled, 500)
    assert (hp["train_freq"], hp["gradient_steps"], hp["n_timesteps"]) == (8, 2, 500)
    # train/sac.yaml's own policy_kwargs merged under the sampled net_arch (no log_std_init:
    # SAC uses it only with gSDE)
    assert hp["policy_kwargs"] == {"net_arch": [32, 32]}
    assert hp["normalize"] == {"norm_obs": True, "norm_reward": False}
    assert hp["learning_starts"] == 100


def test_the_same_seed_gives_the_same_suggestions(tmp_path):
    space = sweep.load_search_space("sac")

    def suggestions(seed: int) -> list[dict]:
        search = sweep.make_search(space, seed, startup_trials=2)
        out = []
        for i in range(5):
            config = search.suggest(f"t{i}")
            out.append(config)
            cost = float(np.log(config["learning_rate"]) ** 2)  # any function of the config
            search.on_trial_complete(f"t{i}", {sweep.SCORE: cost})
        return out

    first, again, other = suggestions(0), suggestions(0), suggestions(1)
    assert first == again and first != other
    assert first[0] == space.points()[0]  # the start point (the shipped settings) first
    for config in first:
        sweep.SearchSpace.hyperparameters(space, config)  # every suggestion decodes


# ----------------------------------------------------------------------- tables
def _rows(space):
    ok = sweep.new_row("aaa", 1, {"learning_rate": 3e-4, "gamma": 0.99}, space)
    for t, c in ((64, 0.9), (128, 0.5), (192, 0.7)):
        sweep.add_result(ok, {"timesteps": t, "cost": c, "worker": "n:1"})
    sweep.finish_row(ok, {"finished": True}, "asha")
    cut = sweep.new_row("bbb", 2, {"learning_rate": 1e-4, "gamma": 0.95}, space)
    sweep.add_result(cut, {"timesteps": 64, "cost": 0.8})
    sweep.finish_row(cut, {"finished": False}, "asha")
    bad = sweep.new_row("ccc", 3, {"learning_rate": 1e-3, "gamma": 0.95}, space)
    sweep.finish_row(bad, {"failed": True, "error": "Traceback ...\nValueError: boom"}, "asha")
    return [ok, cut, bad]


def test_the_trials_table_and_best_yaml_say_what_happened(tmp_path):
    path = tmp_path / "space.yaml"
    path.write_text(yaml.safe_dump(TINY_SPACE))
    space = sweep.load_search_space("ppo", path=path)
    info = {"algo": "ppo", "env_id": "PoseiBoT-Depth-v0", "trials": 3, "timesteps": 192,
            "parameters": ["learning_rate", "gamma"], "out": str(tmp_path)}  # fmt: skip
    rows = _rows(space)
    assert [r["state"] for r in rows] == ["completed", "stopped", "failed"]
    assert rows[0]["score"] == 0.5 and rows[0]["best_timesteps"] == 128
    assert rows[1]["why"] == "stopped by asha at 64 steps"
    assert rows[2]["error"] == "ValueError: boom"
    sweep.write_tables(tmp_path, info, rows, space)
    doc = json.loads((tmp_path / "trials.json").read_text())
    assert doc["best"] == "aaa" and [t["trial"] for t in doc["trials"]] == ["aaa", "bbb", "ccc"]
    assert doc["trials"][0]["curve"] == [[64, 0.9], [128, 0.5], [192, 0.7]]
    md = (tmp_path / "trials.md").read_text()
    assert "| 1 | aaa | completed | 0.5 |" in md and "ValueError: boom" in md
    csv_text = (tmp_path / "trials.csv").read_text()
    assert csv_text.splitlines()[0].startswith("trial,state,why,score")
    best = yaml.safe_load((tmp_path / "best.yaml").read_text())
    assert best["PoseiBoT-Depth-v0"]["learning_rate"] == 3e-4
    assert best["PoseiBoT-Depth-v0"]["n_timesteps"] == 192
    # rov-train takes best.yaml as it is
    args = train_cli.build_parser().parse_args(
        ["--algo", "ppo", "--config", str(tmp_path / "best.yaml"), "--out", str(tmp_path / "r")]
    )
    config, _ = train_cli.config_from_args(args)
    assert config.hyperparams["gamma"] == 0.99 and config.timesteps == 192


def test_an_existing_sweep_is_refused_without_force_or_resume(tmp_path, capsys):
    out = tmp_path / "sw"
    out.mkdir()
    from rov_gym.outputs import write_marker

    write_marker(out, "rov-sweep")
    (out / "trials.json").write_text("{}")
    assert sweep.main([*TINY_SWEEP, "--trials", "2", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert sweep.main(["--resume", str(out)]) == 2  # no sweep.json: not resumable
    assert "not a folder written by rov-sweep" in capsys.readouterr().err
    assert sweep.main([*TINY_SWEEP, "--out", str(tmp_path / "new")]) == 2  # no --trials
    assert "--trials is required" in capsys.readouterr().err


# ----------------------------------------------------------------------- local Ray
def _cli_json(tmp_path: Path, agents: str, seeds: str, *extra: str) -> tuple[dict, dict]:
    from rov_gym.eval.cli import main as leaderboard

    common = ["--agents", agents, "--scenarios", "paper", "--seeds", seeds, "--no-progress",
              "--format", "json"]  # fmt: skip
    assert leaderboard([*common, "--out", str(tmp_path / "local")]) == 0
    assert leaderboard([*common, "--out", str(tmp_path / "ray"), "--backend", "ray", *extra]) == 0
    a, b = (json.loads((tmp_path / d / "leaderboard.json").read_text()) for d in ("local", "ray"))
    return a, b


def test_leaderboard_cli_on_ray_gives_the_local_json(local_ray, tmp_path):
    a, b = _cli_json(tmp_path, "pd", "0-2")
    assert len(a["rows"]) == 1 and a["rows"][0]["episodes"] == 3
    assert without_timing(a) == without_timing(b)


@pytest.mark.slow
def test_learned_agents_travel_to_ray_workers_as_bytes(local_ray, tmp_path):
    a, b = _cli_json(tmp_path, "pd,ppo,sac", "0,1")
    assert len(a["rows"]) == 3
    assert without_timing(a) == without_timing(b)


def test_a_worker_killed_mid_run_is_retried_and_changes_nothing(local_ray, tmp_path):
    guard = tmp_path / "killed"
    agents = [
        AgentSpec("soft", "factory", factory=soft),
        AgentSpec("killer", "factory", factory=functools.partial(kill_once, str(guard))),
    ]
    scenarios = [tiny("paper"), tiny("current")]
    guard.touch()  # the local reference run must not kill this process
    local = run_leaderboard(agents, scenarios, [0, 1, 2], progress=False)
    guard.unlink()
    on_ray = run_leaderboard(agents, scenarios, [0, 1, 2], progress=False, backend="ray")
    assert guard.exists()  # a worker was killed
    assert not on_ray.failures and len(on_ray.summaries) == 4
    a, b = report.json_document(local), report.json_document(on_ray)
    assert without_timing(a) == without_timing(b)


@pytest.mark.slow
def test_a_task_whose_retries_run_out_fails_its_episodes_only(local_ray):
    agents = [AgentSpec("soft", "factory", factory=soft),
              AgentSpec("doomed", "factory", factory=always_kill)]  # fmt: skip
    board = run_leaderboard(agents, [tiny()], [0], progress=False, backend="ray")
    assert [s.agent for s in board.summaries] == ["soft"]
    [failure] = board.failures
    assert failure.startswith("doomed on paper: seed 0:") and "after 3 retries" in failure


@pytest.mark.slow
def test_seeds_as_ray_tasks_give_the_weights_of_sequential_runs(local_ray, tmp_path):
    from safetensors.torch import load_file

    one, two = tmp_path / "one", tmp_path / "ray"
    assert train_cli.main([*TINY_TRAIN, "--seeds", "0-1", "--out", str(one)]) == 0
    assert train_cli.main([*TINY_TRAIN, "--seeds", "0-1", "--out", str(two),
                           "--backend", "ray"]) == 0  # fmt: skip
    for k in (0, 1):
        a = load_file(one / f"seed_{k}" / "final" / "model.safetensors")
        b = load_file(two / f"seed_{k}" / "final" / "model.safetensors")
        assert a.keys() == b.keys() and all((a[n] == b[n]).all() for n in a)


# ----------------------------------------------------------------------- two nodes
@pytest.mark.slow
def test_leaderboard_on_two_nodes_gives_the_local_json_even_with_a_kill(two_nodes, tmp_path):
    assert len([n for n in ray.nodes() if n["Alive"]]) == 2
    guard = tmp_path / "killed"
    agents = [
        AgentSpec("soft", "factory", factory=soft),
        AgentSpec("killer", "factory", factory=functools.partial(kill_once, str(guard))),
    ]
    scenarios = [tiny("paper"), tiny("noisy-sensor")]
    guard.touch()
    local = run_leaderboard(agents, scenarios, [0, 1, 2, 3], workers=2, progress=False)
    on_ray = run_leaderboard(agents, scenarios, [0, 1, 2, 3], progress=False, backend="ray")
    guard.unlink()
    killed = run_leaderboard(agents, scenarios, [0, 1, 2, 3], progress=False, backend="ray")
    assert guard.exists() and not killed.failures
    a = without_timing(report.json_document(local))
    assert a == without_timing(report.json_document(on_ray))
    assert a == without_timing(report.json_document(killed))


@pytest.mark.slow
def test_leaderboard_cli_joins_a_cluster_by_address(two_nodes, tmp_path):
    address = two_nodes.address
    ray.shutdown()  # the command joins the cluster itself
    a, b = _cli_json(tmp_path, "pd,ppo", "0-3", "--address", address)
    assert without_timing(a) == without_timing(b)
    # without --address: a Ray of its own, although a cluster runs on this machine
    a, c = _cli_json(tmp_path / "own", "pd,ppo", "0-3")
    assert without_timing(a) == without_timing(c)


# ----------------------------------------------------------------------- sweeps
def _space_file(tmp_path: Path, entry: dict | None = None) -> Path:
    path = tmp_path / "space.yaml"
    path.write_text(yaml.safe_dump(entry or TINY_SPACE))
    return path


@pytest.mark.slow
def test_a_two_trial_sweep_writes_its_table_and_a_best_yaml_rov_train_takes(local_ray, tmp_path):
    out = tmp_path / "sw"
    argv = [*TINY_SWEEP, "--trials", "2", "--search-space", str(_space_file(tmp_path)),
            "--out", str(out), "--workers", "2"]  # fmt: skip
    assert sweep.main(argv) == 0
    doc = json.loads((out / "trials.json").read_text())
    assert len(doc["trials"]) == 2
    for t in doc["trials"]:
        assert t["state"] in ("completed", "stopped") and t["curve"] and t["score"] is not None
        assert (out / t["out"] / "evaluations.json").is_file()
        assert set(t["hyperparameters"]) == {"learning_rate", "gamma"}
    assert any(t["state"] == "completed" for t in doc["trials"])
    for name in ("trials.md", "trials.csv", "best.yaml", "sweep.json"):
        assert (out / name).is_file()
    best = yaml.safe_load((out / "best.yaml").read_text())["PoseiBoT-Depth-v0"]
    winner = next(t for t in doc["trials"] if t["trial"] == doc["best"])
    assert best["learning_rate"] == winner["hyperparameters"]["learning_rate"]
    # a few hundred steps of rov-train from it
    run = tmp_path / "from-best"
    assert train_cli.main(["--algo", "ppo", "--config", str(out / "best.yaml"), "--timesteps",
                           "128", "--no-progress", "--no-tensorboard", "--no-plot",
                           "--eval-freq", "64", "--eval-episodes", "1", "--env-kwargs",
                           '{"episode_duration": 2.0}', "--out", str(run)]) == 0  # fmt: skip
    assert (run / "final" / "model.safetensors").is_file()
    assert sweep.main(argv) == 2  # the folder holds a sweep now


@pytest.mark.slow
def test_a_raising_trial_is_recorded_failed_and_a_killed_trial_is_retried(local_ray, tmp_path):
    entry = json.loads(json.dumps(TINY_SPACE))
    entry["PoseiBoT-Depth-v0"]["space"] = {"ent_coef": {"choice": [0.0, "broken"]}}
    entry["PoseiBoT-Depth-v0"]["start"] = [{"ent_coef": "broken"}, {"ent_coef": 0.0}]
    out = tmp_path / "sw"
    argv = [*TINY_SWEEP, "--trials", "2", "--search-space", str(_space_file(tmp_path, entry)),
            "--out", str(out), "--scheduler", "none", "--timesteps", "640",
            "--checkpoint-freq", "128"]  # fmt: skip
    killer = _kill_a_running_trial(out / "trials.json")
    assert sweep.main(argv) == 0
    killed = killer.result()
    doc = json.loads((out / "trials.json").read_text())
    failed, ok = doc["trials"]
    assert failed["state"] == "failed" and "TypeError" in failed["traceback"]
    assert "Traceback" in (out / "trials.md").read_text()
    assert ok["state"] == "completed" and ok["curve"][-1][0] == 640
    assert killed and ok["failures"] == 1  # its worker was killed once and the trial retried
    assert doc["best"] == ok["trial"]


def _kill_a_running_trial(table: Path):
    """In a thread: SIGKILL the worker of the first trial that has reported twice."""
    from concurrent.futures import ThreadPoolExecutor

    def watch() -> bool:
        deadline = time.time() + 300
        while time.time() < deadline:
            try:
                rows = json.loads(table.read_text())["trials"]
            except (OSError, ValueError, KeyError):
                rows = []
            for r in rows:
                if r["state"] == "running" and len(r["curve"]) >= 3 and r["worker"]:
                    os.kill(int(r["worker"].rpartition(":")[2]), signal.SIGKILL)
                    return True
            time.sleep(0.2)
        return False

    return ThreadPoolExecutor(1).submit(watch)


@pytest.mark.slow
def test_a_killed_sweep_leaves_readable_tables_and_resumes(local_ray, tmp_path):
    out = tmp_path / "sw"
    address = ray.get_runtime_context().gcs_address
    argv = [*TINY_SWEEP, "--trials", "3", "--search-space", str(_space_file(tmp_path)),
            "--out", str(out), "--scheduler", "none", "--timesteps", "320",
            "--checkpoint-freq", "128"]  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-m", "rov_gym.train.sweep", *argv, "--address",
                             address], stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        deadline = time.time() + 300
        while time.time() < deadline:
            rows = sweep.read_rows(out)
            if any(r["state"] == "completed" for r in rows) and len(rows) >= 2:
                break
            time.sleep(0.2)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    rows = sweep.read_rows(out)  # the partial results are readable
    assert rows[0]["state"] == "completed" and (out / "best.yaml").is_file()
    assert sweep.main(["--resume", str(out), "--trials", "4"]) == 2  # its own settings only
    assert sweep.main(["--resume", str(out)]) == 0
    rows = sweep.read_rows(out)
    done = [r for r in rows if r["state"] == "completed"]
    assert len(done) == 3 and all(r["curve"][-1][0] == 320 for r in done)
    # a trial started after Tune last saved its state is drawn again under a new id
    assert all(r["state"] == "lost" for r in rows if r not in done)
    assert sweep.best_row(rows)["state"] == "completed"
