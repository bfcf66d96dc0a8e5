"""``randomize_loop``: the control period and the actuation delay drawn per episode."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rov_gym  # noqa: F401
from rov_gym import PoseiBoTDepthEnv
from rov_gym.errors import ParameterError
from rov_gym.scenarios import get_scenario

LOOP = {"control_period": [0.1, 0.25], "actuation_delay": [0.0, 0.3]}
QUIET = {"depth_noise_std": 0.0, "attitude_noise_std": 0.0, "rate_noise_std": 0.0,
         "velocity_noise_std": 0.0}  # fmt: skip


def _episode(env: PoseiBoTDepthEnv, seed: int) -> tuple[list, dict]:
    obs, _ = env.reset(seed=seed)
    out, info = [obs], {}
    while True:
        obs, _, term, trunc, info = env.step(np.zeros(2, np.float32) + 0.02)
        out.append(obs)
        if term or trunc:
            return out, info


def test_each_episode_runs_at_its_own_period_for_the_whole_duration():
    env = PoseiBoTDepthEnv(episode_duration=3.0, randomize_loop=LOOP)
    lengths = {}
    for seed in range(6):
        obs, info = _episode(env, seed)
        dt = env.unwrapped._sim.dt[0]
        assert 0.1 <= dt <= 0.25
        assert len(obs) - 1 == round(3.0 / dt) == info["step"]
        assert info["time"] == pytest.approx(info["step"] * dt)
        lengths[seed] = len(obs)
    assert len(set(lengths.values())) > 2  # the periods differ between episodes
    again, _ = _episode(env, 3)
    assert len(again) == lengths[3]  # and a seed fixes them


def test_an_episode_is_the_env_built_at_its_drawn_period_and_delay():
    # noise-free sensors: the two extra uniforms of the reset move no other number, so the
    # randomized episode must equal the fixed env at the drawn period and delay
    kwargs = {"episode_duration": 4.0, "sensor": QUIET}
    env = PoseiBoTDepthEnv(randomize_loop=LOOP, **kwargs)
    checked = 0
    for seed in range(4):
        obs, _ = _episode(env, seed)
        dt, delay = env.unwrapped._sim.dt[0], env.unwrapped._sim.delay_steps[0]
        fixed = PoseiBoTDepthEnv(control_period=float(dt), actuation_delay=float(delay * dt),
                                 **kwargs)  # fmt: skip
        ref, _ = _episode(fixed, seed)
        assert len(ref) == len(obs)
        np.testing.assert_allclose(np.array(obs), np.array(ref), rtol=0, atol=1e-12)
        checked += delay > 0
    assert checked  # at least one episode had a delay


@pytest.mark.parametrize(
    "loop, match",
    [
        ({"period": [0.1, 0.2]}, "unknown keys"),
        ({"control_period": [0.2, 0.1]}, "low <= high"),
        ({"control_period": [0.05, 0.2]}, "control_period must be the range's low end"),
        ({"control_period": 0.1}, "a pair"),
        ({"actuation_delay": [0.0, float("nan")]}, "low <= high"),
        ({"actuation_delay": [0.0, 60.0]}, "below episode_duration"),
        ("fast", "must be a mapping"),
    ],
)
def test_bad_options_are_refused_in_one_line(loop, match):
    with pytest.raises(ParameterError, match=match) as e:
        PoseiBoTDepthEnv(randomize_loop=loop)
    assert "\n" not in str(e.value)
    with pytest.raises(ParameterError, match="replaces actuation_delay"):
        PoseiBoTDepthEnv(actuation_delay=0.2, randomize_loop={"actuation_delay": [0.0, 0.2]})


def test_the_randomized_loop_scenario_adds_the_loop_to_randomized():
    loop = get_scenario("randomized-loop").env_kwargs
    base = get_scenario("randomized").env_kwargs
    assert loop["randomize"] == base["randomize"] and loop["randomize_loop"] == LOOP
    assert loop["random_dive"] and loop["current"]["gauss_markov_std"] > 0
    assert loop["sensor"]["dropout_rate"] > 0
    env = gym.make("PoseiBoT-Depth-v0", scenario="randomized-loop")
    assert env.unwrapped.n_steps == 600  # the shortest period sizes the episode
    env.reset(seed=0)


def test_the_discounted_termination_refuses_a_randomized_period():
    # the env charges each remaining step of the episode's own length; the transform's
    # correction assumes the nominal length and would make leaving the pool pay
    from rov_gym.wrappers import Wrapped

    with pytest.raises(ValueError, match="DiscountedTermination assumes every episode"):
        Wrapped(PoseiBoTDepthEnv(randomize_loop=LOOP), [{"name": "DiscountedTermination"}])
    Wrapped(
        PoseiBoTDepthEnv(randomize_loop={"actuation_delay": [0.0, 0.3]}),
        [{"name": "DiscountedTermination"}],
    )  # fmt: skip  (the delay alone keeps the length)
