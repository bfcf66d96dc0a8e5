"""Metrics of an episode record, the task cost against the env's reward, interval estimates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rov_gym import PoseiBoTDepthEnv
from rov_gym.config import TaskConfig
from rov_gym.dynamics import hover_trim, restoring_forces
from rov_gym.metrics import METRICS, UNITS, episode_metrics, summarize
from rov_gym.rollout import EpisodeRecord, run_episode
from rov_gym.stats import bootstrap_mean_ci, iqm, stratified_bootstrap_ci
from rov_gym.vehicle import DEFAULT_VEHICLE


def record(depth, depth_ref, pitch, thrust, actions, n_steps=None, terminated=False, seed=0,
           seconds=None, rewards=None):  # fmt: skip
    n = len(depth)
    return EpisodeRecord(
        seed=seed,
        n_steps=n if n_steps is None else n_steps,
        time=0.1 * np.arange(1, n + 1),
        depth=np.asarray(depth, float),
        depth_ref=np.asarray(depth_ref, float),
        pitch=np.asarray(pitch, float),
        thrust=np.asarray(thrust, float),
        actions=np.asarray(actions, float),
        rewards=np.zeros(n) if rewards is None else np.asarray(rewards, float),
        step_seconds=np.full(n, 1e-6) if seconds is None else np.asarray(seconds, float),
        terminated=terminated,
        termination_reason="surfaced" if terminated else "",
        start={"time": 0.0, "depth": depth[0], "depth_ref": depth_ref[0], "thrust": np.zeros(4)},
    )


CONFIG = TaskConfig.from_kwargs()


def test_hand_made_episode():
    deg = math.pi / 180.0
    rec = record(
        [1.0, 1.2, 0.9],
        [1.1, 1.0, 1.0],
        [2.0 * deg, -1.0 * deg, 0.0],
        [[0, 0, 3.0, 4.0], [0, 0, -3.0, 0.0], [1.0, 0, 0.0, 4.0]],
        [[0.2, 1.0], [-1.5, 0.0], [0.5, 0.998]],
        seed=7,
        seconds=[1e-6, 2e-6, 3e-6],
    )
    m = episode_metrics(rec, CONFIG)
    e2 = [0.01, 0.04, 0.01]
    assert m.mse_z == pytest.approx(np.mean(e2))
    assert m.mse_pitch == pytest.approx((4.0 + 1.0 + 0.0) / 3)
    assert m.rms_t3 == pytest.approx(math.sqrt((9 + 9 + 0) / 3))
    assert m.rms_t4 == pytest.approx(math.sqrt((16 + 0 + 16) / 3))
    t0 = hover_trim(DEFAULT_VEHICLE)
    dev = np.array([[3.0, 4.0], [-3.0, 0.0], [0.0, 4.0]]) - t0[2:4]
    assert m.rms_trim == pytest.approx(math.sqrt(np.mean(dev**2)))
    assert m.max_abs_ez == pytest.approx(0.2)
    # steps 1 (1.0) and 2 (-1.5 clipped) saturate; 0.998 is below the 0.999 level
    assert m.saturation == pytest.approx(2 / 3)
    assert m.step_us == pytest.approx(2.0)
    step_costs = [
        100 * 0.01 + 0.04 * 4 + 0.01 * (9 + 16 + 0),
        100 * 0.04 + 0.04 * 1 + 0.01 * 9,
        100 * 0.01 + 0.0 + 0.01 * (1 + 16),
    ]
    assert m.cost == pytest.approx(np.mean(step_costs))
    assert not m.terminated and m.steps == 3 and m.seed == 7
    assert set(METRICS) <= set(UNITS)


def test_rms_about_trim_is_zero_at_hover():
    t0 = hover_trim(DEFAULT_VEHICLE)
    rec = record([1.0] * 4, [1.0] * 4, [0.0] * 4, [t0] * 4, [[0, 0]] * 4)
    assert episode_metrics(rec, CONFIG).rms_trim < 1e-12


def test_early_termination_is_charged_like_the_reward():
    rec = record([0.5], [0.5], [0.0], [[0, 0, 0, 0]], [[0, 0]], n_steps=10, terminated=True)
    m = episode_metrics(rec, CONFIG)
    assert m.cost == pytest.approx(100.0 * 9 / 10)
    assert m.terminated and m.termination_reason == "surfaced"


class Constant:
    def __init__(self, value: float) -> None:
        self.value = value

    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.full(2, self.value, np.float32), state


@pytest.mark.parametrize(
    "action, kwargs",
    [(0.0, {}), (0.03, {"depth_weight": 50.0}), (0.03, {"mismatch": {"thrust_gain": 0.85}})],
)
def test_task_cost_is_the_negated_mean_reward(action, kwargs):
    """The cost read from the record with the env's weights equals -sum(reward) / n_steps,
    also when the episode ends early (zero thrust lets the buoyant vehicle surface) and when
    the thrusters produce less than the command (the reward charges the produced thrust)."""
    env = PoseiBoTDepthEnv(episode_duration=10.0, thrust_weight=0.02, **kwargs)
    rec = run_episode(Constant(action), env, seed=3)
    m = episode_metrics(rec, env.config)
    assert m.terminated == (action == 0.0)
    assert m.cost == pytest.approx(-rec.rewards.sum() / env.config.n_steps, rel=1e-12)
    assert m.as_dict()["return"] == pytest.approx(rec.rewards.sum())


def test_summary_row_has_the_issue_keys_and_per_episode_values():
    eps = [
        episode_metrics(record([1.0 + 0.1 * s], [1.0], [0.0], [[0, 0, s, s]], [[0, 0]], seed=s),
                        CONFIG)
        for s in (2, 0, 1)
    ]  # fmt: skip
    s = summarize("a", "b", 1, eps)
    row = s.row()
    for key in ("agent", "scenario", "episodes", "mse_z", "mse_pitch", "rms_t3", "rms_t4"):
        assert key in row
    assert row["episodes"] == 3
    assert row["mse_z"] == pytest.approx(np.mean([0.0, 0.01, 0.04]))
    assert [e.seed for e in s.per_episode] == [0, 1, 2]
    for m in METRICS:
        lo, hi = row[f"{m}_ci95"]
        assert lo <= row[m] <= hi


def test_hover_trim_holds_the_vehicle():
    v = DEFAULT_VEHICLE
    t0 = hover_trim(v)
    tau = v.thrust_map @ t0
    g = restoring_forces(v, np.zeros(6))
    assert tau[2] == pytest.approx(g[2]) and tau[4] == pytest.approx(g[4], abs=1e-9)
    assert t0[0] == t0[1] == 0.0
    assert t0[2] + t0[3] == pytest.approx(v.buoyancy - v.weight)  # 4.3 N buoyant: push down
    from rov_gym.baselines.linearize import trim_thrust

    np.testing.assert_array_equal(t0, trim_thrust(v))  # one definition


def test_bootstrap_interval_respects_the_support():
    # a t interval of these MSEs would reach below zero; the bootstrap stays within them
    values = [1e-4, 2e-4, 1.5e-4, 0.05]
    mean, (lo, hi) = bootstrap_mean_ci(values)
    t_half = 3.182 * np.std(values, ddof=1) / 2.0
    assert mean - t_half < 0.0 < lo <= mean <= hi <= max(values)
    assert bootstrap_mean_ci(values) == (mean, (lo, hi))  # seeded: the same every time
    assert bootstrap_mean_ci([2.5]) == (2.5, None)


def test_iqm_is_rliables_trimmed_mean():
    scipy_stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(0)
    for n in (1, 3, 4, 5, 8, 10, 13):
        x = rng.normal(size=n)
        assert iqm(x) == pytest.approx(scipy_stats.trim_mean(x, 0.25))
    assert iqm([1.0, 2.0, 3.0, 100.0]) == pytest.approx(2.5)  # the outlier run is trimmed


def test_stratified_bootstrap_over_runs():
    rng = np.random.default_rng(1)
    runs = rng.gamma(2.0, size=(5, 10))
    value, (lo, hi) = stratified_bootstrap_ci(runs)
    assert value == pytest.approx(iqm(runs.mean(axis=1)))
    assert lo <= value <= hi
    one, (a, b) = stratified_bootstrap_ci(runs[:1])  # one run: the seeds are resampled
    assert one == pytest.approx(runs[0].mean()) and a < one < b
    with pytest.raises(ValueError, match="runs, episodes"):
        stratified_bootstrap_ci([1.0, 2.0])
