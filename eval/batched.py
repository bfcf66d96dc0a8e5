"""Score one agent on many seeds at once with the batched env (``rov_gym.vector``).

``rov_gym.eval.runner.run_episode`` steps one env per episode; here all seeds of a
scenario step together in one :class:`rov_gym.vector.PoseiBoTDepthVectorEnv`,
sub-env ``i`` seeded with ``seeds[i]``, which gives each episode exactly the
numbers it gets alone (the batched env's equivalence, ``tests/test_vector.py``).

How the agent acts on the batch:

- Learned agents are stateless and act on the whole batch of observations in one
  ``predict`` call. A batched float32 forward pass rounds differently from one
  observation at a time (actions a few float32 ulps apart), and the closed loop
  carries that on: the metrics agree with ``run_episode`` to about 1e-5 relative on
  stable episodes, not bit for bit, and can differ a lot in episodes where the vehicle
  tumbles or leaves the pool at another step (docs/leaderboard.md).
- The PD (``rov_gym.baselines.pd.PDAgent``) acts on the batch through
  :class:`rov_gym.baselines.pd.BatchedPD`, which holds its per-episode memory as arrays and
  gives every episode, bit for bit, the actions of the per-episode PD.
- The other classical agents (MPC, MPC+PD, penalty MPC) and ``factory`` agents keep
  per-episode memory in Python objects, so each sub-env gets its own copy, built from
  the scenario's env as ``run_episode`` builds it.

Classical agents' metrics are therefore identical to ``run_episode``'s::

    from rov_gym.eval.batched import run_batched
    metrics = run_batched("pd", "paper", seeds=range(10))

:func:`run_batch_episodes` is the leaderboard's entry (``rov-leaderboard --batched``):
it takes an agent spec and a scenario and returns :class:`rov_gym.eval.runner.EpisodeOutcome`
objects, with the depth and thrust traces of the seeds asked for.

The per-step compute time is the batch's ``predict`` time divided among the episodes
still running, so ``step_us`` is not comparable with the per-episode runner's.
"""

from __future__ import annotations

import time
from collections.abc import Collection, Sequence
from typing import Any

import numpy as np
from rov_gym.eval.metrics import EpisodeMetrics, metrics_for_env
from rov_gym.eval.runner import (
    AgentSpec,
    EpisodeOutcome,
    Trace,
    _single_thread,
    build_agent,
    resolve_agents,
)
from rov_gym.eval.scenarios import Scenario, get_scenario


def run_batched(
    agent: str, scenario: str, seeds: Sequence[int], **overrides: Any
) -> list[EpisodeMetrics]:
    """Metrics of ``agent`` on ``scenario``, one per seed, all seeds in one batched env.

    Parameters
    ----------
    agent : str
        A built-in agent name or an agent directory (as :func:`rov_gym.eval.runner.resolve_agents`
        takes it).
    scenario : str
        A scenario name.
    seeds : sequence of int
        Episode seeds, sub-env ``i`` seeded with ``seeds[i]``; the result is in this order.
    **overrides
        Env keyword arguments merged over the scenario's (as
        :meth:`rov_gym.eval.scenarios.Scenario.with_overrides` does), e.g. a shorter episode.
    """
    spec = resolve_agents([agent])[0]
    sc = get_scenario(scenario).with_overrides(**overrides)
    return [out.metrics for out in run_batch_episodes(spec, sc, seeds)]


def _batch_policy(spec: AgentSpec, policy: Any, n: int) -> Any:
    """``policy.batched(n)`` for a built-in classical agent that has one (the PD), else None."""
    make = getattr(policy, "batched", None)
    return make(n) if spec.kind == "classical" and callable(make) else None


def run_batch_episodes(
    spec: AgentSpec,
    scenario: Scenario,
    seeds: Sequence[int],
    *,
    trace_seeds: Collection[int] = (),
) -> list[EpisodeOutcome]:
    """Run one agent on ``scenario`` for every seed at once in the batched env.

    Parameters
    ----------
    spec : AgentSpec
        The agent (:func:`rov_gym.eval.runner.resolve_agents`, or a ``factory`` spec).
    scenario : Scenario
        Its env kwargs build the batched env and, for the agents and the metrics, one
        single env (as :func:`rov_gym.eval.runner.run_episode` reads it).
    seeds : sequence of int
        Episode seeds, sub-env ``i`` seeded with ``seeds[i]``.
    trace_seeds : collection of int
        Seeds whose depth and thrust time series are recorded (:class:`rov_gym.eval.runner.Trace`,
        the same as ``run_episode(..., record_trace=True)`` gives).

    Returns
    -------
    list of EpisodeOutcome
        One per seed, in order, each with its metrics (and trace where asked); the
        ``error`` and ``snapshots`` fields are left empty.

    Raises
    ------
    Exception
        Whatever the agent or the env raises: one failure stops the whole batch (the
        leaderboard then reruns it episode by episode, see :mod:`rov_gym.eval.runner`).
    """
    from rov_gym.vector import PoseiBoTDepthVectorEnv

    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds must name at least one episode")
    n = len(seeds)
    # finished sub-envs reset themselves on the next step (NEXT_STEP); what they do
    # after their episode ended is not recorded
    envs = PoseiBoTDepthVectorEnv(n, **scenario.env_kwargs)
    try:
        base = scenario.make_env()
        policy = build_agent(spec, base)
        _single_thread()
        learned = spec.kind == "dir"  # stateless: one predict for the batch
        batch = None if learned else _batch_policy(spec, policy, n)
        if learned or batch is not None:
            agents = [policy]
        else:
            agents = [build_agent(spec, base) for _ in seeds]
        obs, info = envs.reset(seed=seeds)
        for a in agents:
            a.reset()
        shape = envs.single_action_space.shape
        keys = ("depth", "ref", "pitch", "thrust", "actions", "seconds", "time")
        records: list[dict[str, list]] = [{k: [] for k in keys} for _ in seeds]
        traced = [seed in trace_seeds for seed in seeds]
        first = [
            (float(info["time"][i]), float(info["depth"][i]), float(info["depth_ref"][i]))
            + (np.asarray(info["thrust"][i], dtype=float).tolist(),)
            for i in range(n)
        ]
        done = np.zeros(n, dtype=bool)
        ended: list[tuple[bool, str | None]] = [(False, None)] * n
        start = True
        clock = time.perf_counter
        while not done.all():
            t0 = clock()
            if learned:
                actions, _ = policy.predict(
                    obs, episode_start=np.full(n, start), deterministic=True
                )
                actions = np.asarray(actions, dtype=np.float32).reshape(n, *shape)
            elif batch is not None:
                actions = batch.predict_batch(obs, np.full(n, start))
                actions = np.asarray(actions, dtype=np.float32).reshape(n, *shape)
            else:
                actions = np.zeros((n, *shape), dtype=np.float32)
                for i in np.flatnonzero(~done):
                    a, _ = agents[i].predict(
                        obs[i], episode_start=np.array([start]), deterministic=True
                    )
                    actions[i] = np.asarray(a, dtype=np.float32).reshape(shape)
            share = (clock() - t0) / max(1, int((~done).sum()))
            start = False
            obs, _, terminated, truncated, info = envs.step(actions)
            for i in np.flatnonzero(~done):
                r = records[i]
                r["actions"].append(actions[i].tolist())
                r["depth"].append(float(info["depth"][i]))
                r["ref"].append(float(info["depth_ref"][i]))
                r["pitch"].append(float(info["pitch"][i]))
                r["thrust"].append(np.asarray(info["thrust"][i], dtype=float).tolist())
                r["seconds"].append(share)
                if traced[i]:
                    r["time"].append(float(info["time"][i]))
                if terminated[i] or truncated[i]:
                    reason = info["termination_reason"][i] if terminated[i] else None
                    ended[i] = (bool(terminated[i]), reason)
                    done[i] = True
    finally:
        envs.close()
    outcomes = []
    for i, (seed, r) in enumerate(zip(seeds, records)):
        metrics = metrics_for_env(
            base,
            seed=seed,
            depth=r["depth"],
            depth_ref=r["ref"],
            pitch=r["pitch"],
            thrust=r["thrust"],
            actions=r["actions"],
            step_seconds=r["seconds"],
            terminated=ended[i][0],
            termination_reason=ended[i][1],
        )
        trace = None
        if traced[i]:
            t_0, z_0, ref_0, thrust_0 = first[i]
            trace = Trace(
                [t_0] + r["time"],
                [z_0] + r["depth"],
                [ref_0] + r["ref"],
                [thrust_0[2]] + [t[2] for t in r["thrust"]],
                [thrust_0[3]] + [t[3] for t in r["thrust"]],
            )
        outcomes.append(EpisodeOutcome(spec.name, scenario.name, seed, metrics, trace=trace))
    return outcomes
