"""baselines/lti.py: the one discrete LTI model, and controllers built from a task configuration."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym.baselines.base import EnvConfig
from rov_gym.baselines.condensed import build_model
from rov_gym.baselines.estimator import HeavePitchEstimator, linear_model
from rov_gym.baselines.lti import LTIModel
from rov_gym.baselines.mpc import MPCAgent
from rov_gym.errors import ParameterError


def _model(**changes) -> LTIModel:
    base = dict(a=np.eye(2), b=np.ones((2, 1)), c=np.eye(2), dt=0.1, state_names=("z", "w"),
                output_names=("z", "w"), channel="heave", n_base=2, lag=slice(2, 2))  # fmt: skip
    return LTIModel(**{**base, **changes})


def test_the_mpc_the_filter_and_the_offset_free_mpc_share_one_model_type() -> None:
    env = gym.make("PoseiBoT-Depth-v0")
    cfg = EnvConfig.from_env(env)
    models = [build_model(cfg, "heave", False, True), linear_model(cfg.vehicle, 0.1, "heave"),
              HeavePitchEstimator(cfg, cfg.sensor).model,
              make_offset_free(env).model]  # fmt: skip
    for m in models:
        assert type(m) is LTIModel and m.dt == cfg.control_period
        assert m.c.shape == (len(m.output_names), m.n) and m.d.shape == (m.c.shape[0], m.nu)
        with pytest.raises(ValueError, match="read-only"):
            m.a[0, 0] = 1.0
    assert models[-1].disturbance == slice(3, 4)  # the augmented model says where d sits


def make_offset_free(env):
    from rov_gym.baselines.offset_free import OffsetFreeMPCAgent

    return OffsetFreeMPCAgent(env, solver="daqp")


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"a": np.ones((2, 3))}, "A must be square"),
        ({"b": np.ones((3, 1))}, r"B must have shape \(2, \*\)"),
        ({"c": np.ones((1, 2))}, "output_names must name the 1 outputs"),
        ({"dt": 0.0}, "dt must be a finite sample time > 0 s"),
        ({"a": np.array([[np.nan, 0], [0, 1]])}, "A must be finite"),
        ({"channel": "roll"}, "channel must be one of"),
        ({"lag": slice(1, 5)}, "lag must be a slice within the 2 states"),
        ({"allocation": np.ones((3, 1))}, r"allocation must have shape \(4, 1\)"),
    ],
)
def test_a_bad_model_is_a_one_line_parameter_error(changes: dict, message: str) -> None:
    with pytest.raises(ParameterError, match=message) as info:
        _model(**changes)
    assert "\n" not in str(info.value)


def test_a_model_is_a_copy_of_the_arrays_it_was_given() -> None:
    a = np.eye(2)
    m = _model(a=a)
    a[0, 0] = 5.0
    assert m.a[0, 0] == 1.0
    assert m.replace(dt=0.2).dt == 0.2 and m.dt == 0.1


def test_an_agent_built_from_the_configuration_acts_as_one_built_from_the_env() -> None:
    env = gym.make("PoseiBoT-Depth-v0", actuation_delay=0.2)
    cfg = EnvConfig.from_env(env)
    assert (cfg.delay_steps, cfg.cruise_speed) == (2, pytest.approx(0.1))
    assert cfg.sensor is env.unwrapped.config.sensor
    a, b = MPCAgent(env, solver="daqp"), MPCAgent(cfg, solver="daqp")
    obs, _ = env.reset(seed=3)
    for _ in range(15):
        act_a, _ = a.predict(obs)
        act_b, _ = b.predict(obs)
        np.testing.assert_array_equal(act_a, act_b)
        obs, *_ = env.step(act_a)


def test_an_identified_vehicle_reaches_the_mpc_as_data() -> None:
    env = gym.make("PoseiBoT-Depth-v0")
    cfg = EnvConfig.from_env(env)
    heavy = cfg.vehicle.replace(mass=cfg.vehicle.mass * 1.5, thrust_limit=80.0)
    model_cfg = cfg.with_vehicle(heavy)
    assert model_cfg.vehicle is heavy and model_cfg.thrust_limit == 80.0
    assert dataclasses.replace(model_cfg, vehicle=cfg.vehicle, thrust_limit=cfg.thrust_limit) == cfg
    mpc = MPCAgent(model_cfg, solver="daqp")
    nominal = MPCAgent(cfg, solver="daqp")
    assert mpc.config.vehicle is heavy
    assert mpc.model.b[1, 0] < nominal.model.b[1, 0]  # heavier: less heave per newton
    assert mpc.heave_mass > nominal.heave_mass
