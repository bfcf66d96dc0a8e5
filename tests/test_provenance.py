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
