"""The recipes of docs/architecture.md, done as they say: a controller, a scenario, an env
option and a metric."""

from __future__ import annotations

import csv
import dataclasses
import inspect
import io
import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from rov_gym import obs
from rov_gym.baselines.base import AgentStats, EnvConfig, ThrustAgent
from rov_gym.baselines.settings import AgentSettings
from rov_gym.config import TaskConfig
from rov_gym.dynamics import hover_trim
from rov_gym.env import PoseiBoTDepthEnv
from rov_gym.errors import ParameterError, check_range
from rov_gym.eval import report
from rov_gym.eval.runner import run_leaderboard
from rov_gym.eval.specs import AgentSpec
from rov_gym.metrics import METRICS, UNITS, EpisodeMetrics, Summary, episode_metrics
from rov_gym.rollout import run_episode
from rov_gym.scenarios import (
    PAPER_ENV_KWARGS,
    SCENARIOS,
    Scenario,
    get_scenario,
    merge_kwargs,
    resolve_scenarios,
)
from rov_gym.vector import PoseiBoTDepthVectorEnv

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "architecture.md"
SHORT = {"episode_duration": 15.0}


def package_copy(tmp_path: Path) -> Path:
    """The package laid out as installed (``rov_gym`` holding ``baselines``, ``train`` and
    ``eval``), copied with its compiled-kernel cache; the folder to put on ``sys.path``."""
    PoseiBoTDepthEnv().reset(seed=0)  # the kernel compiled (and cached) before the copy
    site = tmp_path / "site"
    shutil.copytree(ROOT / "rov_gym", site / "rov_gym")
    for sub in ("baselines", "train", "eval"):
        shutil.copytree(ROOT / sub, site / "rov_gym" / sub,
                        ignore=shutil.ignore_patterns("agents"))  # fmt: skip
    return site


def edit(path: Path, anchor: str, insert: str, before: bool = False) -> None:
    """Insert ``insert`` after (or ``before``) the one place ``anchor`` in ``path``."""
    text = path.read_text()
    assert text.count(anchor) == 1, f"{path.name}: the recipe's place {anchor!r} moved"
    path.write_text(text.replace(anchor, insert + anchor if before else anchor + insert))


def run_in(site: Path, code: str) -> dict:
    """Run ``code`` with the copy ``site`` as the package; the JSON it prints last."""
    check = f"import rov_gym; assert rov_gym.__file__.startswith({str(site)!r})\n"
    env = {**os.environ, "PYTHONPATH": str(site)}
    done = subprocess.run([sys.executable, "-c", check + code], cwd=site, env=env,
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


class DepthHold:
    """The controller of the recipe: reads the config once, then acts on observations."""

    def __init__(self, env, kp: float = 40.0, kd: float = 80.0) -> None:
        config = env.unwrapped.config
        self.n_act, self.limit = config.n_act, config.vehicle.thrust_limit
        self.trim = hover_trim(config.vehicle)[list(config.active)]
        self.kp, self.kd = kp, kd

    def reset(self) -> None:
        pass

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        error = observation[obs.DEPTH] - observation[obs.reference_now(self.n_act)]
        # a positive thrust pushes down: too shallow (error < 0) or rising (w < 0) asks more
        force = -self.kp * error - self.kd * observation[obs.W]
        a = (self.trim + force / self.n_act) / self.limit
        return np.clip(a, -1.0, 1.0).astype(np.float32), state


class Idle(DepthHold):
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(self.n_act, np.float32), state


def test_the_doc_names_each_recipe_test():
    recipes = DOC.read_text().partition("## Recipes")[2].split("\n### ")[1:]
    assert len(recipes) == 4
    for recipe in recipes:
        names = re.findall(r"`(test_\w+)`", recipe)
        assert names, recipe.partition("\n")[0]
        for name in names:
            assert callable(globals().get(name)), name


def test_a_controller_is_scored_on_the_leaderboard():
    from rov_gym.eval import register_agent, run
    from rov_gym.eval.user_agents import unregister_agent

    register_agent("recipe-depth-hold", DepthHold, replace=True)
    register_agent("recipe-idle", Idle, replace=True)
    try:
        board = run(["recipe-depth-hold?kp=40", "recipe-idle"], scenarios=["paper"],
                    episodes=2, progress=False)  # fmt: skip
    finally:
        unregister_agent("recipe-depth-hold")
        unregister_agent("recipe-idle")
    rows = {s.agent: s for s in board.summaries}
    assert set(rows) == {"recipe-depth-hold?kp=40", "recipe-idle"} and not board.failures
    hold = rows["recipe-depth-hold?kp=40"]
    assert hold.episodes == 2 and board.agent_info["recipe-depth-hold?kp=40"]["parameters"] == {
        "kp": 40
    }
    # it tracks the dive: far better than doing nothing
    assert hold.means["mse_z"] < 0.5 * rows["recipe-idle"].means["mse_z"]
    assert board.ranked("paper")[0].agent == "recipe-depth-hold?kp=40"


@dataclasses.dataclass(frozen=True)
class HoldSettings(AgentSettings):
    """The settings of the recipe's classical controller: a depth gain, checked."""

    kp: float = 40.0
    kd: float | None = None  # None: critically damped on the heave mass, from kp

    def __post_init__(self) -> None:
        check_range("kp", self.kp, low=0.0)
        if self.kd is None:
            object.__setattr__(self, "kd", 2.0 * (self.kp * 136.57) ** 0.5)


class HoldAgent(ThrustAgent):
    """The recipe's classical controller: built from the task configuration and its settings."""

    name = "recipe-hold"
    settings_class = HoldSettings

    def __init__(self, config, settings: HoldSettings | None = None, **overrides) -> None:
        self.settings = self.build_settings(settings, overrides)
        self.config = EnvConfig.of(config)
        self.trim = hover_trim(self.config.vehicle)
        self.stats = AgentStats()

    def reset(self) -> None:
        pass

    def thrust(self, o: np.ndarray) -> np.ndarray:
        error = self.config.reference(o, 0)[0] - o[obs.DEPTH]
        force = self.settings.kp * error - self.settings.kd * o[obs.W]
        return self.trim + np.array([0.0, 0.0, 0.5, 0.5]) * force


def test_a_classical_controller_is_built_from_its_settings_and_registered(monkeypatch):
    from rov_gym.baselines import make_agent, register, registry
    from rov_gym.baselines.registry import _FACTORIES
    from rov_gym.eval import run

    register("recipe-hold", HoldAgent, replace=True)
    try:
        env = PoseiBoTDepthEnv(**SHORT)
        agent = make_agent("recipe-hold", env, kp=60.0)
        assert agent.settings == HoldSettings(kp=60.0) and agent.settings.kd > 0.0
        with pytest.raises(
            TypeError,
            match=r"unrecognized keywords for agent 'recipe-hold': \['ki'\]; allowed: kd, kp",
        ):
            make_agent("recipe-hold", env, ki=1.0)
        with pytest.raises(ParameterError, match="kp must lie in"):
            make_agent("recipe-hold", env, kp=-1.0)
        record = run_episode(agent, env, seed=0)
        idle = run_episode(Idle(env), env, seed=0)
        assert record.n_steps == idle.n_steps > 0
        assert (episode_metrics(record, env.config).mse_z
                < 0.5 * episode_metrics(idle, env.config).mse_z)  # fmt: skip
    finally:
        _FACTORIES.pop("recipe-hold", None)
    # a built-in: its module in baselines/ and its row in the registry's table, and the
    # leaderboard scores it by name, with parameters
    module = type(sys)("rov_gym.baselines.recipe_hold")
    module.HoldAgent = HoldAgent
    monkeypatch.setitem(sys.modules, module.__name__, module)
    row = registry.BuiltinAgent("recipe-hold", "recipe_hold", "HoldAgent")
    monkeypatch.setattr(registry, "BUILTIN_AGENTS", (*registry.BUILTIN_AGENTS, row))
    board = run(["recipe-hold?kp=60"], scenarios=[get_scenario("paper").with_overrides(**SHORT)],
                episodes=1, progress=False)  # fmt: skip
    (summary,) = board.summaries
    assert summary.agent == "recipe-hold?kp=60" and not board.failures
    info = board.agent_info["recipe-hold?kp=60"]
    assert info["class"] == "HoldAgent" and info["effective_parameters"]["kp"] == 60


def test_a_scenario_is_found_by_name_and_scored(monkeypatch):
    from rov_gym.scenarios import _scenario

    # step 1: an entry of SCENARIOS, its changes merged over the paper task
    changes = {"sensor": {"depth_noise_std": 0.05}, **SHORT}
    sc = _scenario("murky", 1, "the paper task with a noisier depth sensor", changes)
    monkeypatch.setitem(SCENARIOS, "murky", sc)
    assert resolve_scenarios(["murky"]) == [sc] and get_scenario("murky") is sc
    assert sc.env_kwargs["sensor"]["depth_noise_std"] == 0.05
    assert sc.env_kwargs["trajectory"] == PAPER_ENV_KWARGS["trajectory"]  # the rest is the paper's
    # step 2: pinned in tests/test_layers.py, and a change of its kwargs needs a new pin
    from test_layers import PINNED_VERSIONS, pin_problems

    assert pin_problems(SCENARIOS, PINNED_VERSIONS) == [
        f"murky: not pinned; pin (1, {sc.kwargs_hash!r})"
    ]
    pins = {**PINNED_VERSIONS, "murky": (1, sc.kwargs_hash)}
    assert pin_problems(SCENARIOS, pins) == []
    changed = Scenario("murky", 1, sc.description, merge_kwargs(sc.env_kwargs, {"pool_depth": 6.0}))
    assert "murky: its kwargs changed" in pin_problems({**SCENARIOS, "murky": changed}, pins)[0]
    board = run_leaderboard([AgentSpec("depth-hold", "factory", factory=DepthHold)],
                            resolve_scenarios(["murky"]), [0], progress=False)  # fmt: skip
    (summary,) = board.summaries
    assert (summary.scenario, summary.scenario_version) == ("murky", 1)
    doc = report.json_document(board)
    assert doc["rows"][0]["scenario"] == "murky"


#: A value other than the default for each env option, and one that is refused.
OPTION_VALUES = {
    "vehicle": ({"thrust_limit": 80.0}, {"thrust_limit": -1.0}),
    "sensor": ({"depth_noise_std": 0.03}, {"depth_noise_std": -1.0}),
    "trajectory": ({"end_depth": 2.5}, {"end_depth": -1.0}),
    "episode_duration": (12.0, -1.0),
    "control_period": (0.05, 0.0),
    "substeps": (2, 0),
    "action_mode": ("all", "up"),
    "preview_steps": (5, -1),
    "depth_weight": (10.0, -1.0),
    "pitch_weight": (0.1, -1.0),
    "thrust_weight": (0.02, -1.0),
    "initial_depth_spread": (0.1, -1.0),
    "initial_angle_spread": (2.0, -1.0),
    "pool_depth": (6.0, 0.0),
    "current": ({"velocity": [0.1, 0.0, 0.0]}, {"velocity": [9.0, 0.0, 0.0]}),
    "mismatch": ({"damping": 0.8}, {"damping": -1.0}),
    "randomize": ({"damping": 0.2}, {"damping": 2.0}),
    "actuation_delay": (0.2, 0.15),
    "random_dive": ({"end_depth": [2.0, 3.0]}, {"end_depth": [3.0, 2.0]}),
    "randomize_loop": ({"actuation_delay": [0.0, 0.2]}, {"actuation_delay": [0.2, 0.1]}),
}


def test_an_env_option_added_as_the_recipe_says_reaches_both_envs_and_the_kernel_row(tmp_path):
    site = package_copy(tmp_path)
    config, layout = site / "rov_gym" / "config.py", site / "rov_gym" / "kernel_layout.py"
    # step 1: the keyword and its default in TaskConfig.from_kwargs, its check a row of
    # SCALAR_OPTIONS, the field
    edit(config, "    ) -> TaskConfig:\n", "        recipe_gain: float = 1.0,\n", before=True)
    edit(config, "    OptionRange(\"actuation_delay\"",
         '    OptionRange("recipe_gain", 0.0, 10.0),\n', before=True)  # fmt: skip
    edit(config, "    randomize_loop: dict | None = None\n", "    recipe_gain: float = 1.0\n")
    # step 2: nothing in rov_gym/env.py; step 3: a row of TASK, filled in task_constants
    edit(
        layout, '    ("DECAYS", 0,', '    ("RECIPE_GAIN", 1, "the recipe\'s gain"),\n', before=True
    )
    edit(layout, '        "H": h,\n', '        "RECIPE_GAIN": config.recipe_gain,\n')
    out = run_in(
        site,
        """
import json
from rov_gym import kernel_layout
from rov_gym.config import TaskConfig
from rov_gym.env import PoseiBoTDepthEnv
from rov_gym.errors import ParameterError
from rov_gym.vector import PoseiBoTDepthVectorEnv
env, venv = PoseiBoTDepthEnv(recipe_gain=2.5), PoseiBoTDepthVectorEnv(2, recipe_gain=2.5)
try:
    PoseiBoTDepthEnv(recipe_gain=-1.0)
    refused = None
except ParameterError as e:
    refused = str(e)
cfg = env.config.kernel_constants()
print(json.dumps({"env": env.config.recipe_gain, "venv": venv.config.recipe_gain,
                  "default": TaskConfig.from_kwargs().recipe_gain, "refused": refused,
                  "slot": kernel_layout.C_RECIPE_GAIN, "cfg": cfg.tolist()}))
""",
    )
    assert (out["env"], out["venv"], out["default"]) == (2.5, 2.5, 1.0)
    assert "recipe_gain" in out["refused"] and "\n" not in out["refused"]
    cfg, slot = out["cfg"], out["slot"]
    assert cfg[slot] == 2.5
    # every other constant is where the layout now puts it, with the value it had
    from rov_gym import kernel_layout

    before = TaskConfig.from_kwargs().kernel_constants()
    assert slot == kernel_layout.C_DECAYS
    assert cfg[:slot] + cfg[slot + 1 :] == before.tolist()


def test_every_env_option_reaches_the_config_of_both_envs():
    options = [p for p in inspect.signature(TaskConfig.from_kwargs).parameters if p != "cls"]
    assert set(options) == set(OPTION_VALUES), "an option without a value in this test"
    for name, (good, bad) in OPTION_VALUES.items():
        expected = getattr(TaskConfig.from_kwargs(**{name: good}), name)
        assert expected != getattr(TaskConfig.from_kwargs(), name), name  # not the default
        env = PoseiBoTDepthEnv(**{name: good})
        venv = PoseiBoTDepthVectorEnv(2, **{name: good})
        try:
            assert getattr(env.config, name) == expected, name
            assert getattr(venv.config, name) == expected, name
        finally:
            env.close()
            venv.close()
        with pytest.raises(ParameterError) as e:
            PoseiBoTDepthEnv(**{name: bad})
        assert "\n" not in str(e.value), name
    # each has its line in the env's documented arguments
    arguments = PoseiBoTDepthEnv.__doc__.partition("## Arguments")[2].partition("## Version")[0]
    assert [n for n in options if f"``{n}``" not in arguments] == []


def test_a_metric_added_as_the_recipe_says_reaches_every_output(tmp_path):
    site = package_copy(tmp_path)
    metrics = site / "rov_gym" / "metrics.py"
    # step 1: the field of EpisodeMetrics, computed from the record in episode_metrics
    edit(metrics, "    step_us_p99: float = math.nan\n", "    final_ez: float = math.nan\n")
    edit(metrics, "        step_us_p99=1e6 * float(np.percentile(record.step_seconds, 99)),\n",
         "        final_ez=float(e[-1]),\n")  # fmt: skip
    # step 2: its name in METRICS, its unit in UNITS
    edit(metrics, '    "step_us_p99",\n)\n', '    "final_ez",\n', before=True)
    edit(metrics, '    "return": "1",\n', '    "final_ez": "m",\n')
    # step 3: a column of the Markdown tables; step 4: a figure of the training evaluations
    edit(site / "rov_gym" / "eval" / "tables.py", '    ("step_us_p99", "step p99 (µs)"),\n',
         '    ("final_ez", "final e_z (m)"),\n')  # fmt: skip
    edit(site / "rov_gym" / "train" / "evaluation.py", '"rms_trim", "return"', ', "final_ez"')
    out = run_in(
        site,
        """
import csv, io, json
import numpy as np
from rov_gym.eval import report
from rov_gym.eval.runner import run_leaderboard
from rov_gym.eval.specs import AgentSpec
from rov_gym.rollout import run_episode
from rov_gym.scenarios import get_scenario
from rov_gym.train.evaluation import evaluate
from rov_gym.baselines import make_agent

sc = get_scenario("paper").with_overrides(episode_duration=15.0)
board = run_leaderboard([AgentSpec("pd", "classical")], [sc], [0, 1], progress=False)
(summary,) = board.summaries
pd = make_agent("pd", sc.make_env())
figures = evaluate(lambda o: pd.predict(o)[0], "PoseiBoT-Depth-v0", sc.env_kwargs, [0, 1],
                   reset=pd.reset)
print(json.dumps({
    "episodes": [ep.final_ez for ep in summary.per_episode],
    "row": summary.row()["final_ez"], "ci": summary.row()["final_ez_ci95"],
    "json": report.json_document(board)["rows"][0]["final_ez"],
    "csv": next(csv.reader(io.StringIO(report.csv_text(board)))),
    "markdown": report.render_markdown(board),
    "evaluation": figures["final_ez"],
    "evaluation_episodes": [e["final_ez"] for e in figures["episodes"]],
}))
""",
    )
    final = out["episodes"]
    assert len(final) == 2 and all(0.0 < abs(x) < 0.5 for x in final)  # the last depth error
    assert out["row"] == pytest.approx(np.mean(final)) and out["ci"] is not None
    assert out["json"] == pytest.approx(out["row"], abs=1e-9)  # rounded in the JSON
    assert "final_ez [m]" in out["csv"] and "final e_z (m)" in out["markdown"]
    assert out["evaluation_episodes"] == final and out["evaluation"] == pytest.approx(
        np.mean(final)
    )


def test_every_metric_reaches_the_summaries_json_and_csv():
    names = {f.name for f in fields(EpisodeMetrics)}
    assert set(METRICS) <= names and set(METRICS) <= set(UNITS)
    assert {m for m, _ in report.COLUMNS} <= set(METRICS)
    board = run_leaderboard([AgentSpec("depth-hold", "factory", factory=DepthHold)],
                            [get_scenario("paper").with_overrides(**SHORT)], [0, 1],
                            progress=False)  # fmt: skip
    (summary,) = board.summaries
    assert isinstance(summary, Summary)
    row = summary.row()
    per_episode = summary.per_episode
    for m in METRICS:
        assert row[m] == pytest.approx(np.mean([getattr(ep, m) for ep in per_episode])), m
        assert f"{m}_ci95" in row, m
    json_row = report.json_document(board)["rows"][0]
    assert set(METRICS) <= set(json_row)
    header = next(csv.reader(io.StringIO(report.csv_text(board))))
    assert {f"{m} [{UNITS[m]}]" for m in METRICS} <= set(header)  # with its unit
