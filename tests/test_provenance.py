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
    meta = json.loads((ROOT / "eval/agents/ppo-randomized/seed_0/metadata.json").read_text())
    text = describe_env(meta["env_kwargs"])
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


def test_the_residual_family_records_the_settings_of_its_config():
    from rov_gym.baselines.tune import TUNING_SEEDS
    from rov_gym.scenarios import SCENARIOS
    from rov_gym.train import hyperparams as hp

    config = ROOT / "train" / "ppo_residual.yaml"
    expected = hp.validate("ppo", hp.load_defaults("ppo", "PoseiBoT-Depth-v0", config))
    expected = hp.gamma_from_per_second(expected, 0.1)  # randomized-loop's control_period
    runs = sorted((ROOT / "eval" / "agents" / "ppo-residual").iterdir())
    assert len(runs) >= 3
    for run in runs:
        meta = json.loads((run / "metadata.json").read_text())
        recorded = meta["hyperparameters"]
        assert sorted(recorded) == sorted(expected)
        for key, value in expected.items():
            if isinstance(value, float):
                assert recorded[key] == pytest.approx(value, rel=1e-12), key
            else:
                assert recorded[key] == value, key
        assert meta["env_kwargs"] == json.loads(json.dumps(SCENARIOS["randomized-loop"].env_kwargs))
        chosen_on = meta["evaluation"]["seeds"]
        assert len(chosen_on) >= 30
        assert not set(chosen_on) & (set(range(10)) | set(TUNING_SEEDS))
        assert meta["final_evaluation"]  # the run's final/ agent, scored beside best/
        base = json.loads((run / "wrappers.json").read_text())[0]
        assert base["name"] == "ResidualAction" and base["kwargs"]["base"] == "pid-ff-kf"
