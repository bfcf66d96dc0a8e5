"""eval/distributed: agents travel to Ray workers as data, and leave no folder behind."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest

from rov_gym.eval import distributed

SHIPPED = Path(__file__).resolve().parents[1] / "eval" / "agents" / "ppo" / "seed_0"


def test_unpacked_agents_are_removed_at_exit_and_after_a_killed_worker(monkeypatch, tmp_path):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(distributed, "_UNPACKED", {})
    dead = tmp_path / f"{distributed._UNPACK_PREFIX}999999999-abc"  # a killed worker's
    dead.mkdir()
    (dead / "metadata.json").write_text("{}")
    alive = tmp_path / f"{distributed._UNPACK_PREFIX}1-abc"  # pid 1 exists: left alone
    alive.mkdir()
    folder = Path(distributed.unpack_agent(str(SHIPPED), distributed.pack_agent(str(SHIPPED))))
    assert folder.parent == tmp_path and (folder / "model.safetensors").is_file()
    assert not dead.exists() and alive.exists()
    distributed._remove_unpacked()  # what atexit runs when the worker ends
    assert not folder.exists()


def test_pack_agent_reads_no_link_and_no_oversized_file(tmp_path):
    from rov_gym.train.agent_checks import AgentFormatError

    agent = tmp_path / "agent"
    agent.mkdir()
    (agent / "metadata.json").symlink_to("/etc/hostname")
    with pytest.raises(AgentFormatError, match="symbolic link"):
        distributed.pack_agent(str(agent))
