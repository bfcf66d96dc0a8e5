"""Batched evaluation gives every episode the metrics it gets alone."""

import pytest

from eval.batched import run_batched
from eval.runner import build_agent, resolve_agents, run_episode
from eval.scenarios import get_scenario


def alone(agent, scenario, seed, **overrides):
    sc = get_scenario(scenario).with_overrides(**overrides)
    env = sc.make_env()
    metrics, _, _ = run_episode(build_agent(resolve_agents([agent])[0], env), env, seed)
    return metrics


def same(a, b, rel=0.0):
    """Equal metrics apart from timing; learned agents within float32 round-off (``rel``)."""
    da, db = a.as_dict(), b.as_dict()
    da.pop("step_us"), db.pop("step_us")
    if rel == 0.0:
        return da == db
    return all(
        da[k] == pytest.approx(db[k], rel=rel) if isinstance(da[k], float) else da[k] == db[k]
        for k in da
    )


# A learned agent's forward pass over a batch of observations is not bit-identical to one
# observation at a time (float32 matrix kernels sum in another order); its metrics agree
# to about 1e-7 relative. Classical agents act per episode and agree exactly.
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
    batch = run_batched(agent, scenario, seeds, episode_duration=4.0)
    assert [m.seed for m in batch] == seeds
    rel = 0.0 if agent in ("pd", "mpc-pd") else LEARNED_REL
    for seed, m in zip(seeds, batch):
        assert same(m, alone(agent, scenario, seed, episode_duration=4.0), rel)
    assert batch[0].mse_z != batch[1].mse_z  # the seeds differ


def test_episodes_that_end_early_stop_being_recorded():
    # with 2 % more buoyancy the PD (no integral action) leaves the pool, at different steps
    light = {"mismatch": {"buoyancy": 1.02}}
    seeds = [0, 1, 2]
    batch = run_batched("pd", "pool", seeds, **light)
    for seed, m in zip(seeds, batch):
        assert same(m, alone("pd", "pool", seed, **light))
        assert m.terminated and m.termination_reason == "surfaced"
    assert len({m.steps for m in batch}) > 1


def test_no_seeds_is_an_error():
    with pytest.raises(ValueError, match="seeds"):
        run_batched("pd", "paper", [])
