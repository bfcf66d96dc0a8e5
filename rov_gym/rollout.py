"""One rollout layer: an agent over seeds, on one env or on the batched env, as episode records.

Every place that runs episodes (the leaderboard, the training evaluations, the paper
protocol, ``rov_gym.train.compare``, the system identification's logger) goes through
:func:`run_episode` (one env) or :func:`run_batch` (the batched env), and every figure is
computed from the :class:`EpisodeRecord` they return by :mod:`rov_gym.metrics`.

An agent is anything with stable-baselines3's ``predict(obs, state, episode_start,
deterministic) -> (action, state)`` and a ``reset()``. For :func:`run_batch` an agent may
also offer ``batched(n)``: an object acting on ``n`` episodes at once, with
``predict_batch(observations, episode_start) -> actions`` (``(n, n_act)``), which keeps
the batch's policy state itself (cleared by its ``reset()`` and where ``episode_start``
is True); the PD and the learned agents do. Otherwise each episode of the batch gets its
own agent from the factory given.

Policy state follows stable-baselines3: the state ``predict`` returns is passed back at
the episode's next step, ``state=None`` and ``episode_start`` True at its first step,
False after; so a recurrent policy or one that integrates its error is scored as it acts.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rov_gym.errors import ParameterError, check_seed
from rov_gym.state import TERMINATION_REASONS

#: Agent statistics whose change over an episode a record keeps (classical agents).
STAT_KEYS = ("solves", "failures", "fallbacks", "clipped")


@dataclass
class EpisodeRecord:
    """What one episode did, step by step: every figure is computed from this.

    Arrays have one row per step run (after each ``env.step``); ``start`` holds the
    values after the reset.
    """

    seed: int
    n_steps: int
    """The episode's full length (steps), whether or not it ran to the end."""
    time: np.ndarray
    """Episode time after each step (s)."""
    depth: np.ndarray
    """True CG depth (m)."""
    depth_ref: np.ndarray
    """Reference depth (m)."""
    pitch: np.ndarray
    """True pitch (rad)."""
    thrust: np.ndarray
    """``(n, 4)`` produced thrust T1..T4 (N)."""
    actions: np.ndarray
    """``(n, n_act)`` the agent's actions as it gave them (before the env's clipping)."""
    rewards: np.ndarray
    step_seconds: np.ndarray
    """Wall time of the agent's ``predict`` at each step (s)."""
    terminated: bool
    termination_reason: str
    start: dict
    """``time``, ``depth``, ``depth_ref``, ``pitch``, ``thrust`` after the reset."""
    stats: dict = field(default_factory=dict)
    """Change of the agent's counters over the episode (:data:`STAT_KEYS` it has)."""
    observations: np.ndarray | None = None
    """``(n + 1, n_obs)`` observations, the reset's first (with ``record="full"``)."""
    states: np.ndarray | None = None
    """``(n + 1, 12)`` true states, the reset's first (with ``record="full"``)."""
    snapshots: list | None = None

    @property
    def steps(self) -> int:
        """Steps run."""
        return int(self.depth.size)


def _stats(agent: Any) -> dict:
    stats = getattr(agent, "stats", None)
    if stats is None:
        return {}
    return {k: stats[k] for k in STAT_KEYS if k in stats}


class _Recorder:
    """Collects one episode's rows (per env of a batch, or the one env)."""

    def __init__(self, seed: int, n_steps: int, info: dict, obs: np.ndarray | None,
                 full: bool) -> None:  # fmt: skip
        self.seed, self.n_steps, self.full = int(seed), int(n_steps), full
        self.start = {
            "time": float(info["time"]),
            "depth": float(info["depth"]),
            "depth_ref": float(info["depth_ref"]),
            "pitch": float(info["pitch"]),
            "thrust": np.asarray(info["thrust"], dtype=float).copy(),
        }
        self.rows: dict[str, list] = {
            k: [] for k in ("time", "depth", "depth_ref", "pitch", "thrust", "actions",
                            "rewards", "seconds")
        }  # fmt: skip
        self.observations = [np.asarray(obs, dtype=float).copy()] if full else None
        self.states = [np.asarray(info["state"], dtype=float).copy()] if full else None
        self.terminated, self.reason = False, ""

    def add(self, action: np.ndarray, reward: float, seconds: float, info_row: dict,
            obs: np.ndarray | None) -> None:  # fmt: skip
        r = self.rows
        r["time"].append(float(info_row["time"]))
        r["depth"].append(float(info_row["depth"]))
        r["depth_ref"].append(float(info_row["depth_ref"]))
        r["pitch"].append(float(info_row["pitch"]))
        r["thrust"].append(np.asarray(info_row["thrust"], dtype=float))
        r["actions"].append(np.asarray(action, dtype=float))
        r["rewards"].append(float(reward))
        r["seconds"].append(float(seconds))
        if self.full:
            self.observations.append(np.asarray(obs, dtype=float).copy())
            self.states.append(np.asarray(info_row["state"], dtype=float).copy())

    def record(self, stats: dict, snapshots: list | None = None) -> EpisodeRecord:
        r = self.rows
        return EpisodeRecord(
            seed=self.seed,
            n_steps=self.n_steps,
            time=np.asarray(r["time"]),
            depth=np.asarray(r["depth"]),
            depth_ref=np.asarray(r["depth_ref"]),
            pitch=np.asarray(r["pitch"]),
            thrust=np.asarray(r["thrust"]).reshape(-1, 4),
            actions=np.asarray(r["actions"]).reshape(len(r["actions"]), -1),
            rewards=np.asarray(r["rewards"]),
            step_seconds=np.asarray(r["seconds"]),
            terminated=self.terminated,
            termination_reason=self.reason,
            start=self.start,
            stats=stats,
            observations=None if self.observations is None else np.asarray(self.observations),
            states=None if self.states is None else np.asarray(self.states),
            snapshots=snapshots,
        )


def run_episode(
    agent: Any,
    env: Any,
    seed: int | None,
    *,
    record: str = "metrics",
    snapshot: Callable[..., Any] | None = None,
    options: dict | None = None,
) -> EpisodeRecord:
    """Run ``agent`` for one episode of ``env`` from ``env.reset(seed=seed)``.

    Parameters
    ----------
    agent:
        ``predict`` and ``reset`` (module docstring); it sees observations only.
    env:
        A PoseiBoT-Depth env (wrapped or not).
    seed:
        The episode's seed (``None``: the env's generator goes on; the record says -1).
    record:
        ``"metrics"``: what the figures need; ``"full"``: also every observation and
        true state (for logs and identification).
    snapshot:
        Called as ``snapshot(env)`` after the reset and ``snapshot(env, info)`` after each
        step (``rov_gym.eval.video.Snapshot.from_env``); the results go in the record.
    options:
        ``env.reset``'s options.
    """
    if record not in ("metrics", "full"):
        raise ParameterError(f"record must be 'metrics' or 'full', got {record!r}")
    seed = check_seed("seed", seed)  # 1.5 or True are refused, never truncated
    shape = env.action_space.shape
    obs, info = env.reset(seed=seed, options=options)
    agent.reset()
    before = _stats(agent)
    rec = _Recorder(-1 if seed is None else seed, env.unwrapped.config.n_steps, info, obs,
                    record == "full")  # fmt: skip
    snaps = [snapshot(env)] if snapshot is not None else None
    state = None
    start = np.array([True])
    clock = time.perf_counter
    while True:
        t0 = clock()
        action, state = agent.predict(obs, state=state, episode_start=start, deterministic=True)
        seconds = clock() - t0
        start = np.array([False])
        action = np.asarray(action, dtype=np.float32).reshape(shape)
        obs, reward, terminated, truncated, info = env.step(action)
        rec.add(action, reward, seconds, info, obs)
        if snaps is not None:
            snaps.append(snapshot(env, info))
        if terminated or truncated:
            rec.terminated = bool(terminated)
            rec.reason = TERMINATION_REASONS[int(info["termination_reason"])]
            break
    after = _stats(agent)
    return rec.record({k: after[k] - before.get(k, 0) for k in after}, snaps)


def run_batch(
    make_agent: Callable[[Any], Any],
    env_kwargs: dict,
    seeds: Sequence[int],
    *,
    record: str = "metrics",
    options: dict | None = None,
) -> list[EpisodeRecord]:
    """One agent on every seed at once in the batched env; one record per seed, in order.

    Sub-env ``i`` is reset with ``seeds[i]`` and gives the numbers the single env gives
    with that seed (:mod:`rov_gym.vector`). ``make_agent(env)`` builds the agent for a
    single env of the same configuration (the agents read their configuration from
    it); if the agent has ``batched(n)`` it acts on the whole batch at once, else each
    episode gets an agent of its own. A finished episode is not stepped further. The
    ``step_seconds`` of a record are the batch's predict time divided among the episodes
    still running. ``record`` is as for :func:`run_episode`.
    """
    from rov_gym.env import PoseiBoTDepthEnv
    from rov_gym.vector import PoseiBoTDepthVectorEnv

    seeds = [check_seed(f"seeds[{i}]", s) for i, s in enumerate(seeds)]
    if not seeds or None in seeds:
        raise ParameterError(f"seeds must name at least one episode, each an integer, got {seeds}")
    n = len(seeds)
    base = PoseiBoTDepthEnv(**env_kwargs)
    # a finished sub-env restarts on the next step (next-step autoreset) and is no longer
    # recorded; its restart draws only from its own generator
    envs = PoseiBoTDepthVectorEnv(n, **env_kwargs)
    try:
        batch, agents = _batch_agents(make_agent, base, n)
        obs, info = envs.reset(seed=seeds, options=options)
        if batch is not None:
            batch.reset()
        else:
            for a in agents:
                a.reset()
        befores = [_stats(a) for a in agents]
        full = record == "full"
        recs = [
            _Recorder(s, base.config.n_steps, _row(info, i), obs[i], full)
            for i, s in enumerate(seeds)
        ]
        _play_batch(envs, batch, agents, recs, obs)
    finally:
        envs.close()
    if batch is not None:
        return [rec.record({}) for rec in recs]
    return [rec.record(_stats_since(a, before))
            for rec, a, before in zip(recs, agents, befores)]  # fmt: skip


def _batch_agents(make_agent: Callable[[Any], Any], base: Any, n: int) -> tuple[Any, list]:
    """The agent of :func:`run_batch`'s ``n`` episodes: ``(batch, [])`` when the first one
    built has ``batched(n)``, else ``(None, agents)``, one an episode."""
    first = make_agent(base)
    batch = first.batched(n) if callable(getattr(first, "batched", None)) else None
    agents = [first] + [make_agent(base) for _ in range(n - 1)] if batch is None else []
    return batch, agents


def _play_batch(envs: Any, batch: Any, agents: list, recs: list, obs: np.ndarray) -> None:
    """Step the batched env from the observations ``obs`` after its reset until every
    episode has ended, recording each running episode's steps in ``recs`` (a finished
    one is no longer stepped)."""
    n = len(recs)
    states: list = [None] * n  # each episode's policy state, carried from step to step
    shape = envs.single_action_space.shape
    done = np.zeros(n, dtype=bool)
    start = True
    clock = time.perf_counter
    while not done.all():
        t0 = clock()
        actions = _batch_actions(batch, agents, states, obs, done, start, shape)
        share = (clock() - t0) / max(1, int((~done).sum()))
        start = False
        live = ~done
        actions[done] = 0.0  # (ignored: those sub-envs restart)
        obs, reward, terminated, truncated, info = envs.step(actions)
        for i in np.flatnonzero(live).tolist():
            rec = recs[i]
            rec.add(actions[i], reward[i], share, _row(info, i), obs[i])
            if terminated[i] or truncated[i]:
                rec.terminated = bool(terminated[i])
                rec.reason = TERMINATION_REASONS[int(info["termination_reason"][i])]
                done[i] = True


def _batch_actions(
    batch: Any,
    agents: list,
    states: list,
    obs: np.ndarray,
    done: np.ndarray,
    start: bool,
    shape: tuple,
) -> np.ndarray:
    """The ``(n, *shape)`` float32 actions of one batched step: from ``batch`` at once, or
    from each running episode's agent (its policy state carried in ``states``; finished
    episodes get zeros)."""
    n = len(done)
    if batch is not None:
        actions = np.asarray(batch.predict_batch(obs, np.full(n, start)), np.float32)
    else:
        actions = np.zeros((n, *shape), dtype=np.float32)
        for i in np.flatnonzero(~done).tolist():
            a, states[i] = agents[i].predict(obs[i], state=states[i],
                                             episode_start=np.array([start]),
                                             deterministic=True)  # fmt: skip
            actions[i] = np.asarray(a, dtype=np.float32).reshape(shape)
    return actions.reshape(n, *shape)


def _stats_since(agent: Any, before: dict) -> dict:
    """What the agent's counters (``stats``) grew by since ``before``."""
    after = _stats(agent)
    return {k: after[k] - before.get(k, 0) for k in after}


def _row(info: dict, i: int) -> dict:
    """Sub-env ``i``'s values of a batched info (one level deep, as the records need)."""
    return {k: v[i] for k, v in info.items() if not k.startswith("_") and not isinstance(v, dict)}


#: Version of the episode-log format written by :func:`write_episode_log`.
LOG_FORMAT = 1


def write_episode_log(path: Any, record: EpisodeRecord, env_kwargs: dict,
                      extra: dict | None = None) -> Any:  # fmt: skip
    """Write an episode record as a ``.npz`` of plain arrays (atomically); return the path.

    Arrays: ``time``, ``depth``, ``depth_ref``, ``pitch`` (``(n,)``), ``thrust``
    (``(n, 4)``, N), ``actions`` (``(n, n_act)``), ``rewards`` and, for a record made with
    ``record="full"``, ``observations`` and ``states`` (``(n + 1, ...)``, the reset's
    first). ``meta`` is a JSON string: the format version, the seed, the episode length,
    the termination, ``env_kwargs`` (what the env was built with) and ``extra``.
    """
    import io
    import json
    from pathlib import Path

    from rov_gym.atomic import atomic_write_bytes

    arrays = {
        "time": record.time,
        "depth": record.depth,
        "depth_ref": record.depth_ref,
        "pitch": record.pitch,
        "thrust": record.thrust,
        "actions": record.actions,
        "rewards": record.rewards,
    }
    if record.observations is not None:
        arrays["observations"] = record.observations
        arrays["states"] = record.states
    meta = {
        "format": "rov-gym-episode-log",
        "format_version": LOG_FORMAT,
        "seed": record.seed,
        "n_steps": record.n_steps,
        "steps": record.steps,
        "terminated": record.terminated,
        "termination_reason": record.termination_reason,
        "start": {k: np.asarray(v).tolist() for k, v in record.start.items()},
        "env_kwargs": env_kwargs,
        **(extra or {}),
    }
    buf = io.BytesIO()
    np.savez(buf, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
    path = Path(path)
    atomic_write_bytes(path, buf.getvalue())
    return path
