"""``rov_gym.eval.run``: the whole ``rov-leaderboard`` command from Python, under its rules.

The same names, checks and files as the command line: agents by name (built-in, a
directory, ``module:Class``, ``file.py:Class``, an entry point, a registered name, with
``?key=value`` parameters) or as :class:`~rov_gym.eval.specs.AgentSpec`; every error is
raised before any episode runs, as a ``ValueError`` subclass with the command line's
one-line message; ``out`` and ``video`` are checked as ``--out`` and ``--video`` are
(a previous run is replaced only with ``force=True``; a folder rov-gym did not write is
never touched), written whole into temporary siblings and renamed into place, and
marked as runs of ``rov-leaderboard``, so that the command line accepts them later::

    from rov_gym.eval import register_agent, run

    register_agent("mine", MyController)
    board = run(["pd", "mine?kp=40"], scenarios=["paper"], episodes=5, out="results")
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from rov_gym.cli_args import UsageError
from rov_gym.eval.results import check_episode_memory
from rov_gym.eval.runner import DEFAULT_BATCHED, Leaderboard
from rov_gym.eval.validate import check_api_arguments


def run(agents: Iterable[Any] | None = None, scenarios: Iterable[str] | None = None,
        seeds: Sequence[int] | None = None, *, episodes: int | None = None,
        out: str | os.PathLike | None = None, force: bool = False,
        formats: Sequence[str] | None = None, video: str | os.PathLike | None = None,
        traces: bool = False, batched: bool = DEFAULT_BATCHED, workers: int = 1,
        backend: str = "local", address: str | None = None, progress: bool = False,
        optimal: str = "shipped") -> Leaderboard:  # fmt: skip
    """Score agents on scenarios and write the results, as ``rov-leaderboard`` does.

    Parameters
    ----------
    agents : iterable of str or AgentSpec, optional
        As ``--agents`` (default: every built-in agent).
    scenarios : iterable of str or Scenario, optional
        Scenario or suite names, as ``--scenarios`` (default: the ``default`` suite), or
        :class:`~rov_gym.scenarios.Scenario` objects (``get_scenario("paper")
        .with_overrides(episode_duration=5.0)``).
    seeds : sequence of int, optional
        Evaluation seeds; or ``episodes`` (seeds 0 to N-1); default: the suite's count.
    out, video : path, optional
        As ``--out`` (md, csv, json, plots and ``index.html``) and ``--video``.
    force : bool
        Replace a previous run in ``out`` or ``video``.
    formats : sequence of str, optional
        What ``out`` receives (:data:`rov_gym.eval.report.FORMATS`, default all).
    traces, batched, workers, backend, address, progress, optimal
        As ``--traces``, ``--batched``, ``--workers``, ``--backend``, ``--address``, the
        progress bar and ``--optimal``; ``batched`` defaults to
        :data:`~rov_gym.eval.runner.DEFAULT_BATCHED` (True), as ``--batched`` and
        :func:`~rov_gym.eval.runner.run_leaderboard` do.

    Returns
    -------
    Leaderboard
        Also in ``board.written``: the files written.

    Raises
    ------
    ValueError
        (UnknownAgentError, UnknownScenarioError, UsageError, OutputError) with the
        command line's message, before any episode.
    """
    agents, scenarios, seeds, episodes, workers = check_api_arguments(
        agents, scenarios, seeds, episodes, workers, backend,
        force=force, traces=traces, batched=batched, progress=progress,
    )  # fmt: skip
    scs, names = _scenarios(scenarios)
    specs = _specs(agents)
    seeds = _seeds(seeds, episodes, names)
    formats = _formats(formats)
    out_p, video_p = _folders(out, video, force, specs, traces=traces, backend=backend,
                              address=address)  # fmt: skip
    check_episode_memory(specs, scs, seeds, traces=traces)
    t0 = time.perf_counter()
    board = run_board(specs, scs, seeds, workers=workers, progress=progress, suite="+".join(names),
                      video=video_p is not None, batched=batched, keep_records=traces,
                      backend=backend, address=address)  # fmt: skip
    _attach_optimal(board, optimal)
    _write(board, specs, names, seeds, out_p, video_p, formats, traces, time.perf_counter() - t0)
    return board


def _scenarios(given: Sequence[Any] | None) -> tuple[list, list[str]]:
    """The scenarios of ``given`` (names, suite names or Scenario objects; default: the
    ``default`` suite), without repeats, and the names as given."""
    from rov_gym.scenarios import Scenario, resolve_scenarios

    given_sc = list(given) if given is not None else ["default"]
    scs = []
    for item in given_sc:
        for sc in [item] if isinstance(item, Scenario) else resolve_scenarios([item]):
            if sc.name not in {s.name for s in scs}:
                scs.append(sc)
    return scs, [sc if isinstance(sc, str) else sc.name for sc in given_sc]


def _specs(agents: Sequence[Any] | None) -> list:
    """The specs of ``agents`` (names or AgentSpec objects; default: every built-in agent),
    without repeats, their ``?key=`` parameters checked."""
    from rov_gym.eval.specs import AgentSpec, builtin_agents, check_parameters, resolve_agents

    given = list(agents) if agents is not None else list(builtin_agents())
    specs: dict[str, AgentSpec] = {}
    for a in given:
        for spec in [a] if isinstance(a, AgentSpec) else resolve_agents([a]):
            specs.setdefault(spec.name, spec)
    check_parameters(list(specs.values()))  # an unknown ?key= is refused before any episode
    return list(specs.values())


def _seeds(seeds: Sequence[int] | None, episodes: int | None, names: list[str]) -> list[int]:
    """``seeds``, or seeds 0 to ``episodes - 1`` (default: the first suite's count, else 10)."""
    from rov_gym.scenarios import SUITES

    if seeds is not None and episodes is not None:
        raise UsageError("give seeds or episodes, not both")
    if seeds is not None:
        return seeds
    if episodes is None:
        episodes = SUITES[names[0]].seeds if names[0] in SUITES else 10
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise UsageError(f"episodes must be a positive integer, got {episodes!r}")
    return list(range(episodes))


def _formats(formats: Sequence[str] | None) -> tuple[str, ...]:
    """What ``out`` receives, checked against :data:`rov_gym.eval.report.FORMATS`."""
    from rov_gym.eval.report import FORMATS
    from rov_gym.eval.validate import names_of

    formats = tuple(FORMATS if formats is None else names_of(formats, "formats"))
    bad = sorted(set(formats) - set(FORMATS))
    if bad or not formats:
        raise UsageError(
            f"formats {list(formats)}: unknown {bad}; choose from {', '.join(FORMATS)}"
        )
    return formats


def _folders(out: Any, video: Any, force: bool, specs: list, *, traces: bool, backend: str,
             address: str | None) -> tuple[Path | None, Path | None]:  # fmt: skip
    """``out`` and ``video`` checked as ``--out`` and ``--video`` are (and the options that
    need them): the two folders, or None where not given."""
    from rov_gym.eval.results import PROG, folders_overlap
    from rov_gym.eval.validate import agent_inputs
    from rov_gym.outputs import check_output_dir

    if traces and out is None:
        raise UsageError("traces are written into out/traces; give out too")
    if address is not None and backend != "ray":
        raise UsageError("address joins a Ray cluster; give backend='ray' too")
    inputs = agent_inputs(specs)
    out_p = video_p = None
    if out is not None:
        out_p = check_output_dir(out, force=force, flag="out", command=PROG, inputs=inputs)
    if video is not None:
        video_p = check_output_dir(video, force=force, flag="video", command=PROG, inputs=inputs)
    if out_p is not None and video_p is not None and folders_overlap(out_p, video_p):
        raise UsageError("video and out must be different folders, neither inside the other")
    return out_p, video_p


def _write(board: Leaderboard, specs: list, names: list[str], seeds: Sequence[int],
           out: Path | None, video: Path | None, formats: tuple, traces: bool,
           wall: float) -> None:  # fmt: skip
    """The results written into ``out`` and ``video``, the files listed in ``board.written``."""
    from rov_gym.eval.report import provenance
    from rov_gym.eval.results import write_results

    call = ["rov_gym.eval.run", f"agents={[s.name for s in specs]}", f"scenarios={names}",
            f"seeds={list(seeds)}"]  # fmt: skip
    details = provenance(call, wall)
    board.written = [  # type: ignore[attr-defined]
        Path(line.removeprefix("wrote "))
        for line in write_results(board, out, video, formats, traces, details)
    ]


def run_board(*args: Any, **kwargs: Any) -> Leaderboard:
    """:func:`rov_gym.eval.runner.run_leaderboard` (a seam for tests)."""
    from rov_gym.eval.runner import run_leaderboard

    return run_leaderboard(*args, **kwargs)


def _attach_optimal(board: Leaderboard, mode: str) -> None:
    from rov_gym.eval.optimal_ref import MODES, attach

    if mode not in MODES:
        raise UsageError(f"optimal {mode!r}: choose from {', '.join(MODES)}")
    attach(board, mode)


def compare(
    a: Any,
    b: Any,
    scenarios: Iterable[str] | None = None,
    seeds: Sequence[int] | None = None,
    *,
    episodes: int | None = None,
    optimal: str = "shipped",
    workers: int = 1,
) -> list[dict]:
    """Agents ``a`` and ``b`` head to head, as ``rov-leaderboard --compare A,B``.

    Both are scored on ``scenarios`` (default: the ``default`` suite) over ``seeds`` (or
    ``episodes``); returns per scenario :func:`rov_gym.eval.pairwise.compare_board`'s dict:
    ``difference`` (``a - b``, task cost), ``ratio``, ``poi`` (``P(a < b)`` over runs), each
    with ``*_ci95`` (seed-paired bootstrap), ``cheaper_on`` and, with a bound, the
    excesses. ``rov_gym.eval.pairwise.compare_text(result)`` prints them.
    """
    from rov_gym.eval.pairwise import compare_board

    from_run = run([a, b], scenarios, seeds, episodes=episodes, workers=workers, optimal=optimal)
    names = [s for s in from_run.agents]
    return compare_board(from_run, names[0], names[1])
