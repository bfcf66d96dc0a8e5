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

from rov_gym.eval.request import Request, make_request
from rov_gym.eval.results import write_results
from rov_gym.eval.runner import DEFAULT_BATCHED, Leaderboard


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
    request = make_request(
        agents, scenarios, seeds, episodes=episodes, out=out, force=force, formats=formats,
        video=video, traces=traces, batched=batched, workers=workers, backend=backend,
        address=address, progress=progress, optimal=optimal,
    )  # fmt: skip
    t0 = time.perf_counter()
    board = score(request)
    lines = write(request, board, time.perf_counter() - t0)
    board.written = [Path(line.removeprefix("wrote ")) for line in lines]  # type: ignore[attr-defined]
    return board


def score(request: Request) -> Leaderboard:
    """The request's episodes run (:func:`run_board`) and the oracle bound's reference row
    attached (:mod:`rov_gym.eval.optimal_ref`): the leaderboard, nothing written."""
    from rov_gym.eval.optimal_ref import attach

    board = run_board(list(request.agents), list(request.scenarios), list(request.seeds),
                      workers=request.workers, progress=request.progress, suite=request.suite,
                      video=request.video is not None, batched=request.batched,
                      keep_records=request.traces, backend=request.backend,
                      address=request.address)  # fmt: skip
    attach(board, request.optimal)
    return board


def write(request: Request, board: Leaderboard, wall: float) -> list[str]:
    """``board`` written into the request's ``out`` and ``video`` as one transaction
    (:func:`rov_gym.eval.results.write_results`), ``wall`` (s, the run's duration) in the
    provenance: the lines ``wrote PATH``, ``out``'s first."""
    from rov_gym.eval.report import provenance

    details = provenance(list(request.command), wall)
    return write_results(board, request.out, request.video, request.formats, request.traces,
                         details)  # fmt: skip


def run_board(*args: Any, **kwargs: Any) -> Leaderboard:
    """:func:`rov_gym.eval.runner.run_leaderboard` (a seam for tests).

    Why a seam: the tests replace it to see what the API and the command line ask the
    runner for, without running episodes; the runner is imported when a board runs, so
    that ``import rov_gym.eval`` stays light."""
    from rov_gym.eval.runner import run_leaderboard

    return run_leaderboard(*args, **kwargs)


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
