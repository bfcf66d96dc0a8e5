"""rov_gym.stats: the bootstrap interval over seeds, the IQM and the stratified bootstrap."""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np
import pytest

from rov_gym.stats import (
    bootstrap_mean_ci,
    iqm,
    paired_comparison,
    probability_of_improvement,
    resampled_run_means,
    seed_paired_probability_of_improvement,
    stratified_bootstrap_ci,
)


def test_iqm_trims_a_quarter_at_each_end():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == 4.5  # mean of 3..6
    assert iqm([1, 2, 3, 4, 5, 6, 7, 1000]) == 4.5  # an outlier is trimmed
    assert iqm([1, 2, 3]) == 2.0  # int(0.75) = 0: nothing trimmed
    assert iqm([5, 1, 9, 3, 7]) == pytest.approx((3 + 5 + 7) / 3)  # int(1.25) = 1, unsorted input
    np.testing.assert_allclose(iqm([[1, 2, 3, 4], [4, 3, 2, 10]], axis=1), [2.5, 3.5])
    with pytest.raises(ValueError):
        iqm([])


def test_bootstrap_interval_of_the_mean():
    rng = np.random.default_rng(0)
    x = rng.normal(2.0, 1.0, 400)
    mean, (lo, hi) = bootstrap_mean_ci(x)
    assert mean == pytest.approx(x.mean(), rel=0, abs=1e-15)
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)  # the normal approximation
    assert lo < mean < hi
    assert (hi - lo) / 2 == pytest.approx(half, rel=0.1)
    assert bootstrap_mean_ci(x) == (mean, (lo, hi))  # fixed seed: bit for bit


def test_bootstrap_interval_stays_within_the_values():
    # a large spread beside the mean: a t interval would go below zero, the bootstrap cannot
    x = [0.001, 0.002, 0.001, 0.5]
    mean, (lo, hi) = bootstrap_mean_ci(x)
    assert 0.001 <= lo < mean < hi <= 0.5
    assert mean - 3.18 * np.std(x, ddof=1) / 2 < 0.0  # what the t interval would give
    assert bootstrap_mean_ci([3.0]) == (3.0, None)
    m, (a, b) = bootstrap_mean_ci([1.0, math.inf])
    assert math.isinf(m) and math.isnan(a) and math.isnan(b)
    with pytest.raises(ValueError):
        bootstrap_mean_ci([])


def test_stratified_bootstrap_resamples_runs_and_the_shared_seeds():
    runs = [[1.0, 2.0, 3.0], [2.0, 2.0, 2.0], [10.0, 10.0, 10.0], [3.0, 4.0, 5.0]]
    value, (lo, hi) = stratified_bootstrap_ci(runs)
    assert value == iqm([2.0, 2.0, 10.0, 4.0]) == 3.0  # IQM of the run means
    assert lo <= value <= hi and hi <= 10.0
    assert stratified_bootstrap_ci(runs) == (value, (lo, hi))
    # identical runs: only the seeds vary, and they are resampled
    same = [[1.0, 2.0, 3.0]] * 4
    v, (a, b) = stratified_bootstrap_ci(same)
    assert v == 2.0 and a < 2.0 < b
    # constant episodes and identical runs: nothing varies
    assert stratified_bootstrap_ci([[2.0, 2.0]] * 3) == (2.0, (2.0, 2.0))
    # one run: the seed bootstrap; one run and one seed: nothing to resample
    v, (a, b) = stratified_bootstrap_ci([[1.0, 3.0]])
    assert v == 2.0 and a == 1.0 and b == 3.0
    assert stratified_bootstrap_ci([[1.5]]) == (1.5, None)
    with pytest.raises(ValueError, match=r"\(runs, episodes\) table"):
        stratified_bootstrap_ci([1.0, 2.0])


def _naive_interval(x: np.ndarray, resamples: int, rng: np.random.Generator) -> tuple:
    """Runs resampled and, within each, its episodes independently: the shared seed effect
    averages away (the scheme the joint resampling replaces)."""
    m, e = x.shape
    pick = rng.integers(0, m, (resamples, m))
    eps = rng.integers(0, e, (resamples, m, e))
    stats = iqm(x[pick[:, :, None], eps].mean(axis=2), axis=1)
    return tuple(np.quantile(stats, [0.025, 0.975]))


def test_the_run_interval_covers_when_the_runs_share_their_seeds():
    # known truth: cost = 1 + seed effect (sd 0.3) + run effect (sd 0.05) + noise (sd 0.02),
    # 5 runs on the same 20 seeds; the population IQM of the runs' expected costs is 1
    rng = np.random.default_rng(7)
    reps, hits, naive = 300, 0, 0
    for _ in range(reps):
        x = (1.0 + rng.normal(0, 0.3, 20)[None, :] + rng.normal(0, 0.05, 5)[:, None]
             + rng.normal(0, 0.02, (5, 20)))  # fmt: skip
        _, (lo, hi) = stratified_bootstrap_ci(x, resamples=400)
        hits += lo <= 1.0 <= hi
        a, b = _naive_interval(x, 400, rng)
        naive += a <= 1.0 <= b
    assert hits / reps >= 0.90
    assert naive / reps < 0.80  # the independent resampling of episodes undercovers


def test_the_paired_difference_covers_and_keeps_the_pairing():
    # two agents on the same seeds: a large shared seed effect (sd 0.3) cancels in the paired
    # difference; the true difference of the expected costs is -0.02
    rng = np.random.default_rng(8)
    reps, hits, widths = 300, 0, []
    for _ in range(reps):
        seed = rng.normal(0, 0.3, 20)
        x = 1.0 + seed[None, :] + rng.normal(0, 0.01, 5)[:, None] + rng.normal(0, 0.02, (5, 20))
        y = 1.02 + seed[None, :] + rng.normal(0, 0.02, (1, 20))
        out = paired_comparison(x, y, resamples=400)
        lo, hi = out["difference_ci95"]
        hits += lo <= -0.02 <= hi
        widths.append(hi - lo)
    assert hits / reps >= 0.90
    assert np.median(widths) < 0.05  # unpaired, the seed effect alone would span ~0.25


def test_resampled_run_means_draw_the_seeds_once_for_every_table():
    x = np.array([[0.0, 10.0, 100.0], [1.0, 11.0, 101.0]])
    y = np.array([[0.0, 10.0, 100.0]])
    rx, ry = resampled_run_means([x, y], 50, np.random.default_rng(0))
    assert rx.shape == (50, 2) and ry.shape == (50, 1)
    # run 1 of x is run 0 + 1 on every seed, y is x's run 0: the same seed draw shows it
    assert np.all(np.isin(np.round(rx - ry, 9), [0.0, 1.0]))


def test_paired_comparison_of_hand_built_tables():
    x = [[1.0, 1.0, 3.0], [1.0, 2.0, 2.0], [4.0, 4.0, 4.0]]  # run means 5/3, 5/3, 4
    y = [[2.0, 2.0, 2.0]]
    out = paired_comparison(x, y)
    assert out["x"] == pytest.approx(iqm([5 / 3, 5 / 3, 4.0])) and out["y"] == 2.0
    assert out["difference"] == pytest.approx(out["x"] - 2.0)
    assert out["ratio"] == pytest.approx(out["x"] / 2.0)
    assert out["poi"] == pytest.approx(2 / 3)  # two of three runs cheaper than y
    for k in ("x", "difference", "ratio", "poi"):
        lo, hi = out[f"{k}_ci95"]
        assert lo <= out[k] <= hi
    assert (out["seeds"], out["runs_x"], out["runs_y"]) == (3, 3, 1)
    assert paired_comparison(x, y) == out  # fixed seed: bit for bit
    assert probability_of_improvement(x, y) == (out["poi"], tuple(out["poi_ci95"]))
    with pytest.raises(ValueError, match="same seeds"):
        paired_comparison(x, [[1.0, 2.0]])


def test_the_seed_paired_probability_counts_seeds_and_pairs_of_runs():
    sp = seed_paired_probability_of_improvement
    # two single runs: the fraction of the seeds on which x is cheaper, a tie counts 1/2
    assert sp([[1.0, 3.0]], [[2.0, 2.0]])[0] == 0.5
    assert sp([[1.0, 2.0]], [[2.0, 2.0]])[0] == 0.75
    # two runs of x against one of y: both cheaper on seed 0, neither on seed 1, while
    # their means over the seeds (2.0 each) are both below y's (2.05)
    x, y = [[1.0, 3.0], [1.5, 2.5]], [[2.0, 2.1]]
    value, (lo, hi) = sp(x, y)
    assert value == 0.5 and 0.0 <= lo < 0.5 < hi <= 1.0
    out = paired_comparison(x, y)
    assert out["poi"] == 1.0 and out["poi_seed_paired"] == 0.5
    assert tuple(out["poi_seed_paired_ci95"]) == (lo, hi) and sp(x, y) == (value, (lo, hi))
    # always cheaper, on every seed and run: 1, with nothing else in the interval
    better, worse = [[0.1, 0.2, 0.3], [0.15, 0.25, 0.35]], [[1.0, 0.5, 3.0]]
    assert sp(better, worse) == (1.0, (1.0, 1.0)) and sp(worse, better) == (0.0, (0.0, 0.0))
    assert sp([[1.0]], [[2.0]]) == (1.0, None)


def test_the_seed_paired_probability_is_informative_and_covers():
    # x costs 0.01 more than a deterministic y on average, with a shared seed effect (sd
    # 0.3), a run effect (sd 0.01) and episode noise (sd 0.02 each): the per-seed ratios
    # straddle 1 and the truth is P(N(0.01, 0.01^2 + 2 0.02^2) < 0) = Phi(-1/3)
    truth = NormalDist().cdf(-0.01 / math.sqrt(0.01**2 + 2 * 0.02**2))
    rng = np.random.default_rng(11)
    reps, hits = 300, 0
    for _ in range(reps):
        seed = rng.normal(0, 0.3, 20)
        x = 1.0 + seed + rng.normal(0, 0.01, (5, 1)) + rng.normal(0, 0.02, (5, 20))
        y = 0.99 + seed + rng.normal(0, 0.02, (1, 20))
        ratio = x / y
        assert ratio.min() < 1.0 < ratio.max()
        out = paired_comparison(x, y, resamples=1000)
        lo, hi = out["poi_seed_paired_ci95"]
        assert 0.0 < out["poi_seed_paired"] < 1.0 and 0.0 < hi and lo < 1.0
        hits += lo <= truth <= hi
        # one run of x against y: over runs it is 0 or 1, on seeds it stays informative
        single = paired_comparison(x[:1], y, resamples=200)
        assert single["poi"] in (0.0, 1.0) and 0.0 < single["poi_seed_paired"] < 1.0
    assert hits / reps >= 0.90  # 0.97 measured
