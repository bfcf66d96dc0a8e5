"""Run agents on scenarios over seeds, in one process or several, with identical results.

Each episode is a pure function of (agent, scenario, seed): a fresh env of the
scenario is reset with the seed, a classical agent is built afresh for it and a
learned agent (stateless at ``deterministic=True``) is reset, and PyTorch runs
on one thread in every process. So the order in which workers pick episodes
cannot change a number, and ``workers=1`` and ``workers=K`` give the same
leaderboard.

With ``batched=True`` each (agent, scenario) runs all its seeds together in the
batched env (:func:`rov_gym.eval.batched.run_batch_episodes`; the workers then take whole
batches): the same numbers for classical agents; for learned agents the same up to
the float32 rounding of a batched forward pass (about 1e-7 relative per action),
which the closed loop carries into the metrics (docs/leaderboard.md). A batch that
raises is rerun episode by episode, so failures are reported exactly as without it.

Agents are named by built-in names (:func:`builtin_agents`) or by the path of
an agent directory written by ``rov-train``. A directory is read by
``rov_gym.train.agent_io.load_agent``, which never executes code from it; a malformed
or tampered directory is refused with its error and the other agents are still
scored. A shipped agent whose directory is missing is reported as unavailable.
"""

from __future__ import annotations

import multiprocessing
import os
import re
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rov_gym.eval.metrics import EpisodeMetrics, Summary, metrics_for_env, summarize
from rov_gym.eval.scenarios import Scenario

#: Classical agents built by ``rov_gym.baselines.make_agent``.
CLASSICAL_AGENTS = ("pd", "mpc", "mpc-pd", "penalty-mpc")
#: Learned agents shipped in ``eval/agents/<name>``.
SHIPPED_AGENTS = ("ppo", "sac", "td3")
#: The built-in agent names that always exist, in the order the default leaderboard lists
#: them; :func:`builtin_agents` adds further agents shipped in ``eval/agents``.
BUILTIN_AGENTS = CLASSICAL_AGENTS + SHIPPED_AGENTS
#: Where the shipped agents live.
SHIPPED_DIR = Path(__file__).resolve().parent / "agents"
_SHIPPED_NAME = re.compile(r"^[a-z0-9][a-z0-9_-]*$")


def builtin_agents() -> tuple[str, ...]:
    """Every built-in agent name: :data:`BUILTIN_AGENTS`, then any other agent directory
    shipped in ``eval/agents`` (a lower-case name holding ``metadata.json``, e.g. an agent
    trained with domain randomization), sorted."""
    extra = []
    if SHIPPED_DIR.is_dir():
        for d in SHIPPED_DIR.iterdir():
            if (
                d.name not in BUILTIN_AGENTS
                and _SHIPPED_NAME.match(d.name)
                and (d / "metadata.json").is_file()
            ):
                extra.append(d.name)
    return BUILTIN_AGENTS + tuple(sorted(extra))


class UnknownAgentError(ValueError):
    """An agent name that is neither built in nor an existing directory."""


class AgentUnavailable(RuntimeError):
    """An agent that cannot be built here (a missing shipped agent or package)."""


class AgentRefused(ValueError):
    """An agent directory that is malformed or tampered with."""


@dataclass(frozen=True)
class AgentSpec:
    """How to build one agent in any process.

    ``kind`` is ``"classical"`` (``rov_gym.baselines.make_agent(name, env)``), ``"dir"``
    (``rov_gym.train.agent_io.load_agent(path)``) or ``"factory"`` (``factory(env)``, a
    picklable callable: custom and stand-in agents).
    """

    name: str
    kind: str
    path: str | None = None
    factory: Callable[[Any], Any] | None = None


def resolve_agents(names: Sequence[str]) -> list[AgentSpec]:
    """Agent specs for built-in names and agent-directory paths, in order, without repeats.

    Raises
    ------
    UnknownAgentError
        For a name that is neither built in nor an existing directory; the
        message lists the built-in names.
    """
    specs: dict[str, AgentSpec] = {}
    builtin = builtin_agents()
    for raw in names:
        name = raw.strip()
        if not name:
            continue
        if name in CLASSICAL_AGENTS:
            spec = AgentSpec(name, "classical")
        elif name in builtin:
            spec = AgentSpec(name, "dir", str(SHIPPED_DIR / name))
        elif os.sep in name or "/" in name or Path(name).is_dir():
            path = Path(name)
            if not path.is_dir():
                raise UnknownAgentError(
                    f"agent directory {name!r} does not exist (or is not a directory); "
                    f"built-in agents: {', '.join(builtin)}"
                )
            spec = AgentSpec(_dir_label(path, specs), "dir", str(path))
        else:
            raise UnknownAgentError(
                f"unknown agent {name!r}; built-in agents: {', '.join(builtin)}, "
                "or give the path of an agent directory written by rov-train"
            )
        specs.setdefault(spec.name, spec)
    return list(specs.values())


def _dir_label(path: Path, taken: dict) -> str:
    """A short name for an agent directory: its folder name, or its path on a clash."""
    label = path.resolve().name or str(path)
    return label if label not in taken and label not in builtin_agents() else str(path)


def _load_dir_agent(path: str) -> Any:
    """``rov_gym.train.agent_io.load_agent(path)`` with its failures sorted into refused or unavailable."""
    if not Path(path).is_dir():
        raise AgentUnavailable(f"agent directory {_display_path(path)} not found")
    try:
        from rov_gym.train.agent_io import load_agent
    except ImportError as e:
        raise AgentUnavailable(f"rov_gym.train.agent_io is not available ({e})") from e
    try:
        from rov_gym.train.agent_io import AgentFormatError
    except ImportError:  # pragma: no cover - agent_io always defines it
        AgentFormatError = ValueError  # noqa: N806
    try:
        return load_agent(path)
    except AgentFormatError as e:
        raise AgentRefused(str(e)) from e
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise AgentRefused(f"{path}: {type(e).__name__}: {e}") from e


def check_agent(spec: AgentSpec) -> dict:
    """What the leaderboard says about ``spec``; raises if it cannot be built.

    Directories are loaded (and so validated) once; classical agents need the
    ``baselines`` package.

    Returns
    -------
    dict
        ``kind``, and for directories ``path``, ``algo`` and ``trained_on``: the
        scenario whose env kwargs the agent was trained with (``metadata.json``), or
        ``"paper vN with other <keys>"``.

    Raises
    ------
    AgentUnavailable, AgentRefused
    """
    info: dict = {"kind": spec.kind}
    if spec.kind == "dir":
        agent = _cache_agent(spec)
        meta = getattr(agent, "metadata", None) or {}
        info["path"] = _display_path(spec.path)
        info["algo"] = meta.get("algo")
        info["trained_on"] = trained_on(meta.get("env_kwargs"))
    elif spec.kind == "classical":
        try:
            from rov_gym.baselines import make_agent  # noqa: F401
        except ImportError as e:
            raise AgentUnavailable(f"rov_gym.baselines.make_agent is not available ({e})") from e
    return info


def _display_path(path: str) -> str:
    """A shipped agent's path relative to the project (the same on every machine)."""
    p = Path(path).resolve()
    try:
        return p.relative_to(SHIPPED_DIR.parent.parent).as_posix()
    except ValueError:
        return str(path)


def trained_on(env_kwargs: Any) -> str | None:
    """The scenario (``name vN``) whose env kwargs equal ``env_kwargs``, else a description."""
    import json

    from rov_gym.eval.scenarios import SCENARIOS

    if env_kwargs is None:
        return None

    def canon(x: Any) -> str:
        return json.dumps(x, sort_keys=True, default=str)

    key = canon(env_kwargs)
    for name in SCENARIOS:
        sc = SCENARIOS[name]
        if canon(sc.env_kwargs) == key:
            return sc.label
    if not env_kwargs:
        return "env defaults"
    if not isinstance(env_kwargs, dict):
        return "other env kwargs"
    paper = SCENARIOS["paper"]
    keys = sorted(set(env_kwargs) | set(paper.env_kwargs))
    changed = [k for k in keys if canon(env_kwargs.get(k)) != canon(paper.env_kwargs.get(k))]
    return f"{paper.label} with other {', '.join(changed)}"


# ------------------------------------------------------------------------- episodes
_LOADED: dict[str, Any] = {}  # learned agents loaded in this process, by path


def _cache_agent(spec: AgentSpec) -> Any:
    if spec.path not in _LOADED:
        _LOADED[spec.path] = _load_dir_agent(spec.path)
        _single_thread()
    return _LOADED[spec.path]


def _single_thread() -> None:
    """One PyTorch thread: the same arithmetic in every process, and no oversubscription."""
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)


def build_agent(spec: AgentSpec, env: Any) -> Any:
    """The agent of ``spec`` for ``env`` (a fresh one, except cached learned agents)."""
    if spec.kind == "classical":
        try:
            from rov_gym.baselines import make_agent
        except ImportError as e:
            raise AgentUnavailable(f"rov_gym.baselines.make_agent is not available ({e})") from e
        return make_agent(spec.name, env)
    if spec.kind == "dir":
        return _cache_agent(spec)
    if spec.kind == "factory":
        return spec.factory(env)
    raise ValueError(f"unknown agent kind {spec.kind!r}")


@dataclass
class Trace:
    """Time series of one episode, for the plots."""

    time: list
    depth: list
    depth_ref: list
    thrust_t3: list
    thrust_t4: list


@dataclass
class EpisodeOutcome:
    """One episode's result: its metrics, or the error that stopped it."""

    agent: str
    scenario: str
    seed: int
    metrics: EpisodeMetrics | None = None
    error: str | None = None
    trace: Trace | None = None
    snapshots: list | None = None


def run_episode(
    agent: Any,
    env: Any,
    seed: int,
    *,
    record_trace: bool = False,
    snapshot: Callable[[Any], Any] | None = None,
) -> tuple[EpisodeMetrics, Trace | None, list | None]:
    """Run one episode of ``agent`` on ``env`` from ``env.reset(seed=seed)``.

    Parameters
    ----------
    agent : Agent
        Anything with ``predict(obs, state, episode_start, deterministic) -> (action, state)``
        and ``reset()``.
    env : PoseiBoTDepthEnv
        The scenario's env (or a wrapper of it).
    seed : int
        The episode's seed.
    record_trace : bool
        Also return the depth and thrust time series.
    snapshot : callable, optional
        Called as ``snapshot(env)`` after the reset and ``snapshot(env, info)`` after
        every step (``rov_gym.eval.video.Snapshot.from_env``); the results are returned.

    Returns
    -------
    metrics, trace or None, snapshots or None
    """
    shape = env.action_space.shape
    obs, info = env.reset(seed=int(seed))
    agent.reset()
    state = None
    start = np.array([True])
    depth, ref, pitch, thrust, actions, seconds, times = [], [], [], [], [], [], []
    snaps = [snapshot(env)] if snapshot is not None else None
    trace0 = (info["time"], info["depth"], info["depth_ref"], info["thrust"])
    terminated, reason = False, None
    clock = time.perf_counter
    while True:
        t0 = clock()
        action, state = agent.predict(obs, state=state, episode_start=start, deterministic=True)
        seconds.append(clock() - t0)
        start = np.array([False])
        action = np.asarray(action, dtype=np.float32).reshape(shape)
        obs, _, terminated, truncated, info = env.step(action)
        actions.append(action.tolist())
        depth.append(info["depth"])
        ref.append(info["depth_ref"])
        pitch.append(info["pitch"])
        thrust.append(np.asarray(info["thrust"], dtype=float).tolist())
        times.append(info["time"])
        if snaps is not None:
            snaps.append(snapshot(env, info))
        if terminated or truncated:
            reason = info.get("termination_reason")
            break
    metrics = metrics_for_env(
        env,
        seed=seed,
        depth=depth,
        depth_ref=ref,
        pitch=pitch,
        thrust=thrust,
        actions=actions,
        step_seconds=seconds,
        terminated=terminated,
        termination_reason=reason,
    )
    trace = None
    if record_trace:
        t3 = [trace0[3][2]] + [t[2] for t in thrust]
        t4 = [trace0[3][3]] + [t[3] for t in thrust]
        trace = Trace([trace0[0]] + times, [trace0[1]] + depth, [trace0[2]] + ref, t3, t4)
    return metrics, trace, snaps


@dataclass(frozen=True)
class _Task:
    spec: AgentSpec
    scenario: Scenario
    seed: int
    record_trace: bool
    record_video: bool


def _video_snapshot() -> Callable[..., Any]:
    from rov_gym.eval.video import Snapshot  # needs rov-gym[render]

    return Snapshot.from_env


def _run_task(task: _Task) -> EpisodeOutcome:
    out = EpisodeOutcome(task.spec.name, task.scenario.name, task.seed)
    try:
        env = task.scenario.make_env()
        agent = build_agent(task.spec, env)
        _single_thread()
        snapshot = _video_snapshot() if task.record_video else None
        out.metrics, out.trace, out.snapshots = run_episode(
            agent, env, task.seed, record_trace=task.record_trace, snapshot=snapshot
        )
    except Exception as e:  # one agent's failure must not stop the leaderboard
        out.error = f"{type(e).__name__}: {e}"
    return out


@dataclass(frozen=True)
class _BatchTask:
    """All seeds of one (agent, scenario) in one batched env."""

    spec: AgentSpec
    scenario: Scenario
    seeds: tuple
    record_trace: bool
    record_video: bool

    def episodes(self) -> list[_Task]:
        """The same work as per-episode tasks (the first seed records what is asked)."""
        first = self.seeds[0]
        return [
            _Task(
                self.spec,
                self.scenario,
                seed,
                self.record_trace and seed == first,
                self.record_video and seed == first,
            )
            for seed in self.seeds
        ]


def _run_batch_task(task: _BatchTask) -> list[EpisodeOutcome]:
    """The outcomes of a batch, or of its episodes one by one if the batch raised.

    Videos need a single env's state (``Snapshot.from_env``), so the first seed's
    snapshots come from that episode run alone, as without batching.
    """
    try:
        from rov_gym.eval.batched import run_batch_episodes

        first = task.seeds[0]
        outcomes = run_batch_episodes(
            task.spec,
            task.scenario,
            task.seeds,
            trace_seeds=(first,) if task.record_trace else (),
        )
        if task.record_video:
            env = task.scenario.make_env()
            agent = build_agent(task.spec, env)
            _single_thread()
            _, _, outcomes[0].snapshots = run_episode(agent, env, first, snapshot=_video_snapshot())
    except Exception:  # rerun alone: each episode's failure reported as run_episode has it
        return [_run_task(t) for t in task.episodes()]
    return outcomes


def _run_any(task: _Task | _BatchTask) -> list[EpisodeOutcome]:
    if isinstance(task, _BatchTask):
        return _run_batch_task(task)
    return [_run_task(task)]


def _episodes(task: _Task | _BatchTask) -> int:
    return len(task.seeds) if isinstance(task, _BatchTask) else 1


def _init_worker() -> None:
    _single_thread()


# ----------------------------------------------------------------------- leaderboard
@dataclass
class Leaderboard:
    """Everything a leaderboard run produced, ready for :mod:`rov_gym.eval.report`.

    ``summaries`` hold one entry per scored agent and scenario, ranked within
    each scenario by mean task cost; ``not_scored`` maps an agent name to why
    it was left out (``unavailable: ...`` or ``refused: ...``); ``agent_info``
    what :func:`check_agent` says of the others; ``failures``
    lists episodes that raised; ``traces`` the first seed's time series per
    (agent, scenario).
    """

    suite: str
    scenarios: list
    seeds: list
    agents: list
    summaries: list = field(default_factory=list)
    not_scored: dict = field(default_factory=dict)
    agent_info: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)
    traces: dict = field(default_factory=dict)
    snapshots: dict = field(default_factory=dict)
    wall_s: float = 0.0

    def ranked(self, scenario: str) -> list[Summary]:
        """The summaries of one scenario, best (lowest task cost) first."""
        return [s for s in self.summaries if s.scenario == scenario]


def run_leaderboard(
    agents: Sequence[AgentSpec],
    scenarios: Sequence[Scenario],
    seeds: Sequence[int],
    *,
    workers: int = 1,
    progress: bool = True,
    suite: str = "custom",
    video: bool = False,
    batched: bool = False,
) -> Leaderboard:
    """Score every agent on every scenario over ``seeds``.

    Parameters
    ----------
    agents : sequence of AgentSpec
        From :func:`resolve_agents`, or ``AgentSpec(name, "factory", factory=...)``.
    scenarios : sequence of Scenario
    seeds : sequence of int
        Episode seeds; each (agent, scenario, seed) is one episode.
    workers : int
        Processes to run episodes in (1: this process). Results do not depend on it.
    progress : bool
        Show a progress bar over episodes (on stderr).
    suite : str
        The suite's name, printed with the results.
    video : bool
        Also collect snapshots of the first seed's episodes (for ``rov_gym.eval.video``).
    batched : bool
        Run each (agent, scenario) with all its seeds in one batched env
        (:func:`rov_gym.eval.batched.run_batch_episodes`) instead of one env per episode;
        ``workers`` then share out these batches. The same leaderboard, bit for bit for
        classical agents and up to the float32 rounding of a batched forward pass for
        learned ones (which the closed loop carries on), except ``step_us``: the
        batch's ``predict`` time divided among its episodes.

    Returns
    -------
    Leaderboard
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("at least one seed is needed")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct, got {seeds}")
    t_start = time.perf_counter()
    board = Leaderboard(suite, list(scenarios), seeds, [a.name for a in agents])
    usable = []
    for spec in agents:
        try:
            board.agent_info[spec.name] = check_agent(spec)
        except AgentRefused as e:
            board.not_scored[spec.name] = f"refused: {e}"
        except AgentUnavailable as e:
            board.not_scored[spec.name] = f"unavailable: {e}"
        else:
            usable.append(spec)
    for sc in scenarios:
        missing = sc.missing_options()
        if missing:
            raise ValueError(
                f"scenario {sc.name!r} needs env option(s) {', '.join(missing)}, which the "
                "installed rov_gym does not accept yet"
            )
    tasks: list[_Task] | list[_BatchTask]
    if batched:
        tasks = [
            _BatchTask(spec, sc, tuple(seeds), True, video) for sc in scenarios for spec in usable
        ]
    else:
        tasks = [
            _Task(spec, sc, seed, seed == seeds[0], video and seed == seeds[0])
            for sc in scenarios
            for spec in usable
            for seed in seeds
        ]
    outcomes = _execute(tasks, workers, progress)
    by_key: dict[tuple[str, str], list[EpisodeMetrics]] = {}
    errors: dict[tuple[str, str], list[str]] = {}
    for out in outcomes:
        key = (out.agent, out.scenario)
        if out.error is not None:
            errors.setdefault(key, []).append(f"seed {out.seed}: {out.error}")
            continue
        by_key.setdefault(key, []).append(out.metrics)
        if out.trace is not None:
            board.traces[key] = out.trace
        if out.snapshots is not None:
            board.snapshots[key] = out.snapshots
    for key, msgs in sorted(errors.items()):
        board.failures.append(f"{key[0]} on {key[1]}: {msgs[0]}" + _more(len(msgs)))
    for sc in scenarios:
        rows = [
            summarize(spec.name, sc.name, sc.version, by_key[(spec.name, sc.name)])
            for spec in usable
            if (spec.name, sc.name) in by_key and (spec.name, sc.name) not in errors
        ]
        rows.sort(key=lambda s: (s.means["cost"], s.agent))
        board.summaries.extend(rows)
    board.wall_s = time.perf_counter() - t_start
    return board


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _more(n: int) -> str:
    return f" (and {n - 1} more episode(s))" if n > 1 else ""


def _execute(
    tasks: Sequence[_Task | _BatchTask], workers: int, progress: bool
) -> list[EpisodeOutcome]:
    """Run the tasks (episodes or batches), in this process or a spawn pool, in any order.

    Returns every episode's outcome, sorted as the tasks are (then by seed within a
    batch); the progress bar counts episodes.
    """
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm comes with the rl extra; without it there is no bar
        bar: Any = _NoBar()
    else:
        bar = tqdm(
            total=sum(_episodes(t) for t in tasks),
            desc="episodes",
            unit="ep",
            disable=not progress,
            file=sys.stderr,
        )
    results: list[EpisodeOutcome] = []
    try:
        if workers == 1 or len(tasks) <= 1:
            _init_worker()
            for task in tasks:
                outs = _run_any(task)
                results.extend(outs)
                bar.update(len(outs))
        else:
            ctx = multiprocessing.get_context("spawn")
            with ctx.Pool(min(workers, len(tasks)), initializer=_init_worker) as pool:
                for outs in pool.imap_unordered(_run_any, tasks, chunksize=1):
                    results.extend(outs)
                    bar.update(len(outs))
    finally:
        bar.close()
    order = {}
    for task in tasks:
        for seed in task.seeds if isinstance(task, _BatchTask) else (task.seed,):
            order[(task.spec.name, task.scenario.name, seed)] = len(order)
    results.sort(key=lambda o: order[(o.agent, o.scenario, o.seed)])
    return results
