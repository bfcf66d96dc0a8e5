"""Policy state through evaluation: ``predict(obs, state, episode_start)`` for every agent.

A toy agent integrates its depth error in the policy state it returns (it keeps nothing
itself), so its figures depend on that state being passed back at every step; it clears
the integral where ``episode_start`` is True, as SB3's recurrent policies do. It is scored
by one env, by the batched env (one agent per episode, and as a batched agent), through
the leaderboard, and inside a ``load_agent`` agent (a stand-in policy with a state).
"""

from __future__ import annotations

import numpy as np
import pytest

from rov_gym.eval.runner import run_leaderboard
from rov_gym.eval.specs import AgentSpec
from rov_gym.metrics import episode_metrics
from rov_gym.rollout import run_batch, run_episode
from rov_gym.scenarios import get_scenario

SCENARIO = get_scenario("mismatch").with_overrides(episode_duration=4.0)  # 40 steps
KI = 0.6  # integral gain: large enough to move the figures within 4 s


class Integrating:
    """Thrust from the depth error and its integral; the integral lives in the state."""

    def __init__(self, env, keep_state: bool = True) -> None:
        self.n = env.action_space.shape[0]
        self.keep_state = keep_state
        self.starts: list[bool] = []

    def reset(self) -> None:
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        start = bool(np.asarray(episode_start).reshape(-1)[0])
        self.starts.append(start)
        obs = np.asarray(obs, dtype=float)
        error = obs[10 + self.n] - obs[0]
        integral = 0.0 if (start or state is None) else float(state[0])
        integral += 0.1 * error
        a = float(np.clip(2.0 * error + KI * integral - obs[6] + 0.02, -1.0, 1.0))
        out = np.array([integral]) if self.keep_state else None
        return np.full(self.n, a, np.float32), out


def integrating(env):
    return Integrating(env)


def forgetful(env):  # the same controller, which drops its state: P only
    return Integrating(env, keep_state=False)


def costs(records, env) -> list[float]:
    return [episode_metrics(r, env.unwrapped.config).cost for r in records]


def test_state_is_carried_and_episode_start_marks_the_first_step():
    env = SCENARIO.make_env()
    agent = Integrating(env)
    rec = run_episode(agent, env, 3)
    assert agent.starts[0] is True and not any(agent.starts[1:])
    assert len(agent.starts) == rec.steps == 40
    with_state = costs([rec], env)[0]
    without = costs([run_episode(Integrating(env, keep_state=False), env, 3)], env)[0]
    assert with_state != pytest.approx(without, rel=1e-3)  # the integral changed the run


def test_batched_env_carries_each_episodes_state_like_one_env():
    env = SCENARIO.make_env()
    seeds = [0, 1, 2]
    single = [run_episode(Integrating(env), env, s) for s in seeds]
    made = []

    def factory(e):
        made.append(Integrating(e))
        return made[-1]

    batch = run_batch(factory, SCENARIO.env_kwargs, seeds)
    assert costs(batch, env) == costs(single, env)  # bit for bit
    for agent in made:
        assert agent.starts[0] is True and not any(agent.starts[1:])
    lost = run_batch(forgetful, SCENARIO.env_kwargs, seeds)
    assert costs(lost, env) != costs(batch, env)


class BatchedIntegrating:
    """The same controller acting on a batch, its state an array of integrals."""

    def __init__(self, env, n: int) -> None:
        self.one, self.n = Integrating(env), n
        self.state = None

    def reset(self, mask=None) -> None:
        self.state = None

    def predict_batch(self, observations, episode_start=None):
        out = np.zeros((self.n, self.one.n), np.float32)
        states = [None] * self.n if self.state is None else list(self.state)
        for i in range(self.n):
            out[i], states[i] = self.one.predict(observations[i], states[i],
                                                 np.asarray(episode_start)[i : i + 1])  # fmt: skip
        self.state = states
        return out


class WithBatched(Integrating):
    def batched(self, n):
        return BatchedIntegrating(self._env, n)


def with_batched(env):
    agent = WithBatched(env)
    agent._env = env
    return agent


def test_a_batched_agent_with_state_gives_the_single_env_figures():
    env = SCENARIO.make_env()
    seeds = [4, 5]
    single = [run_episode(Integrating(env), env, s) for s in seeds]
    assert costs(run_batch(with_batched, SCENARIO.env_kwargs, seeds), env) == costs(single, env)


def test_the_leaderboard_scores_a_stateful_agent_alike_in_both_paths():
    specs = [AgentSpec("integrating", "factory", factory=integrating),
             AgentSpec("forgetful", "factory", factory=forgetful)]  # fmt: skip
    one = run_leaderboard(specs, [SCENARIO], [0, 1], progress=False)
    batched = run_leaderboard(specs, [SCENARIO], [0, 1], progress=False, batched=True)
    by = {s.agent: s.means["cost"] for s in one.summaries}
    assert by == {s.agent: s.means["cost"] for s in batched.summaries}
    assert by["integrating"] != pytest.approx(by["forgetful"], rel=1e-3)


class StatefulPolicy:
    """Stand-in for a recurrent SB3 policy: ``predict(obs, state, episode_start)`` with a
    state of one number per observation row (the steps since the episode started)."""

    def __init__(self, observation_space, action_space) -> None:
        self.observation_space, self.action_space = observation_space, action_space

    def predict(self, obs, state=None, episode_start=None, deterministic=False):
        rows = np.atleast_2d(obs).shape[0]
        count = np.zeros(rows) if state is None else np.asarray(state, dtype=float).copy()
        count[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
        count += 1.0
        action = np.tile(np.clip(0.02 * count - 0.3, -1.0, 1.0)[:, None], (1, 2))
        action = action.astype(np.float32)
        return (action[0] if np.ndim(obs) == 1 else action), count


def test_a_loaded_agent_passes_its_policy_state_in_one_env_and_in_a_batch(tmp_path):
    agent_io = pytest.importorskip("rov_gym.train.agent_io")
    env = SCENARIO.make_env()
    policy = StatefulPolicy(env.observation_space, env.action_space)
    agent = agent_io.LearnedAgent(tmp_path, {"algo": "ppo"}, {}, policy)
    rec = run_episode(agent, env, 0)
    # the count is the step number: the action ramps with it (until the ramp lifts the
    # vehicle out of the water)
    ramp = np.clip(0.02 * np.arange(1, rec.steps + 1) - 0.3, -1, 1)
    assert rec.steps > 10 and rec.actions[:, 0] == pytest.approx(ramp)
    batch = run_batch(lambda e: agent, SCENARIO.env_kwargs, [0, 1])
    assert batch[0].actions.tolist() == rec.actions.tolist()
    ramp = np.clip(0.02 * np.arange(1, batch[1].steps + 1) - 0.3, -1, 1)
    assert batch[1].actions[:, 0] == pytest.approx(ramp)
