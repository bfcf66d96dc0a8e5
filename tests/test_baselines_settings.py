"""baselines/settings.py: frozen, validated settings; make_agent's overrides map onto them."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym.baselines import AGENT_NAMES, make_agent
from rov_gym.baselines.base import EnvConfig
from rov_gym.baselines.mpc import MPCAgent
from rov_gym.baselines.pd import PDAgent
from rov_gym.baselines.settings import (
    EstimatingMPCSettings,
    MPCSettings,
    PDSettings,
    PIDFFSettings,
    PIDSettings,
)
from rov_gym.baselines.tuned import tuned_defaults
from rov_gym.errors import ParameterError, UnknownParameterError


@pytest.fixture(scope="module")
def env():
    return gym.make("PoseiBoT-Depth-v0")


@pytest.mark.parametrize("name", AGENT_NAMES)
def test_an_unknown_override_is_one_line_listing_the_allowed_keys(env, name: str) -> None:
    with pytest.raises(UnknownParameterError) as info:
        make_agent(name, env, no_such_key=1.0)
    msg = str(info.value)
    assert "\n" not in msg and "no_such_key" in msg and "allowed: " in msg
    allowed = msg.split("allowed: ")[1].split(", ")
    assert isinstance(info.value, TypeError) and isinstance(info.value, ValueError)
    assert ONE_ALLOWED_KEY[name] in allowed and "no_such_key" not in allowed


#: A key each agent takes (its own, or its settings').
ONE_ALLOWED_KEY = {"pd": "kp", "pid": "ki", "pid-ff": "lead", "pid-ff-kf": "force_noise",
                   "mpc": "horizon", "mpc-pd": "pd_gains", "penalty-mpc": "penalty_weight",
                   "lqr-preview": "horizon", "mpc-task": "move_weight", "mpc-kf": "sensor_model",
                   "mpc-offset-free": "depth_gate"}  # fmt: skip


@pytest.mark.parametrize(
    ("name", "override", "message"),
    [
        ("pd", {"kp": -1.0}, r"kp must lie in \[0.0, inf\]"),
        ("pd", {"derivative": "central"}, "derivative must be one of"),
        ("pid", {"ki": float("nan")}, "ki must lie in"),
        ("pid-ff", {"lead": -0.1}, "lead must lie in"),
        ("mpc", {"horizon": 0}, r"horizon \(N_P\) must lie in \[1, 10000\]"),
        ("mpc", {"control_horizon": 50}, r"control_horizon .* must lie in \[1, 20\]"),
        ("mpc", {"move_weight": 0.0}, r"move_weight \(R\) must lie in \(0.0, inf\]"),
        ("mpc", {"interface": "ctypes"}, "interface must be one of"),
        ("mpc", {"solver": "no-such-solver"}, "not installed for qpsolvers; available"),
        ("mpc", {"model": "roll"}, "model must be one of"),
        ("mpc-kf", {"sensor_model": "true"}, "sensor_model must be one of"),
        ("mpc-kf", {"estimator": "ukf"}, "estimator must be one of"),
        ("mpc-offset-free", {"disturbance": False}, "always has its disturbance model"),
    ],
)
def test_a_bad_setting_is_a_one_line_parameter_error(env, name, override, message) -> None:
    with pytest.raises(ParameterError, match=message) as info:
        make_agent(name, env, **override)
    assert "\n" not in str(info.value)


def test_settings_are_frozen_and_their_defaults_are_the_tuned_data() -> None:
    s = MPCSettings()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.horizon = 30  # type: ignore[misc]
    tuned = tuned_defaults("mpc")
    assert (s.depth_weight, s.move_weight) == (tuned["depth_weight"], tuned["move_weight"])
    assert MPCSettings(depth_weight=5.0).depth_weight == 5.0
    ff = PIDFFSettings().resolved("pid-ff-kf")
    assert ff.kp == tuned_defaults("pid-ff-kf")["kp"] != tuned_defaults("pid-ff")["kp"]
    assert PIDSettings().ki > 0.0 and PDSettings().kp == 20.9
    assert EstimatingMPCSettings(model="some/identified.json").model == "some/identified.json"


def test_a_settings_object_and_the_same_overrides_build_the_same_agent(env) -> None:
    cfg = EnvConfig.from_env(env)
    by_object = MPCAgent(cfg, MPCSettings(solver="daqp", horizon=12, control_horizon=4))
    by_keys = make_agent("mpc", env, solver="daqp", horizon=12, control_horizon=4)
    assert by_object.settings == by_keys.settings
    np.testing.assert_array_equal(by_object.qp.p, by_keys.qp.p)
    assert make_agent("pd", env, kp=60).settings == PDAgent(cfg, PDSettings(kp=60)).settings
    pd = PDAgent(cfg, PDSettings(kp=60.0), kd=10.0)  # overrides go over the object
    assert (pd.settings.kp, pd.settings.kd) == (60.0, 10.0)
    with pytest.raises(ParameterError, match="must be a PDSettings"):
        PDAgent(cfg, MPCSettings())
