"""rov_gym.stats: the bootstrap interval over seeds, the IQM and the stratified bootstrap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rov_gym.stats import bootstrap_mean_ci, iqm, stratified_bootstrap_ci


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


def test_stratified_bootstrap_resamples_runs_and_their_episodes():
    runs = [[1.0, 2.0, 3.0], [2.0, 2.0, 2.0], [10.0, 10.0, 10.0], [3.0, 4.0, 5.0]]
    value, (lo, hi) = stratified_bootstrap_ci(runs)
    assert value == iqm([2.0, 2.0, 10.0, 4.0]) == 3.0  # IQM of the run means
    assert lo <= value <= hi and hi <= 10.0
    assert stratified_bootstrap_ci(runs) == (value, (lo, hi))
    # identical runs: only the episodes vary, and they are resampled too
    same = [[1.0, 2.0, 3.0]] * 4
    v, (a, b) = stratified_bootstrap_ci(same)
    assert v == 2.0 and a < 2.0 < b
    # constant episodes and identical runs: nothing to resample
    assert stratified_bootstrap_ci([[2.0, 2.0]] * 3) == (2.0, (2.0, 2.0))
    assert stratified_bootstrap_ci([[1.0, 3.0]]) == (2.0, None)
    with pytest.raises(ValueError, match=r"\(runs, episodes\) table"):
        stratified_bootstrap_ci([1.0, 2.0])
