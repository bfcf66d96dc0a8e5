"""The recipes of docs/architecture.md, done as they say: a controller, a scenario, an env
option and a metric."""

from __future__ import annotations

import csv
import dataclasses
import inspect
import io
import re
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

DOC = Path(__file__).resolve().parent.parent / "docs" / "architecture.md"
SHORT = {"episode_duration": 15.0}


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
    text = DOC.read_text()
    for name in re.findall(r"Test: `(test_\w+)`", text) + re.findall(r"`(test_\w+)` checks", text):
        assert name in globals(), name
    assert len(re.findall(r"^### ", text, flags=re.M)) == 4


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

    def __init__(self, config, settings: HoldSettings | None = None, **overrides) -> None:
        self.settings = HoldSettings.build(settings, overrides, agent=self.name)
        self.config = EnvConfig.of(config)
        self.trim = hover_trim(self.config.vehicle)
        self.stats = AgentStats()

    def reset(self) -> None:
        pass

    def thrust(self, o: np.ndarray) -> np.ndarray:
        error = self.config.reference(o, 0)[0] - o[obs.DEPTH]
        force = self.settings.kp * error - self.settings.kd * o[obs.W]
        return self.trim + np.array([0.0, 0.0, 0.5, 0.5]) * force


def test_a_classical_controller_is_built_from_its_settings_and_registered():
    from rov_gym.baselines import make_agent, register
    from rov_gym.baselines.registry import _FACTORIES

    register("recipe-hold", HoldAgent, replace=True)
    try:
        env = PoseiBoTDepthEnv(**SHORT)
        agent = make_agent("recipe-hold", env, kp=60.0)
        assert agent.settings == HoldSettings(kp=60.0) and agent.settings.kd > 0.0
        with pytest.raises(TypeError, match=r"unrecognized keywords .*\['ki'\]; allowed: kd, kp"):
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


def test_a_scenario_is_found_by_name_and_scored(monkeypatch):
    changes = {"sensor": {"depth_noise_std": 0.05}, **SHORT}
    sc = Scenario("murky", 1, "the paper task with a noisier depth sensor",
                  merge_kwargs(PAPER_ENV_KWARGS, changes))  # fmt: skip
    monkeypatch.setitem(SCENARIOS, "murky", sc)
    assert resolve_scenarios(["murky"]) == [sc] and get_scenario("murky") is sc
    assert sc.env_kwargs["sensor"]["depth_noise_std"] == 0.05
    assert sc.env_kwargs["trajectory"] == PAPER_ENV_KWARGS["trajectory"]  # the rest is the paper's
    assert re.fullmatch(r"[0-9a-f]{12}", sc.kwargs_hash)  # what tests/test_layers.py pins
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
