"""noise/chi2.py against scipy.stats (the oracle): the same bits on grids of arguments, edges
included (the module calls the scipy.special functions scipy.stats calls)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from inertia_cli.noise import chi2 as c2


def _same(a, b) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    assert np.array_equal(a, b, equal_nan=True), (a, b)


DF = np.array([0.3, 1.0, 1.9, 2.0, 3.7, 10.0, 57.3, 1e3, 2.5e5])
X = np.array([-1.0, 0.0, 1e-300, 1e-8, 0.01, 0.5, 1.0, 3.3, 17.0, 120.0, 1e4, 3e5, np.inf, np.nan])
Q = np.array([0.0, 1e-300, 1e-12, 0.001, 0.025, 0.5, 0.6827, 0.975, 1 - 1e-12, 1.0])


@pytest.mark.parametrize("df", [*DF, 0.0, -2.0])
def test_chi2_sf_logsf_equal_scipy(df: float) -> None:
    _same(c2.chi2_sf(X, df), stats.chi2.sf(X, df))
    _same(c2.chi2_logsf(X, df), stats.chi2.logsf(X, df))
    for x in X:  # scalars: numpy scalars with the same value
        _same(c2.chi2_sf(x, df), stats.chi2.sf(x, df))


@pytest.mark.parametrize("df", [*DF, 0.0])
def test_chi2_ppf_median_equal_scipy(df: float) -> None:
    _same(c2.chi2_ppf(Q, df), stats.chi2.ppf(Q, df))
    _same(c2.chi2_ppf(np.array([-0.1, 1.1, np.nan]), df), stats.chi2.ppf(np.array([-0.1, 1.1, np.nan]), df))
    _same(c2.chi2_median(df), stats.chi2.median(df))


def test_broadcast_and_arrays_of_df(rng) -> None:
    nu = rng.uniform(1.0, 400.0, size=200)
    z = rng.uniform(0.0, 4.0, size=200)
    _same(c2.chi2_logsf(nu * z, nu), stats.chi2.logsf(nu * z, nu))
    _same(c2.chi2_ppf(0.975, nu), stats.chi2.ppf(0.975, nu))
    _same(c2.chi2_median(nu), stats.chi2.median(nu))


def test_norm_isf_equals_scipy() -> None:
    q = np.array([0.0, 1e-300, 1e-9, 0.00125, 0.05, 0.5, 0.9, 1.0, -0.5, 1.5, np.nan])
    _same(c2.norm_isf(q), stats.norm.isf(q))
    for v in q:
        _same(c2.norm_isf(v), stats.norm.isf(v))
