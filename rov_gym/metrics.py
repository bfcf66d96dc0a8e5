"""Every figure of an episode, from its record: one name and one definition everywhere.

The leaderboard, the training evaluations and learning curves, the paper protocol and
``rov_gym.train.compare`` all compute their figures here, from the
:class:`~rov_gym.rollout.EpisodeRecord` of :mod:`rov_gym.rollout`. Per episode (steps
``k = 1 .. n`` after each ``env.step``, ``n`` the steps run, ``N`` the episode's full
length):

- ``cost``: the task cost, the mean per-step cost the reward is built from,
  ``depth_weight e_k^2 + pitch_weight theta_k^2 (deg) + thrust_weight sum_i T_i,k^2`` with
  the weights of the env, plus ``depth_weight * 1 m^2`` for each step lost to an early
  termination, averaged over ``max(N, n)``: the negated mean reward.
- ``mse_z`` (m^2): mean of ``(z_k - z_ref,k)^2``, the true CG depth against the reference
  (Tables II and IV).
- ``mse_pitch`` (deg^2): mean of ``theta_k^2`` in degrees (Table IV).
- ``rms_t3``, ``rms_t4`` (N): RMS of the produced thrust of T3 and T4 (Table V).
- ``rms_trim`` (N): RMS over T3 and T4 of the produced thrust's deviation from the hover
  trim of the nominal model, ``sqrt(mean ((T3 - T3_0)^2 + (T4 - T4_0)^2) / 2)``: the
  paper's ``u = tau - tau0``, Table III's "T3-T4" figure (:func:`rov_gym.dynamics.hover_trim`;
  the paper's neutrally buoyant model has no trim, ours is 4.3 N buoyant).
- ``max_abs_ez`` (m): largest ``|z_k - z_ref,k|``.
- ``saturation`` (fraction of steps, printed in percent): steps at which at least one
  commanded thruster was at its limit (``|action| >= 0.999`` after clipping to [-1, 1]).
- ``terminated``: whether the episode ended early (the vehicle left the pool).
- ``step_us`` (us): mean wall time of the agent's ``predict`` per step.
- ``step_us_p99`` (us): the 99th percentile of the same per-step times (set against the
  control period, it says whether the controller could run in the loop).
- ``return``: the sum of the rewards (what a learner maximises; ``-cost * N`` when the
  episode runs to its end).

Over episodes, :func:`summarize` gives each metric's mean and a 95 % bootstrap interval
(:func:`rov_gym.stats.bootstrap_mean_ci`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from rov_gym.dynamics import hover_trim
from rov_gym.stats import bootstrap_mean_ci

#: Metrics averaged over episodes, in the order the tables print them.
METRICS = (
    "cost",
    "mse_z",
    "mse_pitch",
    "rms_t3",
    "rms_t4",
    "rms_trim",
    "max_abs_ez",
    "saturation",
    "step_us",
    "step_us_p99",
)
#: Each metric's unit.
UNITS = {
    "cost": "1",
    "mse_z": "m^2",
    "mse_pitch": "deg^2",
    "rms_t3": "N",
    "rms_t4": "N",
    "rms_trim": "N",
    "max_abs_ez": "m",
    "saturation": "fraction",
    "step_us": "us",
    "step_us_p99": "us",
    "return": "1",
}
#: Metrics that are wall times, not results: left out of sort keys and of reproducibility.
TIMING_METRICS = ("step_us", "step_us_p99")
#: |action| at or above this counts as a saturated command.
SATURATION_LEVEL = 0.999
_DEG = 180.0 / math.pi


@dataclass(frozen=True)
class EpisodeMetrics:
    """The metrics of one episode (module docstring for definitions and units)."""

    seed: int
    steps: int
    cost: float
    mse_z: float
    mse_pitch: float
    rms_t3: float
    rms_t4: float
    rms_trim: float
    max_abs_ez: float
    saturation: float
    terminated: bool
    termination_reason: str
    step_us: float
    episode_return: float
    step_us_p99: float = math.nan

    def as_dict(self) -> dict:
        """The fields as a plain dict (``return`` under its own name)."""
        d = asdict(self)
        d["return"] = d.pop("episode_return")
        return d


def episode_metrics(record: Any, config: Any) -> EpisodeMetrics:
    """The metrics of one episode from its :class:`~rov_gym.rollout.EpisodeRecord`.

    ``config`` is the env's :class:`~rov_gym.config.TaskConfig` (``env.unwrapped.config``):
    the episode length, the reward weights and the nominal vehicle whose hover trim
    ``rms_trim`` is taken about.
    """
    n = record.steps
    if n == 0:
        raise ValueError("an episode needs at least one step")
    e = record.depth - record.depth_ref
    th = record.pitch * _DEG
    t = record.thrust
    a = np.clip(record.actions, -1.0, 1.0)
    t0 = hover_trim(config.vehicle)
    e2, th2, t2 = e * e, th * th, t * t
    step_cost = (
        config.depth_weight * e2 + config.pitch_weight * th2 + config.thrust_weight * t2.sum(axis=1)
    )
    n_steps = int(record.n_steps)
    lost = max(0, n_steps - n) if record.terminated else 0
    cost = (float(step_cost.sum()) + config.depth_weight * 1.0 * lost) / max(n_steps, n)
    return EpisodeMetrics(
        seed=int(record.seed),
        steps=n,
        cost=cost,
        mse_z=float(e2.mean()),
        mse_pitch=float(th2.mean()),
        rms_t3=math.sqrt(float(t2[:, 2].mean())),
        rms_t4=math.sqrt(float(t2[:, 3].mean())),
        rms_trim=math.sqrt(float(((t[:, 2:4] - t0[2:4]) ** 2).mean())),
        max_abs_ez=float(np.abs(e).max()),
        saturation=float((np.abs(a).max(axis=1) >= SATURATION_LEVEL).mean()),
        terminated=bool(record.terminated),
        termination_reason=str(record.termination_reason),
        step_us=1e6 * float(np.mean(record.step_seconds)),
        episode_return=float(np.sum(record.rewards)),
        step_us_p99=1e6 * float(np.percentile(record.step_seconds, 99)),
    )


@dataclass(frozen=True)
class Summary:
    """One agent on one scenario over its episodes: each metric's mean and 95 % interval."""

    agent: str
    scenario: str
    scenario_version: int
    episodes: int
    seeds: tuple
    means: dict
    ci95: dict
    early_terminations: int
    per_episode: tuple = ()
    """Every episode's metrics (:class:`EpisodeMetrics`), in seed order."""

    def row(self) -> dict:
        """The JSON row: ``agent``, ``scenario``, ``episodes``, each metric and ``<metric>_ci95``."""
        out: dict = {
            "agent": self.agent,
            "scenario": self.scenario,
            "scenario_version": self.scenario_version,
            "episodes": self.episodes,
        }
        for m in METRICS:
            out[m] = self.means[m]
            ci = self.ci95[m]
            out[f"{m}_ci95"] = None if ci is None else [ci[0], ci[1]]
        out["early_terminations"] = self.early_terminations
        return out


def summarize(
    agent: str, scenario: str, scenario_version: int, episodes: Sequence[EpisodeMetrics]
) -> Summary:
    """Summarise one agent's episodes on one scenario (mean and 95 % bootstrap interval)."""
    if not episodes:
        raise ValueError(f"no episodes of {agent!r} on {scenario!r}")
    eps = sorted(episodes, key=lambda m: m.seed)
    means, cis = {}, {}
    for m in METRICS:
        means[m], cis[m] = bootstrap_mean_ci([getattr(ep, m) for ep in eps])
    return Summary(
        agent=agent,
        scenario=scenario,
        scenario_version=scenario_version,
        episodes=len(eps),
        seeds=tuple(ep.seed for ep in eps),
        means=means,
        ci95=cis,
        early_terminations=sum(ep.terminated for ep in eps),
        per_episode=tuple(eps),
    )


def pooled_rms(values: Sequence[float]) -> float:
    """The RMS over several episodes of equal length from their RMS values."""
    v = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(v * v)))
