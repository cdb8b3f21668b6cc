"""IEEE Std 952 coefficients from the PSD (``inertia fit --method psd``; ``docs/psd-fit.md``).

Data: the log-binned multiscale PSD (:mod:`~inertia_cli.noise.logpsd`), spectral lines and
their aliases left out (:mod:`~inertia_cli.noise.lines`).

Model: the expected Welch ordinate of each bin, linear in theta = (Q^2, N^2, B^2, K^2), from
the discrete-time spectra of the sample-averaged terms (:func:`~inertia_cli.noise.logpsd.term_ordinates`).

Fit: dof-weighted log-PSD regression. For a bin mean with nu dof (chi^2_nu / nu),
E[ln P] = ln S + psi(nu/2) - ln(nu/2) and Var[ln P] = psi'(nu/2) (the psi bias correction);
neighbouring bins of one level correlate as computed by the estimator. The covariance is fixed
before the fit (it depends on the dof only, not on the model, so the weights cannot follow the
model away from the data), and chi^2(theta) = r' C^-1 r, r = y - ln(A theta), is minimised over
theta >= 0 by projected Gauss-Newton (a non-negative least-squares step on the linearised
problem, step halving).

Statuses (as the Allan fit's; ``docs/noise-model.md``): phi = max(1, chi^2/dof) scales every
threshold (a model discrepancy widens intervals and bounds). Backward elimination: while the
least significant kept term lowers chi^2 by less than 2.71 phi when added (the 5 % point of the
chi-bar^2 law of a parameter on its boundary), it is dropped. Kept terms are ``fitted`` with
the profile-likelihood 68 % interval (Delta chi^2 = phi); dropped terms are ``upper-bound``,
value the 95 % profile bound (Delta chi^2 = 2.71 phi) and ci68 = [0, the Delta = phi bound].

Low-pass filter: the quantization column is signed (:func:`fit_binned_psd`): a PSD falling
towards Nyquist like a short (MA(1)-like) output filter is a ``filter`` nuisance, never Q.

Steeper roll-off: a sum of non-negative power laws cannot fall below its white level towards
Nyquist. While the top octave of the band lies significantly (z < -3) and materially (> 2 % in
PSD) below the model fitted to the band under it, it is left out (at most the three octaves
above fs/16), so a sensor's anti-alias filter neither biases N nor hides or fakes Q.

Ramp R: a rate ramp has no stationary PSD (its Welch contribution is f^-2 like K's), so R is
estimated as the least-squares slope of the rate against time, accumulated chunk by chunk,
with the standard error the fitted Q, N, B, K imply (:func:`slope_variance`). |z| >= 1.96 gives
``fitted`` (interval +- 1 se) and the ramp's known Welch contribution is then subtracted from
the PSD fit; otherwise ``upper-bound`` |slope| + 1.645 se.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import InsufficientDataError, UsageError
from ..lines import LINE_ALPHA, SpectralLine
from ..logpsd import BinnedPsd, ramp_ordinates, term_ordinates
from ..spectral_pass import ChannelSpectrum, SpectralAccumulator
from .allan_gls import DCHI2_CI68, DCHI2_UB95, LRT_DETECT, sinusoid_avar
from .common import FIT_TERMS, TERM_ALPHA, default_edf
from .result import ChannelData, ChannelFit

__all__ = [
    "PsdFit",
    "estimate",
    "material_lines",
    "fit_binned_psd",
    "fit_channel_spectrum",
    "slope_variance",
]

_SPECTRAL = ("Q", "N", "B", "K")
_Z_RAMP = 1.96  # two-sided 5 % test of a signed slope
#: a top octave this far (relative PSD) and 3 sd below the model fitted under it is a roll-off
_ROLLOFF_TOL = 0.02
#: at most the top three octaves (above fs/16) are left out as a roll-off
_ROLLOFF_MIN_FRACTION = 1.0 / 16.0
#: a line goes to the Allan fit when its AVAR bump is at least this share of the noise AVAR
LINE_AVAR_SHARE = 0.05
#: humps are left out over [f_lo / 1.25, 1.25 f_hi]
_HUMP_SKIRT = 1.25


# =========================================================================================
# slope of the rate against time: standard error under the noise model
# =========================================================================================


@lru_cache(maxsize=1)
def _slope_integrals() -> tuple[float, float]:
    """I_K = int g^2/x^2 dx and I_B = int g^2/|x| dx over the real line, g = sin x/x^2 - cos x/x."""
    from scipy.integrate import quad

    def g(x: float) -> float:
        if x < 1e-3:
            return x / 3.0 - x**3 / 30.0
        return math.sin(x) / x**2 - math.cos(x) / x

    ik = 2.0 * sum(quad(lambda x: g(x) ** 2 / x**2, a, b, limit=200)[0] for a, b in _pieces())
    ib = 2.0 * sum(quad(lambda x: g(x) ** 2 / x, a, b, limit=200)[0] for a, b in _pieces())
    return ik, ib


def _pieces() -> list[tuple[float, float]]:
    edges = [0.0] + [math.pi * k for k in range(1, 400)] + [math.inf]
    return list(zip(edges[:-1], edges[1:]))


def slope_variance(duration_s: float, *, Q: float = 0.0, N: float = 0.0, B: float = 0.0, K: float = 0.0) -> float:
    """Variance [unit^2/s^2] of the least-squares rate slope over a record of T seconds.

    With weights a(t) = 12 (t - T/2)/T^3, Var = int |a^(f)|^2 S(f) df over the two-sided model
    PSD, |a^(f)|^2 = (36/T^2)(sin x/x^2 - cos x/x)^2, x = pi f T: white 12 N^2/T^3; random
    walk (9 K^2/(pi T)) I_K = 6 K^2/(5 T); flicker (18 B^2/(pi T^2)) I_B; quantization (its
    end-point differences) 72 Q^2/T^4.
    """
    T = float(duration_s)
    ik, ib = _slope_integrals()
    return 12.0 * N**2 / T**3 + 9.0 * K**2 / (math.pi * T) * ik + 18.0 * B**2 / (math.pi * T**2) * ib + 72.0 * Q**2 / T**4


# =========================================================================================
# the log-PSD regression
# =========================================================================================


def _design(b: BinnedPsd, terms: Sequence[str]) -> NDArray[np.float64]:
    """Expected bin means per unit theta: (bins, terms)."""
    L = b.segment_samples
    rates = b.level_rate_hz()
    A = np.empty((b.n_bins, len(terms)))
    cache: dict[tuple[str, int], NDArray[np.float64]] = {}
    for i in range(b.n_bins):
        fsj, lv = float(rates[i]), int(b.level[i])
        for j, t in enumerate(terms):
            key = (t, lv)
            if key not in cache:
                cache[key] = ramp_ordinates(L, fsj) if t == "R" else term_ordinates(t, L, fsj, lv)
            A[i, j] = cache[key][b.ordinates[i]].mean()
    return A


def _tridiagonal_whitener(corr: NDArray[np.float64], sd: NDArray[np.float64]) -> NDArray[np.float64]:
    """W = U^-1 for C = U U', C = corr * sd sd' tridiagonal (neighbouring bins only).

    The bidiagonal Cholesky factor and its inverse by recurrence, O(n^2) without LAPACK
    (a LAPACK call on a small matrix can cost 0.1 s on a loaded machine, OpenBLAS threads).
    """
    n = sd.size
    d = sd**2
    e = np.diag(corr, 1) * sd[:-1] * sd[1:] if n > 1 else np.zeros(0)
    diag = np.empty(n)
    low = np.zeros(n)  # low[i] = U[i, i-1]
    for i in range(n):
        v = d[i] - (low[i] ** 2 if i else 0.0)
        diag[i] = math.sqrt(max(v, 1e-300))
        if i + 1 < n:
            low[i + 1] = e[i] / diag[i]
    W = np.zeros((n, n))
    for i in range(n):
        W[i, i] = 1.0 / diag[i]
        if i:
            W[i, :i] = -low[i] * W[i - 1, :i] / diag[i]
    return W


class _LogProblem:
    """y = ln P - bias, whitened by the fixed covariance; model ln(A theta + offset)."""

    def __init__(self, b: BinnedPsd, A: NDArray[np.float64], offset: NDArray[np.float64]) -> None:
        from scipy.special import polygamma, psi

        nu = b.dof
        self.y = np.log(b.psd) - (psi(nu / 2.0) - np.log(nu / 2.0))
        self.var = polygamma(1, nu / 2.0)
        sd = np.sqrt(self.var)
        self.W = _tridiagonal_whitener(b.corr, sd)
        self.A = A
        self.offset = offset
        # column scales: theta_j = s_j x_j with each column reaching the data somewhere
        with np.errstate(divide="ignore"):
            ratio = np.abs(A) / b.psd[:, None]
        self.scale = 1.0 / np.maximum(ratio.max(axis=0), 1e-300)

    def white(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.W @ v

    def model(self, theta: NDArray[np.float64], cols: Sequence[int], fixed: float = 0.0, fixed_col: int | None = None) -> NDArray[np.float64]:
        e = self.offset + self.A[:, list(cols)] @ theta
        if fixed_col is not None:
            e = e + self.A[:, fixed_col] * fixed
        return e

    def chi2(self, theta: NDArray[np.float64], cols: Sequence[int], fixed: float = 0.0, fixed_col: int | None = None) -> float:
        e = self.model(theta, cols, fixed, fixed_col)
        if np.any(e <= 0):
            return math.inf
        r = self.white(self.y - np.log(e))
        return float(r @ r)

    def solve(self, cols: Sequence[int], *, fixed: float = 0.0, fixed_col: int | None = None,
              start: NDArray[np.float64] | None = None, max_iter: int = 100) -> tuple[NDArray[np.float64], float]:
        """min chi^2 over theta[cols] >= 0 (projected Gauss-Newton); (theta, chi2)."""
        from scipy.optimize import nnls

        cols = list(cols)
        s = self.scale[cols]
        base = self.offset + (self.A[:, fixed_col] * fixed if fixed_col is not None else 0.0)
        if not cols:
            return np.zeros(0), self.chi2(np.zeros(0), cols, fixed, fixed_col)
        As = self.A[:, cols] * s
        if start is None:
            # relative least squares in linear space
            P = np.exp(self.y)
            x, _ = nnls(As / P[:, None], 1.0 - base / P)
            if not np.any(x > 0) and np.all(base <= 0):
                x = np.full(len(cols), 1e-3)
        else:
            x = np.asarray(start, dtype=np.float64) / s
        x = np.maximum(x, 0.0)

        def cost(xx: NDArray[np.float64]) -> float:
            e = base + As @ xx
            if np.any(e <= 0):
                return math.inf
            r = self.white(self.y - np.log(e))
            return float(r @ r)

        c = cost(x)
        if not math.isfinite(c):  # a start with E <= 0 (a negative column too large): drop those
            neg = np.min(As, axis=0) < 0
            x = np.where(neg, 0.0, x) + np.where(neg, 0.0, 1e-3)
            c = cost(x)
            if not math.isfinite(c):  # no admissible model with this fixed value
                return x * s, math.inf
        for _ in range(max_iter):
            e = base + As @ x
            r = self.y - np.log(e)
            J = As / e[:, None]  # d ln e / d x
            both = self.white(np.column_stack([J, r + J @ x]))
            Jw, rhs = both[:, :-1], both[:, -1]
            xn, _ = nnls(Jw, rhs, maxiter=50 * len(cols))
            step = 1.0
            cn = cost(xn)
            while cn > c and step > 1e-6:
                step *= 0.5
                xt = x + step * (xn - x)
                cn = cost(xt)
                if cn <= c:
                    xn = xt
                    break
            if cn > c:
                break
            done = c - cn <= 1e-10 * max(c, 1.0)
            x, c = xn, cn
            if done:
                break
        return x * s, c


@dataclass(frozen=True, kw_only=True)
class PsdFit(ChannelFit):
    """Result of the PSD fit (:func:`estimate`): a :class:`~.result.ChannelFit` plus its internals.

    ``bins`` are the log-binned PSD values fitted and ``model_psd`` the fitted model there;
    ``phi`` the chi^2 scale applied to every threshold; ``f_min_hz`` / ``f_max_hz`` the band
    used; ``slope`` / ``slope_se`` the rate trend [unit/s] that gives R; ``spectral_lines`` the
    lines left out. ``tau_s`` / ``avar`` are the measured Allan points the orchestration
    passed (possibly empty) and ``model_avar`` the PSD model's AVAR there (detected terms plus
    the lines as sinusoids), so that the adequacy check compares the PSD model with the
    measured Allan curve.
    """

    method: str = "psd"
    chi2: float
    dof: int
    phi: float
    f_min_hz: float
    f_max_hz: float
    bins: BinnedPsd
    model_psd: NDArray[np.float64]
    slope: float = 0.0
    slope_se: float = 0.0
    mean: float = 0.0
    spectral_lines: tuple[SpectralLine, ...] = ()
    edf: NDArray[np.float64] | None = None
    sample_rate_hz: float = math.nan
    filter_theta: float = 0.0

    @property
    def reduced_chi2(self) -> float:
        return self.chi2 / self.dof if self.dof > 0 else math.nan

    def fit_info(self) -> dict[str, Any]:
        """The ``fit`` object of the channel JSON (SI)."""
        b = self.bins
        return {
            "method": "psd",
            "objective": "log-PSD regression, dof-weighted, psi bias removed, covariance fixed from the dof",
            "chi2": self.chi2,
            "dof": self.dof,
            "reduced_chi2": self.reduced_chi2 if self.dof > 0 else None,
            "phi": self.phi,
            "f_min_hz": self.f_min_hz,
            "f_max_hz": self.f_max_hz,
            "segment_samples": b.segment_samples,
            "psd_bins": {"f_hz": b.f_hz.tolist(), "psd": b.psd.tolist(), "dof": b.dof.tolist(),
                         "model": self.model_psd.tolist()},
            "slope": self.slope,
            "slope_se": self.slope_se,
            "filter_nuisance": self.filter_theta or None,
            "taus_used": [float(t) for t in self.tau_s],
            "avar_measured": [float(v) for v in self.avar],
            "avar_model": [float(v) for v in self.model_avar] if self.model_avar is not None else None,
            "notes": list(self.notes),
        }


def _why(name: str, kind: str, f_min: float, f_max: float, trimmed: bool) -> str:
    if name == "K":
        region = "rate-random-walk" if kind == "gyro" else "acceleration-random-walk"
        return (f"record too short to reach the {region} region: no f^-2 rise above the other terms down to "
                f"the lowest frequency {f_min:.3g} Hz (about 2/T); value = 95 % profile upper bound")
    if name == "Q":
        why = " (the band above was left out as a low-pass roll-off)" if trimmed else ""
        return (f"not detected: no f^2 rise up to {f_max:.3g} Hz{why}; value = 95 % profile upper bound")
    if name == "B":
        return ("not detected: no 1/f region between the white noise and the random walk; "
                "value = 95 % profile upper bound")
    return "not detected under the other terms; value = 95 % profile upper bound"


def _profile_root(prob: _LogProblem, col: int, others: list[int], chi2_min: float, delta: float,
                  theta_hat: float, scale: float, start: NDArray[np.float64]) -> tuple[float, float]:
    """(lower, upper) theta_col where the profile chi^2 exceeds chi2_min by delta."""
    from scipy.optimize import brentq

    warm = {"x": start.copy()}

    def g(v: float) -> float:
        th, c = prob.solve(others, fixed=v, fixed_col=col, start=warm["x"] if warm["x"].size else None)
        if th.size:
            warm["x"] = np.maximum(th, 0.0)
        return c - chi2_min - delta

    # upper: grow geometrically from the estimate
    step = max(scale, theta_hat * 0.05, 1e-300)
    lo_v, hi_v = theta_hat, theta_hat + step
    for _ in range(200):
        if g(hi_v) > 0:
            break
        lo_v, hi_v = hi_v, hi_v + 2.0 * (hi_v - theta_hat) + step
    else:
        return 0.0, hi_v
    upper = brentq(g, lo_v, hi_v, xtol=1e-6 * hi_v + 1e-300, rtol=1e-6, maxiter=100)
    lower = 0.0
    if theta_hat > 0:
        warm["x"] = start.copy()
        if g(0.0) > 0:
            lower = brentq(g, 0.0, theta_hat, xtol=1e-6 * theta_hat + 1e-300, rtol=1e-6, maxiter=100)
    return lower, upper


def _fit_columns(bins: BinnedPsd, A: NDArray[np.float64], names: list[str], offset: NDArray[np.float64],
                 kind: str, f_min: float, trimmed: bool) -> dict[str, Any]:
    """Selection, intervals and bounds of one set of columns (see :func:`fit_binned_psd`)."""
    prob = _LogProblem(bins, A, offset)
    n_b = bins.n_bins
    if n_b <= len(names):
        raise InsufficientDataError(
            f"the PSD has {n_b} bins for {len(names)} terms: the record is too short for this model"
        )
    all_cols = list(range(len(names)))
    th_full, c_full = prob.solve(all_cols)
    dof_full = n_b - len(names)
    phi = max(1.0, c_full / dof_full)
    kept = list(all_cols)
    th_kept, c_kept = th_full, c_full
    while len(kept) > 1:
        gains = []
        for j in kept:
            rest = [i for i in kept if i != j]
            _, c_wo = prob.solve(rest)
            gains.append((c_wo - c_kept) / phi)
        worst = int(np.argmin(gains))
        if gains[worst] >= LRT_DETECT:
            break
        kept.pop(worst)
        th_kept, c_kept = prob.solve(kept)
    full_theta = np.zeros(len(names))
    full_theta[kept] = th_kept
    # Fisher-type scale per column for the profile search: 1 / sqrt(J'C^-1 J)_jj
    e = np.maximum(prob.model(full_theta, all_cols), 1e-300)
    Jw = prob.white(A / e[:, None])
    info_diag = np.maximum(np.einsum("ij,ij->j", Jw, Jw), 1e-300)
    f_max = float(bins.f_hi_hz.max())
    out: dict[str, Any] = {}
    for j, name in enumerate(names):
        if name == "F":
            continue
        sc = 1.0 / math.sqrt(info_diag[j])
        if j in kept:
            others = [i for i in kept if i != j]
            start = th_kept[[kept.index(i) for i in others]]
            lo, hi = _profile_root(prob, j, others, c_kept, DCHI2_CI68 * phi, float(th_kept[kept.index(j)]), sc, start)
            out[name] = (math.sqrt(max(th_kept[kept.index(j)], 0.0)), (math.sqrt(lo), math.sqrt(hi)), "fitted", None)
        else:
            cols = sorted(kept + [j])
            th_j, c_j = prob.solve(cols)
            tj = float(th_j[cols.index(j)])
            others = [i for i in cols if i != j]
            start = th_j[[cols.index(i) for i in others]]
            _, ub = _profile_root(prob, j, others, c_j, DCHI2_UB95 * phi, tj, sc, start)
            _, hi68 = _profile_root(prob, j, others, c_j, DCHI2_CI68 * phi, tj, sc, start)
            out[name] = (math.sqrt(ub), (0.0, math.sqrt(min(hi68, ub))), "upper-bound",
                         _why(name, kind, f_min, f_max, trimmed))
    theta = {names[i]: float(th_kept[n]) for n, i in enumerate(kept)}
    return {"terms": out, "model": prob.model(th_kept, kept), "chi2": c_kept, "dof": n_b - len(kept),
            "phi": phi, "chi2_full": c_full, "theta": theta}


def fit_binned_psd(
    bins: BinnedPsd,
    *,
    kind: str = "gyro",
    terms: Sequence[str] = _SPECTRAL,
    ramp: float = 0.0,
    f_min_hz: float | None = None,
    trimmed: bool = False,
) -> tuple[dict[str, Any], NDArray[np.float64], float, int, float]:
    """Log-PSD regression of Q, N, B, K on binned data (module docstring).

    ``ramp`` [unit/s] adds the known Welch contribution of a rate ramp. Returns
    ``(terms_dict, model_psd, chi2, dof, phi)`` with ``terms_dict[name] = (value, ci68,
    status, message)`` for the spectral terms asked for, and ``terms_dict["filter"]`` the
    low-pass nuisance (``None`` when the data rise, or stay flat, towards Nyquist).

    The quantization column is signed: white angle noise is an MA(1) of the rate with lag-1
    correlation -1/2, and a sensor's short low-pass filter an MA(1)-like one with a positive
    lag-1 correlation. At every pyramid level both change the PSD by the same shape
    (1 - cos 2 pi u_j) / M (the boundary term of the 2^j-sample averages), so the fit is made
    twice, with the column and with it negated, and the better one kept: a rise is Q, a fall
    a ``filter`` nuisance (never reported as Q; research note s. 5.2).
    """
    names = [t for t in _SPECTRAL if t in terms]
    if not names:
        raise UsageError("terms: the PSD fit needs at least one of Q, N, B, K")
    A = _design(bins, names)
    offset = np.zeros(bins.n_bins)
    if ramp:
        offset = ramp**2 * _design(bins, ["R"])[:, 0]
    f_min = float(bins.f_lo_hz.min()) if f_min_hz is None else f_min_hz
    res = _fit_columns(bins, A, names, offset, kind, f_min, trimmed)
    res["terms"]["filter"] = None
    if "Q" in names:
        iq = names.index("Q")
        A_f = A.copy()
        A_f[:, iq] = -A[:, iq]
        names_f = ["F" if t == "Q" else t for t in names]
        res_f = _fit_columns(bins, A_f, names_f, offset, kind, f_min, trimmed)
        if res_f["theta"].get("F", 0.0) > 0 and res_f["chi2"] < res["chi2"]:
            q = res["terms"]["Q"]
            fs0 = bins.sample_rate_hz
            n2 = res_f["theta"].get("N", 0.0)
            # PSD at Nyquist relative to the white level: 1 - 4 theta_F fs / N^2 at the base rate
            deficit = 4.0 * res_f["theta"]["F"] * fs0 / n2 if n2 > 0 else math.nan
            res_f["terms"]["Q"] = (q[0], q[1], "upper-bound",
                                   "not detected: the PSD falls towards Nyquist (a low-pass filter in the sensor, "
                                   "fitted as a nuisance term, not as Q); value = 95 % profile upper bound")
            res_f["terms"]["filter"] = {"theta": res_f["theta"]["F"], "nyquist_deficit": deficit}
            res = res_f
    return res["terms"], res["model"], res["chi2"], res["dof"], res["phi"]


def _top_octave_deficit(bins: BinnedPsd, res_below: dict[str, Any], f_top: float) -> tuple[float, float]:
    """Weighted mean ln(data / prediction) over the bins in [f_top/2, f_top) and its standard
    error; the prediction extrapolates the detected terms of the fit below (``res_below``)."""
    from scipy.special import polygamma, psi

    sel = (bins.f_hi_hz >= f_top / 2) & (bins.f_hi_hz < f_top)
    if not sel.any():
        return 0.0, math.inf
    names = [t for t in _SPECTRAL if t in res_below and res_below[t][2] == "fitted"]
    top = bins.select(sel)
    pred = _design(top, names) @ np.array([res_below[t][0] ** 2 for t in names])
    filt = res_below.get("filter")
    if filt is not None:
        pred = pred - filt["theta"] * _design(top, ["Q"])[:, 0]
    pred = np.maximum(pred, 1e-300)
    nu = top.dof
    r = np.log(top.psd / pred) - (psi(nu / 2) - np.log(nu / 2))
    w = 1.0 / polygamma(1, nu / 2)
    return float(np.sum(w * r) / np.sum(w)), float(1.0 / math.sqrt(np.sum(w)))


def fit_channel_spectrum(
    spec: ChannelSpectrum,
    *,
    kind: str = "gyro",
    terms: Sequence[str] = FIT_TERMS,
    bins_per_octave: int = 8,
    min_dof: float = 10.0,
    tau_s: NDArray[np.float64] | None = None,
    avar: NDArray[np.float64] | None = None,
) -> PsdFit:
    """PSD fit of one channel: lines left out, roll-off trimmed, R from the slope.

    ``tau_s`` / ``avar``: measured Allan points at which the fitted model's AVAR is evaluated
    (for the adequacy check); optional.
    """
    bad = [t for t in terms if t not in FIT_TERMS]
    if bad:
        raise UsageError(f"terms: unknown {', '.join(bad)}; expected a subset of Q, N, B, K, R")
    fs = spec.sample_rate_hz
    # humps are left out with their skirts (a quarter of their frequency either side, where
    # narrow-band noise still lifts the PSD by several per cent)
    exclude = [((ln.f_lo_hz / _HUMP_SKIRT, ln.f_hi_hz * _HUMP_SKIRT) if ln.kind == "hump" else (ln.f_lo_hz, ln.f_hi_hz))
               + (ln.amplitude**2 / 4.0,) for ln in spec.lines]
    bins_all = spec.psd.binned(spec.channel, bins_per_octave=bins_per_octave, exclude=exclude, min_dof=min_dof)
    f_min = spec.psd.f_min_hz
    notes: list[str] = []
    if spec.lines:
        notes.append(f"{len(spec.lines)} spectral line(s)/hump(s) and their aliases left out of the PSD fit")
    f_top = fs / 2.0
    bins = bins_all
    spectral = [t for t in _SPECTRAL if t in terms]
    trimmed = False
    # low-pass roll-off: predict the top octave from a fit of the band below it; while the
    # data fall significantly and materially (> _ROLLOFF_TOL) below the prediction, drop it
    while f_top / 2 >= fs * _ROLLOFF_MIN_FRACTION:
        below = bins.select(bins.f_hi_hz < f_top / 2)
        if below.n_bins <= len(spectral) + 2:
            break
        res_b, _, _, _, phi_b = fit_binned_psd(below, kind=kind, terms=spectral, f_min_hz=f_min)
        mean_r, se = _top_octave_deficit(bins, res_b, f_top)
        if not (mean_r < math.log(1.0 - _ROLLOFF_TOL) and mean_r < -3.0 * se * math.sqrt(phi_b)):
            break
        trimmed = True
        notes.append(
            f"the PSD above {f_top / 2:.4g} Hz lies {100 * (1 - math.exp(mean_r)):.0f} % below the model fitted "
            "below it (a low-pass filter in the sensor): left out of the fit"
        )
        f_top /= 2
        bins = below
    res, model, c2, dof, phi = fit_binned_psd(bins, kind=kind, terms=spectral, f_min_hz=f_min, trimmed=trimmed)
    # ramp from the slope, its standard error from the spectral terms (upper-bound terms at
    # their bound: a random walk hidden under the bound must not pass for a ramp)
    vals = {t: (res[t][0] if t in res else 0.0) for t in _SPECTRAL}
    se_slope = math.sqrt(slope_variance(spec.duration_s, **vals))
    r_abs = abs(spec.slope)
    if "R" in terms:
        if se_slope > 0 and r_abs / se_slope >= _Z_RAMP:
            res, model, c2, dof, phi = fit_binned_psd(bins, kind=kind, terms=spectral, ramp=spec.slope,
                                                      f_min_hz=f_min, trimmed=trimmed)
            res["R"] = (r_abs, (max(r_abs - se_slope, 0.0), r_abs + se_slope), "fitted", None)
        else:
            res["R"] = (r_abs + 1.645 * se_slope, (0.0, r_abs + se_slope), "upper-bound",
                        f"no significant rate trend: least-squares slope {spec.slope:.3g} +- {se_slope:.3g} per s "
                        f"(|z| < {_Z_RAMP}); a ramp has no PSD, so R comes from the slope of the rate against time")
    filt = res.pop("filter", None)
    if filt is not None:
        notes.append(f"the PSD falls towards Nyquist like a short low-pass filter ({100 * filt['nyquist_deficit']:.3g} % "
                     "below the white level at Nyquist): fitted as a nuisance term (not Q)")
    value, ci68, status, message = {}, {}, {}, {}
    for t in FIT_TERMS:
        if t in res:
            value[t], ci68[t], status[t], message[t] = res[t]
        else:
            value[t], ci68[t], status[t], message[t] = 0.0, None, "absent", None
    tau = np.zeros(0) if tau_s is None else np.asarray(tau_s, dtype=np.float64)
    av = np.zeros(0) if avar is None else np.asarray(avar, dtype=np.float64)
    model_avar = edf = None
    if tau.size:
        from ..model import avar_basis

        det = [t for t in FIT_TERMS if status[t] == "fitted"] or ["N"]
        comps = avar_basis(tau, det) * np.array([value[t] ** 2 for t in det])
        model_avar = comps.sum(axis=1)
        m = np.rint(tau * fs)
        for ln in spec.lines:
            model_avar = model_avar + ln.amplitude**2 * sinusoid_avar(m, fs, ln.frequency_hz)
        if filt is not None:  # the low-pass nuisance: a negative quantization-shaped term, -3 theta / tau^2
            model_avar = np.maximum(model_avar - 3.0 * filt["theta"] / tau**2, 1e-300)
        # EDF of each measured point for the adequacy check: Greenhall's, for the noise that
        # dominates the PSD model there
        edf_func = default_edf()
        alpha = [TERM_ALPHA[det[int(i)]] for i in np.argmax(comps, axis=1)]
        edf = np.array([max(float(edf_func(a, int(mi), spec.n_samples)), 0.5) for a, mi in zip(alpha, m)])
    return PsdFit(
        terms=tuple(t for t in FIT_TERMS if t in terms), value=value, ci68=ci68, status=status, message=message,
        tau_s=tau, avar=av, model_avar=model_avar, edf=edf, notes=tuple(notes), chi2=c2, dof=dof, phi=phi,
        filter_theta=filt["theta"] if filt is not None else 0.0,
        f_min_hz=f_min, f_max_hz=float(bins.f_hi_hz.max()), bins=bins, model_psd=model, slope=spec.slope,
        slope_se=se_slope, mean=spec.mean, spectral_lines=tuple(spec.lines), sample_rate_hz=fs,
    )


def estimate(
    data: ChannelData,
    *,
    terms: Sequence[str] = FIT_TERMS,
    spectrum: ChannelSpectrum | None = None,
    line_alpha: float | None = LINE_ALPHA,
    bins_per_octave: int = 8,
) -> PsdFit:
    """The PSD fit as an estimator (the package's estimator signature).

    ``spectrum``: the channel's statistics from one chunked pass over the recording
    (:func:`~inertia_cli.noise.spectral_pass.spectra_of_recording`, which the orchestration
    shares between channels and with the line report); without it they are computed here from
    ``data.samples``. ``data.tau_s`` / ``data.avar`` (if any) are the Allan points the
    adequacy check compares the PSD model with.
    """
    if spectrum is None:
        if data.samples is None:
            raise UsageError(f"{data.name}: the PSD fit needs the rate samples, not only an Allan table")
        acc = SpectralAccumulator(data.sample_rate_hz, int(np.asarray(data.samples).size), line_alpha=line_alpha)
        acc.update(np.asarray(data.samples, dtype=np.float64))
        spectrum = acc.finish()[0]
    return fit_channel_spectrum(spectrum, kind=data.kind, terms=terms, bins_per_octave=bins_per_octave,
                                tau_s=data.tau_s, avar=data.avar)


def material_lines(fit: PsdFit, *, share: float = LINE_AVAR_SHARE) -> tuple[SpectralLine, ...]:
    """The lines of ``fit`` that matter to the Allan variance (the ones the Allan fit models).

    A line of peak amplitude Omega0 at f0 raises the AVAR most near tau = 0.371 / f0, by
    Omega0^2 sin^4(pi f0 tau) / (m^2 sin^2(pi f0 / fs)) (:func:`~.allan_gls.sinusoid_avar`).
    It is passed on when that peak, over the octave averaging factors m where it lies, is at
    least ``share`` of the AVAR of the PSD-fitted noise there: a weaker line changes no Allan
    point beyond its scatter, and a free column for it would only trade against N.
    """
    from ..model import avar_basis

    if not fit.spectral_lines:
        return ()
    fs = fit.sample_rate_hz
    det = [t for t in FIT_TERMS if fit.status[t] == "fitted"]
    out = []
    for ln in fit.spectral_lines:
        if ln.frequency_hz <= 0:
            continue
        m_peak = max(1.0, 0.371 * fs / ln.frequency_hz)
        m = np.unique(np.clip(np.rint(m_peak * np.array([0.5, 0.71, 1.0, 1.41, 2.0])), 1, None))
        bump = ln.amplitude**2 * sinusoid_avar(m, fs, ln.frequency_hz)
        noise = (avar_basis(m / fs, det) @ np.array([fit.value[t] ** 2 for t in det])) if det else np.zeros(m.size)
        if np.any(bump >= share * np.maximum(noise, 1e-300)):
            out.append(ln)
    return tuple(out)
