"""The paper protocol: the calibration that makes our PD reproduce the paper's PD row.

The paper (Tables II and III) reports, for its simulation of the LSPB dive,

==========  ==================  ========================
controller  MSE z (m^2)         RMS T3-T4 (N)
==========  ==================  ========================
PD          0.0066              4.1139
MPC+PD      0.0040              0.9578
==========  ==================  ========================

but not its sensor noise, PD gains or LSPB timing. We calibrate those open values
so that our PD row matches the paper's PD row; MPC+PD run under the same
conditions is then a prediction, not a fit (docs/calibration.md).

Calibration (:func:`calibrate`, on tuning seeds disjoint from the evaluation seeds):

1. The LSPB timing is the project's standard dive (0.5 m to 3.5 m from 5 s to
   45 s, 10 s blends): the linear segment runs 15-35 s, and the paper's zoom window
   14-34 s starts one second before it, at the end of the first blend; it is written out in :data:`rov_gym.scenarios.PAPER_ENV_KWARGS` (the
   ``paper`` scenario) so that later changes of the env's defaults do not move it.
2. The PD is critically damped about the appendix's heave mass:
   ``K_d = 2 sqrt(K_p (m - Z_wdot))`` with ``m - Z_wdot = 136.5692 kg``.
3. ``K_p`` is set so that the PD's depth MSE is 0.0066 m^2 (the MSE depends on the
   gain and hardly on the noise), then the pressure sensors' noise so that its
   RMS thrust is 4.1139 N (the RMS grows with the noise); two rounds.

The RMS is of the deviation from the hover trim, ``T_i - T_i0`` (the paper's
``u = tau - tau0``), over both vertical thrusters and all steps (the leaderboard's
``rms_trim``, :mod:`rov_gym.metrics`). In the paper's own model (``G_r = 0``: neutral
buoyancy) the trim is zero and the two readings coincide; in ours the vehicle is
4.3 N buoyant, the trim is about 2.15 N per thruster, and an RMS of the thrust
itself could never fall to the paper's 0.9578 N for MPC+PD.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

import rov_gym  # noqa: F401  (registers the env)
from rov_gym.baselines.pd import DEFAULT_KD, DEFAULT_KP
from rov_gym.metrics import EpisodeMetrics, episode_metrics
from rov_gym.rollout import EpisodeRecord, run_episode
from rov_gym.scenarios import PAPER_DEPTH_NOISE_STD, PAPER_ENV_KWARGS, PAPER_TABLES

__all__ = [
    "HEAVE_MASS",
    "PAPER_DEPTH_NOISE_STD",
    "PAPER_ENV_KWARGS",
    "PAPER_IMPROVEMENTS",
    "PAPER_PD_GAINS",
    "PAPER_TABLES",
    "TUNING_SEEDS",
    "Episode",
    "calibrate",
    "critically_damped_kd",
    "evaluate",
    "pooled",
]

#: The appendix's heave mass m - Z_wdot (kg), used for the PD's damping rule.
HEAVE_MASS = 136.5692
#: The paper's headline improvements of MPC+PD over PD (fractions): MSE 40 %, RMS 76 %.
PAPER_IMPROVEMENTS = {
    "mse_z": 1.0 - PAPER_TABLES["MPC+PD"]["mse_z"] / PAPER_TABLES["PD"]["mse_z"],
    "rms_t3_t4": 1.0 - PAPER_TABLES["MPC+PD"]["rms_t3_t4"] / PAPER_TABLES["PD"]["rms_t3_t4"],
}
#: Calibrated PD gains (N/m, N s/m): K_p for the MSE, K_d critically damped. They are
#: the PD agent's defaults (:data:`rov_gym.baselines.pd.DEFAULT_KP`, ``DEFAULT_KD``).
PAPER_PD_GAINS = {"kp": DEFAULT_KP, "kd": DEFAULT_KD}
#: Seeds used to calibrate and tune; the evaluation seeds start at 0 and never meet them.
TUNING_SEEDS = (1000, 1001, 1002, 1003, 1004)


def _read(part: str, name: str) -> property:
    """A read-only attribute ``name`` of the episode's ``part`` (``record`` or ``metrics``)."""
    return property(lambda self: getattr(getattr(self, part), name), doc=f"``{part}.{name}``")


@dataclass
class Episode:
    """One episode of the protocol: its record (:mod:`rov_gym.rollout`) and its figures
    (:mod:`rov_gym.metrics`, the leaderboard's definitions: ``rms_t3_t4`` is ``rms_trim``)."""

    record: EpisodeRecord
    metrics: EpisodeMetrics

    seed = _read("metrics", "seed")
    time = _read("record", "time")
    depth = _read("record", "depth")
    depth_ref = _read("record", "depth_ref")
    pitch = _read("record", "pitch")
    thrust = _read("record", "thrust")
    mse_z = _read("metrics", "mse_z")

    @property
    def rms_t3_t4(self) -> float:
        """Table III's "T3-T4" RMS: the leaderboard's ``rms_trim`` (about the hover trim)."""
        return self.metrics.rms_trim

    #: Mean per-step task cost (the env's weights; the leaderboard's figure).
    cost = _read("metrics", "cost")
    terminated = _read("metrics", "terminated")
    stats = _read("record", "stats")

    def summary(self) -> dict[str, Any]:
        """The figures as JSON values."""
        return {
            "seed": self.seed,
            "mse_z": self.mse_z,
            "rms_t3_t4": self.rms_t3_t4,
            "cost": self.cost,
            "pitch_rms_deg": float(math.sqrt(self.metrics.mse_pitch)),
            "terminated": self.terminated,
            "fallbacks": int(self.stats.get("fallbacks", 0)),
            "clipped": int(self.stats.get("clipped", 0)),
        }


def evaluate(
    name: str, env_kwargs: dict[str, Any], seeds: Sequence[int], **overrides: Any
) -> list[Episode]:
    """Episodes of agent ``name`` (with ``overrides``) on ``gym.make(..., **env_kwargs)``."""
    from rov_gym.baselines import make_agent

    env = gym.make("PoseiBoT-Depth-v0", **env_kwargs)
    agent = make_agent(name, env, **overrides)
    config = env.unwrapped.config
    out = []
    for s in seeds:
        record = run_episode(agent, env, s)
        out.append(Episode(record, episode_metrics(record, config)))
    return out


def pooled(episodes: Sequence[Episode]) -> dict[str, float]:
    """Figures over several episodes: mean MSE and cost, RMS pooled over all steps."""
    return {
        "mse_z": float(np.mean([e.mse_z for e in episodes])),
        "rms_t3_t4": float(np.sqrt(np.mean([e.rms_t3_t4**2 for e in episodes]))),
        "cost": float(np.mean([e.cost for e in episodes])),
        "n_episodes": len(episodes),
    }


def critically_damped_kd(kp: float) -> float:
    """``K_d = 2 sqrt(K_p (m - Z_wdot))`` (N s/m): damping ratio 1 on the appendix's heave mass."""
    return 2.0 * math.sqrt(kp * HEAVE_MASS)


def _pd_row(kp: float, noise: float, seeds: Sequence[int]) -> dict[str, float]:
    kwargs = dict(PAPER_ENV_KWARGS, sensor={"depth_noise_std": noise})
    return pooled(evaluate("pd", kwargs, seeds, kp=kp, kd=critically_damped_kd(kp)))


def calibrate(
    seeds: Sequence[int] = TUNING_SEEDS, rounds: int = 2, verbose: bool = False
) -> dict[str, float]:
    """Re-derive :data:`PAPER_PD_KP` and :data:`PAPER_DEPTH_NOISE_STD` (see the module docstring).

    Secant steps: on ``log K_p`` against ``log MSE`` (the MSE falls about as
    ``K_p^-2``), then on the noise against the RMS (about linear).
    """
    target_mse = PAPER_TABLES["PD"]["mse_z"]
    target_rms = PAPER_TABLES["PD"]["rms_t3_t4"]
    kp, noise = 20.0, 0.02
    for _ in range(rounds):
        x0, f0 = math.log(kp), math.log(_pd_row(kp, noise, seeds)["mse_z"])
        x1 = x0 + math.log(1.5)
        for _ in range(6):
            f1 = math.log(_pd_row(math.exp(x1), noise, seeds)["mse_z"])
            if abs(f1 - math.log(target_mse)) < 1e-3 or f1 == f0:
                break
            x0, x1, f0 = x1, x1 + (math.log(target_mse) - f1) * (x1 - x0) / (f1 - f0), f1
        kp = math.exp(x1)
        y0, g0 = noise, _pd_row(kp, noise, seeds)["rms_t3_t4"]
        y1 = noise * 1.2
        for _ in range(6):
            g1 = _pd_row(kp, y1, seeds)["rms_t3_t4"]
            if abs(g1 - target_rms) < 1e-3 * target_rms or g1 == g0:
                break
            y0, y1, g0 = y1, y1 + (target_rms - g1) * (y1 - y0) / (g1 - g0), g1
        noise = y1
        if verbose:
            print(f"round: kp = {kp:.3f} N/m, depth_noise_std = {noise:.5f} m")
    row = _pd_row(kp, noise, seeds)
    return {"kp": kp, "kd": critically_damped_kd(kp), "depth_noise_std": noise, **row}


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rov_gym.baselines.paper_protocol --calibrate``: re-run the calibration and print it."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calibrate", action="store_true", help="re-run the calibration")
    args = parser.parse_args(argv)
    if args.calibrate:
        result = calibrate(verbose=True)
        print({k: round(v, 5) if isinstance(v, float) else v for k, v in result.items()})
    else:
        print({"PAPER_ENV_KWARGS": PAPER_ENV_KWARGS, "PAPER_PD_GAINS": PAPER_PD_GAINS})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
