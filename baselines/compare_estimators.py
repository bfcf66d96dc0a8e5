"""The figures of docs/baselines.md on the estimator, offset-free MPC, PID and identification.

``python -m rov_gym.baselines.compare_estimators`` runs, on seeds 0-9 of the full 60 s
episodes (about two minutes on a shared 2-core machine):

* ``noisy-sensor``: ``mpc`` against ``mpc-kf`` (with and without the sensor's known
  calibration) and ``mpc-offset-free``, and, as a diagnostic, the same sensors without
  their biases;
* ``paper`` and ``mismatch``: ``mpc``, ``mpc-kf``, ``mpc-offset-free``, ``pd``, ``pid``, and the
  KF against the EKF inside ``mpc-kf`` and ``mpc-offset-free``;
* ``rov-sysid --scenario mismatch --episodes 5 --excitation prbs`` (into a temporary folder,
  or ``--sysid-out``), its factors against the scenario's, and ``mpc-sysid:DIR`` on
  ``mismatch``; and ``rov-sysid --excitation leaderboard-traces`` on tracking episodes of
  ``pd`` and ``mpc-offset-free`` logged as the leaderboard's traces.

Per episode: ``mse_z`` is the mean over steps of ``(info["depth"] - info["depth_ref"])^2`` (and
``mean_ez`` the mean of the error itself),
``rms_thrust`` is ``sqrt(mean over steps of info["thrust"][2:4]^2)`` (T3 and T4 together),
``cost`` the mean per-step task cost (minus the mean reward), ``step_us`` the median wall
time of ``predict``. Cells: the mean over seeds, and the half-width of its 95 % t interval.
``--json PATH`` also writes every figure (atomically).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: Sensor overrides of the diagnostic rows: ``noisy-sensor``'s sensors without their biases.
NO_BIAS = {"depth_bias": 0.0, "pitch_bias": 0.0}
#: The rows of the scenarios whose sensors have no bias to calibrate.
_NOMINAL_SENSOR_RUNS = (
    ("mpc", "mpc", {}),
    ("mpc-kf", "mpc-kf", {}),
    ("mpc-kf, KF", "mpc-kf", {"estimator": "kf"}),
    ("mpc-offset-free", "mpc-offset-free", {}),
    ("mpc-offset-free, EKF", "mpc-offset-free", {"estimator": "ekf"}),
    ("pd", "pd", {}),
    ("pid", "pid", {}),
)
#: (label, agent name, keyword overrides; ``"env"``: env overrides) per scenario.
RUNS = {
    "noisy-sensor": [
        ("mpc", "mpc", {}),
        ("mpc-kf", "mpc-kf", {}),
        ("mpc-kf, KF", "mpc-kf", {"estimator": "kf"}),
        ("mpc-kf, calibrated", "mpc-kf", {"calibrated": True}),
        ("mpc-offset-free", "mpc-offset-free", {}),
        ("mpc-offset-free, EKF", "mpc-offset-free", {"estimator": "ekf"}),
        ("mpc-offset-free, calibrated", "mpc-offset-free", {"calibrated": True}),
        ("pd", "pd", {}),
        ("pid", "pid", {}),
        # the same sensors without their biases (a diagnostic: what the filter does to noise)
        ("mpc, sensors without bias", "mpc", {"env": {"sensor": NO_BIAS}}),
        ("mpc-kf, sensors without bias", "mpc-kf", {"env": {"sensor": NO_BIAS}}),
        ("mpc-offset-free, sensors without bias", "mpc-offset-free", {"env": {"sensor": NO_BIAS}}),
    ],
    "paper": list(_NOMINAL_SENSOR_RUNS),
    "mismatch": list(_NOMINAL_SENSOR_RUNS),
}


def episode_metrics(agent: Any, env: Any, seed: int) -> dict[str, float]:
    """Run one episode of ``agent`` on ``env`` from ``seed`` (:func:`rov_gym.rollout.run_episode`):
    the metrics of the module docstring."""
    from rov_gym.rollout import run_episode

    rec = run_episode(agent, env, seed)
    err = rec.depth - rec.depth_ref
    return {
        "mse_z": float(np.mean(np.square(err))),
        "mean_ez": float(np.mean(err)),
        "rms_thrust": float(np.sqrt(np.mean(np.square(rec.thrust[:, 2:4])))),
        "cost": float(-np.mean(rec.rewards)),
        "step_us": float(np.median(rec.step_seconds) * 1e6),
        "terminated": bool(rec.terminated),
    }


def evaluate(name: str, scenario: str, seeds: Sequence[int], **overrides: Any) -> dict[str, Any]:
    """Metrics of agent ``name`` (``make_agent`` overrides) on ``scenario`` over ``seeds``."""
    from rov_gym.baselines import make_agent
    from rov_gym.scenarios import get_scenario

    overrides = dict(overrides)
    env = get_scenario(scenario).make_env(**overrides.pop("env", {}))
    agent = make_agent(name, env, **overrides)
    rows = [episode_metrics(agent, env, int(s)) for s in seeds]
    out: dict[str, Any] = {
        "seeds": [int(s) for s in seeds],
        "early": sum(r["terminated"] for r in rows),
    }
    for key in ("mse_z", "mean_ez", "rms_thrust", "cost", "step_us"):
        values = np.array([r[key] for r in rows])
        out[key] = float(values.mean())
        out[key + "_ci95"] = _half_width(values)
        out[key + "_per_seed"] = values.tolist()
    return out


def _half_width(values: np.ndarray) -> float:
    if values.size < 2:
        return 0.0
    from scipy import stats

    return float(stats.t.ppf(0.975, values.size - 1) * values.std(ddof=1) / math.sqrt(values.size))


def _cell(m: dict, key: str, fmt: str) -> str:
    return f"{m[key]:{fmt}} ± {m[key + '_ci95']:.2g}"


def table(scenario: str, results: dict[str, dict]) -> str:
    """A markdown table of one scenario's runs."""
    lines = [
        f"#### {scenario}",
        "",
        "| agent | MSE z (m²) | mean e_z (m) | RMS T3,T4 (N) | task cost | step (µs) | early |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, m in results.items():
        lines.append(
            f"| {label} | {_cell(m, 'mse_z', '.3g')} | {_cell(m, 'mean_ez', '.4f')} | "
            f"{_cell(m, 'rms_thrust', '.3f')} | "
            f"{_cell(m, 'cost', '.4g')} | {m['step_us']:.0f} | {m['early']}/{len(m['seeds'])} |"
        )
    return "\n".join(lines)


def sysid_figures(out: Path, seeds: Sequence[int]) -> dict[str, Any]:
    """Run ``rov-sysid --scenario mismatch --episodes 5 --excitation prbs --out OUT`` and score
    ``mpc-sysid:OUT`` on ``mismatch``; the identified factors against the scenario's."""
    import json

    from rov_gym.baselines.sysid import main as sysid_main
    from rov_gym.scenarios import MISMATCH

    argv = ["--scenario", "mismatch", "--episodes", "5", "--excitation", "prbs",
            "--out", str(out), "--force"]  # fmt: skip
    t0 = time.perf_counter()
    status = sysid_main(argv)
    wall = time.perf_counter() - t0
    if status != 0:
        raise RuntimeError(f"rov-sysid {' '.join(argv)} exited with {status}")
    doc = json.loads((out / "identified.json").read_text())
    factors = {}
    for key, f in doc["factors"].items():
        true = MISMATCH[key]
        factors[key] = {
            "true": true,
            "identified": f["value"],
            "se": f["se"],
            "error_percent": None if f["value"] is None else 100.0 * (f["value"] - true) / true,
        }
    return {
        "command": "rov-sysid " + " ".join(argv),
        "wall_s": wall,
        "factors": factors,
        "validation": doc["validation"],
        "not_identifiable": doc["not_identifiable"],
        "mpc_sysid": evaluate(f"mpc-sysid:{out}", "mismatch", seeds),
    }


def tracking_trace_figures(folder: Path, agents: Sequence[str] = ("pd", "mpc-offset-free"),
                           episodes: int = 5, validation: int = 2) -> dict[str, Any]:  # fmt: skip
    """Log tracking episodes of ``mismatch`` (no designed excitation, as the leaderboard's
    traces) with :func:`rov_gym.rollout.run_episode` and identify from them with
    ``rov-sysid --excitation leaderboard-traces``; the factors' errors per agent."""
    import json

    from rov_gym.baselines import make_agent
    from rov_gym.baselines.sysid import log_meta
    from rov_gym.baselines.sysid import main as sysid_main
    from rov_gym.rollout import run_episode, write_episode_log
    from rov_gym.scenarios import MISMATCH, get_scenario

    sc = get_scenario("mismatch")
    out: dict[str, Any] = {}
    for name in agents:
        env = sc.make_env()
        agent = make_agent(name, env)
        traces = folder / "traces" / name
        extra = {**log_meta(env), "agent": name, "scenario": sc.name}
        for seed in range(episodes + validation):
            record = run_episode(agent, env, seed, record="full")
            write_episode_log(traces / f"seed_{seed}.npz", record, sc.env_kwargs, extra)
        argv = ["--scenario", "mismatch", "--episodes", str(episodes), "--validation-episodes",
                str(validation), "--excitation", "leaderboard-traces", "--traces", str(traces),
                "--out", str(folder / f"sysid-{name}"), "--force"]  # fmt: skip
        if sysid_main(argv) != 0:
            raise RuntimeError(f"rov-sysid {' '.join(argv)} failed")
        doc = json.loads((folder / f"sysid-{name}" / "identified.json").read_text())
        out[name] = {
            key: None if f["value"] is None else 100.0 * (f["value"] - MISMATCH[key]) / MISMATCH[key]
            for key, f in doc["factors"].items()
        }  # fmt: skip
    return out


def _print_ratios(sc: dict[str, dict]) -> None:
    """The ratios the docs quote, of the scenarios ``sc`` that were run."""
    if "noisy-sensor" in sc:
        noisy = sc["noisy-sensor"]
        for label in ("mpc-kf", "mpc-kf, calibrated", "mpc-offset-free"):
            r = noisy[label]["mse_z"] / noisy["mpc"]["mse_z"]
            t = noisy[label]["rms_thrust"] / noisy["mpc"]["rms_thrust"]
            print(f"noisy-sensor: {label} / mpc: MSE z x{r:.3f}, RMS thrust x{t:.3f}")
    if "mismatch" in sc and "paper" in sc:
        r = sc["mismatch"]["mpc-offset-free"]["mse_z"] / sc["paper"]["mpc"]["mse_z"]
        r0 = sc["mismatch"]["mpc"]["mse_z"] / sc["paper"]["mpc"]["mse_z"]
        print(f"mismatch mpc-offset-free / paper mpc: MSE z x{r:.3f} (mismatch mpc: x{r0:.2f})")
    if "mismatch" in sc:
        r = sc["mismatch"]["pid"]["mse_z"] / sc["mismatch"]["pd"]["mse_z"]
        print(f"mismatch pid / pd: MSE z x{r:.4f}")


def _print_identified(sy: dict[str, Any]) -> None:
    """The identified factors against the true mismatch, and the validation's depth errors."""
    print(f"\n{sy['command']} ({sy['wall_s']:.1f} s)")
    print("| factor | mismatch | identified | se | error |")
    print("|---|---|---|---|---|")
    for key, f in sy["factors"].items():
        if f["identified"] is None:
            print(f"| {key} | {f['true']} | not identifiable | | |")
        else:
            print(f"| {key} | {f['true']} | {f['identified']:.4f} | {f['se']:.2g} | "
                  f"{f['error_percent']:+.2f} % |")  # fmt: skip
    val = sy["validation"]
    for label in ("identified", "nominal"):
        v = val[label]
        print(f"validation ({val['episodes']} held-out episodes), {label} model: depth RMS "
              f"{val['horizon_steps']} steps ahead {v['depth_rms_ahead']:.3g} m, open loop "
              f"{v['depth_rms_open_loop']:.3g} m")  # fmt: skip


def _sysid_section(args: argparse.Namespace, seeds: Sequence[int], sc: dict) -> dict[str, Any]:
    """Identify on the mismatch scenario and on tracking episodes, print what came out
    (against mpc-offset-free's row of ``sc`` when it was run); returns the figures."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.sysid_out) if args.sysid_out else Path(tmp) / "sysid"
        sy = sysid_figures(out, seeds)
    _print_identified(sy)
    with tempfile.TemporaryDirectory() as tmp:
        tracking = tracking_trace_figures(Path(tmp))
    for name, errors in tracking.items():
        cells = ", ".join(
            f"{k} {'not identifiable' if e is None else f'{e:+.2f} %'}" for k, e in errors.items()
        )
        print(f"rov-sysid on 5 tracking episodes of {name} (leaderboard-traces): {cells}")
    m = sy["mpc_sysid"]
    line = (
        f"mismatch: mpc-sysid MSE z {_cell(m, 'mse_z', '.3g')}, RMS {_cell(m, 'rms_thrust', '.3f')}"
    )
    if "mismatch" in sc:
        of = sc["mismatch"]["mpc-offset-free"]
        line += f" (mpc-offset-free {_cell(of, 'mse_z', '.3g')}, x{m['mse_z'] / of['mse_z']:.3f})"
    print(line)
    return {"sysid": sy, "sysid_from_tracking_episodes": tracking}


def main(argv: Sequence[str] | None = None) -> int:
    """Print every table (and write ``--json``)."""
    p = argparse.ArgumentParser(prog="python -m rov_gym.baselines.compare_estimators")
    p.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    p.add_argument("--scenarios", nargs="*", default=list(RUNS), choices=list(RUNS))
    p.add_argument("--no-sysid", action="store_true", help="skip the identification")
    p.add_argument("--sysid-out", help="folder for rov-sysid's output (default: a temporary one)")
    p.add_argument("--json", help="write every figure to this JSON file")
    args = p.parse_args(argv)
    seeds = range(args.seeds)
    t_start = time.perf_counter()
    figures: dict[str, Any] = {"seeds": list(seeds), "scenarios": {}}
    for scenario in args.scenarios:
        results = {}
        for label, name, overrides in RUNS[scenario]:
            results[label] = evaluate(name, scenario, seeds, **overrides)
        figures["scenarios"][scenario] = results
        print(table(scenario, results), "\n", flush=True)
    _print_ratios(figures["scenarios"])
    if not args.no_sysid:
        figures |= _sysid_section(args, seeds, figures["scenarios"])
    wall = time.perf_counter() - t_start
    figures["wall_s"] = wall
    print(f"finished in {wall:.0f} s")
    if args.json:
        from rov_gym.atomic import atomic_write_json

        atomic_write_json(args.json, figures)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
