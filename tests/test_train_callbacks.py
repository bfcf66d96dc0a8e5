"""rov_gym.train.callbacks: the every-N-steps schedule the evaluation and checkpoint share."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.callbacks import CallbackList  # noqa: E402

from rov_gym.train.callbacks import Periodic, RunClock  # noqa: E402


class Counting(Periodic):
    def __init__(self, every: int, log: list, name: str) -> None:
        super().__init__(every)
        self.log, self.name = log, name

    def act(self, model) -> None:
        self.log.append((self.name, model.num_timesteps))


def _rollouts(callback, model, starts) -> None:
    """What SB3's learn does to a callback: init, then a rollout start after each update."""
    callback.init_callback(model)
    for now in starts:
        model.num_timesteps = now
        callback.on_rollout_start()


def _model(start: int = 0):
    return SimpleNamespace(num_timesteps=start, get_env=lambda: None, logger=None)


def test_acts_at_the_first_rollout_at_or_after_each_multiple():
    log: list = []
    _rollouts(Counting(100, log, "a"), _model(), [64, 128, 192, 256, 320, 384, 448])
    # 100 is first passed at 128, 200 at 256, 300 at 320, 400 at 448
    assert log == [("a", 128), ("a", 256), ("a", 320), ("a", 448)]


def test_a_resumed_run_does_not_act_again_at_its_resume_step():
    log: list = []
    _rollouts(Counting(128, log, "a"), _model(start=256), [256, 320, 384])
    assert log == [("a", 384)]


def test_in_a_callback_list_they_act_in_order_on_the_same_rollout():
    log: list = []
    both = CallbackList([Counting(64, log, "evaluation"), Counting(128, log, "checkpoint")])
    _rollouts(both, _model(), [64, 128, 192])
    assert log == [("evaluation", 64), ("evaluation", 128), ("checkpoint", 128),
                   ("evaluation", 192)]  # fmt: skip


def test_the_run_clock_goes_on_from_its_offset():
    clock = RunClock(offset=10.0)
    first = clock.elapsed()
    assert 10.0 <= first < 11.0 and clock.elapsed() >= first
