"""Your own controller on the leaderboard: by file, module, entry point or
registration, with parameters, provenance and one-line errors (docs/controllers.md)."""

from __future__ import annotations

import json
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from rov_gym.cli_args import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from rov_gym.eval.cli import main
from rov_gym.eval.specs import AgentSpec, UnknownAgentError, resolve_agents
from rov_gym.eval.user_agents import (
    AgentTargetError,
    register_agent,
    split_parameters,
    unregister_agent,
)

CONTROLLER = '''
import numpy as np

class PDFF:
    """Depth P-D with a constant feed-forward; both vertical thrusters alike."""

    def __init__(self, env, kp=3.0, kd=1.0, ff=0.02):
        self.kp, self.kd, self.ff = kp, kd, ff

    def reset(self):
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        u = float(np.clip(self.kp * (obs[12] - obs[0]) - self.kd * obs[6] + self.ff, -1, 1))
        return np.array([u, u], np.float32), state

class NoReset:
    def __init__(self, env):
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros(2, np.float32), state

class TooMany(PDFF):
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros(3, np.float32), state

class TooStrong(PDFF):
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.array([1.5, 0.0], np.float32), state
'''


@pytest.fixture
def ctrl_file(tmp_path: Path) -> Path:
    """A controller in a file outside the project."""
    path = tmp_path / "elsewhere" / "my_ctrl.py"
    path.parent.mkdir()
    path.write_text(CONTROLLER)
    return path


def _rows(out: Path) -> dict:
    doc = json.loads((out / "leaderboard.json").read_text())
    return {r["agent"]: r for r in doc["rows"]}


def test_parameters_are_json_scalars_or_words():
    assert split_parameters('m:C?kp=40&kd=1.5e1&on=true&x=null&s=daqp&q="7"') == (
        "m:C",
        {"kp": 40, "kd": 15.0, "on": True, "x": None, "s": "daqp", "q": "7"},
    )
    assert split_parameters("pd") == ("pd", {})
    for bad, why in [("m:C?kp", "key=value"), ("m:C?kp=[1]", "only scalars"),
                     ("m:C?a=1&a=2", "twice"), ("m:C?", "nothing after")]:  # fmt: skip
        with pytest.raises(AgentTargetError, match=why):
            split_parameters(bad)


def test_a_file_controller_is_scored_with_its_provenance(ctrl_file, tmp_path):
    out = tmp_path / "out"
    agent = f"{ctrl_file}:PDFF?kp=4&kd=1"
    code = main(["--agents", f"pd,{agent}", "--scenarios", "paper", "--episodes", "2",
                 "--out", str(out), "--no-progress", "--workers", "2"])  # fmt: skip
    assert code == EXIT_OK
    rows = _rows(out)
    prov = rows[agent]["provenance"]
    assert prov["kind"] == "user" and prov["class"] == "PDFF"
    assert prov["parameters"] == {"kp": 4, "kd": 1}
    assert prov["path"] == str(ctrl_file.resolve())
    import hashlib

    assert prov["sha256"] == hashlib.sha256(ctrl_file.read_bytes()).hexdigest()
    assert prov["module"].startswith("rov_gym_user_my_ctrl_")
    assert rows["pd"]["provenance"]["class"] == "PDAgent"
    # the parameters act: another gain, other figures
    assert rows[agent]["cost"] != pytest.approx(rows["pd"]["cost"])
    assert (out / "index.html").is_file()


def test_module_controller_gives_the_same_numbers_batched_with_workers_traces_and_video(
    ctrl_file, tmp_path, monkeypatch
):
    monkeypatch.syspath_prepend(str(ctrl_file.parent))
    name = "my_ctrl:PDFF?kp=4"
    runs = {}
    for label, extra in [("plain", ["--workers", "1"]),
                         ("batched", ["--batched", "--workers", "2", "--traces"])]:  # fmt: skip
        out = tmp_path / label
        argv = ["--agents", name, "--scenarios", "paper", "--seeds", "3,5", "--out", str(out),
                "--no-progress", *extra]  # fmt: skip
        assert main(argv) == EXIT_OK
        runs[label] = _rows(out)[name]
    for key in ("cost", "mse_z", "rms_trim"):
        assert runs["plain"][key] == runs["batched"][key]
    assert runs["plain"]["provenance"] == {"kind": "user", "module": "my_ctrl", "class": "PDFF",
                                           "parameters": {"kp": 4},
                                           "effective_parameters": {"kp": 4, "kd": 1.0,
                                                                    "ff": 0.02}}  # fmt: skip
    logs = sorted(p.name for p in (tmp_path / "batched" / "traces").rglob("*.npz"))
    assert logs == ["seed_3.npz", "seed_5.npz"]  # one episode log per seed of the agent


def test_video_for_a_file_controller(ctrl_file, tmp_path):
    pytest.importorskip("rov_gym.eval.video")
    from rov_gym.eval.api import run
    from rov_gym.scenarios import get_scenario

    short = get_scenario("paper").with_overrides(episode_duration=2.0)
    from rov_gym.eval.runner import run_leaderboard

    board = run_leaderboard(resolve_agents([f"{ctrl_file}:PDFF"]), [short], [0], video=True,
                            progress=False, workers=2)  # fmt: skip
    assert len(board.snapshots[(f"{ctrl_file}:PDFF", "paper")]) == 21
    assert callable(run)


@pytest.mark.parametrize(
    "cls, where, message",
    [
        ("NoReset", "not_scored", "NoReset has no reset()"),
        ("TooMany", "failures", "action of shape (3,); the action space is Box(-1, 1, (2,))"),
        ("TooStrong", "failures", "outside the action space [-1, 1]"),
    ],
)
def test_bad_controllers_get_one_line_errors_naming_them(ctrl_file, cls, where, message):
    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.scenarios import get_scenario

    name = f"{ctrl_file}:{cls}"
    board = run_leaderboard(resolve_agents([name, "pd"]), [get_scenario("paper")
                            .with_overrides(episode_duration=1.0)], [0, 1], progress=False)  # fmt: skip
    text = board.not_scored[name] if where == "not_scored" else board.failures[0]
    assert message in text and repr(name) in text and "\n" not in text
    assert [s.agent for s in board.summaries] == ["pd"]


def test_unknown_names_get_suggestions_and_import_errors_one_line(ctrl_file, capsys):
    with pytest.raises(UnknownAgentError, match="did you mean PDFF"):
        resolve_agents([f"{ctrl_file}:PDF"])
    with pytest.raises(UnknownAgentError, match="did you mean mpc-pd"):
        resolve_agents(["mcp-pd"])
    with pytest.raises(UnknownAgentError, match="cannot import module 'no_such_mod'"):
        resolve_agents(["no_such_mod:Ctrl"])
    with pytest.raises(UnknownAgentError, match="does not exist"):
        resolve_agents([f"{ctrl_file.parent}/nope.py:Ctrl"])
    assert main(["--agents", f"{ctrl_file}:PDF", "--no-progress"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "did you mean PDFF" in err


def test_classical_agents_take_parameters_and_refuse_unknown_ones():
    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.scenarios import get_scenario

    sc = get_scenario("paper").with_overrides(episode_duration=5.0)
    board = run_leaderboard(resolve_agents(["pd", "pd?kp=60", "pd?kq=1"]), [sc], [0],
                            progress=False)  # fmt: skip
    costs = {s.agent: s.means["cost"] for s in board.summaries}
    assert set(costs) == {"pd", "pd?kp=60"} and costs["pd"] != costs["pd?kp=60"]
    assert board.agent_info["pd?kp=60"]["parameters"] == {"kp": 60}
    assert "kq" in board.not_scored["pd?kq=1"]


def _lambda_factory():
    return lambda env: None


def test_registered_agents_and_unpicklable_factories(ctrl_file, monkeypatch, tmp_path):
    from rov_gym.eval.api import run

    monkeypatch.syspath_prepend(str(ctrl_file.parent))
    import my_ctrl

    register_agent("mine", my_ctrl.PDFF, replace=True)
    try:
        board = run(["mine?kp=4", "pd"], scenarios=["paper"], episodes=1, out=tmp_path / "o",
                    workers=2)  # fmt: skip
        assert board.agent_info["mine?kp=4"]["registered"] == "mine"
        assert board.agent_info["mine?kp=4"]["class"] == "PDFF"
        marker = json.loads((tmp_path / "o" / ".rov-gym-run.json").read_text())
        assert marker["command"][0] == "rov_gym.eval.run"  # a run marker: a later run
        from rov_gym.outputs import OutputError

        with pytest.raises(OutputError, match="pass --force"):
            run(["pd"], scenarios=["paper"], episodes=1, out=tmp_path / "o")
        argv = ["--agents", "pd", "--scenarios", "paper", "--episodes", "1", "--no-progress",
                "--format", "md", "--out", str(tmp_path / "o")]  # fmt: skip
        assert main(argv) == EXIT_USAGE  # the command line refuses it as a previous run ...
        assert main([*argv, "--force"]) == EXIT_OK  # ... and replaces it with --force
        with pytest.raises(AgentTargetError, match="built-in"):
            register_agent("pd", my_ctrl.PDFF)
        spec = AgentSpec("anon", "factory", factory=_lambda_factory())
        with pytest.raises(ValueError, match="agent 'anon': its factory .* cannot be pickled"):
            run([spec], scenarios=["paper"], episodes=1, workers=2)
    finally:
        unregister_agent("mine")


def test_an_installed_packages_entry_point_adds_an_agent_by_name(ctrl_file, tmp_path,
                                                                 monkeypatch):  # fmt: skip
    site = tmp_path / "site"
    (site / "myplug-1.0.dist-info").mkdir(parents=True)
    (site / "myplug.py").write_text(CONTROLLER)
    (site / "myplug-1.0.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: myplug\nVersion: 1.0\n"
    )
    (site / "myplug-1.0.dist-info" / "entry_points.txt").write_text(
        textwrap.dedent("""\
        [rov_gym.agents]
        plug-pd = myplug:PDFF
        plug-broken = myplug:Missing
        Plug-Caps = myplug:PDFF
        """)
    )
    monkeypatch.syspath_prepend(str(site))
    out = tmp_path / "out"
    code = main(["--agents", "plug-pd?kp=4", "--scenarios", "paper", "--episodes", "1",
                 "--out", str(out), "--no-progress", "--workers", "2"])  # fmt: skip
    assert code == EXIT_OK
    prov = _rows(out)["plug-pd?kp=4"]["provenance"]
    assert prov == {"kind": "user", "entry_point": "plug-pd", "target": "myplug:PDFF",
                    "module": "myplug", "class": "PDFF", "parameters": {"kp": 4},
                    "effective_parameters": {"kp": 4, "kd": 1.0, "ff": 0.02}}  # fmt: skip
    with pytest.raises(UnknownAgentError, match="agent 'plug-broken': myplug has no attribute"):
        resolve_agents(["plug-broken"])
    with pytest.raises(UnknownAgentError, match="did you mean plug-pd"):
        resolve_agents(["plug-pf"])
    # an entry point's name follows the rules of every other agent name
    with pytest.raises(UnknownAgentError, match="entry point 'Plug-Caps'.*lower-case letters"):
        resolve_agents(["Plug-Caps"])
    del sys.modules["myplug"]


def test_failed_user_agent_exits_1(ctrl_file, tmp_path):
    code = main(["--agents", f"{ctrl_file}:NoReset", "--scenarios", "paper", "--episodes",
                 "1", "--no-progress", "--out", str(tmp_path / "board")])  # fmt: skip
    assert code == EXIT_FAILED


def test_checked_agent_accepts_a_batch_of_one():
    from gymnasium import spaces

    from rov_gym.eval.user_agents import AgentActionError, CheckedAgent

    class One:
        def reset(self):
            pass

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((1, 2)), state

    agent = CheckedAgent(One(), "one", spaces.Box(-1, 1, (2,)))
    assert agent.predict(np.zeros(33))[0].shape == (1, 2)

    class Nan(One):
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.array([np.nan, 0.0]), state

    with pytest.raises(AgentActionError, match="non-finite"):
        CheckedAgent(Nan(), "nan", spaces.Box(-1, 1, (2,))).predict(np.zeros(33))


@pytest.mark.slow
def test_a_file_controller_on_ray_gives_the_local_numbers(ctrl_file):
    pytest.importorskip("ray")
    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.scenarios import get_scenario

    specs = resolve_agents([f"{ctrl_file}:PDFF?kp=4"])
    sc = [get_scenario("paper").with_overrides(episode_duration=3.0)]
    local = run_leaderboard(specs, sc, [0, 1], progress=False)
    on_ray = run_leaderboard(specs, sc, [0, 1], progress=False, backend="ray", workers=2)
    assert not on_ray.failures
    assert local.summaries[0].means["cost"] == on_ray.summaries[0].means["cost"]


def test_one_table_of_added_agents_serves_make_agent_and_the_leaderboard(ctrl_file, monkeypatch):
    from rov_gym.baselines import make_agent, register
    from rov_gym.baselines.registry import unregister
    from rov_gym.scenarios import get_scenario

    monkeypatch.syspath_prepend(str(ctrl_file.parent))
    import my_ctrl

    env = get_scenario("paper").make_env()
    register_agent("mine-eval", my_ctrl.PDFF)
    register("mine-classical", my_ctrl.PDFF)
    try:
        # an agent the leaderboard registered is built by make_agent, with its parameters
        assert make_agent("mine-eval", env, kp=5.0).kp == 5.0
        # one the classical registry added is scored by name on the leaderboard
        (spec,) = resolve_agents(["mine-classical"])
        assert spec.kind == "factory" and spec.factory is my_ctrl.PDFF
        with pytest.raises(AgentTargetError, match="registered already"):
            register_agent("mine-classical", my_ctrl.NoReset)
    finally:
        unregister_agent("mine-eval")
        unregister("mine-classical")
    with pytest.raises(ValueError, match="unknown agent 'mine-eval'"):
        make_agent("mine-eval", env)
    with pytest.raises(UnknownAgentError):
        resolve_agents(["mine-classical"])
