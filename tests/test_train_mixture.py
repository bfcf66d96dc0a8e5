"""Training on a mixture of scenarios (rov-train --mix), and the training envs' seeds."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import rov_gym  # noqa: F401
from rov_gym.eval.ranges import scenarios_inside
from rov_gym.sb3_vec import PoseiBoTSB3VecEnv
from rov_gym.scenarios import get_scenario, merge_kwargs
from rov_gym.train import cli
from rov_gym.train import hyperparams as hpmod
from rov_gym.train.envs import make_vec_env
from rov_gym.train.mixture import (
    MixtureError,
    MixtureVecEnv,
    combined_cost,
    parse_mix,
    split_envs,
)
from rov_gym.train.seeding import subenv_seeds
from rov_gym.train.training import TrainConfig, build, run

ENV_ID = "PoseiBoT-Depth-v0"
SHORT = {"episode_duration": 6.0}


def _config(tmp_path, mix=("random-heavy:0.25",), n_envs=4, **kw) -> TrainConfig:
    hp = hpmod.load_defaults("ppo", ENV_ID)
    hp.update({"n_envs": n_envs, "n_steps": 32, "batch_size": 32, "n_epochs": 1,
               "policy_kwargs": "dict(net_arch=[8])"})  # fmt: skip
    mixture = tuple(parse_mix(list(mix)))
    mixture = tuple(type(c)(c.scenario, c.share, merge_kwargs(c.env_kwargs, SHORT))
                    for c in mixture)  # fmt: skip
    return TrainConfig(algo="ppo", env_id=ENV_ID, seed=5, timesteps=kw.pop("timesteps", 128),
                       out=tmp_path / "run", env_kwargs=merge_kwargs(
                           get_scenario("random-dive").env_kwargs, SHORT),
                       hyperparams=hpmod.validate("ppo", hp), eval_freq=10**9,
                       eval_seeds=(900, 901), checkpoint_freq=10**9, progress_bar=False,
                       tensorboard=False, plot=False, scenario="random-dive", mixture=mixture,
                       **kw)  # fmt: skip


@pytest.mark.parametrize(
    "items, message",
    [
        (["random-heavy"], "SCENARIO:SHARE"),
        (["random-heavy:half"], "not a number"),
        (["random-heavy:0"], "(0, 1)"),
        (["random-heavy:1.5"], "(0, 1)"),
        (["random-heavy:nan"], "(0, 1)"),
        (["random-heavy:0.5", "pool:0.5"], "add up to 1"),
        (["random-heavy:0.2", "random-heavy:0.2"], "twice"),
        (["no-such-scenario:0.2"], "no-such-scenario"),
    ],
)
def test_a_bad_mixture_is_refused_with_what_is_allowed(items, message):
    with pytest.raises(MixtureError, match=re.escape(message)):
        parse_mix(items)


def test_shares_become_sub_env_counts_and_none_is_left_empty():
    assert split_envs(64, [0.25]) == [48, 16]
    assert split_envs(10, [0.25, 0.25]) == [6, 2, 2]
    with pytest.raises(MixtureError, match="raise n_envs"):
        split_envs(2, [0.1])


def test_the_mixture_score_is_the_geometric_mean():
    assert combined_cost([0.1, 10.0]) == pytest.approx(1.0)
    assert combined_cost([4.0]) == pytest.approx(4.0)
    assert math.isinf(combined_cost([1.0, math.inf]))


def _inner(vec):
    while not isinstance(vec, (PoseiBoTSB3VecEnv, MixtureVecEnv)):
        vec = vec.venv
    return vec


def test_a_built_model_keeps_the_runs_own_sub_env_seeds(tmp_path):
    """SB3 seeds the env with seed + i when it builds a model: the run's SeedSequence
    seeds must be what the first reset uses, with or without a mixture."""
    for mix in ((), ("random-heavy:0.25",)):
        config = _config(tmp_path, mix=mix)
        model, env, _ = build(config)
        inner = _inner(env)
        parts = inner.venvs if isinstance(inner, MixtureVecEnv) else [inner]
        seeds = [s for p in parts for s in _inner(p)._seeds]
        assert seeds == subenv_seeds(config.seed, 4)
        assert not any(0 <= s < 1000 for s in seeds)  # never an evaluation's seed
        env.close()


def test_each_component_steps_as_its_own_batched_env(tmp_path):
    """The mixture's sub-envs are its components' batched envs, each with its own
    kwargs, transforms built for it (the heavy vehicle's trim) and its seeds."""
    config = _config(tmp_path)
    vec = make_vec_env(config, 4)
    mixture = _inner(vec)
    assert [v.num_envs for v in mixture.venvs] == [3, 1]
    obs = vec.reset()
    action = np.zeros((4, 2), dtype=np.float32)  # the hover trim of each sub-env's vehicle
    for _ in range(5):
        obs, _, _, _ = vec.step(action)
    ref = []
    seeds = subenv_seeds(config.seed, 4)
    for kwargs, lo, hi in ((config.env_kwargs, 0, 3), (config.mixture[0].env_kwargs, 3, 4)):
        own = TrainConfig(**{**config.__dict__, "env_kwargs": kwargs, "mixture": ()})
        part = make_vec_env(own, hi - lo)
        _inner(part).seed(seeds[lo:hi])
        part.reset()
        for _ in range(5):
            o, _, _, _ = part.step(action[lo:hi])
        ref.append(o)
        part.close()
    np.testing.assert_array_equal(obs, np.concatenate(ref))
    trims = [_trim(part) for part in mixture.venvs]
    assert abs(trims[0]) < 5.0 and abs(trims[1]) > 50.0  # 2 N and 57 N: each vehicle's own
    vec.close()


def _trim(vec) -> float:
    while not hasattr(vec, "pipeline"):
        vec = vec.venv
    (trim,) = [t for t in vec.pipeline.transforms if t.name == "TrimAction"]
    return float(np.mean(trim.trim))


def test_a_mixed_run_chooses_on_every_component_and_records_them(tmp_path):
    config = _config(tmp_path, timesteps=128)
    config = TrainConfig(**{**config.__dict__, "eval_freq": 128})
    run(config)
    history = json.loads((config.out / "evaluations.json").read_text())
    row = history[-1]
    names = [c["scenario"] for c in row["components"]]
    assert names == ["random-dive", "random-heavy"]
    costs = [c["cost"] for c in row["components"]]
    assert costs[1] > costs[0]  # the heavy vehicle's task costs more
    assert row["cost"] == pytest.approx(math.sqrt(costs[0] * costs[1]))
    meta = json.loads((config.out / "best" / "metadata.json").read_text())
    recorded = meta["training"]["mixture"]
    assert [(c["scenario"], c["share"]) for c in recorded] == [("random-heavy", 0.25)]
    assert recorded[0]["env_kwargs"]["vehicle"] == {"mass": 97.0}
    saved = json.loads((config.out / "config.json").read_text())
    assert saved["mixture"][0]["scenario"] == "random-heavy"


def test_rov_train_refuses_a_bad_mix_before_any_work(tmp_path, capsys):
    code = cli.main(["--algo", "ppo", "--out", str(tmp_path / "r"), "--mix", "pool:1.2"])
    assert code != 0
    err = capsys.readouterr().err
    assert "(0, 1)" in err and "pool" in err
    assert not (tmp_path / "r").exists()


def test_a_scenario_inside_a_mixed_in_component_is_inside():
    dive = get_scenario("random-dive").env_kwargs
    heavy = get_scenario("random-heavy").env_kwargs
    target = merge_kwargs(heavy, {"random_dive": None, "trajectory": {
        "start_depth": 3.5, "end_depth": 1.0, "start_time": 4.0, "duration": 9.0,
        "blend_time": 2.0}})  # fmt: skip
    target.pop("random_dive")

    class Sc:
        name, env_kwargs = "heavy-slow", target

    alone = scenarios_inside(dive, [Sc])
    mixed = scenarios_inside(dive, [Sc], mixture=[{"scenario": "random-heavy", "share": 0.25,
                                                  "env_kwargs": heavy}])  # fmt: skip
    assert "heavy-slow" in alone["outside"]
    assert mixed["inside"] == ["heavy-slow"]


def test_a_task_observation_that_is_constant_in_training_is_warned_about(tmp_path):
    from rov_gym.train.training import constant_task_observation

    mixed = _config(tmp_path)
    plain = _config(tmp_path, mix=())
    task = [{"name": "TaskObservation", "kwargs": {}}]
    for config in (mixed, plain):
        config.hyperparams = {**config.hyperparams,
                              "env_wrapper": [*config.hyperparams["env_wrapper"], *task]}  # fmt: skip
    assert constant_task_observation(mixed) is None
    assert "same in every env" in constant_task_observation(plain)
    without = _config(tmp_path, mix=())
    assert constant_task_observation(without) is None
