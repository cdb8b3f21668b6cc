"""Alignment metrics from truth error histories (design note section 6).

* Alignment time (enter-and-stay): ``t_a = inf{t : |e(s)| <= tol for all s in [t, T_end]}``,
  computed backwards (the sample after the last one outside the tube). A run whose last
  sample is outside the tube is **right-censored** at T_end: it is kept, flagged, and sorts
  after every aligned run.
* Steady state over a stated late window: per-run time mean m_i and std s_i; across runs the
  law of total variance ``sigma_tot^2 = mean(s_i^2) + var(m_i)``.
* Monte Carlo quantiles of t_a with distribution-free confidence intervals from order
  statistics (binomial coverage), ensemble mean and std of the final errors.
* Information limit of gyrocompassing with white gyro noise N:
  ``sigma_psi(t) = N / (Omega cos L sqrt(t))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..constants import OMEGA_IE_RAD_S

__all__ = [
    "alignment_times",
    "window_stats",
    "quantile_with_ci",
    "TimeSummary",
    "summarize_times",
    "heading_information_limit_rad",
]

Array = NDArray[np.float64]


def alignment_times(time_s: Array, error_rad: Array, tol_rad: float | Array) -> tuple[Array, NDArray[np.bool_]]:
    """Enter-and-stay alignment time per run and channel.

    Parameters
    ----------
    time_s : (n,) [s]
    error_rad : (runs, n, channels) [rad]
    tol_rad : float or (channels,) [rad]
        Half-width of the tube.

    Returns
    -------
    t_align_s : (runs, channels) [s]
        0 if the error never leaves the tube, T_end for censored runs.
    censored : (runs, channels) bool
        True where the last sample is outside the tube (not aligned by T_end).
    """
    outside = np.abs(error_rad) > np.asarray(tol_rad)
    n = time_s.shape[0]
    any_out = outside.any(axis=1)
    last = n - 1 - np.argmax(outside[:, ::-1, :], axis=1)
    censored = any_out & (last == n - 1)
    nxt = np.minimum(last + 1, n - 1)
    t = np.where(any_out, time_s[nxt], time_s[0])
    return np.where(censored, time_s[-1], t), censored


def window_stats(time_s: Array, error_rad: Array, window_s: tuple[float, float]) -> tuple[Array, Array]:
    """Per-run time mean and std (ddof=0) of the error over ``window_s`` = (start, end) [s].

    Returns two (runs, channels) arrays [rad].
    """
    sel = (time_s >= window_s[0]) & (time_s <= window_s[1])
    if not sel.any():
        raise ValueError(f"steady-state window {window_s} s holds no samples (run ends at {time_s[-1]} s)")
    seg = error_rad[:, sel, :]
    return seg.mean(axis=1), seg.std(axis=1)


def total_std(mean_i: Array, std_i: Array) -> Array:
    """Law of total variance over runs: sqrt(mean(s_i^2) + var(m_i)) per channel."""
    var_m = mean_i.var(axis=0, ddof=1) if mean_i.shape[0] > 1 else np.zeros(mean_i.shape[1:])
    return np.sqrt(np.mean(std_i**2, axis=0) + var_m)


class _Binom:
    """``scipy.stats.binom.cdf`` / ``.ppf`` for integer k and 0 < p < 1, through the same special
    functions scipy.stats calls (bit for bit; tests/ins), without importing scipy.stats (~0.7 s
    of every ``align`` / ``predict`` run). Other arguments go to scipy.stats itself."""

    @staticmethod
    def cdf(k: float, n: int, p: float) -> float:
        try:
            from scipy.special._ufuncs import _binom_cdf
        except ImportError:  # pragma: no cover - older or newer scipy: the public route
            from scipy.stats import binom

            return float(binom.cdf(k, n, p))
        if not 0.0 < p < 1.0:  # pragma: no cover - not used with these
            from scipy.stats import binom

            return float(binom.cdf(k, n, p))
        k = math.floor(k)
        if k < 0:
            return 0.0
        if k >= n:
            return 1.0
        return float(_binom_cdf(float(k), float(n), float(p)))

    @staticmethod
    def ppf(q: float, n: int, p: float) -> float:
        try:
            from scipy.special._ufuncs import _binom_ppf
        except ImportError:  # pragma: no cover
            from scipy.stats import binom

            return float(binom.ppf(q, n, p))
        if not (0.0 < q < 1.0 and 0.0 < p < 1.0):  # pragma: no cover - not used with these
            from scipy.stats import binom

            return float(binom.ppf(q, n, p))
        return float(_binom_ppf(float(q), float(n), float(p)))


binom = _Binom()


def _rank_ci(n: int, q: float, level: float) -> tuple[int | None, int | None, float]:
    """1-based ranks (lo, hi) of a distribution-free CI for the q-quantile and its coverage.

    ``P(X_(lo) <= xi_q <= X_(hi)) = F_B(hi - 1) - F_B(lo - 1)`` with B ~ Binomial(n, q). A side
    that cannot be attained with n samples is ``None`` (unbounded).
    """
    alpha = 1.0 - level
    lo = int(binom.ppf(alpha / 2.0, n, q))  # P(B <= lo - 1) <= alpha/2
    while lo > 0 and binom.cdf(lo - 1, n, q) > alpha / 2.0:
        lo -= 1
    hi = int(binom.ppf(1.0 - alpha / 2.0, n, q)) + 1
    lo_rank = lo if lo >= 1 else None
    hi_rank = hi if hi <= n else None
    cov = (binom.cdf((hi_rank or n + 1) - 1, n, q) if hi_rank else 1.0) - (binom.cdf(lo_rank - 1, n, q) if lo_rank else 0.0)
    return lo_rank, hi_rank, float(cov)


def quantile_with_ci(values: Array, q: float, level: float = 0.95) -> tuple[float, float | None, float | None]:
    """Order-statistic q-quantile of ``values`` (1-D) and its distribution-free CI.

    The point estimate is the ``ceil(q n)``-th smallest value (so with one run it is that run's
    value). CI bounds that cannot be reached with the given number of runs are ``None``.
    Censored values must be passed as their censoring time (they sort last).
    """
    v = np.sort(np.asarray(values, dtype=float))
    n = v.size
    if n == 0:
        raise ValueError("no values")
    k = max(1, math.ceil(q * n))
    lo, hi, _ = _rank_ci(n, q, level)
    return float(v[k - 1]), (float(v[lo - 1]) if lo else None), (float(v[hi - 1]) if hi else None)


@dataclass(frozen=True)
class TimeSummary:
    """Monte Carlo summary of one channel's alignment time [s].

    ``median_censored`` / ``p95_censored``: the quantile falls on a censored run (then it is only
    a lower bound, equal to T_end).
    """

    median_s: float
    p95_s: float
    ci95_median_s: tuple[float | None, float | None]
    ci95_p95_s: tuple[float | None, float | None]
    censored: int
    runs: int
    median_censored: bool
    p95_censored: bool


def summarize_times(t_s: Array, censored: NDArray[np.bool_]) -> TimeSummary:
    """Median and 95th percentile with 95 % CIs of one channel's times (runs,)."""
    t = np.asarray(t_s, dtype=float)
    cens = np.asarray(censored, dtype=bool)
    # censored runs sort after all aligned runs (their true time is > T_end)
    key = np.where(cens, np.inf, t)
    med, mlo, mhi = quantile_with_ci(key, 0.5)
    p95, plo, phi = quantile_with_ci(key, 0.95)
    t_end = float(np.max(t)) if t.size else math.nan

    def fix(x: float | None) -> float | None:
        return None if x is None else (t_end if math.isinf(x) else x)

    return TimeSummary(
        median_s=fix(med),  # type: ignore[arg-type]
        p95_s=fix(p95),  # type: ignore[arg-type]
        ci95_median_s=(fix(mlo), fix(mhi)),
        ci95_p95_s=(fix(plo), fix(phi)),
        censored=int(cens.sum()),
        runs=int(t.size),
        median_censored=bool(math.isinf(med)),
        p95_censored=bool(math.isinf(p95)),
    )


def heading_information_limit_rad(n_rad_rt_s: float, lat_rad: float, t_s: Array | float) -> Array:
    """Information limit of heading from gyrocompassing with white gyro noise.

    ``sigma_psi(t) = N / (Omega cos L sqrt(t))`` [rad], N the IEEE 952 angle-random-walk
    coefficient of the east gyro [rad/sqrt(s)], t the averaging time [s].
    """
    t = np.asarray(t_s, dtype=float)
    return n_rad_rt_s / (OMEGA_IE_RAD_S * math.cos(lat_rad) * np.sqrt(t))
