"""The shipped YAML settings and search spaces agree with the transforms they train through."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from rov_gym.train import hyperparams as hpmod
from rov_gym.train.training import TrainConfig

TRAIN = Path(__file__).resolve().parents[1] / "train"


@pytest.mark.parametrize("name", ["ppo", "sac", "td3", "sac_best", "td3_best"])
def test_discounted_termination_uses_the_algorithms_gamma(name):
    algo = name.split("_")[0]
    hp = hpmod.validate(
        algo, hpmod.load_defaults(algo, "PoseiBoT-Depth-v0", TRAIN / f"{name}.yaml")
    )
    config = TrainConfig(algo=algo, env_id="PoseiBoT-Depth-v0", seed=0, timesteps=1, out=None,
                         hyperparams=hp)  # fmt: skip
    terms = [w for w in config.wrappers if w["name"] == "DiscountedTermination"]
    assert terms and all(w["kwargs"]["gamma"] == hp["gamma"] for w in terms)
    assert hp["normalize"] == {"norm_obs": True, "norm_reward": False}  # the shipped set-up
    assert "log_std_init" not in hp.get("policy_kwargs", {}) or algo == "ppo"


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_search_spaces_let_discounted_termination_follow_the_sampled_gamma(algo):
    text = (TRAIN / f"{algo}_search.yaml").read_text()
    space = yaml.safe_load(text)["PoseiBoT-Depth-v0"]
    choices = space["space"]["env_wrapper"]["choice"] + [space["start"][0]["env_wrapper"]]
    for wrappers in filter(None, choices):
        for w in wrappers:
            if isinstance(w, dict) and "DiscountedTermination" in w:
                assert "gamma" not in (w["DiscountedTermination"] or {})
    if algo == "sac":  # log_std_init acts only with gSDE, which the SAC settings leave off
        assert "policy_kwargs.log_std_init" not in space["space"]


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_the_mixture_search_spaces_train_through_the_mixture_transforms_at_each_gamma(algo):
    from rov_gym.train.sweep.space import load_search_space

    space = load_search_space(algo, "PoseiBoT-Depth-v0", TRAIN / f"{algo}_mixture_search.yaml")
    base = hpmod.load_defaults(algo, "PoseiBoT-Depth-v0", TRAIN / f"{algo}_mixture.yaml")
    assert space.base["env_wrapper"] == base["env_wrapper"]
    (gammas,) = [p.args for p in space.params if p.name == "gamma"]
    for gamma in gammas:
        hp = hpmod.validate(algo, {**space.base, "gamma": gamma})
        config = TrainConfig(algo=algo, env_id="PoseiBoT-Depth-v0", seed=0, timesteps=1,
                             out=None, hyperparams=hp)  # fmt: skip
        (term,) = [w for w in config.wrappers if w["name"] == "DiscountedTermination"]
        assert term["kwargs"]["gamma"] == gamma
