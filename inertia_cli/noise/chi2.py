"""The chi-square and normal tail functions of the fit, without importing scipy.stats.

``scipy.stats`` costs ~20 MB of resident memory and 0.3-0.8 s of start-up in every
``inertia fit`` (a fifth of the bounded-memory budget of a streamed fit, ``docs/streaming.md``);
the fit needs five of its functions. These call the same :mod:`scipy.special` functions that
``scipy.stats.chi2`` and ``scipy.stats.norm`` (scipy 1.17) call with location 0 and scale 1,
so the values are bit for bit scipy's; ``tests/noise/test_chi2.py`` checks that against
scipy.stats on grids of arguments, edges included.

* ``chi2_sf(x, df)``    = ``chi2.sf``: ``chdtrc(df, x)`` for x > 0, 1 for x <= 0;
* ``chi2_logsf(x, df)`` = ``chi2.logsf``: ``log(chdtrc(df, x))`` above the median,
  ``log1p(-chdtr(df, x))`` below it (x > 0), 0 for x <= 0;
* ``chi2_ppf(q, df)``   = ``chi2.ppf``: ``2 gammaincinv(df / 2, q)`` for 0 < q < 1, 0 at q = 0,
  inf at q = 1 (``chi2_median(df)`` is ``chi2_ppf(0.5, df)``, as ``chi2.median``);
* ``norm_isf(q)``       = ``norm.isf``: ``-ndtri(q)`` for 0 < q < 1, inf at 0, -inf at 1.

Invalid arguments (df <= 0, q outside [0, 1], NaN) give NaN, as scipy.stats does. Scalars in
give NumPy scalars out (float64), arrays give arrays.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["chi2_sf", "chi2_logsf", "chi2_ppf", "chi2_median", "norm_isf"]


def _out(v: np.ndarray) -> Any:
    return v[()] if v.ndim == 0 else v


def _sf_like(x: ArrayLike, df: ArrayLike, log: bool) -> Any:
    from scipy.special import chdtrc

    xx, dd = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(df, dtype=np.float64))
    out = np.full(xx.shape, -np.inf if log else 0.0)  # x = inf: sf 0
    good = (dd > 0) & ~np.isnan(xx)
    out[~good] = np.nan
    out[good & (xx <= 0)] = 0.0 if log else 1.0
    inner = good & (xx > 0)
    if np.any(inner):
        xi, di = xx[inner], dd[inner]
        if not log:
            out[inner] = chdtrc(di, xi)
        else:  # above the median log(sf), below it log1p(-cdf): the precise one of the two
            from scipy.special import chdtr, gammaincinv

            upper = xi > 2 * gammaincinv(di / 2, 0.5)
            v = np.empty(xi.shape)
            with np.errstate(divide="ignore"):
                v[upper] = np.log(chdtrc(di[upper], xi[upper]))
                v[~upper] = np.log1p(-chdtr(di[~upper], xi[~upper]))
            out[inner] = v
    return _out(out)


def chi2_sf(x: ArrayLike, df: ArrayLike) -> Any:
    """P(X > x) for X ~ chi^2 with ``df`` degrees of freedom (``scipy.stats.chi2.sf``)."""
    return _sf_like(x, df, log=False)


def chi2_logsf(x: ArrayLike, df: ArrayLike) -> Any:
    """log P(X > x) (``scipy.stats.chi2.logsf``: the log of :func:`chi2_sf`)."""
    return _sf_like(x, df, log=True)


def chi2_ppf(q: ArrayLike, df: ArrayLike) -> Any:
    """The q-quantile of chi^2 with ``df`` degrees of freedom (``scipy.stats.chi2.ppf``)."""
    from scipy.special import gammaincinv

    qq, dd = np.broadcast_arrays(np.asarray(q, dtype=np.float64), np.asarray(df, dtype=np.float64))
    out = np.full(qq.shape, np.nan)
    good = dd > 0
    out[good & (qq == 0)] = 0.0
    out[good & (qq == 1)] = np.inf
    inner = good & (qq > 0) & (qq < 1)
    if np.any(inner):
        out[inner] = 2 * gammaincinv(dd[inner] / 2, qq[inner])
    return _out(out)


def chi2_median(df: ArrayLike) -> Any:
    """The median of chi^2 with ``df`` degrees of freedom (``scipy.stats.chi2.median``)."""
    return chi2_ppf(0.5, df)


def norm_isf(q: ArrayLike) -> Any:
    """z with P(Z > z) = q for a standard normal Z (``scipy.stats.norm.isf``)."""
    from scipy.special import ndtri

    qq = np.asarray(q, dtype=np.float64)
    out = np.full(qq.shape, np.nan)
    out[qq == 0] = np.inf
    out[qq == 1] = -np.inf
    inner = (qq > 0) & (qq < 1)
    if np.any(inner):
        out[inner] = -ndtri(qq[inner])
    return _out(out)
