"""Any two agents, head to head: ``rov-leaderboard --compare A,B`` and
:func:`rov_gym.eval.compare`.

Both agents are scored on the same scenarios and evaluation seeds, and per scenario
:func:`rov_gym.eval.verdict.head_to_head` gives, on every seed both were scored on, the
seed-paired difference ``A - B`` of their task costs (a family's: the IQM over its runs
of each run's mean), the ratio ``A / B``, the probability of improvement ``P(A < B)``
over training runs (rliable's; for two deterministic agents 0, 1/2 or 1, the sign of the
difference), each with its 95 % interval (the seeds resampled once for both, each
agent's runs resampled), how many seeds ``A`` was the cheaper on, and, where the oracle
bound was solved on those seeds, each agent's excess over it and their ratio.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from rov_gym.eval.verdict import cost_table, head_to_head, poi_text, value_ci


def cheaper_on(board: Any, scenario: str, a: str, b: str, seeds: Sequence[int]) -> int:
    """On how many of ``seeds`` agent ``a``'s cost (the mean over its runs on that seed)
    is below ``b``'s."""
    rows = {s.agent: s for s in board.ranked(scenario)}
    (sa, ta), (sb, tb) = cost_table(board, rows[a]), cost_table(board, rows[b])
    ia, ib = {s: i for i, s in enumerate(sa)}, {s: i for i, s in enumerate(sb)}
    return int(sum(np.mean(ta[:, ia[s]]) < np.mean(tb[:, ib[s]]) for s in seeds))


def compare_board(board: Any, a: str, b: str) -> list[dict]:
    """Per scenario of ``board`` where both were scored: :func:`head_to_head` of ``a``
    against ``b`` on all their common seeds, with ``cheaper_on`` (seeds)."""
    out = []
    for sc in board.scenarios:
        scored = {s.agent for s in board.ranked(sc.name)}
        if a not in scored or b not in scored:
            missing = ", ".join(x for x in (a, b) if x not in scored)
            out.append({"scenario": sc.name, "x_agent": a, "y_agent": b,
                        "not_scored": missing})  # fmt: skip
            continue
        h = head_to_head(board, sc.name, a, b)
        h["cheaper_on"] = cheaper_on(board, sc.name, a, b, h["seeds_used"])
        out.append(h)
    return out


def compare_text(results: list[dict], board: Any | None = None) -> str:
    """The figures of :func:`compare_board` as lines of text."""
    from rov_gym.eval.report import seeds_text

    lines = []
    for h in results:
        a, b = h["x_agent"], h["y_agent"]
        if "not_scored" in h:
            lines.append(f"{a} against {b} on {h['scenario']}: {h['not_scored']} not scored")
            continue
        runs = lambda n: "" if n == 1 else f" (x{n} runs)"  # noqa: E731
        lines += [
            f"{a}{runs(h['runs_x'])} against {b}{runs(h['runs_y'])} on {h['scenario']}, "
            f"seeds {seeds_text(h['seeds_used'])} (paired by seed) [95 % intervals]:",
            f"  task cost: {a} {value_ci(h['x'], h['x_ci95'], 4)}, {b} "
            f"{value_ci(h['y'], h['y_ci95'], 4)}",
            f"  difference {a} - {b}: {value_ci(h['difference'], h['difference_ci95'], sign=True)}"
            f"; ratio {a} / {b}: {value_ci(h['ratio'], h['ratio_ci95'], 4)}",
            f"  P({a} < {b}): {poi_text(h['poi'], h['poi_ci95'], a, b)}; here "
            f"{h['poi_reduces_to']}; {a} cheaper on {h['cheaper_on']} of {h['seeds']} seeds",
            f"  P({a} < {b} on a seed, a random pair of runs): "
            f"{poi_text(h['poi_seed_paired'], h['poi_seed_paired_ci95'], a, b)}",
        ]
        if "excess_ratio" in h:
            lines.append(
                f"  excess over optimal ({h['excess_seeds']} seeds): {a} "
                f"{value_ci(h['x_excess'], h['x_excess_ci95'])}, {b} "
                f"{value_ci(h['y_excess'], h['y_excess_ci95'])}; ratio "
                f"{value_ci(h['excess_ratio'], h['excess_ratio_ci95'])}"
            )
        else:
            lines.append("  excess over optimal: no bound for these seeds")
    return "\n".join(lines) + "\n"


def parse_pair(text: str, flag: str = "--compare") -> tuple[str, str]:
    """``"A,B"`` as ``(A, B)``: two different agent names, or a one-line error."""
    from rov_gym.cli_args import UsageError

    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != 2 or not all(parts):
        raise UsageError(f"{flag} {text!r}: give two agents as A,B (e.g. {flag} pid-ff-kf,mpc)")
    if parts[0] == parts[1]:
        raise UsageError(f"{flag} {text!r}: the two agents must differ")
    return parts[0], parts[1]


def compare_main(pair: str, args: Any, prog: str) -> int:
    """``rov-leaderboard --compare A,B``: score the two on ``--scenarios`` and ``--seeds``
    / ``--episodes``, print the figures; returns the exit status."""
    from rov_gym.cli_args import (
        EXIT_FAILED,
        EXIT_OK,
        UsageError,
        exit_usage,
        parse_seeds,
        positive_int,
        worker_count,
    )
    from rov_gym.cli_args import names as split_names
    from rov_gym.eval.optimal_ref import attach
    from rov_gym.eval.runner import run_leaderboard
    from rov_gym.eval.specs import UnknownAgentError, resolve_agents
    from rov_gym.scenarios import SUITES, UnknownScenarioError, resolve_scenarios

    try:
        a, b = parse_pair(pair)
        if args.agents is not None:
            raise UsageError("--compare A,B scores those two agents; leave out --agents")
        for flag, value in (("--out", args.out), ("--video", args.video)):
            if value is not None:
                raise UsageError(f"--compare prints its figures; {flag} is not written with it")
        names = split_names(args.scenarios, "--scenarios") or ["default"]
        scenarios = resolve_scenarios(names)
        specs = resolve_agents([a, b])
        if args.seeds is not None:
            seeds = parse_seeds(args.seeds)
        else:
            n = None if args.episodes is None else positive_int(args.episodes, "--episodes",
                                                                100_000)  # fmt: skip
            seeds = list(range(n if n is not None else
                               SUITES[names[0]].seeds if names[0] in SUITES else 10))  # fmt: skip
        workers = worker_count(args.workers, "--workers", "local")
    except (UnknownScenarioError, UnknownAgentError, UsageError, ValueError) as e:
        return exit_usage(prog, str(e))
    board = run_leaderboard(specs, scenarios, seeds, workers=workers,
                            progress=not args.no_progress, suite="+".join(names))  # fmt: skip
    attach(board, getattr(args, "optimal", "shipped"))
    print(compare_text(compare_board(board, specs[0].name, specs[1].name), board), end="")
    for name, why in board.not_scored.items():
        print(f"{prog}: {name} not scored: {why}")
    return EXIT_FAILED if board.not_scored or board.failures else EXIT_OK
