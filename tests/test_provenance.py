"""The families' "trained on" text: generated from their metadata, and what the docs hold."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rov_gym.scenarios import MISMATCH, RANDOMIZE
from rov_gym.train.provenance import (
    BEGIN,
    END,
    block,
    describe_env,
    replace_block,
    scenarios_inside,
)

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("doc", ["docs/training.md", "README.md"])
def test_docs_state_what_the_shipped_metadata_records(doc):
    text = (ROOT / doc).read_text()
    if doc == "README.md" and BEGIN not in text:
        pytest.skip("the README holds no generated trained-on table")
    start, stop = text.index(BEGIN), text.index(END) + len(END)
    assert text[start:stop] == block(), (
        f"{doc}'s trained-on table is stale: python -m rov_gym.train.provenance --write {doc}"
    )


def test_the_text_says_what_a_run_did_not_train_with():
    from rov_gym.scenarios import SCENARIOS

    text = describe_env(SCENARIOS["randomized"].env_kwargs)
    assert "no sensor faults" in text and "no current" in text and "depth noise 0.0172 m" in text
    assert "thrust gain ±15 %" in text
    noisy = describe_env({"sensor": {"dropout_rate": 0.05}, "current": {"velocity": [0, 0, 0.1]}})
    assert "no sensor faults" not in noisy and "stale readings 0.05" in noisy
    assert "current 0, 0, 0.1 m/s" in noisy


def test_the_mismatch_plant_lies_inside_the_randomization_box():
    inside, edges = scenarios_inside({"randomize": RANDOMIZE})
    assert "mismatch" in inside
    on_edge = {k for k, f in MISMATCH.items() if abs(abs(f - 1) - RANDOMIZE[k]) < 1e-9}
    assert len(edges["mismatch"]) == len(on_edge) >= 4
    assert scenarios_inside({}) == ([], {})


def test_a_document_without_the_markers_is_refused():
    with pytest.raises(ValueError, match="no trained-on block"):
        replace_block("no table here", block())


#: Each family retrained on the final env: its config, the scenario its env kwargs start
#: from, the changes made on top (``rov-train --env-kwargs``), its runs, the first
#: transform's name; the settings given on the command line (``--timesteps``).
FAMILIES = {
    "ppo": ("ppo_mixture.yaml", "random-dive", {"random_dive": {"duration": [7.0, 45.0]}}, 5,
            "TrimAction"),
    "ppo-randomized": ("ppo_randomized.yaml", "randomized-loop", {}, 5, "TrimAction"),
    "ppo-generalist": ("ppo_randomized.yaml", "randomized-tuning", {}, 5, "TrimAction",
                       {"n_timesteps": 3000000}),
    "ppo-residual": ("ppo_residual.yaml", "randomized-loop", {}, 3, "ResidualAction"),
    "sac": ("sac_mixture.yaml", "random-dive", {"random_dive": {"duration": [7.0, 45.0]}}, 5,
            "TrimAction"),
    "td3": ("td3_mixture.yaml", "random-dive", {"random_dive": {"duration": [7.0, 45.0]}}, 5,
            "TrimAction"),
}  # fmt: skip
#: What every retrained family mixed into its training (rov-train --mix): scenario, share.
MIXTURE = [("random-heavy", 0.25)]


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_a_retrained_family_records_the_settings_of_its_config(family):
    from rov_gym.baselines.tune import TUNING_SEEDS
    from rov_gym.scenarios import SCENARIOS, merge_kwargs
    from rov_gym.train import hyperparams as hp

    config, scenario, changes, n_runs, first, *given = FAMILIES[family]
    algo = json.loads(next((ROOT / "eval" / "agents" / family).glob("*/metadata.json"))
                      .read_text())["algo"]  # fmt: skip
    expected = hp.validate(
        algo, hp.load_defaults(algo, "PoseiBoT-Depth-v0", ROOT / "train" / config)
    )
    expected |= given[0] if given else {}
    env_kwargs = merge_kwargs(SCENARIOS[scenario].env_kwargs, changes)
    expected = hp.gamma_from_per_second(expected, env_kwargs["control_period"])
    runs = sorted((ROOT / "eval" / "agents" / family).iterdir())
    assert len(runs) == n_runs
    for run in runs:
        meta = json.loads((run / "metadata.json").read_text())
        recorded = meta["hyperparameters"]
        assert sorted(recorded) == sorted(expected)
        for key, value in expected.items():
            if isinstance(value, float):
                assert recorded[key] == pytest.approx(value, rel=1e-12), key
            else:
                assert recorded[key] == value, key
        assert meta["env_kwargs"] == json.loads(json.dumps(env_kwargs))
        chosen_on = meta["evaluation"]["seeds"]
        assert len(chosen_on) >= 30
        assert not set(chosen_on) & (set(range(10)) | set(TUNING_SEEDS))
        assert meta["final_evaluation"]  # the run's final/ agent, scored beside best/
        mixture = meta["training"]["mixture"]
        assert [(c["scenario"], c["share"]) for c in mixture] == MIXTURE
        for c in mixture:  # the scenario's own kwargs, its rewards weighed by PD's cost
            assert c["env_kwargs"] == json.loads(json.dumps(SCENARIOS[c["scenario"]].env_kwargs))
            assert 0.0 < c["reward_weight"] < 1.0
        wrappers = json.loads((run / "wrappers.json").read_text())
        assert wrappers[-1]["name"] == "TaskObservation"  # which vehicle of the mixture
        assert wrappers[0]["name"] == first
        if first == "ResidualAction":
            assert wrappers[0]["kwargs"]["base"] == "pid-ff-kf"
        else:  # the physical action range: the trim of the env the agent acts on
            assert wrappers[0]["kwargs"]["from_env"] is True
