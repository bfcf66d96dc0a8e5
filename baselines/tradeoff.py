"""Error-effort trade-off curves of ``pd``, ``pid-ff`` and MPC+PD on ``paper`` (one figure).

``python -m rov_gym.baselines.tradeoff --out docs/figures/tradeoff`` sweeps each
controller's main gain and plots the depth MSE against the RMS thrust about the trim (the
paper's Tables II and III axes) on the ``paper`` scenario, evaluation seeds 0-2, and
writes ``tradeoff.png``, ``tradeoff.json`` and ``tradeoff.md`` into the folder (replaced
whole; ``--force`` over a previous run). The curves separate what sets the gap between the
paper's PD and the MPC:

- *gain*: moving along the ``pd`` curve (``K_p``, ``K_d`` critically damped);
- *derivative source*: ``pd`` with the backward difference of the noisy depth against
  ``pd (velocity)``, the same law with the measured heave rate (``derivative="velocity"``);
- *feed-forward*: ``pd (velocity)`` against ``pid-ff`` (the model's force along the
  reference, and the integral), whose gains are scaled by a common factor about the
  tuning protocol's.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

#: Evaluation seeds of the figure.
SEEDS = (0, 1, 2)
#: The PD sweep (K_p, N/m; K_d critically damped on the heave mass).
PD_KP = (10.0, 20.9, 40.0, 80.0, 160.0, 320.0)
#: pid-ff: factors on its tuned K_p (K_d by the square root, K_i by the factor).
PID_FF_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
#: MPC+PD: the MPC's depth weight Q_z.
MPC_PD_QZ = (1.0e2, 1.0e3, 1.0e4, 1.0e5, 1.0e6)


def curves() -> dict[str, list[dict[str, Any]]]:
    """Every curve's points: ``{"setting", "mse_z", "rms_trim", "cost"}``."""
    from rov_gym.baselines.paper_protocol import critically_damped_kd, evaluate, pooled
    from rov_gym.baselines.tuned import tuned_defaults
    from rov_gym.scenarios import get_scenario

    kwargs = get_scenario("paper").env_kwargs
    tuned = tuned_defaults("pid-ff")
    out: dict[str, list[dict[str, Any]]] = {"pd": [], "pd (velocity)": [], "pid-ff": [],
                                            "mpc-pd": []}  # fmt: skip

    def point(name: str, setting: str, **kw: Any) -> dict[str, Any]:
        row = pooled(evaluate(name, kwargs, SEEDS, **kw))
        return {"setting": setting, "mse_z": row["mse_z"], "rms_trim": row["rms_t3_t4"],
                "cost": row["cost"]}  # fmt: skip

    for kp in PD_KP:
        kd = critically_damped_kd(kp)
        out["pd"].append(point("pd", f"K_p={kp:g}", kp=kp, kd=kd))
        out["pd (velocity)"].append(point("pd", f"K_p={kp:g}", kp=kp, kd=kd,
                                          derivative="velocity"))  # fmt: skip
    for f in PID_FF_FACTORS:
        out["pid-ff"].append(point("pid-ff", f"x{f:g}", kp=tuned["kp"] * f,
                                   kd=tuned["kd"] * math.sqrt(f), ki=tuned["ki"] * f))  # fmt: skip
    for qz in MPC_PD_QZ:
        out["mpc-pd"].append(point("mpc-pd", f"Q_z={qz:g}", depth_weight=qz, solver="daqp"))
    return out


def plot(data: dict[str, list[dict[str, Any]]], path: Any) -> None:
    """The figure: MSE against RMS about trim, one line per controller, log-log."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for (name, pts), marker in zip(data.items(), "osD^"):
        x = [p["rms_trim"] for p in pts]
        y = [p["mse_z"] for p in pts]
        ax.plot(x, y, marker=marker, label=name)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("RMS of T3, T4 about the hover trim (N)")
    ax.set_ylabel("depth MSE (m²)")
    ax.set_title(f"Error-effort trade-off on paper v1, seeds {SEEDS[0]}-{SEEDS[-1]}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(data: dict[str, list[dict[str, Any]]]) -> str:
    """The curves' points as a markdown table."""
    lines = ["| controller | setting | MSE z (m²) | RMS about trim (N) | task cost |",
             "|---|---|---|---|---|"]  # fmt: skip
    for name, pts in data.items():
        for p in pts:
            lines.append(f"| `{name}` | {p['setting']} | {p['mse_z']:.3g} | "
                         f"{p['rms_trim']:.3g} | {p['cost']:.4g} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring)."""
    from rov_gym.atomic import atomic_write_json, atomic_write_text
    from rov_gym.outputs import check_output_dir, staged_output

    parser = argparse.ArgumentParser(prog="python -m rov_gym.baselines.tradeoff",
                                     description=__doc__.splitlines()[0])  # fmt: skip
    parser.add_argument("--out", required=True, help="folder for tradeoff.png/.json/.md")
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace a previous run of this command in --out (nothing else)",
    )
    args = parser.parse_args(argv)
    try:
        check_output_dir(args.out, force=args.force,
                         command="python -m rov_gym.baselines.tradeoff")  # fmt: skip
    except ValueError as exc:
        parser.error(str(exc))
    data = curves()
    with staged_output(args.out, "python -m rov_gym.baselines.tradeoff") as tmp:
        plot(data, tmp / "tradeoff.png")
        atomic_write_json(tmp / "tradeoff.json", {"seeds": list(SEEDS), "curves": data})
        atomic_write_text(tmp / "tradeoff.md", table(data))
    print(table(data))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
