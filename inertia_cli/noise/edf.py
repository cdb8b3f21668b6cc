"""Equivalent degrees of freedom, noise identification and chi-square confidence intervals.

* :func:`equivalent_dof` - Greenhall's EDF algorithm (C. A. Greenhall and W. J. Riley,
  "Uncertainty of stability variances based on finite differences", PTTI 2003), through
  ``allantools.edf_greenhall``; where that routine gives up (white PM, unmodified variance,
  fewer than d + 1 strides: it raises ``NotImplementedError``) we evaluate the same
  paper's exact basic sum, eq. (13) (``allantools.ci.edf_greenhall_simple``).
* :func:`noise_id_lag1` - dominant power-law exponent alpha from the lag-1 autocorrelation
  of the m-averaged rate (W. J. Riley and C. A. Greenhall, "Power law noise identification
  using the lag 1 autocorrelation", EFTF 2004), needing at least 30 averages.
* :func:`noise_id_b1` - Barnes' B1 ratio (standard variance / Allan variance of the
  averages; D. A. Howe et al., 2000, table 3, via ``allantools.ci.b1_theory``), the
  fallback for 8 to 29 averages.
* :func:`chi2_interval` - the chi-square interval of a variance with ``edf`` degrees of
  freedom (NIST SP 1065 eq. (43)), identical to ``allantools.confidence_interval``.

alpha convention: S_y(f) ~ f^alpha for the rate ("frequency") series: +2 white PM
(quantization), +1 flicker PM, 0 white FM (angle/velocity random walk), -1 flicker FM (bias
instability), -2 random-walk FM (rate random walk), -3 flicker-walk FM, -4 random-run FM.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from ..errors import InsufficientDataError, UsageError
from .taus import ESTIMATORS

__all__ = [
    "ALPHA_RANGE",
    "LAG1_MIN_AVERAGES",
    "B1_MIN_AVERAGES",
    "equivalent_dof",
    "noise_id_lag1",
    "noise_id_b1",
    "lag1_alpha_from_averages",
    "b1_alpha_from_averages",
    "chi2_interval",
]

#: (d, overlapping, modified) of each estimator in Greenhall's parametrisation: d = 2 for
#: the Allan family, 3 for the Hadamard family.
_GREENHALL: dict[str, tuple[int, bool, bool]] = {
    "oadev": (2, True, False),
    "adev": (2, False, False),
    "mdev": (2, True, True),
    "ohdev": (3, True, False),
    "hdev": (3, False, False),
}

#: Valid alpha range of each estimator (Greenhall needs alpha + 2 d > 1, alpha <= 2).
ALPHA_RANGE: dict[str, tuple[int, int]] = {
    "oadev": (-2, 2),
    "adev": (-2, 2),
    "mdev": (-2, 2),
    "ohdev": (-4, 2),
    "hdev": (-4, 2),
}

#: Longest exact Greenhall basic sum evaluated in the white-PM fallback.
_EXACT_SUM_MAX = 3000

#: Fewest m-averages for the lag-1 ACF noise identification (Riley & Greenhall 2004).
LAG1_MIN_AVERAGES = 30
#: Fewest m-averages for the B1-ratio identification.
B1_MIN_AVERAGES = 8


def _greenhall_params(estimator: str) -> tuple[int, bool, bool]:
    try:
        return _GREENHALL[estimator]
    except KeyError:
        raise UsageError(f"estimator={estimator!r}: expected one of {', '.join(ESTIMATORS)}") from None


def clamp_alpha(alpha: int, estimator: str) -> int:
    """Clip alpha into the range where Greenhall's EDF exists for ``estimator``."""
    lo, hi = ALPHA_RANGE[estimator]
    return int(min(max(int(alpha), lo), hi))


@functools.lru_cache(maxsize=4096)
def _edf_cached(alpha: int, m: int, n_phase: int, estimator: str) -> float:
    from allantools.ci import edf_greenhall, edf_greenhall_simple, edf_simple

    d, overlapping, modified = _greenhall_params(estimator)
    try:
        edf = float(edf_greenhall(alpha, d, m, n_phase, overlapping=overlapping, modified=modified))
    except NotImplementedError:
        # Greenhall's algorithm has no formula for white PM (alpha = 2) on an unmodified
        # variance with fewer than d + 1 strides (allantools raises). Where the exact basic
        # sum of the same paper (eq. 13) is short we evaluate it; otherwise (its cost grows
        # with m) NIST SP 1065 table 5's white-PM approximation.
        s = m if overlapping else 1
        f = 1 if modified else m
        if (d + 1) * s <= _EXACT_SUM_MAX:
            edf = float(edf_greenhall_simple(alpha, d, m, s, f, n_phase))
        else:
            edf = float(edf_simple(n_phase, m, alpha))
    if not (math.isfinite(edf) and edf > 0):  # pragma: no cover - defensive
        edf = float(edf_simple(n_phase, m, alpha))
    return edf


def equivalent_dof(alpha: int, m: int, n_samples: int, estimator: str = "oadev") -> float:
    """Greenhall's equivalent degrees of freedom of a variance estimate.

    Parameters
    ----------
    alpha : int
        Power-law exponent of the dominant noise (S_y ~ f^alpha), within
        :data:`ALPHA_RANGE` of the estimator ([-2, 2] Allan family, [-4, 2] Hadamard).
    m : int
        Averaging factor (tau = m / sample_rate_hz).
    n_samples : int
        Number of *rate* samples; the phase series has n_samples + 1 points.
    estimator : str
        ``"oadev"``, ``"adev"``, ``"mdev"``, ``"ohdev"`` or ``"hdev"``.

    Returns
    -------
    float
        EDF (> 0).

    Examples
    --------
    >>> round(equivalent_dof(0, 1, 1000, "oadev"), 1)   # white FM, m = 1: ~ N - 2 terms
    999.0
    """
    d, _, _ = _greenhall_params(estimator)
    lo, hi = ALPHA_RANGE[estimator]
    a = int(alpha)
    if not lo <= a <= hi:
        raise UsageError(f"alpha={alpha!r}: {estimator} needs an integer alpha in [{lo}, {hi}]")
    m = int(m)
    if m < 1:
        raise UsageError(f"m={m}: the averaging factor must be >= 1")
    return _edf_cached(a, m, int(n_samples) + 1, estimator)


def chi2_interval(
    dev: NDArray[np.float64] | float, edf: NDArray[np.float64] | float, ci_level: float = 0.683
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Chi-square confidence interval of a deviation (NIST SP 1065 eq. (43)).

    dev_lo = dev sqrt(edf / chi2_{(1+p)/2}(edf)), dev_hi = dev sqrt(edf / chi2_{(1-p)/2}(edf)),
    the same numbers as ``allantools.confidence_interval``.

    Parameters
    ----------
    dev : array_like [unit of the deviation]
    edf : array_like
        Degrees of freedom, broadcastable to ``dev``.
    ci_level : float
        Two-sided coverage probability p in (0, 1); 0.683 is Stable32's "1 sigma".
    """
    from scipy.stats import chi2

    if not 0.0 < float(ci_level) < 1.0:
        raise UsageError(f"ci_level={ci_level!r}: expected a probability in (0, 1)")
    dev = np.asarray(dev, dtype=np.float64)
    edf = np.asarray(edf, dtype=np.float64)
    p = float(ci_level)
    lo = dev * np.sqrt(edf / chi2.ppf(0.5 + p / 2.0, edf))
    hi = dev * np.sqrt(edf / chi2.ppf(0.5 - p / 2.0, edf))
    return lo, hi


# --- noise identification ----------------------------------------------------------------


def _dot(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    # not np.dot: OpenBLAS threads its 1-D dot above ~10^4 points, which costs 100x on a
    # loaded machine; einsum stays single-threaded
    return float(np.einsum("i,i->", a, b))


def _detrend_linear(z: NDArray[np.float64]) -> NDArray[np.float64]:
    t = np.arange(z.size, dtype=np.float64)
    t -= t.mean()
    zc = z - z.mean()
    denom = _dot(t, t)
    slope = _dot(t, zc) / denom if denom > 0 else 0.0
    return zc - slope * t


def _lag1(z: NDArray[np.float64]) -> float:
    zc = z - z.mean()
    den = _dot(zc, zc)
    if den <= 0.0:
        return 0.0
    return _dot(zc[:-1], zc[1:]) / den


def lag1_alpha_from_averages(ybar: NDArray[np.float64], *, dmax: int = 2) -> tuple[int, float]:
    """Riley-Greenhall lag-1 ACF noise ID on m-averaged rate values ``ybar``.

    The averages are linearly detrended, then differenced until rho = r1 / (1 + r1) < 0.25
    (or ``dmax`` differences); alpha = -round(2 rho) - 2 d.

    Returns
    -------
    (alpha_int, alpha_float)
    """
    z = np.asarray(ybar, dtype=np.float64)
    if z.size < LAG1_MIN_AVERAGES:
        raise InsufficientDataError(
            f"lag-1 noise identification needs >= {LAG1_MIN_AVERAGES} averages, got {z.size}"
        )
    z = _detrend_linear(z)
    d = 0
    while True:
        r1 = _lag1(z)
        rho = r1 / (1.0 + r1) if r1 > -1.0 else -1.0
        if rho < 0.25 or d >= dmax:
            return int(-round(2.0 * rho) - 2 * d), float(-2.0 * (rho + d))
        z = np.diff(z)
        d += 1


def b1_alpha_from_averages(ybar: NDArray[np.float64]) -> int:
    """Noise ID from Barnes' B1 ratio of the averages (for 8 to 29 averages).

    B1 = sample variance / Allan variance of the L averages; its expectation for the tau
    exponent mu of AVAR ~ tau^mu is ``allantools.ci.b1_theory(L, mu)``. The measured ratio
    is assigned to the nearest mu on a geometric-mean boundary; mu = 1, 0, -1 map to
    alpha = -2, -1, 0 and mu = -2 (white or flicker PM, which B1 cannot separate) to +2.
    """
    from allantools.ci import b1_theory

    z = np.asarray(ybar, dtype=np.float64)
    n = z.size
    if n < B1_MIN_AVERAGES:
        raise InsufficientDataError(f"B1 noise identification needs >= {B1_MIN_AVERAGES} averages, got {n}")
    avar = 0.5 * float(np.mean(np.diff(z) ** 2))
    if avar <= 0.0:
        return 0
    b1 = float(np.var(z, ddof=1)) / avar
    mus = (2, 1, 0, -1, -2)  # increasing redness from the end: B1 decreases along this list
    theory = [float(b1_theory(n, mu)) for mu in mus]
    mu = mus[-1]
    for i in range(len(mus) - 1):
        boundary = math.sqrt(theory[i] * theory[i + 1])
        if b1 > boundary:
            mu = mus[i]
            break
    return {2: -3, 1: -2, 0: -1, -1: 0, -2: 2}[mu]


def _block_means(rate: NDArray[np.float64], m: int, max_points: int) -> NDArray[np.float64]:
    n_avg = min(rate.shape[0] // m, max_points)
    return rate[: n_avg * m].reshape(n_avg, m).mean(axis=1)


def noise_id_lag1(rate: NDArray[np.float64], m: int, *, dmax: int = 2, max_points: int = 1 << 20) -> int:
    """Dominant power-law alpha of a rate series at averaging factor ``m`` (lag-1 ACF).

    Parameters
    ----------
    rate : (n,) float64 [any unit]
        Rate ("frequency") samples.
    m : int
        Averaging factor.
    dmax : int
        Maximum number of differences: 2 for the Allan family (alpha >= -2 resolvable), 3
        for the Hadamard family.
    max_points : int
        At most this many m-averages (from the start of the record) are used; the ACF needs
        far fewer than 2**20 for a clear decision.

    Returns
    -------
    int
        alpha, unclipped (see :data:`ALPHA_RANGE` for what each estimator accepts).

    Raises
    ------
    InsufficientDataError
        If ``rate`` holds fewer than 30 averages of ``m`` samples.
    """
    r = np.asarray(rate, dtype=np.float64)
    if r.ndim != 1:
        raise UsageError(f"rate: expected a 1-D array, got shape {r.shape}")
    return lag1_alpha_from_averages(_block_means(r, int(m), max_points), dmax=dmax)[0]


def noise_id_b1(rate: NDArray[np.float64], m: int) -> int:
    """Dominant alpha from the B1 ratio of the m-averages (see :func:`b1_alpha_from_averages`)."""
    r = np.asarray(rate, dtype=np.float64)
    return b1_alpha_from_averages(_block_means(r, int(m), 1 << 20))
