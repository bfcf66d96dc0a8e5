"""Interval estimates: over evaluation seeds, and over training runs as rliable recommends.

Two questions, two estimators:

- **One agent over evaluation seeds** (a classical controller, one trained policy):
  :func:`bootstrap_mean_ci` gives the mean and a 95 % percentile-bootstrap interval of
  the mean. A bootstrap interval lies within the values observed, so a quantity that
  cannot be negative (an MSE, an RMS, a cost) never gets a negative lower bound, which a
  symmetric t interval gives whenever the spread is large beside the mean.
- **An agent family over training runs** (several seeds of one algorithm): following
  Agarwal et al., "Deep Reinforcement Learning at the Edge of the Statistical Precipice"
  (NeurIPS 2021), the unit of evidence is a training run. :func:`iqm` is the interquartile
  mean of the runs' scores and :func:`stratified_bootstrap_ci` its 95 % interval. The
  runs are scored on the *same* evaluation seeds, so a seed's effect (an easy or a hard
  draw of the task) is common to every run: each resample draws the seeds with
  replacement once, for every run, and the runs with replacement
  (:func:`resampled_run_means`). Resampling each run's episodes independently would
  average the shared seed effect away and give intervals that are too narrow. Each
  scenario is scored separately: one stratum.
- **Two agents on the same seeds** (:func:`paired_comparison`): the difference and the
  ratio of their scores, rliable's probability of improvement over runs
  (:func:`probability_of_improvement`) and the seed-paired probability that one is
  cheaper on a seed (:func:`seed_paired_probability_of_improvement`), each with an
  interval from resamples that draw the seeds once for both agents (the pairing kept)
  and each agent's runs independently.

Every resampling draws from ``numpy.random.default_rng(seed)`` with a fixed seed, so the
same values give the same interval, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: Bootstrap resamples (the interval's Monte Carlo error is well below its width).
RESAMPLES = 10_000
#: Seed of every bootstrap: the same values always give the same interval.
BOOTSTRAP_SEED = 20211206


def bootstrap_mean_ci(
    values: Sequence[float], level: float = 0.95, resamples: int = RESAMPLES
) -> tuple[float, tuple[float, float] | None]:
    """Mean of ``values`` and the percentile-bootstrap interval of the mean at ``level``.

    Returns ``(mean, (lo, hi))``; with a single value the interval is ``None`` (there is
    no spread to resample). Non-finite values make the mean and the interval non-finite.
    """
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("no values to summarise")
    mean = float(x.mean())
    if x.size == 1:
        return mean, None
    if not np.all(np.isfinite(x)):
        return mean, (math.nan, math.nan)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    idx = rng.integers(0, x.size, (resamples, x.size))
    means = x[idx].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return mean, (float(lo), float(hi))


def iqm(scores, axis: int = -1):
    """Interquartile mean: the mean of the middle 50 % of ``scores`` along ``axis``.

    rliable's definition, ``scipy.stats.trim_mean(scores, 0.25)``: ``int(0.25 n)`` values
    trimmed at each end of the sorted ``n`` values, the rest averaged.
    """
    x = np.sort(np.asarray(scores, dtype=float), axis=axis)
    n = x.shape[axis]
    if n == 0:
        raise ValueError("no scores")
    k = int(0.25 * n)
    out = np.take(x, np.arange(k, n - k), axis=axis).mean(axis=axis)
    return float(out) if np.ndim(out) == 0 else out


def _counts(rng: np.random.Generator, n: int, resamples: int) -> np.ndarray:
    """``(resamples, n)``: how often each of ``n`` indices was drawn, ``n`` draws with
    replacement per resample (integer counts: sums over them are exact)."""
    draws = rng.integers(0, n, (resamples, n))
    out = np.zeros((resamples, n))
    np.add.at(out, (np.repeat(np.arange(resamples), n), draws.ravel()), 1.0)
    return out


def _draws(
    tables: Sequence[np.ndarray], resamples: int, rng: np.random.Generator
) -> tuple[np.ndarray, list[np.ndarray]]:
    """One bootstrap draw for tables on the same seeds: ``(seeds, picks)``. ``seeds`` is
    ``(resamples, seeds)``: each seed's weight (how often it was drawn, over the number of
    seeds), the same for every table; ``picks`` one ``(resamples, runs)`` array of drawn
    run indices per table, drawn independently."""
    e = tables[0].shape[1]
    seeds = _counts(rng, e, resamples) / e  # (B, e) weights, summing to 1
    return seeds, [rng.integers(0, x.shape[0], (resamples, x.shape[0])) for x in tables]


def _run_means(tables: Sequence[np.ndarray], seeds: np.ndarray, picks: list) -> list[np.ndarray]:
    # (B, runs): every run on the drawn seeds, then the drawn runs
    return [np.take_along_axis(seeds @ x.T, p, axis=1) for x, p in zip(tables, picks, strict=True)]


def resampled_run_means(
    tables: Sequence[np.ndarray], resamples: int, rng: np.random.Generator
) -> list[np.ndarray]:
    """Bootstrap resamples of several agents' run means on the same evaluation seeds.

    ``tables`` are ``(runs, seeds)`` arrays whose column ``s`` is the same evaluation seed
    in every table. Each resample draws the seeds with replacement **once, for every table
    and every run** (the seeds are shared, so their common effect is resampled, not
    averaged away, and the pairing between agents is kept), and, independently for each
    table, its runs with replacement. Returns one ``(resamples, runs)`` array per table:
    each drawn run's mean over the drawn seeds.
    """
    return _run_means(tables, *_draws(tables, resamples, rng))


def _interval(stats: np.ndarray, level: float) -> tuple[float, float]:
    if not np.all(np.isfinite(stats)):
        return math.nan, math.nan
    lo, hi = np.quantile(stats, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def _table(runs: Sequence[Sequence[float]], what: str = "runs") -> np.ndarray:
    x = np.asarray(runs, dtype=float)
    if x.ndim != 2 or x.shape[0] == 0 or x.shape[1] == 0:
        raise ValueError(f"{what} must be a (runs, episodes) table, got shape {x.shape}")
    return x


def stratified_bootstrap_ci(
    runs: Sequence[Sequence[float]],
    level: float = 0.95,
    resamples: int = RESAMPLES,
) -> tuple[float, tuple[float, float] | None]:
    """The IQM over training runs and its bootstrap interval, the seeds resampled jointly.

    Parameters
    ----------
    runs:
        One sequence per training run, all of the same length: that run's per-episode
        scores on the same evaluation seeds (column ``s`` is seed ``s`` in every run).
        Each run is scored by its episodes' mean.
    level:
        Coverage of the interval.
    resamples:
        Bootstrap resamples.

    Returns
    -------
    (IQM of the run means, (lo, hi))
        Each resample draws the evaluation seeds with replacement, the same draw for every
        run (:func:`resampled_run_means`), and the runs with replacement, and recomputes
        the IQM of the drawn runs' means over the drawn seeds; the interval is the
        percentile interval of those IQMs. One scenario is one stratum. ``None`` only with
        one run and one seed (nothing to resample); with one run it is the seed bootstrap.
    """
    x = _table(runs)
    value = iqm(x.mean(axis=1))
    if x.size == 1:
        return value, None
    if not np.all(np.isfinite(x)):
        return value, (math.nan, math.nan)
    [means] = resampled_run_means([x], resamples, np.random.default_rng(BOOTSTRAP_SEED))
    return value, _interval(iqm(means, axis=1), level)


# ------------------------------------------------------------- two agents, paired by seed
def _wins(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``P(A < B)`` over all pairs of ``a``'s and ``b``'s entries along the last axis but
    one: ties count 1/2. ``a`` is ``(..., m)``, ``b`` ``(..., k)``; returns ``(...)``."""
    x, y = a[..., :, None], b[..., None, :]
    return ((x < y) + 0.5 * (x == y)).mean(axis=(-2, -1))


def _seed_wins(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(seeds, m, k)``: ``S(a[i, s], b[j, s])`` for every seed ``s`` and every pair of a
    run ``i`` of ``a`` (``(m, seeds)``) and a run ``j`` of ``b`` (``(k, seeds)``): 1 when
    ``a``'s cost is the lower on that seed, 1/2 on a tie, else 0."""
    x, y = a.T[:, :, None], b.T[:, None, :]
    return (x < y) + 0.5 * (x == y)


def _resampled_seed_wins(wins: np.ndarray, seeds: np.ndarray, picks: list) -> np.ndarray:
    """``(resamples,)``: the mean of ``wins`` (:func:`_seed_wins`) over the drawn seeds
    (``seeds``' weights) and over every pair of drawn runs (``picks``, :func:`_draws`)."""
    m, k = wins.shape[1], wins.shape[2]
    cx = (picks[0][:, :, None] == np.arange(m)).sum(axis=1) / m  # (B, m) run weights
    cy = (picks[1][:, :, None] == np.arange(k)).sum(axis=1) / k
    per_seed = np.einsum("bi,sij,bj->bs", cx, wins, cy, optimize=True)
    return (per_seed * seeds).sum(axis=1)


def paired_comparison(
    x: Sequence[Sequence[float]],
    y: Sequence[Sequence[float]],
    level: float = 0.95,
    resamples: int = RESAMPLES,
) -> dict:
    """Agent X against agent Y on the same evaluation seeds, lower scores better.

    Parameters
    ----------
    x, y:
        ``(runs, seeds)`` tables of per-episode scores (task costs), column ``s`` of both
        on the same evaluation seed; a classical agent is one run.

    Returns
    -------
    dict
        ``x`` and ``y``: each agent's IQM over its runs of the run means (a single run: its
        mean over the seeds); ``difference`` ``x - y``; ``ratio`` ``x / y``; ``poi``, the
        probability of improvement ``P(X < Y)`` over runs
        (:func:`probability_of_improvement`); ``poi_seed_paired``, the probability that X
        is cheaper on a random seed for a random pair of runs
        (:func:`seed_paired_probability_of_improvement`); each
        with ``<key>_ci95`` (at ``level``): the percentile interval over resamples that
        draw the seeds once for both agents (the pairing kept) and each agent's runs
        independently (:func:`resampled_run_means`); ``None`` when there is nothing to
        resample (one run each and one seed). ``seeds`` and ``runs_x``/``runs_y``: the
        table sizes.
    """
    a, b = _table(x, "x"), _table(y, "y")
    if a.shape[1] != b.shape[1]:
        raise ValueError(
            f"x and y must be (runs, seeds) tables on the same seeds, got {a.shape} and {b.shape}"
        )
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("paired comparison: the scores must be finite")
    ma, mb = a.mean(axis=1), b.mean(axis=1)
    va, vb, wins = iqm(ma), iqm(mb), _seed_wins(a, b)
    out: dict = {"x": va, "y": vb, "difference": va - vb,
                 "ratio": va / vb if vb != 0 else math.nan, "poi": float(_wins(ma, mb)),
                 "poi_seed_paired": float(wins.mean()), "seeds": int(a.shape[1]),
                 "runs_x": int(a.shape[0]), "runs_y": int(b.shape[0])}  # fmt: skip
    if a.shape[0] == b.shape[0] == a.shape[1] == 1:
        keys = ("x", "y", "difference", "ratio", "poi", "poi_seed_paired")
        return out | {f"{k}_ci95": None for k in keys}
    seeds, picks = _draws([a, b], resamples, np.random.default_rng(BOOTSTRAP_SEED))
    rx, ry = _run_means([a, b], seeds, picks)
    sx, sy = iqm(rx, axis=1), iqm(ry, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = sx / sy
    for key, stats in (("x", sx), ("y", sy), ("difference", sx - sy), ("ratio", ratio),
                       ("poi", _wins(rx, ry)),
                       ("poi_seed_paired", _resampled_seed_wins(wins, seeds, picks))):  # fmt: skip
        out[f"{key}_ci95"] = list(_interval(stats, level))
    return out


def probability_of_improvement(
    x: Sequence[Sequence[float]],
    y: Sequence[Sequence[float]],
    level: float = 0.95,
    resamples: int = RESAMPLES,
) -> tuple[float, tuple[float, float] | None]:
    """The probability that ``x`` improves on ``y`` when lower is better, at the level of
    training runs as rliable defines it, paired by seed, and its bootstrap interval.

    rliable's probability of improvement (Agarwal et al., NeurIPS 2021, Sec. 4.3) on one
    task is the Mann-Whitney statistic of two algorithms' *runs*, each run scored once on
    the task. Here a run's score is its mean cost over the evaluation seeds both agents
    were scored on (the same seeds: the pairing), and lower is better:

    .. math::

        P(X < Y) = \\frac{1}{m k} \\sum_{i=1}^{m} \\sum_{j=1}^{k} S(\\bar x_i, \\bar y_j),\\qquad
        S(a, b) = \\begin{cases} 1 & a < b \\\\ 1/2 & a = b \\\\ 0 & a > b \\end{cases}

    over the ``m`` runs of ``x`` and the ``k`` runs of ``y``. 0.5 is a tie; 1.0 means every
    run of ``x`` is cheaper than every run of ``y``. Against a deterministic agent (one
    run, ``k = 1``) it is the fraction of ``x``'s runs cheaper than that agent on the seeds;
    between two single runs it is 0, 1/2 or 1, the sign of the paired mean difference
    (then :func:`paired_comparison`'s ``difference`` and its interval carry the
    information).

    Returns
    -------
    (P(X < Y), (lo, hi))
        The interval as :func:`paired_comparison` draws it (the seeds once for both, each
        agent's runs independently); ``None`` when there is nothing to resample.
    """
    out = paired_comparison(x, y, level, resamples)
    ci = out["poi_ci95"]
    return out["poi"], None if ci is None else (ci[0], ci[1])


def seed_paired_probability_of_improvement(
    x: Sequence[Sequence[float]],
    y: Sequence[Sequence[float]],
    level: float = 0.95,
    resamples: int = RESAMPLES,
) -> tuple[float, tuple[float, float] | None]:
    """The probability that ``x`` is cheaper than ``y`` on one evaluation seed, for a
    random pair of their runs, and its bootstrap interval (lower is better).

    Where :func:`probability_of_improvement` compares runs by their mean over every seed
    (so that with one or two deterministic agents it can only be 0, 1/2 or 1), this one
    compares episodes on the same seed:

    .. math::

        P_{seed}(X < Y) = \\frac{1}{n m k} \\sum_{s=1}^{n} \\sum_{i=1}^{m} \\sum_{j=1}^{k}
        S(x_{i s}, y_{j s})

    over the ``n`` seeds both were scored on, the ``m`` runs of ``x`` and the ``k`` runs
    of ``y`` (``S`` as in :func:`probability_of_improvement`: 1, 1/2 on a tie, 0). It is
    the chance that, on a random seed of the suite's distribution and a random run of
    each, ``x``'s episode costs less: 0.5 is even, 1.0 means ``x`` is cheaper on every
    seed for every pair of runs. Between two deterministic agents (one run each) it is
    the fraction of the seeds on which ``x`` is cheaper, ties 1/2.

    Returns
    -------
    (P_seed(X < Y), (lo, hi))
        The percentile interval at ``level`` over resamples that draw the seeds with
        replacement once for both agents (the pairing kept) and each agent's runs with
        replacement, independently (the same draws as :func:`paired_comparison`, a
        stratified bootstrap over seeds and runs); ``None`` when there is nothing to
        resample (one run each and one seed).
    """
    out = paired_comparison(x, y, level, resamples)
    ci = out["poi_seed_paired_ci95"]
    return out["poi_seed_paired"], None if ci is None else (ci[0], ci[1])


# ----------------------------------------------------------------- performance profiles
def performance_profile(scores: Sequence[float], thresholds: Sequence[float]) -> np.ndarray:
    """The fraction of ``scores`` at or below each threshold (lower is better).

    rliable's score distribution (Agarwal et al. 2021, Sec. 4.1) for costs:
    :math:`\\hat F(\\tau) = \\frac{1}{N} \\sum_{n} [x_n \\le \\tau]`, one score per run
    and task.
    """
    x = np.sort(np.asarray(scores, dtype=float).ravel())
    if x.size == 0:
        raise ValueError("no scores")
    t = np.asarray(thresholds, dtype=float)
    return np.searchsorted(x, t, side="right") / x.size
