"""Reproduce the paper's Tables II and III in two protocols (``rov-reproduce``).

*Paper protocol.* The env as calibrated in :mod:`rov_gym.baselines.paper_protocol` (so that
our PD reproduces the paper's PD row), the PD with the calibrated gains, MPC+PD
with its defaults; MPC alone and the penalty MPC are printed as extra rows. Our
MPC+PD row is a prediction and is printed beside the paper's, with both relative
improvements.

*Fair protocol.* The same env; PD (``K_p``, critically damped ``K_d``) and MPC+PD
(the MPC's depth weight ``Q_z``) each swept over their main gain on tuning seeds,
each tuned to the lowest mean task cost of the env (its reward's weights on depth
error, pitch and thrust), then evaluated on the evaluation seeds. The sweeps give
the effort-error trade-off curve of each controller (``reproduce_tradeoff.png``).

Run ``rov-reproduce`` or ``python -m rov_gym.baselines.reproduce --help``. With ``--out DIR``
it writes ``reproduce_tradeoff.png``, ``reproduce_depth.png`` (Fig. 5 and 6: reference, PD
and MPC+PD depth against time, with the 14-34 s zoom) and ``reproduce.json`` into DIR,
replaced whole (:mod:`rov_gym.outputs`: a previous run there needs ``--force``); the
project's own copy is ``docs/figures/reproduce`` (``rov-reproduce --out
docs/figures/reproduce --force``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rov_gym.atomic import atomic_write_json
from rov_gym.baselines.paper_protocol import (
    PAPER_ENV_KWARGS,
    PAPER_IMPROVEMENTS,
    PAPER_PD_GAINS,
    PAPER_TABLES,
    TUNING_SEEDS,
    Episode,
    critically_damped_kd,
    evaluate,
    pooled,
)

#: The most evaluation episodes (each controller's records are kept for the figures: about
#: 60 kB an episode, six controllers).
MAX_EPISODES = 1000
#: The PD sweep: K_p (N/m), K_d critically damped.
PD_SWEEP = (5.0, 10.0, 15.0, 20.9, 30.0, 40.0, 60.0, 80.0, 160.0, 320.0)
#: The MPC+PD sweep: the MPC's depth weight Q_z (1/m^2).
MPC_PD_SWEEP = (1.0e1, 1.0e2, 3.0e2, 1.0e3, 3.0e3, 1.0e4, 3.0e4, 1.0e5, 1.0e6)


def _improvement(ours: dict[str, float], base: dict[str, float], key: str) -> float:
    return 1.0 - ours[key] / base[key]


def _change(improvement: float) -> str:
    """A relative improvement as words: ``0.4`` -> "40 % lower", ``-0.1`` -> "10 % higher"."""
    return f"{100 * abs(improvement):.0f} % {'lower' if improvement >= 0 else 'higher'}"


def write_json_atomic(path: Path, data: Any) -> None:
    """Write ``data`` as JSON to ``path`` through a temporary file and ``os.replace``."""
    atomic_write_json(path, data, indent=1, sort_keys=True)


def paper_protocol(seeds: Sequence[int], solver: str) -> dict[str, Any]:
    """The paper protocol's rows (pooled figures and per-seed episodes)."""
    runs = {
        "PD": evaluate("pd", PAPER_ENV_KWARGS, seeds, **PAPER_PD_GAINS),
        "MPC+PD": evaluate("mpc-pd", PAPER_ENV_KWARGS, seeds, solver=solver),
        "MPC": evaluate("mpc", PAPER_ENV_KWARGS, seeds, solver=solver),
        "penalty MPC": evaluate("penalty-mpc", PAPER_ENV_KWARGS, seeds),
    }
    rows = {k: pooled(v) for k, v in runs.items()}
    return {
        "rows": rows,
        "improvement": {
            key: _improvement(rows["MPC+PD"], rows["PD"], key) for key in ("mse_z", "rms_t3_t4")
        },
        "episodes": runs,
    }


def fair_protocol(seeds: Sequence[int], tune_seeds: Sequence[int], solver: str) -> dict[str, Any]:
    """Sweeps on the tuning seeds, the tuned gains, and the tuned rows on the evaluation seeds."""
    pd_sweep = [
        {
            "kp": kp,
            **pooled(
                evaluate("pd", PAPER_ENV_KWARGS, tune_seeds, kp=kp, kd=critically_damped_kd(kp))
            ),
        }
        for kp in PD_SWEEP
    ]
    mpc_sweep = [
        {
            "depth_weight": q,
            **pooled(
                evaluate("mpc-pd", PAPER_ENV_KWARGS, tune_seeds, solver=solver, depth_weight=q)
            ),
        }
        for q in MPC_PD_SWEEP
    ]
    kp = min(pd_sweep, key=lambda r: r["cost"])["kp"]
    q = min(mpc_sweep, key=lambda r: r["cost"])["depth_weight"]
    runs = {
        "PD": evaluate("pd", PAPER_ENV_KWARGS, seeds, kp=kp, kd=critically_damped_kd(kp)),
        "MPC+PD": evaluate("mpc-pd", PAPER_ENV_KWARGS, seeds, solver=solver, depth_weight=q),
    }
    rows = {k: pooled(v) for k, v in runs.items()}
    return {
        "tuned": {"PD": {"kp": kp, "kd": critically_damped_kd(kp)}, "MPC+PD": {"depth_weight": q}},
        "sweeps": {"PD": pd_sweep, "MPC+PD": mpc_sweep},
        "rows": rows,
        "improvement": {
            key: _improvement(rows["MPC+PD"], rows["PD"], key)
            for key in ("mse_z", "rms_t3_t4", "cost")
        },
        "episodes": runs,
    }


def format_tables(paper: dict[str, Any], fair: dict[str, Any], n_seeds: int) -> str:
    """The printed tables: ours beside the paper's, with relative improvements."""
    lines = [
        f"Paper protocol ({n_seeds} evaluation seeds; PD calibrated to the paper's PD row)",
        f"{'controller':<13}{'MSE z (m^2)':>13}{'paper':>9}{'RMS T3-T4 (N)':>15}{'paper':>9}{'task cost':>11}",
    ]
    for name, row in paper["rows"].items():
        ref = PAPER_TABLES.get(name)
        pm = f"{ref['mse_z']:.4f}" if ref else "-"
        pr = f"{ref['rms_t3_t4']:.4f}" if ref else "-"
        lines.append(
            f"{name:<13}{row['mse_z']:>13.5f}{pm:>9}{row['rms_t3_t4']:>15.4f}{pr:>9}{row['cost']:>11.4f}"
        )
    imp, pimp = paper["improvement"], PAPER_IMPROVEMENTS
    lines.append(
        f"MPC+PD against PD: MSE {_change(imp['mse_z'])} (paper's tables {_change(pimp['mse_z'])}, "
        f"its text 40 % lower), RMS {_change(imp['rms_t3_t4'])} (paper's tables "
        f"{_change(pimp['rms_t3_t4'])}, its text 76 % lower)"
    )
    t = fair["tuned"]
    lines += [
        "",
        f"Fair protocol (each tuned for the env's task cost on seeds {list(TUNING_SEEDS[:3])}; "
        f"{n_seeds} evaluation seeds)",
        f"PD K_p = {t['PD']['kp']:g} N/m, K_d = {t['PD']['kd']:.1f} N s/m; "
        f"MPC+PD Q_z = {t['MPC+PD']['depth_weight']:g}",
        f"{'controller':<13}{'MSE z (m^2)':>13}{'RMS T3-T4 (N)':>15}{'task cost':>11}",
    ]
    for name, row in fair["rows"].items():
        lines.append(
            f"{name:<13}{row['mse_z']:>13.5f}{row['rms_t3_t4']:>15.4f}{row['cost']:>11.4f}"
        )
    fi = fair["improvement"]
    lines.append(
        f"MPC+PD against PD: MSE {_change(fi['mse_z'])}, RMS {_change(fi['rms_t3_t4'])}, "
        f"task cost {_change(fi['cost'])}"
    )
    return "\n".join(lines)


def plot(paper: dict[str, Any], fair: dict[str, Any], out: Path) -> list[Path]:
    """Save the trade-off figure and the Fig. 5/6-like depth figure; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for name, draw in (("reproduce_tradeoff.png", _plot_tradeoff),
                       ("reproduce_depth.png", _plot_depth)):  # fmt: skip
        fig = draw(plt, paper, fair)
        fig.tight_layout()
        paths.append(out / name)
        fig.savefig(paths[-1], dpi=120)
        plt.close(fig)
    return paths


def _plot_tradeoff(plt: Any, paper: dict[str, Any], fair: dict[str, Any]) -> Any:
    """The effort-error trade-off: each sweep, its tuned point, the paper protocol's row
    and the paper's own row, RMS thrust (N) against depth MSE (m^2)."""
    fig, ax = plt.subplots(figsize=(9.0, 4.8))
    for name, key, marker in (("PD", "kp", "o"), ("MPC+PD", "depth_weight", "s")):
        sweep = fair["sweeps"][name]
        xs = [r["rms_t3_t4"] for r in sweep]
        ys = [r["mse_z"] for r in sweep]
        (line,) = ax.plot(xs, ys, marker=marker, label=f"{name} sweep (tuning seeds)")
        for r, x, y in zip(sweep, xs, ys, strict=True):
            ax.annotate(
                f"{r[key]:g}", (x, y), textcoords="offset points", xytext=(4, 3), fontsize=7
            )
        tuned = fair["rows"][name]
        ax.plot(tuned["rms_t3_t4"], tuned["mse_z"], marker="*", ms=14, color=line.get_color(),
                ls="none", label=f"{name} tuned (evaluation seeds)")  # fmt: skip
        ours = paper["rows"][name]
        ax.plot(ours["rms_t3_t4"], ours["mse_z"], marker="P", ms=10, color=line.get_color(),
                mec="k", ls="none", label=f"{name} paper protocol")  # fmt: skip
        ref = PAPER_TABLES[name]
        ax.plot(ref["rms_t3_t4"], ref["mse_z"], marker="x", ms=10, mew=2, color=line.get_color(),
                ls="none", label=f"{name}, the paper's Tables II-III")  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("RMS of T3, T4 about trim (N)")
    ax.set_ylabel("depth MSE (m$^2$)")
    ax.set_title("Effort-error trade-off, PoseiBoT-Depth-v0 (paper-protocol env)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return fig


def _plot_depth(plt: Any, paper: dict[str, Any], fair: dict[str, Any]) -> Any:
    """Fig. 5 and 6: the reference, PD and MPC+PD depth (m) against time (s) on the first
    evaluation seed, whole and zoomed on 14-34 s."""
    pd_ep: Episode = paper["episodes"]["PD"][0]
    mpc_ep: Episode = paper["episodes"]["MPC+PD"][0]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, zoom in zip(axes, (False, True), strict=True):
        ax.plot(pd_ep.time, pd_ep.depth_ref, "k--", lw=1.2, label="reference (LSPB)")
        ax.plot(pd_ep.time, pd_ep.depth, label="PD")
        ax.plot(mpc_ep.time, mpc_ep.depth, label="MPC+PD")
        ax.invert_yaxis()
        ax.set_xlabel("t (s)")
        ax.set_ylabel("depth z (m, down)")
        ax.grid(True, alpha=0.3)
        if zoom:
            sel = (pd_ep.time >= 14.0) & (pd_ep.time <= 34.0)
            lo = min(pd_ep.depth[sel].min(), mpc_ep.depth[sel].min(), pd_ep.depth_ref[sel].min())
            hi = max(pd_ep.depth[sel].max(), mpc_ep.depth[sel].max(), pd_ep.depth_ref[sel].max())
            ax.set_xlim(14.0, 34.0)
            ax.set_ylim(hi + 0.05, lo - 0.05)
            ax.set_title("zoom 14 s <= t <= 34 s (cf. Fig. 6)")
        else:
            ax.set_title(f"depth, paper protocol, seed {pd_ep.seed} (cf. Fig. 5)")
            ax.legend()
    return fig


def _json_ready(result: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in result.items() if k != "episodes"}
    out["per_seed"] = {k: [e.summary() for e in v] for k, v in result["episodes"].items()}
    return out


def _parser() -> Any:
    """The command line of ``rov-reproduce``."""
    from rov_gym.cli_args import Parser

    parser = Parser(
        prog="rov-reproduce",
        description="Reproduce the paper's Tables II and III in two protocols.",
    )
    parser.add_argument(
        "--episodes",
        default="10",
        help=f"evaluation episodes: seeds FIRST .. FIRST+N-1 (default 10, at most {MAX_EPISODES})",
    )
    parser.add_argument("--first-seed", default="0", help="first evaluation seed (default 0)")
    parser.add_argument(
        "--tune-seeds", default="3", help=f"tuning seeds taken from {list(TUNING_SEEDS)}"
    )
    parser.add_argument(
        "--solver", default="clarabel", help="QP solver for the MPCs (qpsolvers name)"
    )
    parser.add_argument(
        "--out",
        type=str,
        default=None,
        help="folder for reproduce.json and the figures (replaced whole; without --out "
        "the tables are only printed). The project's own figures are docs/figures/reproduce",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace a previous rov-reproduce run in --out (nothing else)",
    )
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    return parser


def _checked_args(args: Any) -> tuple[list[int], list[int], Path | None]:
    """The evaluation seeds, the tuning seeds and the checked ``--out`` folder (or
    ``None``); raises ``UsageError`` or ``OutputError`` (one line) on bad input."""
    from rov_gym.cli_args import MAX_SEED, UsageError, bounded_int, positive_int
    from rov_gym.outputs import check_output_dir

    n = positive_int(args.episodes, "--episodes", MAX_EPISODES)
    first = bounded_int(args.first_seed, "--first-seed", 0, MAX_SEED - n + 1)
    n_tune = positive_int(args.tune_seeds, "--tune-seeds", len(TUNING_SEEDS))
    seeds = list(range(first, first + n))
    tune = list(TUNING_SEEDS[:n_tune])
    if set(seeds) & set(tune):
        raise UsageError(
            f"evaluation seeds {first}-{first + n - 1} must not meet the tuning seeds {tune}"
        )
    import qpsolvers

    if args.solver not in qpsolvers.available_solvers:
        raise UsageError(
            f"--solver must be one of {sorted(qpsolvers.available_solvers)}, got {args.solver!r}"
        )
    out = (
        None
        if args.out is None
        else check_output_dir(args.out, force=args.force, command="rov-reproduce")
    )
    return seeds, tune, out


def _write_results(
    out: Path,
    args: Any,
    paper: dict[str, Any],
    fair: dict[str, Any],
    result: dict[str, Any],
    elapsed: float,
) -> int:
    """Write ``reproduce.json`` (``result``, then the figures' names and the wall time
    ``elapsed`` in s) and the figures into ``out`` as one replacement; returns the exit
    status (a failure leaves the previous run there untouched)."""
    from rov_gym.cli_args import EXIT_FAILED, EXIT_INTERRUPTED
    from rov_gym.outputs import OutputConflict, staged_output

    kept = f"{out} still holds the previous run, if any; nothing was changed"
    stamp = {"episodes": len(result["evaluation_seeds"]), "solver": args.solver}
    try:
        with staged_output(out, "rov-reproduce", stamp) as tmp:
            figures = [] if args.no_plots else plot(paper, fair, tmp)
            result = result | {"figures": [p.name for p in figures], "wall_time_s": elapsed}
            write_json_atomic(tmp / "reproduce.json", result)
    except KeyboardInterrupt:
        print(f"rov-reproduce: interrupted while writing; {kept}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OutputConflict as e:  # --out changed during the run: the results kept aside
        print(f"rov-reproduce: error: {e}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as e:
        reason = f"{e.strerror}: {e.filename}" if e.strerror else e
        print(f"rov-reproduce: error: could not write the results ({reason}); {kept}",
              file=sys.stderr)  # fmt: skip
        return EXIT_FAILED
    print(f"wrote {out}: reproduce.json{''.join(', ' + p.name for p in figures)}; {elapsed:.1f} s")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``rov-reproduce``; returns the exit status (2 for bad input)."""
    from rov_gym.cli_args import EXIT_INTERRUPTED, UsageError, exit_usage
    from rov_gym.outputs import OutputError

    args = _parser().parse_args(argv)
    try:
        seeds, tune, out = _checked_args(args)
    except (UsageError, OutputError) as e:
        return exit_usage("rov-reproduce", str(e))
    t0 = time.perf_counter()
    try:
        paper = paper_protocol(seeds, args.solver)
        fair = fair_protocol(seeds, tune, args.solver)
    except KeyboardInterrupt:
        print("rov-reproduce: interrupted; no file was written or changed", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(format_tables(paper, fair, len(seeds)))
    elapsed = time.perf_counter() - t0
    if out is None:
        print(f"{elapsed:.1f} s; no --out, no files written")
        return 0
    result = {
        "env_kwargs": PAPER_ENV_KWARGS,
        "paper_tables": PAPER_TABLES,
        "paper_improvements": PAPER_IMPROVEMENTS,
        "evaluation_seeds": seeds,
        "tuning_seeds": tune,
        "solver": args.solver,
        "paper_protocol": _json_ready(paper),
        "fair_protocol": _json_ready(fair),
    }
    return _write_results(out, args, paper, fair, result, elapsed)


if __name__ == "__main__":
    raise SystemExit(main())
