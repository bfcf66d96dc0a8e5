"""The pool-gap ablation builds the pool scenario up from the paper scenario."""

from rov_gym.eval.pool_gap import score, stages
from rov_gym.scenarios import get_scenario


def test_stages_run_from_paper_to_pool():
    s = stages()
    assert s[0][1] == get_scenario("paper").env_kwargs
    assert s[-1][1] == get_scenario("pool").env_kwargs
    assert len({repr(kwargs) for _, kwargs in s}) == len(s)  # every stage adds something


def test_buoyancy_row_changes_only_buoyancy():
    *_, (label, kwargs) = stages(buoyancy=1.02)
    assert "1.02" in label
    pool = get_scenario("pool").env_kwargs
    assert kwargs["mismatch"] == pool["mismatch"] | {"buoyancy": 1.02}
    assert {k: v for k, v in kwargs.items() if k != "mismatch"} == {
        k: v for k, v in pool.items() if k != "mismatch"
    }


def test_pool_conditions_degrade_pd_tracking():
    short = {"episode_duration": 20.0}
    paper = score("pd", stages()[0][1] | short, [0])
    pool = score("pd", stages()[-1][1] | short, [0])
    assert pool["mse_z"] > paper["mse_z"]


def test_a_learned_family_is_scored_over_its_runs():
    short = {"episode_duration": 5.0}
    r = score("ppo", stages()[0][1] | short, [0, 1])
    assert r["episodes"] == 2 * 5  # five training runs, two seeds each
    assert r["cost"] > 0.0 and r["early"] == 0
