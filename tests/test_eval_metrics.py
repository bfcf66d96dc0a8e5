"""Leaderboard metrics: a hand-made episode, the task cost against the env's reward, 95 % CIs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rov_gym.eval.metrics import METRICS, episode_metrics, mean_ci95, summarize, t_quantile_975
from rov_gym.eval.runner import run_episode


def test_hand_made_episode():
    deg = math.pi / 180.0
    m = episode_metrics(
        seed=7,
        depth=[1.0, 1.2, 0.9],
        depth_ref=[1.1, 1.0, 1.0],
        pitch=[2.0 * deg, -1.0 * deg, 0.0],
        thrust=[[0, 0, 3.0, 4.0], [0, 0, -3.0, 0.0], [1.0, 0, 0.0, 4.0]],
        actions=[[0.2, 1.0], [-1.5, 0.0], [0.5, 0.998]],
        step_seconds=[1e-6, 2e-6, 3e-6],
        n_steps=3,
        depth_weight=100.0,
        pitch_weight=0.04,
        thrust_weight=0.01,
        trim=[0.0, 0.0, 1.0, 2.0],
    )
    e2 = [0.01, 0.04, 0.01]
    assert m.mse_z == pytest.approx(np.mean(e2))
    assert m.mse_pitch == pytest.approx((4.0 + 1.0 + 0.0) / 3)
    assert m.rms_t3 == pytest.approx(math.sqrt((9 + 9 + 0) / 3))
    assert m.rms_t4 == pytest.approx(math.sqrt((16 + 0 + 16) / 3))
    # about the trim (1, 2): T3 - 1 = 2, -4, -1 and T4 - 2 = 2, -2, 2
    assert m.rms_trim == pytest.approx(math.sqrt((4 + 16 + 1 + 4 + 4 + 4) / 6))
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


def test_early_termination_is_charged_like_the_reward():
    m = episode_metrics(
        seed=0,
        depth=[0.5],
        depth_ref=[0.5],
        pitch=[0.0],
        thrust=[[0, 0, 0, 0]],
        actions=[[0, 0]],
        step_seconds=[0.0],
        n_steps=10,
        depth_weight=100.0,
        pitch_weight=0.04,
        thrust_weight=0.01,
        terminated=True,
        termination_reason="surfaced",
    )
    assert m.cost == pytest.approx(100.0 * 9 / 10)
    assert m.terminated and m.termination_reason == "surfaced"


class _Constant:
    def __init__(self, value: float) -> None:
        self.value = value

    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.full(2, self.value, np.float32), state


@pytest.mark.parametrize("action, weights", [(0.0, {}), (0.03, {"depth_weight": 50.0})])
def test_task_cost_is_the_negated_mean_reward(action, weights):
    """The cost read from info with the env's weights equals -sum(reward) / n_steps, also when
    the episode ends early (zero thrust lets the positively buoyant vehicle surface)."""
    import rov_gym

    env = rov_gym.PoseiBoTDepthEnv(episode_duration=10.0, thrust_weight=0.02, **weights)
    metrics, _, _ = run_episode(_Constant(action), env, seed=3)
    rewards = []
    env.reset(seed=3)
    while True:
        _, r, term, trunc, _ = env.step(np.full(2, action, np.float32))
        rewards.append(r)
        if term or trunc:
            break
    assert metrics.steps == len(rewards)
    assert metrics.terminated == (action == 0.0)
    assert metrics.cost == pytest.approx(-sum(rewards) / env.n_steps, rel=1e-12)


def test_t_quantile_matches_scipy():
    stats = pytest.importorskip("scipy.stats")
    for df in [1, 2, 5, 9, 29, 30, 31, 45, 100, 1000]:
        assert t_quantile_975(df) == pytest.approx(stats.t.ppf(0.975, df), abs=2e-6)
    with pytest.raises(ValueError, match="degrees of freedom"):
        t_quantile_975(0)


def test_mean_ci95():
    values = [1.0, 2.0, 4.0, 5.0]
    mean, (lo, hi) = mean_ci95(values)
    half = 3.182446305284 * np.std(values, ddof=1) / 2.0
    assert mean == 3.0
    assert (lo, hi) == pytest.approx((3.0 - half, 3.0 + half))
    assert mean_ci95([2.5]) == (2.5, None)


def test_summary_row_has_the_issue_keys():
    eps = [
        episode_metrics(
            seed=s,
            depth=[1.0 + 0.1 * s],
            depth_ref=[1.0],
            pitch=[0.0],
            thrust=[[0, 0, s, s]],
            actions=[[0, 0]],
            step_seconds=[1e-5],
            n_steps=1,
            depth_weight=100.0,
            pitch_weight=0.04,
            thrust_weight=0.01,
        )
        for s in (2, 0, 1)
    ]
    row = summarize("a", "b", 1, eps).row()
    for key in ("agent", "scenario", "episodes", "mse_z", "mse_pitch", "rms_t3", "rms_t4"):
        assert key in row
    assert row["episodes"] == 3
    assert row["mse_z"] == pytest.approx(np.mean([0.0, 0.01, 0.04]))
    for m in METRICS:
        lo, hi = row[f"{m}_ci95"]
        assert lo <= row[m] <= hi


def test_hover_trim_holds_the_vehicle():
    from rov_gym.eval.metrics import hover_trim

    import rov_gym
    from rov_gym.dynamics import restoring_forces

    v = rov_gym.DEFAULT_VEHICLE
    t0 = hover_trim(v)
    tau = v.thrust_map @ t0
    g = restoring_forces(v, np.zeros(6))
    assert tau[2] == pytest.approx(g[2]) and tau[4] == pytest.approx(g[4], abs=1e-9)
    assert t0[0] == t0[1] == 0.0
    assert t0[2] + t0[3] == pytest.approx(v.buoyancy - v.weight)  # 4.3 N buoyant: push down
    try:
        from rov_gym.baselines.linearize import trim_thrust
    except ImportError:
        return
    np.testing.assert_allclose(t0, trim_thrust(v), atol=1e-9)
