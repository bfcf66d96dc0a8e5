"""One leaderboard task, runnable in any process: an episode, or a batch of seeds.

A task names an agent run (:class:`rov_gym.eval.specs.AgentSpec`), a scenario and seeds;
:func:`run_task` builds the env and the agent, runs the episodes in the rollout layer
(:func:`rov_gym.rollout.run_episode` or :func:`rov_gym.rollout.run_batch`) and returns
their outcomes with the figures of :mod:`rov_gym.metrics`. The local executor
(:mod:`rov_gym.eval.runner`) and the Ray one (:mod:`rov_gym.eval.distributed`) both run it.
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from rov_gym.eval.specs import AgentSpec, build_agent, single_thread
from rov_gym.eval.user_agents import user_frame
from rov_gym.metrics import EpisodeMetrics, episode_metrics
from rov_gym.rollout import EpisodeRecord, run_batch, run_episode
from rov_gym.scenarios import Scenario

#: Whether a ``KeyboardInterrupt`` raised while an episode runs fails that episode (in a
#: worker process, which ignores Ctrl-C, only an agent raises one) or, in the
#: leaderboard's own process, stops the leaderboard (Ctrl-C). ``SystemExit`` (an agent
#: calling ``sys.exit``) always fails the episode only.
AGENT_INTERRUPTS_FAIL = False


def _agent_stopped(e: BaseException) -> bool:
    """Whether ``e`` is an agent's attempt to stop the process, to be reported as that
    episode's failure (see :data:`AGENT_INTERRUPTS_FAIL`)."""
    return isinstance(e, SystemExit) or (isinstance(e, KeyboardInterrupt) and AGENT_INTERRUPTS_FAIL)


#: The longest error text an episode's failure carries into the files (characters).
MAX_ERROR_CHARS = 400


def short_error(text: str, limit: int = MAX_ERROR_CHARS) -> str:
    """``text`` on one line, cut to ``limit`` characters (the files quote it)."""
    from rov_gym.errors import one_line

    line = one_line(text)
    return line if len(line) <= limit else line[: limit - 3] + "..."


def _error_text(e: BaseException) -> str:
    """One bounded line: what was raised and where in the user's code (``user_frame``)."""
    if isinstance(e, SystemExit):
        return short_error(f"SystemExit: the agent called sys.exit({e.code!r}){user_frame(e)}")
    return short_error(f"{type(e).__name__}: {e}{user_frame(e)}")


@dataclass
class Trace:
    """Time series of one episode, for the plots (the reset's values first)."""

    time: list
    depth: list
    depth_ref: list
    thrust_t3: list
    thrust_t4: list
    pitch: list = field(default_factory=list)
    """True pitch (rad), when recorded."""

    @classmethod
    def of(cls, record: EpisodeRecord) -> Trace:
        """The trace of an episode record."""
        s = record.start
        return cls(
            [s["time"], *record.time.tolist()],
            [s["depth"], *record.depth.tolist()],
            [s["depth_ref"], *record.depth_ref.tolist()],
            [float(s["thrust"][2]), *record.thrust[:, 2].tolist()],
            [float(s["thrust"][3]), *record.thrust[:, 3].tolist()],
            [float(s.get("pitch", record.pitch[0] if record.pitch.size else 0.0)),
             *record.pitch.tolist()],
        )  # fmt: skip


@dataclass
class EpisodeOutcome:
    """One episode's result: its metrics, or the error that stopped it."""

    agent: str
    run: str
    scenario: str
    seed: int
    metrics: EpisodeMetrics | None = None
    error: str | None = None
    #: the formatted traceback of ``error`` (``rov-leaderboard -v`` prints it)
    traceback: str | None = None
    trace: Trace | None = None
    snapshots: list | None = None
    record: EpisodeRecord | None = None


@dataclass(frozen=True)
class Task:
    """One episode, or with ``batch`` all the seeds of one (agent run, scenario) at once."""

    agent: str
    spec: AgentSpec
    scenario: Scenario
    seeds: tuple
    record_trace: bool
    record_video: bool
    keep_records: bool
    batch: bool

    def episodes(self) -> list[Task]:
        """The same work as one task per episode (the first seed records what is asked)."""
        first = self.seeds[0]
        return [
            Task(self.agent, self.spec, self.scenario, (s,), self.record_trace and s == first,
                  self.record_video and s == first, self.keep_records, False)
            for s in self.seeds
        ]  # fmt: skip


def _video_snapshot() -> Callable[..., Any]:
    from rov_gym.eval.video import Snapshot  # needs rov-gym[render]

    return Snapshot.from_env


def _outcome(task: Task, seed: int, record: EpisodeRecord, config: Any) -> EpisodeOutcome:
    return EpisodeOutcome(
        task.agent,
        task.spec.path or task.spec.name,
        task.scenario.name,
        seed,
        metrics=episode_metrics(record, config),
        trace=Trace.of(record) if task.record_trace and seed == task.seeds[0] else None,
        snapshots=record.snapshots,
        record=record if task.keep_records else None,
    )


def _run_episode_task(task: Task) -> EpisodeOutcome:
    seed = task.seeds[0]
    out = EpisodeOutcome(task.agent, task.spec.path or task.spec.name, task.scenario.name, seed)
    try:
        env = task.scenario.make_env()
        agent = build_agent(task.spec, env)
        single_thread()
        snapshot = _video_snapshot() if task.record_video else None
        record = run_episode(
            agent, env, seed, snapshot=snapshot, record="full" if task.keep_records else "metrics"
        )
        out = _outcome(task, seed, record, env.config)
    except Exception as e:  # one agent's failure must not stop the leaderboard
        out.error = _error_text(e)
        out.traceback = traceback.format_exc()
    except BaseException as e:  # sys.exit, or KeyboardInterrupt in a worker: the agent's
        if not _agent_stopped(e):
            raise
        out.error = _error_text(e)
        out.traceback = traceback.format_exc()
    return out


def _run_batch_task(task: Task) -> list[EpisodeOutcome]:
    """The outcomes of a batch, or of its episodes one by one if the batch raised.

    Videos need a single env's state, so the first seed's snapshots come from that
    episode run alone, as without batching.
    """
    try:
        env_kwargs = task.scenario.env_kwargs
        records = run_batch(
            lambda env: build_agent(task.spec, env),
            env_kwargs,
            task.seeds,
            record="full" if task.keep_records else "metrics",
        )
        single_thread()
        config = task.scenario.make_env().config
        outcomes = [_outcome(task, s, r, config) for s, r in zip(task.seeds, records)]
        if task.record_video:
            env = task.scenario.make_env()
            rec = run_episode(build_agent(task.spec, env), env, task.seeds[0],
                              snapshot=_video_snapshot())  # fmt: skip
            outcomes[0].snapshots = rec.snapshots
    except Exception:  # rerun alone: each episode's failure reported as run_episode has it
        return [_run_episode_task(t) for t in task.episodes()]
    except BaseException as e:  # an agent's sys.exit (or KeyboardInterrupt in a worker)
        if not _agent_stopped(e):
            raise
        return [_run_episode_task(t) for t in task.episodes()]
    return outcomes


def run_task(task: Task) -> list[EpisodeOutcome]:
    """One task's outcomes (any process; also what a Ray worker runs)."""
    single_thread()
    if task.batch:
        return _run_batch_task(task)
    return [_run_episode_task(task)]


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def progress_bar(total: int, enabled: bool) -> Any:
    """A tqdm bar over episodes on stderr (nothing without tqdm or when disabled)."""
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm comes with the rl extra; without it there is no bar
        return _NoBar()
    return tqdm(total=total, desc="episodes", unit="ep", disable=not enabled, file=sys.stderr)


def order_outcomes(tasks: Sequence[Task], results: list[EpisodeOutcome]) -> list[EpisodeOutcome]:
    """``results`` sorted as the tasks are (then by seed within a batch)."""
    order = {}
    for t in tasks:
        for s in t.seeds:
            order[(t.agent, t.spec.path or t.spec.name, t.scenario.name, s)] = len(order)
    return sorted(results, key=lambda o: order[(o.agent, o.run, o.scenario, o.seed)])
