"""Run agents on scenarios over seeds, in one process or several, with identical results.

Each episode is a pure function of (agent, scenario, seed): a fresh env of the scenario
is reset with the seed, a classical agent is built afresh for it and a learned agent
(memoryless at ``deterministic=True``) is reset, and PyTorch runs on one thread in every
process. So the order in which workers pick episodes cannot change a number, and
``workers=1`` and ``workers=K`` give the same leaderboard. The episodes themselves run
in the rollout layer (:func:`rov_gym.rollout.run_episode`, and
:func:`rov_gym.rollout.run_batch` with ``batched=True``) and every figure comes from
:mod:`rov_gym.metrics`.

By default (``batched=True``) each (agent, scenario) runs all its seeds together in the
batched env (the workers then take whole batches), with the same numbers as one episode
at a time: the batched env steps each sub-env as the single env steps, the batched PD is
the PD's arithmetic, and a learned MLP policy acts in float64, each observation alone
(:mod:`rov_gym.train.inference`), so its action does not depend on the batch. A batch
that raises is rerun episode by episode, so failures are reported exactly as without it.

An agent family (a folder of agent directories, one per training seed) is one row: its
metrics are computed over training runs x evaluation seeds, and the row also carries
the interquartile mean over runs with its stratified-bootstrap interval and every run's
figures (:mod:`rov_gym.stats`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rov_gym.eval.specs import (
    AgentRefused,
    AgentSpec,
    AgentUnavailable,
    check_agent,
    check_picklable,
)
from rov_gym.eval.tasks import (
    EpisodeOutcome,
    Task,
    Trace,
    order_outcomes,
    progress_bar,
    run_task,
)
from rov_gym.metrics import METRICS, EpisodeMetrics, Summary, summarize
from rov_gym.scenarios import Scenario
from rov_gym.stats import stratified_bootstrap_ci

#: Whether a leaderboard runs each (agent, scenario) with all its seeds in one batched env:
#: the one default of :func:`run_leaderboard`, :func:`rov_gym.eval.run` and
#: ``rov-leaderboard --batched`` (the figures are the same either way, bit for bit; only
#: the timing figures ``step_us`` differ).
DEFAULT_BATCHED = True

__all__ = ["EpisodeOutcome", "Leaderboard", "Trace", "family_statistics", "run_leaderboard"]


# ----------------------------------------------------------------------- leaderboard
@dataclass(repr=False)
class Leaderboard:
    """Everything a leaderboard run produced, ready for :mod:`rov_gym.eval.report`.

    ``summaries`` hold one entry per scored agent and scenario, ranked within each
    scenario by task cost (a family by the IQM of its runs' costs); ``not_scored`` maps
    an agent name to why it was left out (``unavailable: ...`` or ``refused: ...``);
    ``agent_info`` what :func:`~rov_gym.eval.specs.check_agent` says of the others;
    ``failures`` lists episodes that raised; ``traces`` the first seed's time series per
    (agent, scenario); ``records`` every episode's record when asked to keep them;
    ``optimal`` the oracle bound's records per scenario and seed, looked up in
    ``optimal_mode`` (:mod:`rov_gym.eval.optimal_ref`; None: looked up on first use).
    """

    suite: str
    scenarios: list
    seeds: list
    agents: list
    summaries: list = field(default_factory=list)
    families: dict = field(default_factory=dict)
    not_scored: dict = field(default_factory=dict)
    agent_info: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)
    #: the first failed episode's traceback per failure line (``rov-leaderboard -v``)
    tracebacks: dict = field(default_factory=dict)
    traces: dict = field(default_factory=dict)
    snapshots: dict = field(default_factory=dict)
    records: dict = field(default_factory=dict)
    finals: dict = field(default_factory=dict)
    wall_s: float = 0.0
    optimal: dict | None = None
    optimal_mode: str = "shipped"

    def ranked(self, scenario: str) -> list[Summary]:
        """The summaries of one scenario, best (lowest task cost) first."""
        return [s for s in self.summaries if s.scenario == scenario]

    def family(self, agent: str, scenario: str) -> dict | None:
        """The training-run statistics of a family row (None for a single agent)."""
        return self.families.get((agent, scenario))

    def __repr__(self) -> str:
        from rov_gym.eval.summary import board_repr

        return board_repr(self)

    def to_records(self) -> list[dict]:
        """One flat dict per (agent, scenario): :func:`rov_gym.eval.summary.to_records`."""
        from rov_gym.eval.summary import to_records

        return to_records(self)

    def to_dataframe(self) -> Any:
        """The records as a ``pandas.DataFrame`` (needs pandas, imported only here)."""
        from rov_gym.eval.summary import to_dataframe

        return to_dataframe(self)

    def final(self, agent: str, scenario: str) -> dict | None:
        """The ``final/`` agents' figures beside a row's ``best/`` (None without them):
        ``summary`` (a :class:`~rov_gym.metrics.Summary`) and, for a family, ``family``."""
        return self.finals.get((agent, scenario))


def family_statistics(runs: dict[str, list[EpisodeMetrics]]) -> dict:
    """Per metric, the IQM over training runs and its stratified-bootstrap 95 % interval,
    and each run's mean figures. ``runs`` maps a run (its path) to its episodes, all on
    the same evaluation seeds."""
    names = sorted(runs)
    table = {m: [[getattr(e, m) for e in sorted(runs[r], key=lambda e: e.seed)] for r in names]
             for m in METRICS}  # fmt: skip
    iqm, ci = {}, {}
    for m in METRICS:
        iqm[m], ci[m] = stratified_bootstrap_ci(table[m])
    per_run = []
    for j, r in enumerate(names):
        row = {"run": r, "episodes": len(runs[r])}
        row |= {m: float(np.mean(table[m][j])) for m in METRICS}
        row["early_terminations"] = sum(e.terminated for e in runs[r])
        per_run.append(row)
    worst = max(per_run, key=lambda r: (r["cost"], r["run"]))
    return {
        "runs": len(names),
        "iqm": iqm,
        "iqm_ci95": ci,
        "per_run": per_run,
        "worst": worst,
        "cost_by_run": table["cost"],
        "seeds": sorted(e.seed for e in runs[names[0]]),
    }


def run_leaderboard(agents: Sequence[AgentSpec], scenarios: Sequence[Scenario],
                    seeds: Sequence[int], *, workers: int = 1, progress: bool = True,
                    suite: str = "custom", video: bool = False, batched: bool = DEFAULT_BATCHED,
                    keep_records: bool = False, backend: str = "local",
                    address: str | None = None) -> Leaderboard:  # fmt: skip
    """Score every agent on every scenario over ``seeds``.

    Parameters
    ----------
    agents : sequence of AgentSpec
        From :func:`~rov_gym.eval.specs.resolve_agents`, or
        ``AgentSpec(name, "factory", factory=...)``.
    scenarios : sequence of Scenario
    seeds : sequence of int
        Episode seeds; each (agent run, scenario, seed) is one episode.
    workers : int
        Processes to run episodes in (1: this process). Results do not depend on it.
    progress : bool
        Show a progress bar over episodes (on stderr).
    suite : str
        The suite's name, printed with the results.
    video : bool
        Also collect snapshots of the first seed's episodes (for ``rov_gym.eval.video``).
    batched : bool
        Run each (agent run, scenario) with all its seeds in one batched env (default)
        instead of one env per episode; the figures are the same (module docstring).
    keep_records : bool
        Keep every episode's full record (observations, true states, actions, thrusts)
        in ``Leaderboard.records``, keyed by (agent, run, scenario, seed).
    backend : str
        ``"local"`` (this machine's processes) or ``"ray"`` (Ray tasks, see
        :mod:`rov_gym.eval.distributed`).
    address : str or None
        With ``backend="ray"``: the cluster to join (``"auto"``, ``"ray://HOST:PORT"``);
        None starts a local Ray with ``workers`` CPUs.

    Returns
    -------
    Leaderboard
    """
    workers, seeds = _check_run(agents, scenarios, seeds, workers, backend)
    t_start = time.perf_counter()
    board = Leaderboard(suite, list(scenarios), seeds, [a.name for a in agents])
    usable, finals = _usable_agents(board, agents)
    tasks = _tasks(usable, scenarios, seeds, batched=batched, video=video,
                   keep_records=keep_records)  # fmt: skip
    if backend == "ray":
        from rov_gym.eval.distributed import execute_on_ray

        outcomes = execute_on_ray(tasks, workers=workers, address=address, progress=progress)
    else:
        outcomes = _execute(tasks, workers, progress)
    _collect(board, usable, outcomes)
    _set_finals_aside(board, finals)
    board.wall_s = time.perf_counter() - t_start
    return board


def _check_run(agents: Sequence[AgentSpec], scenarios: Sequence[Scenario], seeds: Any,
               workers: Any, backend: str) -> tuple[int, list[int]]:  # fmt: skip
    """The checks of ``--workers`` and ``--seeds``, the scenarios' names, and that the
    agents can be sent to worker processes or Ray tasks: the workers and the seeds."""
    from rov_gym.eval.validate import check_scenario_name, check_seeds, check_workers

    workers = check_workers(workers, backend)
    seeds = check_seeds(seeds)
    for sc in scenarios:
        check_scenario_name(sc.name)
    if backend == "ray" or workers > 1:
        check_picklable(agents, "Ray tasks" if backend == "ray" else f"{workers} worker processes")
    return workers, seeds


def _usable_agents(board: Leaderboard,
                   agents: Sequence[AgentSpec]) -> tuple[list[AgentSpec], dict[str, str]]:  # fmt: skip
    """The agents :func:`~rov_gym.eval.specs.check_agent` accepts (what it says of each in
    ``board.agent_info``, why the others are left out in ``board.not_scored``), followed by
    the ``final/`` agents scored beside ``best/`` rows as hidden rows; and those finals'
    names mapped to their rows' names."""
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
    finals = {}  # the final/ agents beside best/ rows: scored as hidden rows, not ranked
    for spec in list(usable):
        extra = spec.final_spec()
        if extra is not None:
            try:
                check_agent(extra)
            except (AgentRefused, AgentUnavailable) as e:
                board.not_scored[extra.name] = f"refused: {e}"
            else:
                finals[extra.name] = spec.name
                usable.append(extra)
    return usable, finals


def _tasks(usable: Sequence[AgentSpec], scenarios: Sequence[Scenario], seeds: list[int], *,
           batched: bool, video: bool, keep_records: bool) -> list[Task]:  # fmt: skip
    """The episodes to run, per scenario, agent and training run: one task with every
    seed when ``batched``, else one per seed; the first seed of a family's first run
    records the trace (and the video's snapshots)."""
    tasks = []
    for sc in scenarios:
        for spec in usable:
            for j, run in enumerate(spec.runs()):
                first = j == 0  # a family's first run records the trace and the video
                if batched:
                    tasks.append(Task(spec.name, run, sc, tuple(seeds), first, video and first,
                                       keep_records, True))  # fmt: skip
                else:
                    tasks += [
                        Task(spec.name, run, sc, (s,), first and s == seeds[0],
                              video and first and s == seeds[0], keep_records, False)
                        for s in seeds
                    ]  # fmt: skip
    return tasks


def _collect(board: Leaderboard, usable: list[AgentSpec], outcomes: list[EpisodeOutcome]) -> None:
    by_key: dict[tuple[str, str], list[EpisodeOutcome]] = {}
    errors: dict[tuple[str, str], list[str]] = {}
    tracebacks: dict[tuple[str, str], str] = {}
    for out in outcomes:
        key = (out.agent, out.scenario)
        if out.error is not None:
            errors.setdefault(key, []).append(f"seed {out.seed}: {out.error}")
            if out.traceback and key not in tracebacks:
                tracebacks[key] = f"seed {out.seed}:\n{out.traceback}"
            continue
        by_key.setdefault(key, []).append(out)
        if out.trace is not None:
            board.traces[key] = out.trace
        if out.snapshots is not None:
            board.snapshots[key] = out.snapshots
        if out.record is not None:
            board.records[(out.agent, out.run, out.scenario, out.seed)] = out.record
    for key, msgs in sorted(errors.items()):
        more = f" (and {len(msgs) - 1} more episode(s))" if len(msgs) > 1 else ""
        board.failures.append(f"{key[0]} on {key[1]}: {msgs[0]}{more}")
        if key in tracebacks:
            board.tracebacks[board.failures[-1]] = tracebacks[key]
    specs = {s.name: s for s in usable}
    for sc in board.scenarios:
        rows = []
        for spec in usable:
            key = (spec.name, sc.name)
            if key not in by_key or key in errors:
                continue
            outs = by_key[key]
            rows.append(summarize(spec.name, sc.name, sc.version, [o.metrics for o in outs]))
            if spec.kind == "family":
                runs: dict[str, list[EpisodeMetrics]] = {}
                for o in outs:
                    runs.setdefault(o.run, []).append(o.metrics)
                board.families[key] = family_statistics(runs)
        rows.sort(key=lambda s: (_score(board, specs[s.agent], s), s.agent))
        board.summaries.extend(rows)


def _set_finals_aside(board: Leaderboard, finals: dict[str, str]) -> None:
    """Move the rows of the ``final/`` specs out of the ranking into ``board.finals``."""
    kept = []
    for s in board.summaries:
        if s.agent not in finals:
            kept.append(s)
            continue
        entry = {"summary": s}
        fam = board.families.pop((s.agent, s.scenario), None)
        if fam is not None:
            entry["family"] = fam
        board.finals[(finals[s.agent], s.scenario)] = entry
    board.summaries = kept


def _score(board: Leaderboard, spec: AgentSpec, s: Summary) -> float:
    """The ranking figure: the mean task cost, or a family's IQM over its runs."""
    fam = board.family(s.agent, s.scenario)
    return fam["iqm"]["cost"] if fam is not None else s.means["cost"]


def _execute(tasks: Sequence[Task], workers: int, progress: bool) -> list[EpisodeOutcome]:
    """Run the tasks in this process or in worker processes (:mod:`rov_gym.eval.workers`:
    a worker that dies fails its task's episodes), in any order; outcomes in task order.

    With one worker, the tasks run in this process, unless an agent is user code imported
    by name (``module:Class``, ``file.py:Class``, an entry point): those run in one worker
    process, so that an agent ending its process (``os._exit``, a crash in native code)
    fails its episodes instead of ending the leaderboard. The kernel is compiled (or its
    cache loaded) here first, so that the progress bar's estimate counts episodes only and
    the workers load the cache this writes."""
    from rov_gym.eval.workers import run_in_workers
    from rov_gym.warmup import compile_with_notice

    compile_with_notice(enabled=progress)
    bar = progress_bar(sum(len(t.seeds) for t in tasks), progress)
    results: list[EpisodeOutcome] = []
    isolate = any(t.spec.kind == "user" for t in tasks)
    try:
        if (workers == 1 or len(tasks) <= 1) and not isolate:
            for task in tasks:
                outs = run_task(task)
                results.extend(outs)
                bar.update(len(outs))
        else:
            results = run_in_workers(tasks, workers, lambda outs: bar.update(len(outs)))
    finally:
        bar.close()
    return order_outcomes(tasks, results)
