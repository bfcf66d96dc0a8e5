"""Score one agent on many seeds at once with the batched env (``rov_gym.vector``).

``eval.runner.run_episode`` steps one env per episode; here all seeds of a
scenario step together in one :class:`rov_gym.vector.PoseiBoTDepthVectorEnv`,
sub-env ``i`` seeded with ``seeds[i]``, which gives each episode exactly the
numbers it gets alone (the batched env's equivalence, ``tests/test_vector.py``).
Learned agents are stateless and act on the whole batch of observations in one
``predict`` call (a batched float32 forward pass rounds differently from one
observation at a time: the metrics then agree with ``run_episode`` to about 1e-7
relative, not bit for bit); classical agents keep per-episode memory, so each
sub-env gets its own copy, built from the scenario's env as ``run_episode``
builds it, and their metrics are identical::

    from eval.batched import run_batched
    metrics = run_batched("pd", "paper", seeds=range(10))

The per-step compute time is the batch's ``predict`` time divided among the
episodes, so ``step_us`` is not comparable with the per-episode runner's.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from eval.metrics import EpisodeMetrics, metrics_for_env
from eval.runner import build_agent, resolve_agents
from eval.scenarios import get_scenario


def run_batched(
    agent: str, scenario: str, seeds: Sequence[int], **overrides: Any
) -> list[EpisodeMetrics]:
    """Metrics of ``agent`` (a built-in name or an agent directory) on ``scenario``, per seed.

    ``overrides`` are env keyword arguments merged over the scenario's (as
    :meth:`eval.scenarios.Scenario.with_overrides` does), e.g. a shorter episode.
    """
    from rov_gym.vector import PoseiBoTDepthVectorEnv

    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds must name at least one episode")
    spec = resolve_agents([agent])[0]
    sc = get_scenario(scenario).with_overrides(**overrides)
    # finished sub-envs reset themselves on the next step (NEXT_STEP); what they do
    # after their episode ended is not recorded
    envs = PoseiBoTDepthVectorEnv(len(seeds), **sc.env_kwargs)
    base = sc.make_env()
    policy = build_agent(spec, base)
    batched = spec.kind == "dir"  # learned agents: stateless, one predict for the batch
    agents = [policy] if batched else [build_agent(spec, base) for _ in seeds]
    obs, _ = envs.reset(seed=seeds)
    for a in agents:
        a.reset()
    n = len(seeds)
    shape = envs.single_action_space.shape
    records: list[dict[str, list]] = [
        {"depth": [], "ref": [], "pitch": [], "thrust": [], "actions": [], "seconds": []}
        for _ in seeds
    ]
    done = np.zeros(n, dtype=bool)
    ended = [(False, None)] * n
    start = True
    while not done.all():
        t0 = time.perf_counter()
        if batched:
            actions, _ = policy.predict(obs, episode_start=np.full(n, start), deterministic=True)
            actions = np.asarray(actions, dtype=np.float32).reshape(n, *shape)
        else:
            actions = np.zeros((n, *shape), dtype=np.float32)
            for i in np.flatnonzero(~done):
                a, _ = agents[i].predict(obs[i], episode_start=np.array([start]))
                actions[i] = np.asarray(a, dtype=np.float32).reshape(shape)
        share = (time.perf_counter() - t0) / max(1, int((~done).sum()))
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
            if terminated[i] or truncated[i]:
                reason = info["termination_reason"][i] if terminated[i] else None
                ended[i] = (bool(terminated[i]), reason)
                done[i] = True
    return [
        metrics_for_env(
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
        for i, (seed, r) in enumerate(zip(seeds, records))
    ]
