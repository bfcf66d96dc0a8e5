"""The rollout layer: one episode loop on a single env, one on the batched env, the same records."""

import math

import numpy as np
import pytest

from rov_gym.eval.specs import build_agent, resolve_agents
from rov_gym.metrics import episode_metrics
from rov_gym.rollout import run_batch, run_episode
from rov_gym.scenarios import get_scenario


def alone(agent, scenario, seed, **overrides):
    sc = get_scenario(scenario).with_overrides(**overrides)
    env = sc.make_env()
    spec = resolve_agents([agent])[0].runs()[0]  # a family: its first training run
    return episode_metrics(run_episode(build_agent(spec, env), env, seed), env.config)


def batched(agent, scenario, seeds, **overrides):
    sc = get_scenario(scenario).with_overrides(**overrides)
    spec = resolve_agents([agent])[0].runs()[0]
    config = sc.make_env().config
    records = run_batch(lambda env: build_agent(spec, env), sc.env_kwargs, seeds)
    return [episode_metrics(r, config) for r in records]


def same(a, b, rel=0.0):
    """Equal metrics apart from timing; learned agents within float32 round-off (``rel``)."""
    da, db = a.as_dict(), b.as_dict()
    da.pop("step_us"), db.pop("step_us"), da.pop("step_us_p99"), db.pop("step_us_p99")
    if rel == 0.0:
        return da == db
    return all(
        da[k] == pytest.approx(db[k], rel=rel) if isinstance(da[k], float) else da[k] == db[k]
        for k in da
    )


# A learned agent's forward pass over a batch of observations is not bit-identical to one
# observation at a time (float32 matrix kernels sum in another order); on these short
# episodes its metrics agree to about 1e-7 relative (the closed loop carries the difference
# on over longer ones, docs/leaderboard.md). Classical agents agree exactly.
LEARNED_REL = 1e-5


@pytest.mark.parametrize(
    "agent, scenario",
    [
        ("pd", "paper"),
        ("mpc-pd", "noisy-sensor"),
        ("ppo", "current"),
        ("ppo-randomized", "mismatch"),
    ],
)
def test_batched_episodes_equal_single_episodes(agent, scenario):
    seeds = [3, 0, 11]
    batch = batched(agent, scenario, seeds, episode_duration=4.0)
    assert [m.seed for m in batch] == seeds
    rel = 0.0 if agent in ("pd", "mpc-pd") else LEARNED_REL
    for seed, m in zip(seeds, batch):
        assert same(m, alone(agent, scenario, seed, episode_duration=4.0), rel)
    assert batch[0].mse_z != batch[1].mse_z  # the seeds differ


def test_episodes_that_end_early_stop_being_recorded():
    # with 2 % more buoyancy the PD (no integral action) leaves the pool, at different steps
    light = {"mismatch": {"buoyancy": 1.02}}
    seeds = [0, 1, 2]
    batch = batched("pd", "pool", seeds, **light)
    for seed, m in zip(seeds, batch):
        assert same(m, alone("pd", "pool", seed, **light))
        assert m.terminated and m.termination_reason == "surfaced"
    assert len({m.steps for m in batch}) > 1


def test_no_seeds_is_an_error():
    with pytest.raises(ValueError, match="seeds"):
        batched("pd", "paper", [])


def test_full_records_hold_observations_and_states():
    env = get_scenario("paper").make_env(episode_duration=2.0)
    spec = resolve_agents(["pd"])[0]
    rec = run_episode(build_agent(spec, env), env, 5, record="full")
    assert rec.observations.shape == (rec.steps + 1, env.observation_space.shape[0])
    assert rec.states.shape == (rec.steps + 1, 12)
    assert rec.states[-1, 2] == rec.depth[-1]
    kwargs = get_scenario("paper").with_overrides(episode_duration=2.0).env_kwargs
    [brec] = run_batch(lambda e: build_agent(spec, e), kwargs, [5], record="full")
    assert np.array_equal(brec.observations, rec.observations)
    assert np.array_equal(brec.states, rec.states)


# ------------------------------------------------------------------ the batched PD
# With buoyancy randomized by +-4 % (without integral action the PD surfaces above about
# +1.5 %), seeds 1, 8 and 9 leave the pool at different steps and 0 and 2 run the 12 s.
EARLY = {"randomize": {"buoyancy": 0.04}, "episode_duration": 12.0}
EARLY_SEEDS = [1, 0, 8, 9, 2]


def pd_actions_alone(sc, seed, **gains):
    from rov_gym.baselines.pd import PDAgent

    env = sc.make_env()
    agent = PDAgent(env, **gains)
    obs, _ = env.reset(seed=seed)
    actions, thrusts, k = [], [], 0
    while True:
        action, _ = agent.predict(obs, episode_start=k == 0)
        actions.append(action)
        thrusts.append(agent.last_info["thrust_command"])
        obs, _, terminated, truncated, _ = env.step(action)
        k += 1
        if terminated or truncated:
            return np.array(actions), np.array(thrusts), terminated


def pd_actions_batched(sc, seeds, **gains):
    from rov_gym.baselines.pd import PDAgent
    from rov_gym.vector import PoseiBoTDepthVectorEnv

    n = len(seeds)
    envs = PoseiBoTDepthVectorEnv(n, **sc.env_kwargs)
    agent = PDAgent(sc.make_env(), **gains).batched(n)
    obs, _ = envs.reset(seed=seeds)
    runs, thrusts = [[] for _ in seeds], [[] for _ in seeds]
    done, start = np.zeros(n, dtype=bool), True
    while not done.all():
        actions = agent.predict_batch(obs, np.full(n, start))
        assert actions.dtype == np.float32 and actions.shape == (n, 2)
        start = False
        for i in np.flatnonzero(~done):
            runs[i].append(actions[i])
            thrusts[i].append(agent.last_thrust[i].copy())
        obs, _, terminated, truncated, _ = envs.step(actions)
        done |= terminated | truncated
    return [np.array(r) for r in runs], [np.array(t) for t in thrusts]


@pytest.mark.parametrize("derivative", ["difference", "velocity"])
@pytest.mark.parametrize("scenario", ["paper", "noisy-sensor", "mismatch"])
def test_batched_pd_gives_the_per_episode_pd_actions_bit_for_bit(scenario, derivative):
    sc = get_scenario(scenario).with_overrides(**EARLY)
    batch, batch_thrusts = pd_actions_batched(sc, EARLY_SEEDS, derivative=derivative)
    ended_early = []
    for seed, run, thrust in zip(EARLY_SEEDS, batch, batch_thrusts):
        single, single_thrust, terminated = pd_actions_alone(sc, seed, derivative=derivative)
        assert run.shape == single.shape
        assert (run == single).all(), f"seed {seed}"
        # and the float64 commands before the float32 action, which would show an
        # operation order that the float32 rounding of the action happens to hide
        assert (thrust == single_thrust).all(), f"seed {seed}"
        ended_early.append(bool(terminated))
    # some episodes leave the pool (at different steps) while the others go on
    assert any(ended_early) and not all(ended_early)
    assert len({len(run) for run in batch}) >= 3


def test_batched_pd_memory_is_per_episode():
    from rov_gym.baselines.pd import PDAgent

    env = get_scenario("paper").make_env()
    obs, _ = env.reset(seed=0)
    moved = obs.copy()
    moved[0] += 0.05  # episode 1 sees another depth at its second step
    moved[2] += 0.01  # and another pitch
    batch = PDAgent(env).batched(2)
    alone = [PDAgent(env), PDAgent(env)]
    steps = [
        (np.stack([obs, obs]), [True, True]),
        (np.stack([obs, moved]), [False, False]),
        (np.stack([moved, moved]), [False, True]),  # only episode 1 forgets its memory
        (np.stack([obs, obs]), None),
    ]
    for rows, start in steps:
        actions = batch.predict_batch(rows, start)
        for i, agent in enumerate(alone):
            single, _ = agent.predict(rows[i], episode_start=bool(start and start[i]))
            assert (actions[i] == single).all()
            assert (batch.last_thrust[i] == agent.last_info["thrust_command"]).all()
    assert (actions[0] != actions[1]).any()  # the two memories differ
    with pytest.raises(ValueError, match="shape"):
        batch.predict_batch(rows[:1])
    with pytest.raises(ValueError, match="finite"):
        batch.predict_batch(np.full_like(rows, np.nan))


def test_numpy_trigonometry_is_math_trigonometry_here():
    # the batched PD's velocity derivative relies on it (as the batched env does)
    rng = np.random.default_rng(0)
    x = np.concatenate(
        [rng.uniform(-np.pi, np.pi, 20000), rng.normal(0.0, 0.05, 20000).astype(np.float32)]
    ).astype(np.float64)
    assert np.sin(x).tolist() == [math.sin(v) for v in x.tolist()]
    assert np.cos(x).tolist() == [math.cos(v) for v in x.tolist()]


def test_run_batch_acts_on_the_batch_for_pd_and_learned_agents_only():
    from rov_gym.baselines.pd import BatchedPD

    env = get_scenario("paper").make_env()
    pd, mpc_pd, ppo = resolve_agents(["pd", "mpc-pd", "ppo"])
    assert isinstance(build_agent(pd, env).batched(3), BatchedPD)
    assert not hasattr(build_agent(mpc_pd, env), "batched")
    learned = build_agent(ppo.runs()[0], env)  # the shipped ppo is a family: one of its runs
    assert learned.batched(3).predict_batch(np.zeros((3, 33), np.float32)).shape == (3, 2)


@pytest.mark.parametrize("agent", ["pd", "penalty-mpc"])
def test_batched_runs_end_early_as_alone_and_trace_the_same(agent):
    from rov_gym.eval.runner import Trace

    sc = get_scenario("mismatch").with_overrides(**EARLY)
    [spec] = resolve_agents([agent])
    config = sc.make_env().config
    records = run_batch(lambda env: build_agent(spec, env), sc.env_kwargs, EARLY_SEEDS)
    assert [r.seed for r in records] == EARLY_SEEDS
    for rec in records:
        env = sc.make_env()
        single = run_episode(build_agent(spec, env), env, rec.seed)
        assert same(episode_metrics(rec, config), episode_metrics(single, config))
        assert Trace.of(rec) == Trace.of(single) and len(Trace.of(rec).depth) == rec.steps + 1
    if agent == "pd":
        assert [r.terminated for r in records] == [True, False, True, True, False]


# ------------------------------------------------------------------ the leaderboard
class Broken:
    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros(5, np.float32), state  # wrong shape


def broken(env):
    return Broken()


def test_batched_leaderboard_fails_traces_and_films_as_the_per_episode_one():
    from rov_gym.eval.report import render_markdown
    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.eval.specs import AgentSpec

    try:
        import rov_gym.eval.video  # noqa: F401
    except ImportError:
        video = False
    else:
        video = True
    specs = [AgentSpec("broken", "factory", factory=broken), *resolve_agents(["pd"])]
    scenarios = [get_scenario("pool").with_overrides(episode_duration=3.0)]
    boards = [
        run_leaderboard(specs, scenarios, [4, 0], progress=False, video=video, batched=b)
        for b in (False, True)
    ]
    alone, batch = boards
    assert len(alone.failures) == 1 and alone.failures[0].startswith("broken on pool: seed 4")
    assert batch.failures == alone.failures
    assert [s.agent for s in batch.summaries] == ["pd"]
    for a, b in zip(alone.summaries, batch.summaries, strict=True):
        assert {k: v for k, v in a.means.items() if k not in ("step_us", "step_us_p99")} == {
            k: v for k, v in b.means.items() if k not in ("step_us", "step_us_p99")
        }
    assert set(batch.traces) == {("pd", "pool")} and batch.traces == alone.traces
    if video:
        assert len(batch.snapshots[("pd", "pool")]) == 16  # after the reset and 15 steps
        assert batch.snapshots == alone.snapshots
    assert render_markdown(batch).count("| pd ") == render_markdown(alone).count("| pd ")


@pytest.mark.parametrize("seed", [1.5, True, -1, "3"])
def test_a_seed_that_is_not_a_non_negative_integer_is_refused_not_truncated(seed):
    import gymnasium as gym

    from rov_gym.errors import ParameterError

    class Still:
        def reset(self, *a):
            pass

        def predict(self, obs, **k):
            return np.zeros(2, np.float32), None

    with pytest.raises(ParameterError, match="seed"):
        run_episode(Still(), gym.make("PoseiBoT-Depth-v0"), seed)
    with pytest.raises(ParameterError, match="seeds"):
        run_batch(lambda env: Still(), {}, [0, seed])
