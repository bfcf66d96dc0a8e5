"""rov_gym.ray_backend: finding Ray, and starting, joining and leaving it around a block.

A stand-in ``ray`` module records the calls, so that this runs without Ray (the real
sessions are exercised by tests/test_scale.py when Ray is installed)."""

from __future__ import annotations

import sys
import types

import pytest

from rov_gym.cli_args import UsageError
from rov_gym.ray_backend import EXTRA, ray_session, require_ray


class FakeRay(types.ModuleType):
    def __init__(self, initialized: bool = False) -> None:
        super().__init__("ray")
        self.initialized = initialized
        self.calls: list = []

    def is_initialized(self) -> bool:
        return self.initialized

    def init(self, **kwargs) -> None:
        self.calls.append(("init", kwargs))
        self.initialized = True

    def shutdown(self) -> None:
        self.calls.append(("shutdown", {}))
        self.initialized = False


@pytest.fixture
def fake_ray(monkeypatch):
    ray = FakeRay()
    monkeypatch.setitem(sys.modules, "ray", ray)
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    return ray


def test_without_ray_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(UsageError, match=rf"pip install 'rov-gym\[{EXTRA}\]'"):
        require_ray()


def test_a_local_ray_of_its_own_with_the_workers_and_shut_down_after(fake_ray):
    with ray_session(workers=3) as ray:
        assert ray is fake_ray and ray.initialized
    (name, kwargs), last = fake_ray.calls
    assert name == "init" and kwargs["address"] == "local" and kwargs["num_cpus"] == 3
    assert last[0] == "shutdown" and not fake_ray.initialized


def test_an_address_or_ray_address_is_joined_without_num_cpus(fake_ray, monkeypatch):
    with ray_session(workers=3, address="ray://head:10001"):
        pass
    kwargs = fake_ray.calls[0][1]
    assert kwargs["address"] == "ray://head:10001" and "num_cpus" not in kwargs
    fake_ray.calls.clear()
    monkeypatch.setenv("RAY_ADDRESS", "auto")
    with ray_session(workers=3):
        pass
    kwargs = fake_ray.calls[0][1]
    assert "address" not in kwargs and "num_cpus" not in kwargs  # ray.init reads RAY_ADDRESS
    assert fake_ray.calls[-1][0] == "shutdown"


def test_a_running_ray_is_used_as_it_is_and_left_running(fake_ray):
    fake_ray.initialized = True
    with ray_session(workers=2):
        pass
    assert fake_ray.calls == [] and fake_ray.initialized


def test_the_session_is_shut_down_when_the_block_raises(fake_ray):
    with pytest.raises(RuntimeError), ray_session():
        raise RuntimeError("boom")
    assert [c[0] for c in fake_ray.calls] == ["init", "shutdown"]
