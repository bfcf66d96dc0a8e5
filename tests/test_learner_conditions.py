"""The learner's conditions: a physical action range, the loop of each episode, the
discount per second, and residual agents (a classical controller plus a bounded correction)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import rov_gym  # noqa: E402, F401
from rov_gym.baselines import make_agent  # noqa: E402
from rov_gym.dynamics import hover_trim  # noqa: E402
from rov_gym.errors import ParameterError  # noqa: E402
from rov_gym.loop_randomization import episode_config  # noqa: E402
from rov_gym.rollout import run_batch, run_episode  # noqa: E402
from rov_gym.scenarios import SUITES, get_scenario  # noqa: E402
from rov_gym.train.agent_io import AgentFormatError, load_agent, save_agent  # noqa: E402
from rov_gym.train.residual import EnvView, ResidualAction  # noqa: E402
from rov_gym.wrappers import (  # noqa: E402
    DiscountedTermination,
    ErrorIntegral,
    LoopObservation,
    ThrustLagEstimate,
    TrimAction,
    Wrapped,
    episode_loops,
    from_specs,
    vec_wrapped,
)

SHIPPED = Path(__file__).resolve().parents[1] / "eval" / "agents"
ENV_ID = "PoseiBoT-Depth-v0"
#: The nominal vehicle's hover trim of T3 and T4 (N), recorded as data: the action range
#: every family had before it followed the env it acts on (2.14 N +- scale, whatever the payload).
NOMINAL_TRIM = [2.140138348340412, 2.164221272840239]
RECORDED_TRIM = [{"name": "TrimAction", "kwargs": {"scale": 20.0, "trim": NOMINAL_TRIM,
                                                   "limit": 100.0}},
                 {"name": "RelativeObservation"}]  # fmt: skip
LOOP_KWARGS = {"control_period": 0.1,
               "randomize_loop": {"control_period": [0.1, 0.25], "actuation_delay": [0.0, 0.3]}}  # fmt: skip


def _agent_dir(tmp_path: Path, specs: list, env_kwargs: dict, zero: bool = False) -> Path:
    """A PPO agent directory trained through ``specs`` for 0 steps (``zero``: its
    deterministic action is exactly 0)."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = gym.make(ENV_ID, **env_kwargs)
    wrapped = Wrapped(env, specs)
    model = PPO("MlpPolicy", DummyVecEnv([lambda: wrapped]), policy_kwargs={"net_arch": [8]},
                seed=1, device="cpu")  # fmt: skip
    if zero:
        model.policy.action_net.weight.data.zero_()
        model.policy.action_net.bias.data.zero_()
    return save_agent(tmp_path / "agent", algo="ppo", model=model, vec_normalize=None,
                      env_id=ENV_ID, env_kwargs=env_kwargs, hyperparameters={}, seed=1,
                      timesteps=0, wrappers=wrapped.pipeline.specs())  # fmt: skip


# ------------------------------------------------------------ the physical action range
def test_a_learned_agent_reaches_the_hover_thrust_of_every_default_scenario(tmp_path):
    specs = [{"name": "TrimAction", "kwargs": {"scale": 20.0, "from_env": True}},
             {"name": "RelativeObservation"}]  # fmt: skip
    agent = load_agent(_agent_dir(tmp_path, specs, {}))
    assert json.loads((agent.path / "wrappers.json").read_text())[0]["kwargs"]["from_env"]
    # an agent with the nominal trim recorded (as every family was before the physical range)
    shipped = load_agent(_agent_dir(tmp_path / "recorded", RECORDED_TRIM, {}))
    retrained = load_agent(SHIPPED / "ppo" / "seed_0")
    reached_by_shipped = []
    for name in SUITES["default"].scenarios:
        env = get_scenario(name).make_env()
        config = env.unwrapped.config
        hover = hover_trim(config.vehicle)[list(config.active)]
        limit = config.vehicle.thrust_limit
        bound = agent.for_env(env)
        # the action 0 asks for the hover thrust, and the box spans +-20 N about it
        np.testing.assert_allclose(bound.pipeline.action(np.zeros(2)) * limit, hover, atol=1e-4)
        low, high = (bound.pipeline.action(np.full(2, s)) * limit for s in (-1.0, 1.0))
        np.testing.assert_allclose(high - low, 40.0, atol=1e-3)
        # the recorded nominal trim of a shipped agent reaches only 2.14 +- 20 N
        lo, hi = (shipped.for_env(env).pipeline.action(np.full(2, s)) * limit for s in (-1, 1))
        reached_by_shipped.append(bool(np.all((lo <= hover) & (hover <= hi))))
        # the retrained ppo asks for this env's hover thrust with its action 0
        own = retrained.for_env(env).pipeline.action(np.zeros(2)) * limit
        np.testing.assert_allclose(own, hover, atol=1e-4)
    assert reached_by_shipped.count(False) == 1  # heavy-payload's -71.5 N
    assert not reached_by_shipped[SUITES["default"].scenarios.index("heavy-payload")]


def test_an_agent_with_a_recorded_trim_acts_as_recorded_on_every_env(tmp_path):
    agent = load_agent(_agent_dir(tmp_path, RECORDED_TRIM, {}))
    env = get_scenario("heavy-payload").make_env()
    assert agent.for_env(env) is agent  # nothing follows the env: the recorded offset
    trim = agent.pipeline.transforms[0]
    assert trim.name == "TrimAction" and not trim.from_env
    np.testing.assert_allclose(trim.trim, NOMINAL_TRIM)


def test_the_retrained_families_take_the_trim_of_the_env_they_act_on():
    env = get_scenario("heavy-payload").make_env()
    hover = hover_trim(env.unwrapped.config.vehicle)[list(env.unwrapped.config.active)]
    for family in ("ppo", "ppo-randomized", "ppo-generalist", "sac", "td3"):
        agent = load_agent(SHIPPED / family / "seed_0")
        bound = agent.for_env(env)
        assert bound is not agent
        trim = bound.pipeline.transforms[0]
        assert trim.name == "TrimAction" and trim.from_env
        np.testing.assert_allclose(trim.trim, hover)  # -71.5 N, not the recorded 2.14 N


def test_from_env_must_be_a_flag():
    config = get_scenario("paper").make_env().unwrapped.config
    with pytest.raises(ParameterError, match="from_env must be true or false"):
        TrimAction(from_env="yes", config=config)


# ------------------------------------------------------------ the loop of each episode
def _episode(env, pipeline, seed: int, leave_at: int | None, gamma: float) -> tuple:
    """pid-ff-kf's episode (``leave_at``: from that step on, full upward thrust until the
    vehicle leaves the pool); the discounted return of the transformed rewards."""
    obs, _ = env.reset(seed=seed)
    dt, delay = (x[0] for x in episode_loops(env))
    pipeline.set_loop(dt, delay)
    episode = episode_config(env.unwrapped.config, dt, delay)  # the base on the episode's loop
    base = make_agent("pid-ff-kf", EnvView(episode))
    total, k, terminated = 0.0, 0, False
    while True:
        action = base.predict(obs)[0] if leave_at is None or k < leave_at else -np.ones(2)
        obs, r, terminated, truncated, info = env.step(np.asarray(action, np.float32))
        r = float(pipeline.reward(np.asarray(r), np.asarray(terminated), info["step"]))
        total += gamma**k * r
        k += 1
        if terminated or truncated:
            return total, terminated, dt, k


@pytest.mark.parametrize("seed", [3, 5, 11])
def test_leaving_the_pool_never_pays_on_a_loop_randomized_env(seed):
    import gymnasium as gym

    gamma = 0.99
    env = gym.make(ENV_ID, **LOOP_KWARGS)
    own = from_specs([{"name": "DiscountedTermination",
                       "kwargs": {"gamma": gamma, "from_env": True}}],
                     env.unwrapped.config)  # fmt: skip
    fixed = DiscountedTermination(gamma=gamma, depth_weight=100.0, n_steps=600)
    stay, stayed_in, dt, n = _episode(env, own, seed, None, gamma)
    assert not stayed_in and n == round(60.0 / dt)
    paid_before = []
    for leave_at in (5, 50, n // 2):
        leave, left, _, k = _episode(env, own, seed, leave_at, gamma)
        assert left and k < n
        assert leave < stay, (dt, leave_at, leave, stay)
        old, _, _, _ = _episode(env, fixed, seed, leave_at, gamma)
        paid_before.append(old > stay)
    # the fixed 600-step correction paid for leaving early in a longer-period episode
    assert any(paid_before) == (dt > 0.12)


def test_the_correction_at_a_batch_step_is_the_finished_episodes_own():
    from stable_baselines3.common.vec_env import VecMonitor

    from rov_gym.config import TaskConfig
    from rov_gym.sb3_vec import PoseiBoTSB3VecEnv

    def venv():
        v = VecMonitor(PoseiBoTSB3VecEnv(2, full_info=False, **LOOP_KWARGS))
        v.seed([8, 108])
        return v

    plain, inner = venv(), venv()
    specs = [{"name": "DiscountedTermination", "kwargs": {"gamma": 0.9, "from_env": True}},
             {"name": "LoopObservation"}]  # fmt: skip
    wrapped = vec_wrapped(inner, specs, TaskConfig.from_kwargs(**LOOP_KWARGS))
    plain.reset()
    obs = wrapped.reset()
    dts = episode_loops(inner)[0]
    assert dts[0] > 0.15  # a long-period episode: fewer steps than the nominal 600
    np.testing.assert_allclose(obs[:, -2], dts / 0.1, rtol=1e-6)
    up = -np.ones((2, 2), np.float32)  # both leave the pool upwards
    for _ in range(200):
        _, raw_r, _, _ = plain.step(up)
        obs, r, done, infos = wrapped.step(up)
        if done[0]:
            break
    assert done[0] and not infos[0]["TimeLimit.truncated"]
    remaining = round(60.0 / dts[0]) - int(infos[0]["step"])
    expected = raw_r[0] + 100.0 * remaining - 100.0 * (1 - 0.9**remaining) / (1 - 0.9)
    assert r[0] == pytest.approx(expected, rel=1e-5)
    # the finished episode's last observation shows its loop, the new one's its own
    assert infos[0]["terminal_observation"][-2] == pytest.approx(dts[0] / 0.1, rel=1e-6)
    new_dt = episode_loops(inner)[0][0]
    assert new_dt != dts[0]
    np.testing.assert_allclose(obs[0, -2], new_dt / 0.1, rtol=1e-6)


def test_the_memory_transforms_use_the_episodes_own_period():
    config = get_scenario("paper").make_env().unwrapped.config
    lag = ThrustLagEstimate(from_env=True, config=config)
    integral = ErrorIntegral(from_env=True, config=config)
    recorded = ThrustLagEstimate(config=config)
    for t in (lag, integral, recorded):
        t.set_loop(np.array([0.1, 0.25]), np.array([0, 1]))
    raw = np.zeros((2, config.n_obs))
    raw[:, 0] = 1.0  # 1 m below the reference (0 m): one step integrates dt * 1 m
    raw[:, 10:12] = 0.5  # the previous command, 50 N on both thrusters
    np.testing.assert_allclose(integral.append(raw, raw)[:, -1], [0.1, 0.25])
    tc = config.vehicle.thruster_time_constant
    produced = lag.append(raw, raw)[:, -2] * lag.scale + lag.trim[0]
    np.testing.assert_allclose(produced, 50.0 * (1 - np.exp(-np.array([0.1, 0.25]) / tc)),
                               rtol=1e-5)  # fmt: skip
    # a transform not built from_env keeps its recorded decay whatever the loop
    np.testing.assert_allclose(recorded.append(raw, raw)[:, -2] * 10 + recorded.trim[0],
                               50.0 * (1 - math.exp(-0.1 / tc)), rtol=1e-5)  # fmt: skip


def test_a_single_env_shows_the_policy_its_drawn_loop():
    import gymnasium as gym

    env = Wrapped(gym.make(ENV_ID, **LOOP_KWARGS), [{"name": "LoopObservation"}])
    seen = set()
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        dt, delay = (x[0] for x in episode_loops(env))
        np.testing.assert_allclose(obs[-2:], [dt / 0.1, delay * dt / 0.1], rtol=1e-6)
        seen.add(round(float(dt), 6))
    assert len(seen) == 4
    assert LoopObservation(config=env.unwrapped.config).kwargs()["control_period"] == 0.1


def test_the_discount_is_stated_per_second():
    from rov_gym.train.training import TrainConfig, TrainingError

    cfg = TrainConfig("ppo", ENV_ID, 0, 1, Path("/tmp/x"), env_kwargs={"control_period": 0.2},
                      hyperparams={"gamma_per_second": 0.9})  # fmt: skip
    assert cfg.hyperparams["gamma"] == pytest.approx(0.9**0.2)
    with pytest.raises(TrainingError, match="disagree"):
        TrainConfig("ppo", ENV_ID, 0, 1, Path("/tmp/x"),
                    hyperparams={"gamma_per_second": 0.9, "gamma": 0.99})  # fmt: skip


# ------------------------------------------------------------ residual agents
RESIDUAL = [{"name": "ResidualAction", "kwargs": {"base": "pid-ff-kf", "bound": 10.0}},
            {"name": "RelativeObservation"},
            {"name": "ThrustLagEstimate", "kwargs": {"from_env": True}},
            {"name": "LoopObservation"}]  # fmt: skip


@pytest.mark.parametrize("scenario", ["paper", "heavy-payload", "pool"])
def test_a_zero_correction_is_the_base_controllers_episode_bit_for_bit(tmp_path, scenario):
    agent = load_agent(_agent_dir(tmp_path, RESIDUAL, {}, zero=True))
    env = get_scenario(scenario).make_env()
    bound = agent.for_env(env)
    ours, base = (run_episode(a, env, 4) for a in (bound, make_agent("pid-ff-kf", env)))
    for key in ("actions", "rewards", "depth", "pitch", "thrust"):
        assert np.array_equal(getattr(ours, key), getattr(base, key)), key
    # the second episode with the same agent: its base was reset with the episode
    again = run_episode(bound, env, 4)
    assert np.array_equal(again.actions, ours.actions)
    # batched, as the leaderboard runs a task: each episode its own base
    kwargs = get_scenario(scenario).env_kwargs
    batch = run_batch(lambda e: agent.for_env(e), kwargs, [4, 5])
    alone = run_batch(lambda e: make_agent("pid-ff-kf", e), kwargs, [4, 5])
    for b, a in zip(batch, alone, strict=True):
        assert np.array_equal(b.actions, a.actions)


def test_the_correction_bound_is_honoured():
    config = get_scenario("paper").make_env().unwrapped.config
    t = ResidualAction(bound=5.0, config=config)
    rng = np.random.default_rng(0)
    raw = np.tile(get_scenario("paper").make_env().reset(seed=0)[0], (3, 1))
    t.append(raw, raw)
    base = t._base.copy()
    for a in (np.ones((3, 2)), -np.ones((3, 2)), 7 * rng.standard_normal((3, 2))):
        out = t.action(a).astype(np.float64) * config.vehicle.thrust_limit
        diff = out - base * config.vehicle.thrust_limit
        assert np.all(np.abs(diff) <= 5.0 + 1e-4)
    np.testing.assert_allclose(np.abs(t.action(np.ones((3, 2))) - base) * 100, 5.0, atol=1e-4)


def test_a_residual_agent_names_its_base_and_a_foreign_base_is_refused(tmp_path):
    path = _agent_dir(tmp_path, RESIDUAL, {})
    specs = json.loads((path / "wrappers.json").read_text())
    assert specs[0]["name"] == "ResidualAction" and specs[0]["kwargs"]["base"] == "pid-ff-kf"
    for bad in ("os.system", "mpc-sysid:/tmp", "pd?kp=1"):
        specs[0]["kwargs"]["base"] = bad
        (path / "wrappers.json").write_text(json.dumps(specs))
        with pytest.raises(AgentFormatError, match="ResidualAction base must be a classical"):
            load_agent(path)
    specs[0]["kwargs"]["base"] = "mpc-offset-free"
    (path / "wrappers.json").write_text(json.dumps(specs))
    agent = load_agent(path).for_env(get_scenario("paper").make_env())
    assert agent.pipeline.transforms[0].base == "mpc-offset-free"


def test_residual_action_must_come_first_and_replaces_trim_action():
    config = get_scenario("paper").make_env().unwrapped.config
    with pytest.raises(ParameterError, match="must come first"):
        from_specs([{"name": "RelativeObservation"}, {"name": "ResidualAction"}], config)
    with pytest.raises(ParameterError, match="both map the policy's action"):
        from_specs([{"name": "ResidualAction"}, {"name": "TrimAction"}], config)


def test_a_correction_in_modes_bounds_the_differential_thrust():
    config = get_scenario("paper").make_env().unwrapped.config
    t = ResidualAction(bound=10.0, pitch_bound=0.5, config=config)
    raw = get_scenario("paper").make_env().reset(seed=0)[0]
    t.append(raw, raw)
    base = t._base * config.vehicle.thrust_limit
    out = t.action(np.array([1.0, 1.0])).astype(np.float64) * config.vehicle.thrust_limit
    np.testing.assert_allclose(out - base, [10.5, 9.5], atol=1e-4)  # common 10 N, +-0.5 N
    with pytest.raises(ParameterError, match="pitch_bound"):
        ResidualAction(pitch_bound=-1.0, config=config)
