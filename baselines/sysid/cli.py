"""``rov-sysid``: the command line (log or read episodes, identify, validate, write).

The output folder goes through :mod:`rov_gym.outputs`: checked before any work, written
into a temporary sibling and renamed into place; ``--force`` replaces only a folder that
a rov-gym command wrote.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rov_gym.atomic import atomic_write_json, atomic_write_text
from rov_gym.baselines.identified import SysIdError
from rov_gym.baselines.sysid.excitation import EXCITATIONS, log_episodes
from rov_gym.baselines.sysid.fit import identify
from rov_gym.baselines.sysid.logs import Trace, find_traces, read_trace
from rov_gym.baselines.sysid.plant import validate
from rov_gym.baselines.sysid.report import identified_document, summary
from rov_gym.cli_args import MAX_SEED, Parser, UsageError, exit_usage, integer, nonempty, number
from rov_gym.outputs import OutputConflict, OutputError, check_output_dir, staged_output

if TYPE_CHECKING:
    from rov_gym.scenarios import Scenario

#: The most episodes (fitted plus held out) one identification logs or reads.
MAX_EPISODES = 1000


def _parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="rov-sysid",
        description="Identify PoseiBoT's heave and pitch parameters from logged episodes "
                    "(docs/baselines.md, 'System identification').",
        raises=SysIdError,
    )  # fmt: skip
    p.add_argument("--scenario", required=True, help="leaderboard scenario (e.g. mismatch)")
    p.add_argument("--episodes", type=integer(1, MAX_EPISODES), required=True,
                   help=f"episodes to fit on (1 to {MAX_EPISODES})")  # fmt: skip
    p.add_argument("--excitation", required=True, choices=EXCITATIONS,
                   help="prbs or chirp: log excited episodes around a stabilising PD; "
                        "leaderboard-traces: read the logs under --traces")  # fmt: skip
    p.add_argument("--out", required=True,
                   help="output folder (new, empty, or a previous rov-sysid run with --force)")  # fmt: skip
    p.add_argument("--traces", help="folder of logs for --excitation leaderboard-traces")
    p.add_argument("--validation-episodes", type=integer(0, MAX_EPISODES), default=2,
                   help="held-out episodes for the validation (default 2)")  # fmt: skip
    p.add_argument("--seed", type=integer(0, MAX_SEED), default=0,
                   help=f"first seed of the logged episodes (0 to {MAX_SEED})")  # fmt: skip
    p.add_argument(
        "--control-period",
        type=number(1e-3, 10.0),
        default=None,
        help="control period (s) the logs must have (default: the scenario's; 0.001 to 10)",
    )
    p.add_argument("--force", action="store_true",
                   help="replace a previous rov-sysid run in --out (never another command's run "
                        "or a folder rov-gym did not write)")  # fmt: skip
    return p


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Everything ``rov-sysid`` does for parsed ``args``; returns the identified document."""
    from rov_gym.scenarios import UnknownScenarioError, get_scenario

    try:
        sc = get_scenario(args.scenario)
    except UnknownScenarioError as exc:
        raise SysIdError(str(exc)) from None
    nonempty(args.traces, "--traces")
    total, asked = _checked_request(args, sc)
    out = check_output_dir(args.out, force=args.force, command="rov-sysid",
                           inputs=[args.traces] if args.traces else [])  # fmt: skip
    if args.excitation == "leaderboard-traces":
        if not args.traces:
            raise SysIdError("--excitation leaderboard-traces needs --traces DIR")
    elif args.traces:
        raise SysIdError(f"--traces is read only with --excitation leaderboard-traces, "
                         f"not {args.excitation}")  # fmt: skip
    details = {"scenario": sc.name, "excitation": args.excitation}
    with staged_output(out, "rov-sysid", details) as tmp:
        traces = _episode_traces(args, sc, total, asked, tmp)
        fit_on, held_out = traces[: args.episodes], traces[args.episodes :]
        ident = identify(fit_on)
        validation = validate(ident, held_out)
        info = {
            "scenario": sc.name,
            "excitation": args.excitation,
            "control_period": asked,
            "episodes": [str(t.path.name) for t in fit_on],
            "early_terminations": sum(bool(t.meta.get("terminated")) for t in traces),
        }
        doc = identified_document(ident, validation, info)
        atomic_write_json(tmp / "identified.json", doc)
        atomic_write_text(tmp / "summary.txt", summary(doc) + "\n")
    return doc


def _checked_request(args: argparse.Namespace, sc: Scenario) -> tuple[int, float]:
    """The number of episodes (fitted plus held out) and the control period (s) the logs
    must have, for scenario ``sc``; a one-line ``SysIdError`` for what cannot be done."""
    total = args.episodes + args.validation_episodes
    if total > MAX_EPISODES:
        raise SysIdError(
            f"--episodes + --validation-episodes must be at most {MAX_EPISODES}, got {total}"
        )
    if args.seed + total - 1 > MAX_SEED:
        raise SysIdError(
            f"--seed {args.seed}: the {total} episodes' seeds must stay in [0, {MAX_SEED}]"
        )
    asked = args.control_period
    if asked is None:
        asked = float(sc.env_kwargs.get("control_period", 0.1))
    if not (asked > 0.0 and math.isfinite(asked)):
        raise SysIdError(f"--control-period must be a number > 0 s, got {asked}")
    if sc.env_kwargs.get("current"):
        raise SysIdError(
            f"scenario {sc.name!r} has a water current; the regressor uses the body velocity, "
            "not the velocity relative to the water: identify in still water"
        )
    return total, asked


def _episode_traces(
    args: argparse.Namespace, sc: Scenario, total: int, asked: float, tmp: Path
) -> list[Trace]:
    """The ``total`` episodes' logs, read from ``--traces`` or logged now into
    ``tmp/logs``, each checked to have the control period ``asked`` (s)."""
    if args.excitation == "leaderboard-traces":
        paths = find_traces(args.traces, sc.name)
        if len(paths) < total:
            raise SysIdError(
                f"--traces {args.traces}: {len(paths)} logs of scenario {sc.name!r}, "
                f"{args.episodes} + {args.validation_episodes} (validation) needed"
            )
        paths = paths[:total]
    else:
        overrides = {} if args.control_period is None else {"control_period": asked}
        paths = log_episodes(sc.name, range(args.seed, args.seed + total), args.excitation,
                             tmp / "logs", **overrides)  # fmt: skip
    traces = [read_trace(p) for p in paths]
    for tr in traces:
        if abs(tr.control_period - asked) > 1e-9 * asked:
            raise SysIdError(
                f"{tr.path}: logged with control_period {tr.control_period} s, but "
                f"{asked} s was asked (--control-period, default the scenario's)"
            )
    return traces


def main(argv: Sequence[str] | None = None) -> int:
    """``rov-sysid``: exit status 0, or 2 with a one-line error (no traceback)."""
    try:
        args = _parser().parse_args(argv)
        doc = run(args)
    except OutputConflict as exc:  # --out changed during the run: the results kept aside
        print(f"rov-sysid: error: {exc}", file=sys.stderr)
        return 1
    except (SysIdError, OutputError, UsageError) as exc:
        return exit_usage("rov-sysid", str(exc))
    except (OSError, ValueError, TypeError) as exc:
        return exit_usage("rov-sysid", f"{type(exc).__name__}: {exc}")
    print(summary(doc))
    print(f"wrote {Path(args.out) / 'identified.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
