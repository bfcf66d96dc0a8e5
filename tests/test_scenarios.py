"""rov_gym.scenarios: named, versioned env configurations, suites and their lookup."""

from __future__ import annotations

import pytest

from rov_gym.config import TaskConfig
from rov_gym.scenarios import (
    PAPER_ENV_KWARGS,
    SCENARIOS,
    SUITES,
    UnknownScenarioError,
    canonical_json,
    get_scenario,
    get_suite,
    merge_kwargs,
    resolve_scenarios,
    scenario_kwargs,
)


def test_merge_kwargs_merges_mappings_key_by_key_and_copies():
    base = {"sensor": {"depth_noise_std": 0.02, "depth_bias": 0.0}, "pool_depth": 5.0,
            "trajectory": {"end_depth": 3.5}}  # fmt: skip
    out = merge_kwargs(base, {"sensor": {"depth_bias": 0.01}, "pool_depth": 4.0,
                              "trajectory": None})  # fmt: skip
    assert out == {"sensor": {"depth_noise_std": 0.02, "depth_bias": 0.01}, "pool_depth": 4.0,
                   "trajectory": None}  # fmt: skip
    assert base["sensor"] == {"depth_noise_std": 0.02, "depth_bias": 0.0}  # untouched
    out["sensor"]["depth_noise_std"] = 1.0
    assert base["sensor"]["depth_noise_std"] == 0.02  # a deep copy


def test_the_hash_is_that_of_the_canonical_json():
    assert canonical_json({"b": 1, "a": [1, 2]}) == canonical_json({"a": [1, 2], "b": 1})
    assert canonical_json({"a": 1}) == '{"a":1}'
    sc = get_scenario("mismatch")
    same = sc.with_overrides()
    moved = sc.with_overrides(pool_depth=6.0)
    assert same.kwargs_hash == sc.kwargs_hash and moved.kwargs_hash != sc.kwargs_hash
    assert (moved.name, moved.version, moved.label) == (sc.name, sc.version, "mismatch v1")
    assert sc.env_kwargs.get("pool_depth") != 6.0  # with_overrides copies


def test_every_scenario_is_the_paper_task_plus_its_changes_and_builds():
    for name, sc in SCENARIOS.items():
        assert sc.name == name and sc.version >= 1 and sc.description
        # every paper key is there (the changes are merged over the paper task)
        assert set(PAPER_ENV_KWARGS) <= set(sc.env_kwargs), name
        TaskConfig.from_kwargs(**sc.env_kwargs)  # valid env arguments
    assert get_scenario("paper").env_kwargs == PAPER_ENV_KWARGS
    assert get_scenario("mismatch").env_kwargs["mismatch"]["thrust_gain"] == 0.85


def test_unknown_names_list_the_known_ones_unquoted():
    with pytest.raises(UnknownScenarioError) as e:
        get_scenario("papr")
    text = str(e.value)
    assert text.startswith("unknown scenario 'papr'; known scenarios: paper,")
    assert "suites: default" in text and isinstance(e.value, KeyError)
    with pytest.raises(UnknownScenarioError, match="unknown suite 'nope'; known suites: default"):
        get_suite("nope")
    with pytest.raises(UnknownScenarioError, match="unknown scenario 'nope'"):
        resolve_scenarios(["paper", "nope"])


def test_suites_name_scenarios_and_resolve_in_order_without_repeats():
    for suite in SUITES.values():
        assert suite.seeds >= 1 and set(suite.scenarios) <= set(SCENARIOS)
    assert get_suite("all").scenarios == tuple(SCENARIOS)
    names = [s.name for s in resolve_scenarios(["mismatch", "robustness", "paper"])]
    assert names == ["mismatch", *[n for n in SUITES["robustness"].scenarios if n != "mismatch"],
                     "paper"]  # fmt: skip


def test_scenario_kwargs_and_make_env_merge_overrides():
    kwargs = scenario_kwargs("noisy-sensor", sensor={"depth_bias": 0.0}, episode_duration=2.0)
    assert kwargs["sensor"]["depth_bias"] == 0.0 and kwargs["episode_duration"] == 2.0
    assert get_scenario("noisy-sensor").env_kwargs["sensor"]["depth_bias"] != 0.0
    assert (
        kwargs["sensor"]["dropout_rate"]
        == get_scenario("noisy-sensor").env_kwargs["sensor"]["dropout_rate"]
    )
    env = get_scenario("noisy-sensor").make_env(episode_duration=2.0, sensor={"depth_bias": 0.0})
    try:
        assert env.config.n_steps == 20 and env.config.sensor.depth_bias == 0.0
        assert env.config.sensor.dropout_rate > 0.0  # the scenario's own values are kept
    finally:
        env.close()
