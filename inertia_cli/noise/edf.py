"""Equivalent degrees of freedom, noise identification and chi-square confidence intervals.

* :func:`equivalent_dof` - Greenhall's EDF algorithm (C. A. Greenhall and W. J. Riley,
  "Uncertainty of stability variances based on finite differences", PTTI 2003), implemented
  here (:func:`greenhall_edf`, tested against ``allantools.edf_greenhall``); where the
  algorithm gives up (white PM, unmodified variance, fewer than d + 1 strides) we evaluate the
  same paper's exact basic sum, eq. (13) (:func:`greenhall_edf_simple`). A run imports
  neither allantools nor scipy.stats (their import is ~1 s); allantools is the tests' oracle.
* :func:`noise_id_lag1` - dominant power-law exponent alpha from the lag-1 autocorrelation
  of the m-averaged rate (W. J. Riley and C. A. Greenhall, "Power law noise identification
  using the lag 1 autocorrelation", EFTF 2004), needing at least 30 averages.
* :func:`noise_id_b1` - Barnes' B1 ratio (standard variance / Allan variance of the
  averages; D. A. Howe et al., 2000, table 3, :func:`b1_theory`), the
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
from typing import Any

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


# --- Greenhall's EDF algorithm -------------------------------------------------------------
# C. A. Greenhall and W. J. Riley, "Uncertainty of stability variances based on finite
# differences", 35th PTTI Meeting, 2003 (the same algorithm as NIST's and allantools'
# ``edf_greenhall``, which the tests use as the oracle). Equation numbers are the paper's.
# Written here so that a run never imports allantools or scipy.stats (about 1 s of start-up).

#: J_max of the paper: longest basic sum evaluated before switching to the asymptotic tables.
_J_MAX = 100

#: Table 1 (modified variances): (a0, a1) by alpha = 2 .. -4 (rows) and d = 1, 2, 3 (columns).
_TABLE1 = (
    ((2.0 / 3.0, 1.0 / 3.0), (7.0 / 9.0, 1.0 / 2.0), (22.0 / 25.0, 2.0 / 3.0)),
    ((0.840, 0.345), (0.997, 0.616), (1.141, 0.843)),
    ((1.079, 0.368), (1.033, 0.607), (1.184, 0.848)),
    (None, (1.048, 0.534), (1.180, 0.816)),
    (None, (1.302, 0.535), (1.175, 0.777)),
    (None, None, (1.194, 0.703)),
    (None, None, (1.489, 0.702)),
)
#: Table 2 (unmodified variances, alpha <= 1): (a0, a1), same layout.
_TABLE2 = (
    ((3.0 / 2.0, 1.0 / 2.0), (35.0 / 18.0, 1.0), (231.0 / 100.0, 3.0 / 2.0)),
    ((78.6, 25.2), (790.0, 410.0), (9950.0, 6520.0)),
    ((2.0 / 3.0, 1.0 / 6.0), (2.0 / 3.0, 1.0 / 3.0), (7.0 / 9.0, 1.0 / 2.0)),
    (None, (0.852, 0.375), (0.997, 0.617)),
    (None, (1.079, 0.368), (1.033, 0.607)),
    (None, None, (1.053, 0.553)),
    (None, None, (1.302, 0.535)),
)
#: Table 3 (unmodified, alpha = +1): (b0, b1) by d.
_TABLE3 = ((6.0, 4.0), (15.23, 12.0), (47.8, 40.0))
#: Binomial weights of the d-th difference, centre first: sz(t) = sum_k c_k (sx(t-k) + sx(t+k)).
_DIFF_WEIGHTS = {1: (2.0, -1.0), 2: (6.0, -4.0, 1.0), 3: (20.0, -15.0, 6.0, -1.0)}


def _table(table: tuple[Any, ...], alpha: int, d: int) -> tuple[float, float]:
    entry = table[2 - alpha][d - 1]
    if entry is None:  # pragma: no cover - excluded by ALPHA_RANGE / alpha + 2d > 1
        raise UsageError(f"no Greenhall table entry for alpha={alpha}, d={d}")
    return entry


# The arithmetic below follows the published algorithm term by term, in the order of NIST's /
# allantools' transcription (checked bit for bit in tests/noise/test_edf_port.py), so results
# do not move when the EDF code moved from allantools into this module.


def _sw(t: float, alpha: int) -> float:
    """Eq. (7): the generalised autocovariance of the phase-integrated noise."""
    if alpha == 2:
        return -abs(t)
    if alpha == 0:
        return abs(t**3)
    if alpha == -2:
        return abs(t**5)
    if alpha == -4:
        return abs(t**7)
    if alpha not in (1, -1, -3):  # pragma: no cover - excluded by ALPHA_RANGE
        raise UsageError(f"alpha={alpha}: expected an integer in [-4, 2]")
    if t == 0:
        return 0.0
    return t ** (3 - alpha) * float(np.log(np.abs(t)))  # t^2, t^4, t^6 times log|t| (numpy's log, as the oracle)


def _sx(t: float, f: float, alpha: int) -> float:
    """Eq. (8); f = inf is the limit used for unmodified variances at large m."""
    if f == math.inf:
        return _sw(t, alpha + 2)
    a = 2 * _sw(t, alpha)
    b = _sw(t - 1.0 / float(f), alpha)
    c = _sw(t + 1.0 / float(f), alpha)
    return f**2 * (a - b - c)


def _sz(t: float, f: float, alpha: int, d: int) -> float:
    """Eq. (9): the d-th difference of sx."""
    if d == 1:
        return 2 * _sx(t, f, alpha) - _sx(t - 1.0, f, alpha) - _sx(t + 1.0, f, alpha)
    if d == 2:
        a = 6 * _sx(t, f, alpha)
        b = 4 * _sx(t - 1.0, f, alpha)
        c = 4 * _sx(t + 1.0, f, alpha)
        dd = _sx(t - 2.0, f, alpha)
        e = _sx(t + 2.0, f, alpha)
        return a - b - c + dd + e
    a = 20.0 * _sx(t, f, alpha)
    b = 15.0 * _sx(t - 1.0, f, alpha)
    c = 15.0 * _sx(t + 1.0, f, alpha)
    dd = 6.0 * _sx(t - 2.0, f, alpha)
    e = 6.0 * _sx(t + 2.0, f, alpha)
    ff = _sx(t - 3.0, f, alpha)
    g = _sx(t + 3.0, f, alpha)
    return a - b - c + dd + e - ff - g


def _basic_sum(j: float, m_terms: float, s: float, f: float, alpha: int, d: int) -> float:
    """Eq. (10): BasicSum(J, M, S, F)."""
    first = _sz(0, f, alpha, d) ** 2
    second = (1 - float(j) / float(m_terms)) * _sz(float(j) / float(s), f, alpha, d) ** 2
    third = 0.0
    for k in range(1, int(j)):
        third += 2 * (1.0 - float(k) / float(m_terms)) * _sz(float(k) / float(s), f, alpha, d) ** 2
    return first + second + third


def _inv(sz0: float, count: float, basic: float) -> float:
    return (1.0 / (sz0**2 * count)) * basic


def greenhall_edf_simple(alpha: int, d: int, m: int, s: float, f: float, n_phase: int) -> float:
    """Eq. (13): the exact EDF of the basic sum (no asymptotic shortcut), for any stride S and
    filter factor F."""
    length = m / f + m * d
    m_terms = 1 + math.floor(s * (n_phase - length) / m)
    j = min(m_terms, (d + 1) * s)
    return 1.0 / _inv(_sz(0, f, alpha, d), m_terms, _basic_sum(j, m_terms, s, f, alpha, d))


def greenhall_edf(alpha: int, d: int, m: int, n_phase: int, *, overlapping: bool, modified: bool) -> float:
    """Greenhall's EDF (section 3 of the paper, cases 1-4) of a variance with d-th differences.

    Raises NotImplementedError for white PM (alpha = 2) on an unmodified variance with fewer
    than d + 1 strides (case 4.1, for which the paper gives no formula), like allantools.
    """
    f = 1 if modified else int(m)
    s = int(m) if overlapping else 1
    length = m / f + m * d
    m_terms = 1 + math.floor(s * (n_phase - length) / m)
    j = min(m_terms, (d + 1) * s)
    r = m_terms / s
    if modified:  # case 1
        if j <= _J_MAX:
            return 1.0 / _inv(_sz(0, 1, alpha, d), m_terms, _basic_sum(j, m_terms, s, 1, alpha, d))
        if r > d + 1:
            a0, a1 = _table(_TABLE1, alpha, d)
            return 1.0 / ((1.0 / r) * (a0 - a1 / r))
        mp = _J_MAX / r
        return 1.0 / _inv(_sz(0, f, alpha, d), _J_MAX, _basic_sum(_J_MAX, _J_MAX, mp, 1, alpha, d))
    if alpha <= 0:  # case 2
        if j <= _J_MAX:
            fp = m if m * (d + 1) <= _J_MAX else math.inf
            return 1.0 / _inv(_sz(0, fp, alpha, d), m_terms, _basic_sum(j, m_terms, s, fp, alpha, d))
        if r > d + 1:
            a0, a1 = _table(_TABLE2, alpha, d)
            return 1.0 / ((1.0 / r) * (a0 - a1 / r))
        mp = _J_MAX / r
        return 1.0 / _inv(_sz(0, math.inf, alpha, d), _J_MAX, _basic_sum(_J_MAX, _J_MAX, mp, math.inf, alpha, d))
    if alpha == 1:  # case 3
        if j <= _J_MAX:
            return 1.0 / _inv(_sz(0, m, 1, d), m_terms, _basic_sum(j, m_terms, s, m, 1, d))
        b0, b1 = _TABLE3[d - 1]
        if r > d + 1:
            a0, a1 = _table(_TABLE2, alpha, d)
            return 1.0 / ((1.0 / ((b0 + b1 * float(np.log(m))) ** 2 * r)) * (a0 - a1 / r))
        mp = _J_MAX / r
        return 1.0 / ((1.0 / ((b0 + b1 * float(np.log(m))) ** 2 * _J_MAX)) * _basic_sum(_J_MAX, _J_MAX, mp, mp, 1, d))
    # case 4: alpha = 2, unmodified
    if math.ceil(r) <= d:
        raise NotImplementedError("Greenhall case 4.1 (white PM, fewer than d + 1 strides)")
    a0 = math.comb(4 * d, 2 * d) / math.comb(2 * d, d) ** 2
    a1 = d / 2.0
    return 1.0 / ((1.0 / m_terms) * (a0 - a1 / r))


def edf_simple(n_phase: int, m: int, alpha: int) -> float:
    """NIST SP 1065 table 5: simple EDF approximations of the overlapping ADEV (Stein 1985);
    any other alpha gets N - 1 (uncorrelated)."""
    n = float(n_phase)
    mm = float(m)
    if alpha == 2:
        return (n + 1.0) * (n - 2.0 * mm) / (2.0 * (n - mm))
    if alpha == 0:
        return ((3.0 * (n - 1.0) / (2.0 * mm)) - (2.0 * (n - 2.0) / n)) * ((4.0 * mm * mm) / (4.0 * mm * mm + 5.0))
    if alpha == 1:
        a = (n - 1.0) / (2.0 * mm)
        b = (2.0 * mm + 1.0) * (n - 1.0) / 4.0
        return math.exp(math.sqrt(math.log(a) * math.log(b)))
    if alpha == -1:
        if mm == 1.0:
            return 2.0 * (n - 2.0) / (2.3 * n - 4.9)
        return 5.0 * n * n / (4.0 * mm * (n + 3.0 * mm))
    if alpha == -2:
        return (n - 2.0) / (mm * (n - 3.0) ** 2) * ((n - 1.0) ** 2 - 3.0 * mm * (n - 1.0) + 4.0 * mm * mm)
    return n - 1.0


@functools.lru_cache(maxsize=4096)
def _edf_cached(alpha: int, m: int, n_phase: int, estimator: str) -> float:
    d, overlapping, modified = _greenhall_params(estimator)
    try:
        edf = float(greenhall_edf(alpha, d, m, n_phase, overlapping=overlapping, modified=modified))
    except NotImplementedError:
        # Greenhall's algorithm has no formula for white PM (alpha = 2) on an unmodified
        # variance with fewer than d + 1 strides. Where the exact basic sum of the same paper
        # (eq. 13) is short we evaluate it; otherwise (its cost grows with m) NIST SP 1065
        # table 5's white-PM approximation.
        s = m if overlapping else 1
        f = 1 if modified else m
        if (d + 1) * s <= _EXACT_SUM_MAX:
            edf = float(greenhall_edf_simple(alpha, d, m, s, f, n_phase))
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
    from scipy.special import gammaincinv  # chi2.ppf(q, k) = 2 gammaincinv(k / 2, q), as scipy.stats

    if not 0.0 < float(ci_level) < 1.0:
        raise UsageError(f"ci_level={ci_level!r}: expected a probability in (0, 1)")
    dev = np.asarray(dev, dtype=np.float64)
    edf = np.asarray(edf, dtype=np.float64)
    p = float(ci_level)
    lo = dev * np.sqrt(edf / (2 * gammaincinv(edf / 2, 0.5 + p / 2.0)))
    hi = dev * np.sqrt(edf / (2 * gammaincinv(edf / 2, 0.5 - p / 2.0)))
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


def b1_theory(n: int, mu: int) -> float:
    """Expected B1 ratio of ``n`` averages for AVAR ~ tau^mu (Howe, Beard, Greenhall and Riley,
    "Enhancements to GPS operations and clock evaluations using a total Hadamard deviation",
    2000, table 3; the same values as ``allantools.ci.b1_theory``)."""
    nf = float(n)
    if mu == 2:
        return nf * (nf + 1.0) / 6.0
    if mu == 1:
        return nf / 2.0
    if mu == 0:
        return float(n * np.log(n) / (2.0 * (n - 1.0) * np.log(2)))
    if mu == -1:
        return 1.0
    if mu == -2:
        return (nf * nf - 1.0) / (1.5 * nf * (nf - 1.0))
    return nf * (1.0 - nf**mu) / (2.0 * (nf - 1.0) * (1.0 - 2.0**mu))


def b1_alpha_from_averages(ybar: NDArray[np.float64]) -> int:
    """Noise ID from Barnes' B1 ratio of the averages (for 8 to 29 averages).

    B1 = sample variance / Allan variance of the L averages; its expectation for the tau
    exponent mu of AVAR ~ tau^mu is :func:`b1_theory` ``(L, mu)``. The measured ratio
    is assigned to the nearest mu on a geometric-mean boundary; mu = 1, 0, -1 map to
    alpha = -2, -1, 0 and mu = -2 (white or flicker PM, which B1 cannot separate) to +2.
    """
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
