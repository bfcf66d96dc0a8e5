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
  mean of the runs' scores and :func:`stratified_bootstrap_ci` its 95 % interval from the
  stratified bootstrap: runs are resampled with replacement within each task (here: each
  scenario is scored separately, so one stratum), each run keeping its per-seed episodes.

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


def stratified_bootstrap_ci(
    runs: Sequence[Sequence[float]],
    level: float = 0.95,
    resamples: int = RESAMPLES,
) -> tuple[float, tuple[float, float] | None]:
    """The IQM over training runs and its stratified-bootstrap interval.

    Parameters
    ----------
    runs:
        One sequence per training run, all of the same length: that run's per-episode
        scores on the same evaluation seeds. Each run is scored by its episodes' mean.
    level:
        Coverage of the interval.

    Returns
    -------
    (IQM of the run means, (lo, hi)): the interval resamples the runs with replacement
    and, within each resampled run, its episodes, and recomputes the IQM; ``None`` with a
    single run.
    """
    x = np.asarray(runs, dtype=float)
    if x.ndim != 2 or x.shape[1] == 0:
        raise ValueError(f"runs must be a (runs, episodes) table, got shape {x.shape}")
    value = iqm(x.mean(axis=1))
    m, e = x.shape
    if m == 1:
        return value, None
    if not np.all(np.isfinite(x)):
        return value, (math.nan, math.nan)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    pick = rng.integers(0, m, (resamples, m))
    episodes = rng.integers(0, e, (resamples, m, e))
    means = x[pick[:, :, None], episodes].mean(axis=2)
    stats = iqm(means, axis=1)
    lo, hi = np.quantile(stats, [(1 - level) / 2, (1 + level) / 2])
    return value, (float(lo), float(hi))


# ------------------------------------------------------------- probability of improvement
def _pairwise_wins(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``S[i, j, s]``: 1 where ``x[i, s] < y[j, s]``, 0.5 where equal, 0 where greater."""
    a, b = x[:, None, :], y[None, :, :]
    return (a < b).astype(float) + 0.5 * (a == b)


def probability_of_improvement(
    x: Sequence[Sequence[float]],
    y: Sequence[Sequence[float]],
    level: float = 0.95,
    resamples: int = RESAMPLES,
) -> tuple[float, tuple[float, float] | None]:
    """The probability that ``x`` improves on ``y`` when lower is better, paired by seed,
    and its stratified-bootstrap interval.

    rliable's probability of improvement (Agarwal et al., NeurIPS 2021, Sec. 4.3) is the
    Mann-Whitney statistic of two algorithms' runs on a task. For costs, lower is better,
    so it counts the pairs where ``x`` is *lower*; pairing the episodes by evaluation seed
    ``s`` gives

    .. math::

        P(X < Y) = \\frac{1}{m k e} \\sum_{i=1}^{m} \\sum_{j=1}^{k} \\sum_{s=1}^{e}
            S(x_{i,s}, y_{j,s}),\\qquad
        S(a, b) = \\begin{cases} 1 & a < b \\\\ 1/2 & a = b \\\\ 0 & a > b \\end{cases}

    over the ``m`` runs of ``x``, the ``k`` runs of ``y`` and the ``e`` seeds both were
    scored on: rliable's statistic with the seeds as its tasks. 0.5 is a tie; 1.0 means
    every run of ``x`` beat every run of ``y`` on every seed.

    Parameters
    ----------
    x, y:
        ``(runs, seeds)`` tables of per-episode costs, column ``s`` of both on the same
        evaluation seed (a classical agent is one run).
    level:
        Coverage of the interval.
    resamples:
        Bootstrap resamples.

    Returns
    -------
    (P(X < Y), (lo, hi))
        The interval is the percentile interval of the statistic recomputed on resamples
        that draw the runs of ``x``, the runs of ``y`` and the seeds (the same seeds for
        both: the pairing is kept) with replacement, each independently; ``None`` when
        there is nothing to resample (one run each and one seed).
    """
    a, b = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] == 0 or a.shape[1] != b.shape[1]:
        raise ValueError(
            f"x and y must be (runs, seeds) tables on the same seeds, got {a.shape} and {b.shape}"
        )
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("probability of improvement: the costs must be finite")
    wins = _pairwise_wins(a, b)
    value = float(wins.mean())
    m, k, e = wins.shape
    if m == k == e == 1:
        return value, None
    rng = np.random.default_rng(BOOTSTRAP_SEED)

    def counts(n: int) -> np.ndarray:  # (resamples, n): how often each index was drawn
        draws = rng.integers(0, n, (resamples, n))
        rows = np.repeat(np.arange(resamples), n)
        out = np.zeros((resamples, n))
        np.add.at(out, (rows, draws.ravel()), 1.0)
        return out

    # integer counts and wins in halves: sums are exact, so a sweep gives exactly 1.0 or 0.0
    total = np.einsum("bi,bj,bs,ijs->b", counts(m), counts(k), counts(e), wins)
    stats = total / (m * k * e)
    lo, hi = np.quantile(stats, [(1 - level) / 2, (1 + level) / 2])
    return value, (float(lo), float(hi))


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
