"""Consistency of a Kalman filter: normalized innovation squared and a whiteness test.

A filter whose model and noise covariances are right produces innovations
``nu_k = y_k - C x^-_k`` that are zero-mean, white, with covariance ``S_k``
(Bar-Shalom, Li and Kirubarajan, *Estimation with Applications to Tracking and
Navigation*, 2001, sec. 5.4). Per scalar measurement the normalized innovation
``epsilon_k = nu_k / sqrt(s_k)`` then has unit variance: its mean square, the
**normalized innovation squared** (NIS), is near 1, and its autocorrelation vanishes at
every lag. Whiteness is tested with the Ljung-Box statistic (Ljung and Box, Biometrika
65, 1978):

.. math::  Q(h) = n (n + 2) \\sum_{k=1}^{h} \\frac{\\hat\\rho_k^2}{n - k},

which for white innovations is chi-square with ``h`` degrees of freedom; ``Q(10)`` above
its 95 % quantile (18.31) rejects whiteness. A negative lag-1 autocorrelation means the
filter follows the measurement too closely (too much process noise for its
measurement noise), a positive one that it lags it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: Lags of the reported Ljung-Box statistic.
LJUNG_BOX_LAGS = 10


def autocorrelation(x: np.ndarray, lags: int) -> np.ndarray:
    """Sample autocorrelation ``rho_1 .. rho_lags`` of ``x`` (mean removed)."""
    x = np.asarray(x, dtype=float)
    x = x - x.mean()
    den = float(x @ x)
    if x.size <= lags or den == 0.0:
        return np.full(lags, math.nan)
    return np.array([float(x[k:] @ x[:-k]) / den for k in range(1, lags + 1)])


def ljung_box(x: np.ndarray, lags: int = LJUNG_BOX_LAGS) -> float:
    """The Ljung-Box statistic ``Q(lags)`` of the sequence ``x`` (module docstring)."""
    n = np.asarray(x).size
    rho = autocorrelation(x, lags)
    k = np.arange(1, lags + 1)
    return float(n * (n + 2) * np.sum(rho**2 / (n - k)))


def chi2_quantile_95(dof: int) -> float:
    """The 95 % quantile of the chi-square law with ``dof`` degrees of freedom."""
    from scipy.stats import chi2

    return float(chi2.ppf(0.95, dof))


class InnovationMonitor:
    """Collects one episode's normalized innovations per channel and summarizes them.

    Parameters
    ----------
    channels:
        Names of the scalar measurements, in the filter's order.
    """

    def __init__(self, channels: tuple) -> None:
        self.channels = tuple(channels)
        self._rows: list[np.ndarray] = []
        self._used: list[np.ndarray] = []

    def clear(self) -> None:
        """Forget the recorded innovations (episode start)."""
        self._rows, self._used = [], []

    def record(self, normalized: np.ndarray, used: np.ndarray) -> None:
        """One step's normalized innovations and which measurements were used (not gated)."""
        self._rows.append(np.array(normalized, dtype=float))
        self._used.append(np.array(used, dtype=bool))

    def statistics(self, lags: int = LJUNG_BOX_LAGS) -> dict[str, Any]:
        """Per channel: ``nis`` (mean normalized innovation squared), ``lag1`` autocorrelation,
        ``ljung_box`` ``Q(lags)``, its 95 % ``threshold``, ``white`` (Q below it) and ``n``."""
        out: dict[str, Any] = {}
        threshold = chi2_quantile_95(lags)
        if not self._rows:
            return {c: {"n": 0} for c in self.channels}
        e, used = np.vstack(self._rows), np.vstack(self._used)
        for i, c in enumerate(self.channels):
            x = e[used[:, i], i]
            q = ljung_box(x, lags) if x.size > lags + 1 else math.nan
            out[c] = {
                "n": int(x.size),
                "nis": float(np.mean(x**2)) if x.size else math.nan,
                "lag1": float(autocorrelation(x, 1)[0]) if x.size > 2 else math.nan,
                "ljung_box": q,
                "threshold": threshold,
                "white": bool(q < threshold),
            }
        return out
