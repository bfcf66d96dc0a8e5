"""``rov-leaderboard`` (also ``python -m rov_gym.eval``): score agents on a seeded scenario suite.

Without arguments it scores every built-in agent on the ``default`` suite, writes the
results (tables, plots, ``index.html``) into a new folder ``results/leaderboard/<date_time>``
(or ``--out DIR``), and ends by printing a compact summary (task cost, one row per agent,
one column per scenario, no line wider than 120 columns) and the path of ``index.html``;
the wide per-scenario tables are in the folder's ``leaderboard.md``. See ``rov-leaderboard --help`` and docs/leaderboard.md. Every user error (an
unknown agent or scenario, bad seeds, an output folder that cannot be used) is found
before any episode runs and ends with a one-line message and exit status 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from rov_gym.cli_args import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    SEED_FORMS,
    Parser,
    UsageError,
    exit_usage,
    nonempty,
    parse_seeds,
    positive_int,
    worker_count,
)
from rov_gym.eval.request import CLI_WORDING, Request, make_request
from rov_gym.eval.results import PROG
from rov_gym.eval.runner import DEFAULT_BATCHED, Leaderboard
from rov_gym.eval.workers import Terminated
from rov_gym.outputs import OutputConflict, OutputError
from rov_gym.scenarios import SCENARIOS, SUITES, UnknownScenarioError

#: Where results go without ``--out``: a new ``<date_time>`` folder under it for each run.
DEFAULT_OUT = Path("results") / "leaderboard"
#: Worker processes without ``--workers``: the machine's cores, at most 2 (the target).
DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))


def build_parser() -> argparse.ArgumentParser:
    """The command line's parser."""
    p = Parser(
        prog=PROG,
        description=(
            "Score classical and learned agents on PoseiBoT-Depth-v0 over a seeded suite "
            "of named scenarios, ranked by the task cost the reward is built from."
        ),
    )
    _add_selection_arguments(p)
    _add_run_arguments(p)
    _add_output_arguments(p)
    add_verdict_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="print the traceback of each failed agent's first failed episode (your "
        "controller's file and line); without it, each failure is one line",
    )
    p.add_argument(
        "--list", action="store_true", help="list the built-in agents, scenarios and suites"
    )
    return p


def _add_selection_arguments(p: argparse.ArgumentParser) -> None:
    """What is scored: ``--agents``, ``--scenarios``, ``--seeds`` or ``--episodes``."""
    from rov_gym.eval.specs import builtin_agents

    p.add_argument(
        "--agents",
        nargs="+",
        metavar="AGENT",
        help=f"built-in names ({', '.join(builtin_agents())}), agent directories written by "
        "rov-train, family folders of them (one agent per training seed), your own "
        "controller as module:Class or path/to/file.py:Class, or a name an installed "
        "package adds (entry-point group rov_gym.agents); parameters after '?', "
        "'file.py:Class?kp=40&kd=12' (JSON scalars; docs/controllers.md); comma- or "
        "space-separated (default: every built-in agent)",
    )
    p.add_argument(
        "--scenarios",
        nargs="+",
        metavar="NAME",
        help=f"scenario names ({', '.join(SCENARIOS)}) or suite names ({', '.join(SUITES)}), "
        "comma- or space-separated (default: the 'default' suite)",
    )
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", help=f"evaluation seeds: {SEED_FORMS}")
    seeds.add_argument(
        "--episodes", help="N episodes per agent and scenario: seeds 0 to N-1 (default: 10)"
    )


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    """Where and how episodes run: ``--workers``, ``--batched``, ``--backend``, ``--address``."""
    p.add_argument(
        "--workers",
        default=str(DEFAULT_WORKERS),
        help="parallel processes (or Ray CPUs) for episodes; results are identical for any "
        f"number (default {DEFAULT_WORKERS}: the CPU count, at most 2)",
    )
    p.add_argument(
        "--batched",
        action=argparse.BooleanOptionalAction,
        default=DEFAULT_BATCHED,
        help="score each (agent, scenario) with all its seeds in one batched env "
        "(rov_gym.vector; the default) or, with --no-batched, one env per episode; "
        "--workers shares out these batches. Both give the same results bit for bit "
        "(docs/leaderboard.md); batched, step_us is the batch's predict time divided among "
        "its episodes",
    )
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="where episodes run: this machine's processes (default) or Ray tasks "
        "(pip install 'rov-gym[scale]'; docs/scale.md)",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the cluster to join ('auto', 'ray://HOST:PORT'); default: "
        "a local Ray with --workers CPUs, shut down at the end",
    )


def _add_output_arguments(p: argparse.ArgumentParser) -> None:
    """What is written: ``--out``, ``--format``, ``--video``, ``--traces``, ``--final``, ``--force``."""
    from rov_gym.eval.report import FORMATS

    p.add_argument(
        "--out",
        type=str,
        help="folder for leaderboard.md/.csv/.json, the plots and index.html (the results as "
        "a page to browse offline); it is replaced whole, never mixed with an earlier run "
        f"(default: a new folder {DEFAULT_OUT}/<date_time> for each run)",
    )
    p.add_argument(
        "--format",
        default=",".join(FORMATS),
        help=f"what --out receives, comma-separated from {', '.join(FORMATS)} (default: all)",
    )
    p.add_argument(
        "--video",
        type=str,
        metavar="DIR",
        help="also write a video of each agent's first-seed episode and a side-by-side per "
        "scenario into DIR",
    )
    p.add_argument(
        "--traces",
        action="store_true",
        help="also write every episode's per-step log (observations, actions, thrusts, "
        "true states) into --out/traces, in the format rov-sysid reads",
    )
    p.add_argument(
        "--final",
        action="store_true",
        help="score the final/ agent of each rov-train run folder (and of a family's run "
        "folders) as the row, instead of its best/ (by default final/ is scored beside "
        "best/, where present, and reported in the JSON and the family table)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace a previous rov-leaderboard run in --out or --video (never another "
        "command's run, such as a rov-train folder, nor a folder rov-gym did not write)",
    )


def add_verdict_arguments(p: argparse.ArgumentParser) -> None:
    """``--optimal`` and ``--compare`` (:mod:`rov_gym.eval.optimal_ref`,
    :mod:`rov_gym.eval.pairwise`)."""
    from rov_gym.eval.optimal_ref import MODES

    p.add_argument(
        "--optimal",
        choices=MODES,
        default="shipped",
        help="the oracle bound's reference row and every agent's excess over it: the bounds "
        "shipped for these scenarios and seeds (default), 'compute' to solve the missing "
        "ones (needs casadi), or 'off'",
    )
    p.add_argument(
        "--compare",
        metavar="A,B",
        help="score only agents A and B on --scenarios and print their seed-paired "
        "difference, ratio and probability of improvement with 95 %% intervals",
    )


def _list_text() -> str:
    from rov_gym.eval.specs import builtin_agents
    from rov_gym.eval.user_agents import entry_point_agents, registered_agents

    lines = ["agents: " + ", ".join(builtin_agents())]
    plugins = {**entry_point_agents(), **{n: "register_agent" for n in registered_agents()}}
    if plugins:
        lines.append("installed agents: " + ", ".join(f"{n} ({t})" for n, t in plugins.items()))
    lines += ["", "scenarios:"]
    for sc in SCENARIOS.values():
        lines.append(f"  {sc.label}: {sc.description}")
    lines += ["", "suites:"]
    for suite in SUITES.values():
        lines.append(f"  {suite.name}: {', '.join(suite.scenarios)} ({suite.description})")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the leaderboard; returns the exit status (0 ok, 1 agents refused or failed, 2
    usage, 130 Ctrl-C, 143 SIGTERM: both end the workers and write nothing)."""
    from rov_gym.eval.workers import sigterm_raises

    with sigterm_raises() as signals:
        try:
            status = _main(argv)
        except KeyboardInterrupt as e:  # one that arrived outside the run's own handlers
            why = "terminated" if isinstance(e, Terminated) else "interrupted"
            print(f"{PROG}: {why}; no file was written or changed", file=sys.stderr)
            status = EXIT_INTERRUPTED
    return EXIT_TERMINATED if signals.fired else status


#: The exit status after SIGTERM (128 + 15, as a shell reports a process it ended).
EXIT_TERMINATED = 143


def _main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.list:
        print(_list_text())
        return EXIT_OK
    if args.compare is not None:
        from rov_gym.eval.pairwise import compare_main

        return compare_main(args.compare, args, PROG)

    from rov_gym.eval.api import score
    from rov_gym.eval.specs import UnknownAgentError

    try:
        request = request_from_args(args, argv)
    except (UnknownScenarioError, UnknownAgentError, UsageError, OutputError, ValueError) as e:
        return exit_usage(PROG, str(e))
    t0 = time.perf_counter()
    try:
        board = score(request)
    except KeyboardInterrupt as e:
        why = "terminated" if isinstance(e, Terminated) else "interrupted"
        print(f"{PROG}: {why}; no file was written or changed", file=sys.stderr)
        return EXIT_INTERRUPTED
    return _write(board, request, args.verbose, time.perf_counter() - t0)


def request_from_args(args: argparse.Namespace, argv: Sequence[str] | None = None) -> Request:
    """The parsed options as the checked request of :func:`rov_gym.eval.api.score`: the
    option's text read (seeds, counts, formats), every check that of
    :func:`rov_gym.eval.request.make_request`, worded as the command line's flags."""
    from rov_gym.eval.report import FORMATS

    seeds = episodes = None
    if args.seeds is not None:
        seeds = parse_seeds(args.seeds)
    elif args.episodes is not None:
        episodes = positive_int(args.episodes, "--episodes", 100_000)
    nonempty(args.address, "--address")
    return make_request(
        args.agents,
        args.scenarios,
        seeds,
        episodes=episodes,
        out=args.out,
        force=args.force,
        formats=None if args.format == ",".join(FORMATS) else args.format,
        video=args.video,
        traces=args.traces,
        batched=args.batched,
        workers=worker_count(args.workers, "--workers", args.backend),
        backend=args.backend,
        address=args.address,
        progress=not args.no_progress,
        optimal=args.optimal,
        final=args.final,
        default_out=default_out() if args.out is None else None,
        command=[PROG, *(sys.argv[1:] if argv is None else argv)],
        wording=CLI_WORDING,
    )


def _write(board: Leaderboard, request: Request, verbose: bool, wall: float) -> int:
    """The results written and the summary printed: the exit status."""
    from rov_gym.eval.api import write

    out, video = request.out, request.video
    try:
        lines = write(request, board, wall)
    except KeyboardInterrupt as e:
        why = "terminated" if isinstance(e, Terminated) else "interrupted"
        print(f"{PROG}: {why} while writing; {_kept(out, video)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OutputConflict as e:  # the folder changed during the run: the results kept aside
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return EXIT_FAILED
    except (OSError, OutputError) as e:
        reason = f"{e.strerror}: {e.filename}" if isinstance(e, OSError) and e.strerror else e
        print(f"{PROG}: error: could not write the results ({reason}); {_kept(out, video)}",
              file=sys.stderr)  # fmt: skip
        return EXIT_FAILED
    for line in lines:
        if not line.startswith(f"wrote {out}"):
            print(line, file=sys.stderr)
    print(f"finished in {wall:.1f} s; wrote {_count(lines, out)} files into {out}",
          file=sys.stderr)  # fmt: skip
    print_tracebacks(board, verbose)
    print_summary(board, out)
    refused = any(why.startswith("refused") for why in board.not_scored.values())
    return EXIT_FAILED if refused or board.failures or not board.summaries else EXIT_OK


def default_out(now: float | None = None) -> Path:
    """A new folder for a run without ``--out``: ``results/leaderboard/<date_time>``
    (local time; ``-2``, ``-3``, ... when two runs start in the same second), so that
    running the command again never replaces or mixes an earlier run."""
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S", time.localtime(now))
    path, n = DEFAULT_OUT / stamp, 1
    while path.exists():
        n += 1
        path = DEFAULT_OUT / f"{stamp}-{n}"
    return path


def _count(lines: list[str], out: Path) -> int:
    return sum(line.startswith(f"wrote {out}") for line in lines)


def print_summary(board, out: Path, width: int = 120) -> None:
    """The end of the command's output (stdout): the compact cost table of
    :func:`rov_gym.eval.summary.compact_lines`, where the full tables are, and the path of
    ``index.html`` alone on the last line (to click or paste)."""
    from rov_gym.eval.summary import compact_lines

    files = "leaderboard.md and the page" if (out / "leaderboard.md").is_file() else "the page"
    lines = [*compact_lines(board, width), "",
             f"The per-scenario tables, the verdict and the plots are in {files} beside it:",
             str(out / "index.html")]  # fmt: skip
    print("\n".join(lines))


def print_tracebacks(board, verbose: bool) -> None:
    """With ``-v``, each failure's traceback on stderr (the first failed episode of each
    agent and scenario); without it, a line saying that ``-v`` shows them."""
    if not board.tracebacks:
        return
    if not verbose:
        print(f"{PROG}: {len(board.failures)} agent(s) failed; -v (--verbose) prints the "
              "traceback with your file and line", file=sys.stderr)  # fmt: skip
        return
    for failure, text in board.tracebacks.items():
        print(f"{PROG}: {failure.split(': ', 1)[0]}, {text.rstrip()}", file=sys.stderr)


def _kept(out: Path | None, video: Path | None) -> str:
    folders = " and ".join(str(p) for p in (out, video) if p is not None)
    return f"{folders} still hold(s) the previous run, if any; nothing was changed"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
