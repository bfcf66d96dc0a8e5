"""``rov-leaderboard`` (also ``python -m rov_gym.eval``): score agents on a seeded scenario suite.

Without arguments it scores every built-in agent on the ``default`` suite and
prints the table. See ``rov-leaderboard --help`` and docs/leaderboard.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from rov_gym.eval.scenarios import SCENARIOS, SUITES, UnknownScenarioError, resolve_scenarios

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
#: Worker processes without ``--workers``: the machine's cores, at most 2 (the target).
DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``--seeds``: ``N`` (seeds 0..N-1), ``a,b,c`` (those seeds) or ``a:b`` (a..b-1).

    A single explicit seed is written ``7,``.

    Raises
    ------
    ValueError
        Naming the accepted forms, for anything else, for negative seeds,
        repeats or an empty set.
    """
    forms = "N (seeds 0..N-1), a comma list such as 3,7,11 (one seed: 7,) or a range a:b"
    s = text.strip()
    try:
        if ":" in s:
            lo, hi = (int(p) for p in s.split(":"))
            seeds = list(range(lo, hi))
        elif "," in s:
            seeds = [int(p) for p in s.split(",") if p.strip()]
        else:
            n = int(s)
            if n < 1:
                raise ValueError
            seeds = list(range(n))
    except ValueError:
        raise ValueError(f"--seeds {text!r} is not valid; use {forms}") from None
    if not seeds:
        raise ValueError(f"--seeds {text!r} gives no seeds; use {forms}")
    if min(seeds) < 0:
        raise ValueError(f"--seeds {text!r}: seeds must be >= 0")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds {text!r}: seeds must be distinct")
    return seeds


def _split(values: Sequence[str] | None) -> list[str]:
    out = []
    for v in values or ():
        out += [p.strip() for p in v.split(",") if p.strip()]
    return out


def build_parser() -> argparse.ArgumentParser:
    """The command line's parser."""
    from rov_gym.eval.report import FORMATS
    from rov_gym.eval.runner import builtin_agents

    p = argparse.ArgumentParser(
        prog="rov-leaderboard",
        description=(
            "Score classical and learned agents on PoseiBoT-Depth-v0 over a seeded suite "
            "of named scenarios, ranked by the task cost the reward is built from."
        ),
    )
    p.add_argument(
        "--agents",
        nargs="+",
        metavar="AGENT",
        help=f"built-in names ({', '.join(builtin_agents())}) and/or agent directories "
        "written by rov-train, comma- or space-separated (default: every built-in agent)",
    )
    p.add_argument(
        "--scenarios",
        nargs="+",
        metavar="NAME",
        help=f"scenario names ({', '.join(SCENARIOS)}) or suite names ({', '.join(SUITES)}), "
        "comma- or space-separated (default: the 'default' suite)",
    )
    p.add_argument(
        "--seeds",
        help="N (seeds 0..N-1), an explicit list a,b,c, or a range a:b (default: the suite's, 10)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=DEFAULT_WORKERS,
        help="parallel processes for episodes; results are identical for any number "
        f"(default {DEFAULT_WORKERS}: the CPU count, at most 2)",
    )
    p.add_argument(
        "--batched",
        action="store_true",
        help="score each (agent, scenario) with all its seeds in one batched env "
        "(rov_gym.vector) instead of one env per episode; --workers then shares out these "
        "batches. The results equal the per-episode runner's bit for bit for classical "
        "agents, and for learned agents up to the float32 rounding of a batched forward "
        "pass (about 1e-7 relative per action; the closed loop carries it into the "
        "metrics, a lot in episodes where the vehicle tumbles, see docs/leaderboard.md); "
        "step_us is the batch's predict time divided among its episodes",
    )
    p.add_argument("--out", type=Path, help="folder for leaderboard.md/.csv/.json and the plots")
    p.add_argument(
        "--format",
        default=",".join(FORMATS),
        help=f"what --out receives, comma-separated from {', '.join(FORMATS)} (default: all)",
    )
    p.add_argument(
        "--video",
        type=Path,
        metavar="DIR",
        help="also write a video of each agent's first-seed episode and a side-by-side per "
        "scenario into DIR",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--list", action="store_true", help="list the built-in agents, scenarios and suites"
    )
    return p


def _list_text() -> str:
    from rov_gym.eval.runner import builtin_agents

    lines = ["agents: " + ", ".join(builtin_agents()), "", "scenarios:"]
    for name in SCENARIOS:
        sc = SCENARIOS[name]
        missing = sc.missing_options()
        note = f" [needs env options: {', '.join(missing)}]" if missing else ""
        lines.append(f"  {sc.label}{note}: {sc.description}")
    lines += ["", "suites:"]
    for suite in SUITES.values():
        lines.append(f"  {suite.name}: {', '.join(suite.scenarios)} ({suite.description})")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the leaderboard; returns the exit status (0 ok, 1 agents refused or failed, 2 usage)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.list:
        print(_list_text())
        return EXIT_OK

    from rov_gym.eval.report import FORMATS, render_markdown, write_outputs
    from rov_gym.eval.runner import (
        UnknownAgentError,
        builtin_agents,
        resolve_agents,
        run_leaderboard,
    )

    def usage(msg: str) -> int:
        print(f"rov-leaderboard: error: {msg}", file=sys.stderr)
        return EXIT_USAGE

    names = _split(args.scenarios) or ["default"]
    suite = "+".join(names)
    try:
        scenarios = resolve_scenarios(names)
        agents = resolve_agents(_split(args.agents) or list(builtin_agents()))
        if args.seeds is not None:
            seeds = parse_seeds(args.seeds)
        else:
            seeds = list(range(SUITES[names[0]].seeds if names[0] in SUITES else 10))
    except (UnknownScenarioError, UnknownAgentError, ValueError) as e:
        return usage(str(e))
    if args.workers < 1:
        return usage(f"--workers must be >= 1, got {args.workers}")
    formats = tuple(_split([args.format]))
    bad = sorted(set(formats) - set(FORMATS))
    if bad or not formats:
        return usage(f"--format {args.format!r}: unknown {bad}; choose from {', '.join(FORMATS)}")
    if not scenarios:
        return usage(f"suite {suite!r} has no scenario that the installed env accepts")
    for sc in scenarios:
        missing = sc.missing_options()
        if missing:
            return usage(
                f"scenario {sc.name!r} needs env option(s) {', '.join(missing)}, which the "
                "installed rov_gym does not accept yet"
            )

    if args.video is not None:
        try:
            import rov_gym.eval.video  # noqa: F401
        except ImportError as e:
            return usage(f"--video needs the render extra (pip install 'rov-gym[render]'): {e}")
    t0 = time.perf_counter()
    try:
        board = run_leaderboard(
            agents,
            scenarios,
            seeds,
            workers=args.workers,
            progress=not args.no_progress,
            suite=suite,
            video=args.video is not None,
            batched=args.batched,
        )
    except KeyboardInterrupt:
        print("rov-leaderboard: interrupted; no file was written or changed", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(render_markdown(board, terminal=True), end="")
    if args.out is not None:
        for path in write_outputs(board, args.out, formats):
            print(f"wrote {path}", file=sys.stderr)
    if args.video is not None:
        from rov_gym.eval.report import write_videos

        for path in write_videos(board, args.video):
            print(f"wrote {path}", file=sys.stderr)
    print(f"finished in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    refused = any(why.startswith("refused") for why in board.not_scored.values())
    return EXIT_FAILED if refused or board.failures or not board.summaries else EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
