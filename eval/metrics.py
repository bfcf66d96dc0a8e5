"""The leaderboard's metrics: per episode from its recorded steps, then over seeds with 95 % CIs.

Per episode (steps ``k = 1 .. n`` after each ``env.step``, ``n`` the steps run):

- ``cost``: the task cost, the mean per-step cost the reward is built from,
  ``depth_weight e_k^2 + pitch_weight theta_k^2 (deg) + thrust_weight sum_i T_i,k^2`` with
  the weights read from the env, plus ``depth_weight * 1 m^2`` for each step lost to an
  early termination, averaged over the episode's full length: the negated mean reward.
- ``mse_z`` (m^2): mean of ``(z_k - z_ref,k)^2``, the true CG depth against the reference
  (Tables II and IV).
- ``mse_pitch`` (deg^2): mean of ``theta_k^2`` in degrees (Table IV).
- ``rms_t3``, ``rms_t4`` (N): RMS of the produced thrust of T3 and T4 (Table V).
- ``rms_trim`` (N): RMS over T3 and T4 of the produced thrust's deviation from the hover
  trim ``T_0`` of the nominal model, ``sqrt(mean ((T3 - T3_0)^2 + (T4 - T4_0)^2) / 2)``:
  the paper's ``u = tau - tau0``, so Table III's "T3-T4" figure (the trim is the thrust
  that holds the level vehicle at rest, :func:`hover_trim`; the paper's neutrally buoyant
  model has none, ours is 4.3 N buoyant, about 2.15 N per thruster).
- ``max_abs_ez`` (m): largest ``|z_k - z_ref,k|``.
- ``saturation``: fraction of steps at which at least one commanded thruster was at its
  limit (``|action| >= 0.999`` after the env's clipping to [-1, 1]).
- ``terminated``: whether the episode ended early (the vehicle left the pool).
- ``step_us`` (us): mean wall time of the agent's ``predict`` per step.

Over seeds every metric is summarised by its mean and a two-sided 95 % confidence
interval from the t distribution with ``n - 1`` degrees of freedom,
``mean +- t_{0.975, n-1} s / sqrt(n)``; with one seed the interval is undefined (None).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

#: Metrics averaged over seeds, in the order the tables print them.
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
)
#: Metrics that are wall times, not results: left out of sort keys and of reproducibility.
TIMING_METRICS = ("step_us",)
#: |action| at or above this counts as a saturated command.
SATURATION_LEVEL = 0.999
_DEG = 180.0 / math.pi

# t_{0.975, df} for df = 1..30 (to 12 digits); beyond, a Cornish-Fisher expansion.
_T975 = (
    12.706204736175,
    4.302652729749,
    3.182446305284,
    2.776445105198,
    2.570581835636,
    2.446911851145,
    2.364624251593,
    2.306004135204,
    2.262157162798,
    2.228138851986,
    2.200985160092,
    2.178812829667,
    2.160368656463,
    2.144786687918,
    2.13144954556,
    2.119905299221,
    2.109815577833,
    2.100922040241,
    2.093024054408,
    2.085963447266,
    2.079613844728,
    2.073873067904,
    2.068657610419,
    2.063898561628,
    2.059538552753,
    2.055529438643,
    2.05183051648,
    2.048407141795,
    2.045229642133,
    2.042272456301,
)
_Z975 = 1.959963984540054


def t_quantile_975(df: int) -> float:
    """The 0.975 quantile of Student's t distribution with ``df >= 1`` degrees of freedom.

    Exact (to 12 digits) up to 30 degrees of freedom; above, the Cornish-Fisher
    expansion around the normal quantile, whose error there is below 1e-6.
    """
    if df < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {df}")
    if df <= len(_T975):
        return _T975[df - 1]
    z = _Z975
    g1 = (z**3 + z) / 4.0
    g2 = (5 * z**5 + 16 * z**3 + 3 * z) / 96.0
    g3 = (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / 384.0
    g4 = (79 * z**9 + 776 * z**7 + 1482 * z**5 - 1920 * z**3 - 945 * z) / 92160.0
    return z + g1 / df + g2 / df**2 + g3 / df**3 + g4 / df**4


def mean_ci95(values: Sequence[float]) -> tuple[float, tuple[float, float] | None]:
    """Mean of ``values`` and its two-sided 95 % t confidence interval (None for one value).

    Parameters
    ----------
    values : sequence of float
        One value per seed.

    Returns
    -------
    mean : float
    interval : (lo, hi) or None
        ``mean -+ t_{0.975, n-1} s / sqrt(n)`` with ``s`` the sample standard deviation.
    """
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("no values to summarise")
    mean = float(x.mean())
    if x.size == 1:
        return mean, None
    half = t_quantile_975(x.size - 1) * float(x.std(ddof=1)) / math.sqrt(x.size)
    return mean, (mean - half, mean + half)


def hover_trim(vehicle: Any) -> np.ndarray:
    """Thrusts T1..T4 (N) that hold the level vehicle at rest with T3 and T4: ``tau_0 = g(eta_0)``.

    Eq. (3) at rest: the vertical thrusters cancel the net buoyancy ``B - W`` in heave
    and leave no pitch moment (least squares over the heave and pitch rows of the
    thrust map ``L``). The leaderboard takes it from the nominal model
    (``env.vehicle``), the one the controllers know.
    """
    from rov_gym.dynamics import restoring_forces

    g = restoring_forces(vehicle, np.zeros(6))
    rows = [2, 4]  # heave Z and pitch M
    lmap = np.asarray(vehicle.thrust_map)[:, 2:4]
    out = np.zeros(4)
    out[2:4] = np.linalg.lstsq(lmap[rows], g[rows], rcond=None)[0]
    return out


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
    termination_reason: str | None
    step_us: float

    def as_dict(self) -> dict:
        """The fields as a plain dict."""
        return asdict(self)


def episode_metrics(
    *,
    seed: int,
    depth: Sequence[float],
    depth_ref: Sequence[float],
    pitch: Sequence[float],
    thrust: Sequence[Sequence[float]],
    actions: Sequence[Sequence[float]],
    step_seconds: Sequence[float],
    n_steps: int,
    depth_weight: float,
    pitch_weight: float,
    thrust_weight: float,
    terminated: bool = False,
    termination_reason: str | None = None,
    trim: Sequence[float] | None = None,
) -> EpisodeMetrics:
    """Metrics of one episode from what was recorded after each step.

    Parameters
    ----------
    seed : int
        The episode's seed.
    depth, depth_ref, pitch : sequence of float, length n
        True CG depth (m), reference depth (m) and true pitch (rad) after each step
        (``info["depth"]``, ``info["depth_ref"]``, ``info["pitch"]``).
    thrust : (n, 4) array
        Produced thrust of T1..T4 (N) after each step (``info["thrust"]``).
    actions : (n, n_act) array
        The agent's normalized commands, before the env's clipping.
    step_seconds : sequence of float, length n
        Wall time of the agent's ``predict`` at each step (s).
    n_steps : int
        The episode's full length in steps (``env.n_steps``); steps after an early
        termination cost ``depth_weight * 1 m^2`` each, as in the env's reward.
    depth_weight, pitch_weight, thrust_weight : float
        The env's reward weights.
    terminated : bool
        Whether the episode ended early.
    termination_reason : str or None
        ``info["termination_reason"]`` of the last step.
    trim : sequence of 4 float, optional
        Hover trim thrusts T1..T4 (N) that ``rms_trim`` is taken about (default zero).
    """
    z = np.asarray(depth, dtype=float)
    n = z.size
    if n == 0:
        raise ValueError("an episode needs at least one step")
    e = z - np.asarray(depth_ref, dtype=float)
    th = np.asarray(pitch, dtype=float) * _DEG
    t = np.asarray(thrust, dtype=float).reshape(n, 4)
    a = np.clip(np.asarray(actions, dtype=float).reshape(n, -1), -1.0, 1.0)
    t0 = np.zeros(4) if trim is None else np.asarray(trim, dtype=float).reshape(4)
    if not (e.size == th.size == len(step_seconds) == n):
        raise ValueError("depth, depth_ref, pitch and step_seconds must have the same length")
    e2, th2, t2 = e * e, th * th, t * t
    step_cost = depth_weight * e2 + pitch_weight * th2 + thrust_weight * t2.sum(axis=1)
    lost = max(0, int(n_steps) - n) if terminated else 0
    cost = (float(step_cost.sum()) + depth_weight * 1.0 * lost) / max(int(n_steps), n)
    return EpisodeMetrics(
        seed=int(seed),
        steps=n,
        cost=cost,
        mse_z=float(e2.mean()),
        mse_pitch=float(th2.mean()),
        rms_t3=math.sqrt(float(t2[:, 2].mean())),
        rms_t4=math.sqrt(float(t2[:, 3].mean())),
        rms_trim=math.sqrt(float(((t[:, 2:4] - t0[2:4]) ** 2).mean())),
        max_abs_ez=float(np.abs(e).max()),
        saturation=float((np.abs(a).max(axis=1) >= SATURATION_LEVEL).mean()),
        terminated=bool(terminated),
        termination_reason=termination_reason,
        step_us=1e6 * float(np.mean(step_seconds)),
    )


def metrics_for_env(env: Any, **recorded: Any) -> EpisodeMetrics:
    """:func:`episode_metrics` with the episode length, cost weights and trim read from ``env``.

    ``recorded`` holds the per-episode arguments (``seed``, ``depth``, ``depth_ref``,
    ``pitch``, ``thrust``, ``actions``, ``step_seconds``, ``terminated``,
    ``termination_reason``).
    """
    base = env.unwrapped
    return episode_metrics(
        n_steps=base.n_steps,
        depth_weight=base.depth_weight,
        pitch_weight=base.pitch_weight,
        thrust_weight=base.thrust_weight,
        trim=hover_trim(base.vehicle),
        **recorded,
    )


@dataclass(frozen=True)
class Summary:
    """One agent on one scenario over its seeds: each metric's mean and 95 % CI."""

    agent: str
    scenario: str
    scenario_version: int
    episodes: int
    seeds: tuple
    means: dict
    ci95: dict
    early_terminations: int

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
    """Summarise one agent's episodes on one scenario (mean and 95 % t CI per metric)."""
    if not episodes:
        raise ValueError(f"no episodes of {agent!r} on {scenario!r}")
    eps = sorted(episodes, key=lambda m: m.seed)
    means, cis = {}, {}
    for m in METRICS:
        means[m], cis[m] = mean_ci95([getattr(ep, m) for ep in eps])
    return Summary(
        agent=agent,
        scenario=scenario,
        scenario_version=scenario_version,
        episodes=len(eps),
        seeds=tuple(ep.seed for ep in eps),
        means=means,
        ci95=cis,
        early_terminations=sum(ep.terminated for ep in eps),
    )
