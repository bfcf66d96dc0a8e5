"""rov_gym.config: the env's arguments validated into a TaskConfig, and what follows from them."""

from __future__ import annotations

import numpy as np
import pytest

from rov_gym import obs
from rov_gym.config import (
    ACTION_MODES,
    RANDOM_DIVE_KEYS,
    TaskConfig,
    episode_steps,
    lspb_from_unit,
)
from rov_gym.errors import ParameterError
from rov_gym.scenarios import MISMATCH
from rov_gym.trajectory import LSPB


def test_episode_steps_rounds_and_is_at_least_one():
    assert episode_steps(60.0, 0.1) == 600
    assert episode_steps(1.0, 0.3) == 3  # 3.33 rounds down
    assert episode_steps(1.0, 0.4) == 2  # 2.5 rounds to even
    assert episode_steps(0.01, 0.1) == 1


@pytest.mark.parametrize("mode", sorted(ACTION_MODES))
def test_derived_sizes_follow_the_arguments(mode):
    cfg = TaskConfig.from_kwargs(episode_duration=3.0, control_period=0.2, preview_steps=4,
                                 action_mode=mode, actuation_delay=0.4)  # fmt: skip
    assert cfg.n_steps == 15 and cfg.delay_steps == 2
    assert cfg.active == ACTION_MODES[mode] and cfg.n_act == len(ACTION_MODES[mode])
    assert cfg.n_obs == obs.size(cfg.n_act, 4) == cfg.observation_low.shape[0]
    np.testing.assert_allclose(cfg.times, 0.2 * np.arange(15 + 4 + 1))
    # the preview of the reference is bounded by the pool, the rest is symmetric
    preview = obs.preview(cfg.n_act)
    assert np.all(cfg.observation_low[preview] == 0.0)
    assert np.all(cfg.observation_high[preview] == cfg.pool_depth)


def test_reference_is_the_trajectory_at_the_control_steps_and_read_only():
    dive = {"start_depth": 1.0, "end_depth": 2.0, "start_time": 1.0, "duration": 2.0,
            "blend_time": 0.5}  # fmt: skip
    cfg = TaskConfig.from_kwargs(trajectory=dive, episode_duration=5.0, preview_steps=3)
    np.testing.assert_array_equal(cfg.reference, LSPB(**dive)(cfg.times)[0])
    assert cfg.reference[0] == 1.0 and cfg.reference[-1] == 2.0
    for arr in (cfg.reference, cfg.times, cfg.observation_low, cfg.observation_high):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0.0


def test_mismatch_builds_the_plant_and_faults_set_the_flag():
    nominal = TaskConfig.from_kwargs()
    assert nominal.plant == nominal.vehicle and not nominal.faulty
    cfg = TaskConfig.from_kwargs(mismatch=MISMATCH, sensor={"corrupt_rate": 0.01})
    assert cfg.vehicle == nominal.vehicle  # the model the controllers see stays nominal
    assert cfg.plant.thrust_gain == pytest.approx(MISMATCH["thrust_gain"])
    assert cfg.plant.added_mass[2] == pytest.approx(
        MISMATCH["added_mass"] * nominal.vehicle.added_mass[2]
    )
    assert cfg.faulty


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"control_period": 0.1, "actuation_delay": 0.15}, "multiple of control_period"),
        ({"action_mode": "sideways"}, "action_mode must be one of"),
        ({"episode_duration": 0.05}, "episode_duration"),
        ({"episode_duration": 1e6, "control_period": 1e-3}, "at most 1000000 steps"),
        ({"trajectory": {"end_depth": 5.5}}, "end_depth must lie in (0, pool_depth)"),
        ({"trajectory": {"end_depth": 4.9}}, "deepest CG depth the pressure sensors"),
        ({"current": {"speed": 1.0}}, "current has unknown keys ['speed']"),
        ({"random_dive": {"duration": [30.0, 20.0]}}, "lo <= hi"),
        ({"random_dive": {"depth": [1.0, 2.0]}}, "random_dive has unknown keys ['depth']"),
        ({"random_dive": {"end_depth": [1.0, 5.5]}}, "random_dive.end_depth must lie in"),
    ],
)
def test_bad_arguments_are_refused_naming_what_is_allowed(kwargs, message):
    with pytest.raises(ParameterError) as e:
        TaskConfig.from_kwargs(**kwargs)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_current_and_its_gauss_markov_part():
    assert TaskConfig.from_kwargs().current is None
    still = TaskConfig.from_kwargs(current={"velocity": [0.1, 0.0, 0.0]})
    assert still.current["velocity"] == (0.1, 0.0, 0.0) and not still.gauss_markov
    moving = TaskConfig.from_kwargs(current={"gauss_markov_std": 0.05})
    assert moving.gauss_markov and moving.current["gauss_markov_time"] == 60.0


def test_random_dive_ranges_and_the_dive_drawn_from_them():
    cfg = TaskConfig.from_kwargs(random_dive={"end_depth": [2.0, 4.0], "duration": [20, 40]})
    rd = cfg.random_dive
    assert set(rd) == set(RANDOM_DIVE_KEYS)
    nominal = LSPB()
    assert rd["start_depth"] == (nominal.start_depth, nominal.start_depth)  # not drawn: fixed
    low = lspb_from_unit(rd, [-1.0] * len(RANDOM_DIVE_KEYS))
    high = lspb_from_unit(rd, [1.0] * len(RANDOM_DIVE_KEYS))
    mid = lspb_from_unit(rd, [0.0] * len(RANDOM_DIVE_KEYS))
    assert (low.end_depth, high.end_depth, mid.end_depth) == (2.0, 4.0, 3.0)
    assert (low.duration, high.duration) == (20.0, 40.0)
    # the blend stays the same share of half the duration as the fixed trajectory's
    share = nominal.blend_time / (0.5 * nominal.duration)
    assert high.blend_time == pytest.approx(share * 0.5 * 40.0)
    with pytest.raises(ValueError):
        lspb_from_unit(rd, [0.0] * (len(RANDOM_DIVE_KEYS) - 1))
