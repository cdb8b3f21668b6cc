"""The Allan-variance estimator (``method="weighted"``): generalised least squares on ln AVAR
with a covariance fixed from the data, term selection by likelihood ratio, profile bounds.

Method (``docs/fit.md``; research note ``real-sensor-identification.md`` sections 2-5):

1. **Points.** y_i = ln AVAR_i - [psi(nu_i/2) - ln(nu_i/2)]: the log of the measured
   overlapping AVAR with its bias removed (E ln(chi^2_nu/nu) = psi(nu/2) - ln(nu/2)), Var y_i
   = psi'(nu_i/2), nu_i Greenhall's EDF (:func:`inertia_cli.noise.edf.equivalent_dof`).
   The variance of a log point depends on the noise *shape* at tau_i, not on its level, so the
   weights cannot follow the model upwards (the runaway of a model-proportional reweighting).
2. **Covariance, fixed before the fit.** Pass 1: the EDF's noise exponent alpha from the
   measured curve's local slope (alpha = -2 mu - 1, mu the log-log slope of the ADEV, clipped
   to [-2, 2]), diagonal covariance; fit. Pass 2: nu_i from the pass-1 model's shape (the
   dominant term's alpha, the mixture correction of :class:`~.spectral.AvarProblem`) and the
   full correlation rho_ij between points from the pass-1 model spectrum; Sigma = D rho D is
   then frozen for everything that follows (selection, bounds, intervals). Grids denser than
   one point per octave are thinned by the orchestration; rho is shrunk 10 % towards the
   identity when its condition number exceeds 1e4.
3. **Model.** AVAR = A theta, theta >= 0: the IEEE terms, Gauss-Markov columns, one sinusoid
   column per given spectral line (IEEE Std 952 Annex C, discrete form for point samples:
   Omega0^2 sin^4(pi f0 m tau0) / (m^2 sin^2(pi f0 tau0)), Omega0 the peak amplitude) and,
   where the data fall below the white-noise line at the shortest taus, a *negative*
   c/tau^2 column: the sensor's low-pass filter (sigma^2 = N^2/tau - 1.5 M1/tau^2 beyond the
   filter's memory, M1 the first absolute moment of the rate autocovariance). That column is
   a nuisance: it is never reported as Q, and Q is then not identifiable (``absent``).
   Solved by Gauss-Newton steps that are each a non-negative least-squares problem
   (Lawson-Hanson on the whitened, linearised problem), with step halving.
4. **Model-discrepancy floor.** If chi^2 exceeds its degrees of freedom, delta is chosen so
   that chi^2 = dof under Sigma + delta^2 I (Paule & Mandel, J. Res. NBS 1982), and every
   test, bound and interval below uses that covariance. delta is a relative AVAR error the
   power-law model cannot explain; it is reported.
5. **Selection that cannot cascade.** All terms are estimated together in the full model.
   Term k is *detected* when Lambda_k = chi^2(theta_k = 0) - chi^2_min > 2.71, the 5 % point of
   the boundary law 1/2 chi^2_0 + 1/2 chi^2_1 (Chernoff 1954; Self & Liang 1987). Nothing is
   deleted sequentially, so no test depends on another's outcome.
6. **Intervals and bounds.** A detected term's 68 % interval is its profile interval at
   Delta chi^2 = 1 (the other coefficients refitted, >= 0). An undetected term is
   ``upper-bound`` at its profile 95 % bound (Delta chi^2 = 2.71): the bounding model, with the
   others refitted, still passes through the data.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, minimize

from ...errors import FitError, InsufficientDataError, UsageError
from ..chi2 import chi2_sf  # scipy.stats.chi2.sf, without importing scipy.stats
from .common import (FIT_TERMS, TERM_ALPHA, EdfFunc, avar_basis, check_gauss_markov, default_edf, gauss_markov_avar,
                     slope_alpha)
from .observability import why_unseen
from .log_gls import LogGls, finite_record_correlation, log_moments
from .result import AvarFit, ChannelData
from .spectral import PSD_TERMS, AvarProblem

__all__ = ["fit_avar", "estimate", "point_estimate", "LRT_DETECT", "DCHI2_CI68", "DCHI2_UB95", "sinusoid_avar"]

#: 5 % point of the boundary law 1/2 chi2_0 + 1/2 chi2_1 (= the 90 % point of chi2_1).
LRT_DETECT = 2.705543454095404
#: chi^2 gain that switches to the low-pass-filter nuisance instead of Q (a structural choice,
#: so stricter than a term's detection: p = 0.14 % under the boundary law).
LRT_FILTER = 9.0
#: Delta chi^2 of a two-sided 68.27 % profile interval.
DCHI2_CI68 = 1.0
#: Delta chi^2 of a one-sided 95 % profile bound (= the 90 % point of chi2_1).
DCHI2_UB95 = 2.705543454095404
#: rho is shrunk towards the identity above this condition number (research note s. 2.2).
_COND_MAX = 1e4
#: significance level of the chi^2 test that calls for the discrepancy floor delta.
CHI2_REJECT = 0.01
#: largest delta (relative AVAR) searched by Paule-Mandel.
_DELTA_MAX = 10.0


def sinusoid_avar(m: NDArray[np.float64], sample_rate_hz: float, frequency_hz: float) -> NDArray[np.float64]:
    """AVAR at tau = m / f_s of a sampled sinusoid of unit peak amplitude [unit^2 per unit^2].

    Omega0 sin(2 pi f0 t + phi), point-sampled at f_s: sigma^2(m tau0) = sin^4(pi f0 m tau0) /
    (m^2 sin^2(pi f0 tau0)) times Omega0^2 (IEEE Std 952 Annex C in its exact discrete form;
    the continuous sin^4(pi f0 tau)/(pi f0 tau)^2 is its limit for f0 << f_s). Tones above the
    Nyquist frequency alias by themselves (the formula is periodic in f0).
    """
    x = math.pi * float(frequency_hz) / float(sample_rate_hz)
    s = math.sin(x)
    mm = np.asarray(m, dtype=np.float64)
    if abs(s) < 1e-12:
        return np.zeros_like(mm)
    return np.sin(x * mm) ** 4 / (mm**2 * s * s)


# -----------------------------------------------------------------------------------------
# the design: named non-negative columns
# -----------------------------------------------------------------------------------------


@dataclass
class _Design:
    names: list[str]
    A: NDArray[np.float64]

    def sub(self, keep: Sequence[str]) -> _Design:
        idx = [self.names.index(k) for k in keep]
        return _Design([self.names[i] for i in idx], self.A[:, idx])


def _columns(tau: NDArray[np.float64], m: NDArray[np.int64], fs: float, terms: Sequence[str], lines: Sequence[Any],
             tau_c: Sequence[float], with_filter: bool) -> _Design:
    terms = [t for t in terms if not (with_filter and t == "Q")]  # Q and the filter are collinear
    names: list[str] = list(terms)
    cols = [avar_basis(tau, terms)] if terms else []
    if with_filter:
        names.append("filter")
        cols.append((-1.0 / tau**2)[:, None])
    for k, ln in enumerate(lines):
        names.append(f"line{k}")
        cols.append(sinusoid_avar(m, fs, float(ln.frequency_hz))[:, None])
    for k, tc in enumerate(tau_c):
        names.append(f"gm{k}")
        cols.append(gauss_markov_avar(tau, 1.0, tc)[:, None])
    A = np.hstack(cols) if cols else np.zeros((tau.size, 0))
    return _Design(names, A)


# -----------------------------------------------------------------------------------------
# covariance of the log points
# -----------------------------------------------------------------------------------------


def _model_alpha(prob: AvarProblem, design: _Design, x: NDArray[np.float64], tau_c: Sequence[float]) -> tuple[NDArray[np.int64], list[str]]:
    """alpha of the term dominating the model at each tau (IEEE terms and GM; nuisance columns
    and lines do not set the noise type), and the dominant names."""
    comp = design.A * x[None, :]
    alphas, names = [], []
    for j, nm in enumerate(design.names):
        if nm in TERM_ALPHA:
            alphas.append(np.full(prob.tau.size, TERM_ALPHA[nm]))
            names.append(nm)
        elif nm.startswith("gm"):
            r = prob.tau / tau_c[int(nm[2:])]
            alphas.append(np.where(r < 0.5, -2, np.where(r > 2.0, 0, -1)))
            names.append(nm)
    keep = [j for j, nm in enumerate(design.names) if nm in TERM_ALPHA or nm.startswith("gm")]
    if not keep or not np.any(comp[:, keep] > 0):
        return np.zeros(prob.tau.size, dtype=np.int64), ["N"] * prob.tau.size
    dom = np.argmax(comp[:, keep], axis=1)
    al = np.array(alphas)[dom, np.arange(prob.tau.size)].astype(np.int64)
    return al, [names[i] for i in dom]


def _psd_x(design: _Design, x: NDArray[np.float64], tau_c: Sequence[float]) -> tuple[list[str], NDArray[np.float64]]:
    """(names, theta) in the layout AvarProblem's spectral functions expect: IEEE PSD terms,
    then the GM sigma^2 in tau_c order."""
    terms = [nm for nm in design.names if nm in PSD_TERMS]
    vals = [x[design.names.index(nm)] for nm in terms]
    vals += [x[design.names.index(f"gm{k}")] for k in range(len(tau_c))]
    return terms, np.asarray(vals, dtype=np.float64)


# -----------------------------------------------------------------------------------------
# the fit
# -----------------------------------------------------------------------------------------


@dataclass
class _Fit:
    design: _Design
    x: NDArray[np.float64]
    chi2: float
    n_iter: int
    tau_c: tuple[float, ...] = ()


@dataclass
class _Channel:
    """Everything the estimator needs about one channel, frozen after pass 2."""

    tau: NDArray[np.float64]
    m: NDArray[np.int64]
    avar: NDArray[np.float64]
    fs: float
    n: int
    kind: str | None
    terms: tuple[str, ...]
    lines: tuple[Any, ...]
    n_gm: int
    prob: AvarProblem
    correlated: bool
    bias_correct: bool
    nu: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    alpha: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sigma0: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    gls: LogGls | None = None
    notes: list[str] = field(default_factory=list)

    def log_points(self, nu: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        bias, var = log_moments(nu)
        y = np.log(self.avar) - (bias if self.bias_correct else 0.0)
        return y, var

    def fit(self, design: _Design, x0: NDArray[np.float64] | None = None) -> _Fit:
        assert self.gls is not None
        x, f, it = self.gls.solve(design.A, x0)
        return _Fit(design, x, f, it)

    def fit_gm(self, with_filter: bool, tau_c0: Sequence[float] | None) -> _Fit:
        """The full model; with Gauss-Markov terms chi^2 is minimised over log tau_c too."""
        if not self.n_gm:
            return self.fit(_columns(self.tau, self.m, self.fs, self.terms, self.lines, (), with_filter))
        lo, hi = math.log(self.tau[0]), math.log(self.tau[-1])

        def run(logtc: NDArray[np.float64]) -> _Fit:
            tcs = tuple(float(v) for v in np.exp(np.sort(np.clip(logtc, lo, hi))))
            f = self.fit(_columns(self.tau, self.m, self.fs, self.terms, self.lines, tcs, with_filter))
            f.tau_c = tcs
            return f

        if tau_c0 is None:
            grid = np.linspace(lo, hi, 24 if self.n_gm == 1 else 12)
            cands = ([np.array([g]) for g in grid] if self.n_gm == 1
                     else [np.array([a, b]) for i, a in enumerate(grid) for b in grid[i + 1:]])
            start = min(cands, key=lambda c: run(c).chi2)
        else:
            start = np.log(np.asarray(tau_c0, dtype=np.float64))
        res = minimize(lambda v: run(v).chi2, start, method="Nelder-Mead",
                       options={"xatol": 1e-4, "fatol": 1e-9, "maxiter": 300})
        return run(res.x)


def _prepare(ch: _Channel, allow_filter: bool) -> tuple[_Fit, bool]:
    """Pass 1 (alpha from the data, diagonal), pass 2 (nu and rho from the pass-1 model), and
    the choice between a Q term and the low-pass filter nuisance. Freezes ch.gls's covariance.
    Returns the pass-2 full fit and whether the filter nuisance is used."""
    alpha1 = slope_alpha(ch.tau, ch.avar)
    nu1 = ch.prob.edf(alpha1)
    y1, var1 = ch.log_points(nu1)
    ch.gls = LogGls(y1, np.diag(var1))
    p1 = ch.fit_gm(False, None)
    if allow_filter and "Q" in ch.terms:
        p1f = ch.fit_gm(True, p1.tau_c or None)
        if p1f.chi2 < p1.chi2:
            p1 = p1f
    # pass 2: EDF from the pass-1 model's shape, correlation from its spectrum
    alpha, dominant = _model_alpha(ch.prob, p1.design, p1.x, p1.tau_c)
    nu = ch.prob.edf(alpha)
    names, xs = _psd_x(p1.design, p1.x, p1.tau_c)
    if not p1.tau_c and ch.correlated:
        nu = nu * ch.prob.mixture_edf_factor(names, xs, dominant)
    y, var = ch.log_points(nu)
    rho = ch.prob.correlation(names, xs, p1.tau_c) if ch.correlated else np.eye(ch.tau.size)
    rho = finite_record_correlation(rho, ch.m, ch.n)
    if ch.tau.size > 1 and np.linalg.cond(rho) > _COND_MAX:
        rho = 0.9 * rho + 0.1 * np.eye(ch.tau.size)
        ch.notes.append("the correlation between taus was shrunk 10 % towards the identity (condition > 1e4)")
    sd = np.sqrt(var)
    ch.nu, ch.alpha = nu, alpha
    ch.sigma0 = rho * np.outer(sd, sd)
    ch.gls = LogGls(y, ch.sigma0)
    # Q or filter nuisance, decided under the frozen covariance
    full = ch.fit_gm(False, p1.tau_c or None)
    use_filter = False
    if allow_filter and "Q" in ch.terms:
        withf = ch.fit_gm(True, p1.tau_c or None)
        jf = withf.design.names.index("filter")
        if withf.x[jf] > 0 and full.chi2 - withf.chi2 > LRT_FILTER:
            use_filter = True
            full = withf
    return full, use_filter


def _dof(ch: _Channel, f: _Fit) -> int:
    return int(ch.tau.size - np.count_nonzero(f.x > 0) - len(f.tau_c))


def _paule_mandel(ch: _Channel, full: _Fit) -> tuple[float, _Fit]:
    """delta with chi^2_min(Sigma + delta^2 I) = dof, refitted at delta; 0 unless the chi^2 test
    rejects the model at :data:`CHI2_REJECT` (scatter the statistical covariance explains
    needs no floor, and a floor there would drown the precise short-tau points)."""
    assert ch.gls is not None
    dof = _dof(ch, full)
    if dof <= 0 or chi2_sf(full.chi2, dof) >= CHI2_REJECT:
        return 0.0, full
    eye = np.eye(ch.tau.size)
    state = {"fit": full}

    def g(log_delta: float) -> float:
        ch.gls.set_cov(ch.sigma0 + math.exp(2 * log_delta) * eye)  # type: ignore[union-attr]
        f = ch.fit_gm("filter" in full.design.names, full.tau_c or None) if ch.n_gm else ch.fit(full.design, state["fit"].x)
        state["fit"] = f
        return f.chi2 - dof

    lo, hi = math.log(1e-6), math.log(_DELTA_MAX)
    if g(hi) > 0:
        ch.notes.append(f"the model-discrepancy floor reached its cap delta = {_DELTA_MAX:g}")
        return _DELTA_MAX, state["fit"]
    ld = brentq(g, lo, hi, xtol=1e-3, rtol=1e-6)
    g(ld)
    return math.exp(ld), state["fit"]


def _profile(ch: _Channel, full: _Fit, j: int, theta: float, warm: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
    """min chi^2 with column j fixed at theta (the others refitted >= 0)."""
    assert ch.gls is not None
    A = full.design.A
    others = [i for i in range(A.shape[1]) if i != j]
    x, f, _ = ch.gls.solve(A[:, others], [warm[others], full.x[others]], offset=theta * A[:, j])
    out = np.empty(A.shape[1])
    out[others] = x
    out[j] = theta
    return f, out


def _profile_limit(ch: _Channel, full: _Fit, j: int, dchi2: float, s_guess: float, upper: bool) -> tuple[float, NDArray[np.float64]]:
    """theta_j where the profile chi^2 reaches chi2_min + dchi2 (above or below the estimate);
    for the lower limit 0 when the profile at 0 stays below. Returns (theta, bounding vector)."""
    target = full.chi2 + dchi2
    th0 = float(full.x[j])
    cache: dict[float, tuple[float, NDArray[np.float64]]] = {}
    warm = {"x": full.x.copy()}

    def prof(t: float) -> float:
        if t not in cache:
            f, xv = _profile(ch, full, j, t, warm["x"])
            cache[t] = (f, xv)
            if math.isfinite(f):
                warm["x"] = xv
        return cache[t][0]

    if not upper:
        if th0 <= 0 or prof(0.0) <= target:
            return 0.0, cache.get(0.0, (0.0, full.x))[1]
        t = brentq(lambda v: prof(v) - target, 0.0, th0, xtol=1e-6 * th0, rtol=1e-4)
        return t, cache[t][1] if t in cache else _profile(ch, full, j, t, full.x)[1]
    # upper: bracket geometrically from the Gaussian guess
    step = s_guess * math.sqrt(dchi2) if s_guess > 0 and math.isfinite(s_guess) else max(th0, 1e-30)
    hi = th0 + max(step, 1e-12 * max(th0, 1e-300))
    for _ in range(80):
        if prof(hi) > target:
            break
        hi = th0 + 4.0 * (hi - th0)
    else:
        return math.inf, full.x
    lo = th0
    # solve in log(theta - th0) would be nicer; brentq on theta with a relative tolerance suffices
    t = brentq(lambda v: prof(v) - target, lo, hi, xtol=1e-6 * hi, rtol=1e-4)
    prof(t)
    return t, cache[t][1]


def fit_avar(
    tau_s: NDArray[np.float64],
    avar: NDArray[np.float64],
    m: NDArray[np.int64],
    n_samples: int,
    *,
    terms: Sequence[str] = FIT_TERMS,
    gauss_markov: int = 0,
    lines: Sequence[Any] = (),
    edf_func: EdfFunc | None = None,
    kind: str | None = "gyro",
    correlated: bool = True,
    bias_correct: bool = True,
    filter_nuisance: bool = True,
    min_terms: float = 1.0,
) -> AvarFit:
    """Log-AVAR generalised least-squares fit of the IEEE 952 model (module docstring).

    Parameters
    ----------
    tau_s : (k,) array [s]
        Averaging times of the overlapping AVAR points (at most about two per octave).
    avar : (k,) array [unit^2]
        Measured overlapping Allan variance at ``tau_s``.
    m : (k,) int array
        Averaging factors (tau / tau0), for the EDF.
    n_samples : int
        Length of the rate series the AVAR came from.
    terms : sequence of str
        Terms to fit (subset of ``Q N B K R``); the others are reported ``absent``.
    gauss_markov : 0, 1 or 2
        Number of first-order Gauss-Markov terms to add (nonlinear in tau_c).
    lines : sequence
        Spectral lines (objects with ``frequency_hz`` [Hz] and ``amplitude`` [unit], the peak
        amplitude Omega0), each modelled by a sinusoid AVAR column with a free amplitude.
    edf_func : callable(alpha, m, n_samples) -> float, optional
        EDF of an overlapping AVAR point; default Greenhall's
        (:func:`inertia_cli.noise.edf.equivalent_dof`).
    kind : "gyro" or "accel"
        Only used for the wording of messages.
    correlated : bool
        Use the correlation between the AVAR points (default). False: diagonal covariance.
    bias_correct : bool
        Remove the log bias psi(nu/2) - ln(nu/2) of each point (default). False fits ln AVAR
        as given, e.g. an exact closed-form curve.
    filter_nuisance : bool
        Allow the negative 1/tau^2 nuisance of a low-pass filter when the data call for it.
    min_terms : float
        Points whose overlapping sum has fewer than ``min_terms`` x m terms (n + 1 - 2m) are
        left out (reported in ``excluded``); 0 keeps every point.

    Returns
    -------
    AvarFit

    Raises
    ------
    InsufficientDataError
        Fewer AVAR points than parameters.
    FitError
        No positive model fits the points.
    """
    edf_func = edf_func or default_edf()
    tau = np.asarray(tau_s, dtype=np.float64)
    y = np.asarray(avar, dtype=np.float64)
    m_arr = np.asarray(m, dtype=np.int64)
    good = np.isfinite(y) & (y > 0) & np.isfinite(tau) & (tau > 0)
    tau, y, m_arr = tau[good], y[good], m_arr[good]
    order = np.argsort(tau)
    tau, y, m_arr = tau[order], y[order], m_arr[order]
    tau, y, m_arr, excluded = _usable_points(tau, y, m_arr, int(n_samples), min_terms)
    unknown = set(terms) - set(FIT_TERMS)
    if unknown:
        raise UsageError(f"terms: unknown {', '.join(sorted(unknown))}; expected a subset of Q, N, B, K, R")
    terms = tuple(t for t in FIT_TERMS if t in set(terms))
    n_gm = check_gauss_markov(gauss_markov)
    lines = tuple(ln for ln in lines if float(ln.frequency_hz) > 0)
    n_par = len(terms) + 2 * n_gm + len(lines)
    if tau.size < max(n_par, 2) + 1:
        raise InsufficientDataError(
            f"only {tau.size} usable Allan-variance points for {n_par} parameters: "
            "the record is too short for this model (use a longer record or fewer --terms)"
        )
    fs = float(m_arr[0] / tau[0])
    ch = _Channel(tau, m_arr, y, fs, int(n_samples), kind, terms, lines, n_gm,
                  AvarProblem(tau, y, m_arr, n_samples, edf_func, kind, correlated), correlated, bias_correct)
    full, use_filter = _prepare(ch, filter_nuisance)
    if not np.any(full.x > 0):
        raise FitError("no noise term could be fitted: the Allan variance is not positive")
    chi2_0 = full.chi2
    delta, full = _paule_mandel(ch, full)
    fit = _finish(ch, full, use_filter, delta, chi2_0)
    return dataclasses.replace(fit, excluded=excluded) if excluded else fit


def _usable_points(tau: NDArray[np.float64], y: NDArray[np.float64], m: NDArray[np.int64], n: int,
                   min_terms: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64],
                                              tuple[dict[str, Any], ...]]:
    """Leave out the points whose overlapping sum holds fewer than ``min_terms`` averaging
    lengths of terms (n + 1 - 2m < min_terms m): one or two effectively independent
    differences, a chi^2 with about one degree of freedom whose log is far from normal and
    whose weight rests entirely on the record length assumed. Returns the kept points and
    the reasons for the others."""
    few = (n + 1 - 2 * m) < min_terms * m
    excluded = tuple({"tau_s": float(t_), "reason": (
        f"fewer than {min_terms:g} averaging length of terms in the overlapping sum (n + 1 - 2m = "
        f"{n + 1 - 2 * int(mm)} < {min_terms:g} m): about one degree of freedom, too few for a "
        "log-normal weight")} for t_, mm in zip(tau[few], m[few]))
    return tau[~few], y[~few], m[~few], excluded


def point_estimate(
    tau_s: NDArray[np.float64],
    avar: NDArray[np.float64],
    m: NDArray[np.int64],
    n_samples: int,
    *,
    terms: Sequence[str] = FIT_TERMS,
    kind: str | None = "gyro",
    correlated: bool = True,
) -> dict[str, float]:
    """The estimate theta (squared coefficients of the detected terms and the nuisance columns,
    by column name) of :func:`fit_avar` without its bounds and intervals: covariance passes,
    discrepancy floor, selection, fit.
    For resampling (:func:`~.bootstrap.bootstrap_intervals`)."""
    tau, y, m_arr, _ = _usable_points(np.asarray(tau_s, dtype=np.float64), np.asarray(avar, dtype=np.float64),
                                      np.asarray(m, dtype=np.int64), int(n_samples), 1.0)
    ch = _Channel(tau, m_arr, y, float(m_arr[0] / tau[0]), int(n_samples), kind, tuple(terms), (), 0,
                  AvarProblem(tau, y, m_arr, n_samples, default_edf(), kind, correlated), correlated, True)
    full, _ = _prepare(ch, True)
    _, full = _paule_mandel(ch, full)
    _, _, red, _ = _select(ch, full)
    return {nm: float(v) for nm, v in zip(red.design.names, red.x)}


def _finish(ch: _Channel, full: _Fit, use_filter: bool, delta: float, chi2_0: float) -> AvarFit:
    assert ch.gls is not None
    names = full.design.names
    lrt, detected, red, notes = _select(ch, full)
    names_r = red.design.names
    x = red.x
    model = red.design.A @ x
    cov = ch.gls.fisher_cov(red.design.A, x)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))

    value: dict[str, float] = {}
    ci68: dict[str, tuple[float, float] | None] = {}
    status: dict[str, str] = {}
    message: dict[str, str | None] = {}
    for name in FIT_TERMS:
        if name not in ch.terms:
            value[name], ci68[name], status[name] = 0.0, None, "absent"
            message[name] = "excluded by the user (--terms)"
            continue
        if name not in names:  # Q replaced by the filter nuisance
            value[name], ci68[name], status[name] = 0.0, None, "absent"
            message[name] = ("not identifiable: the shortest taus fall below the white-noise line (the sensor's "
                             "low-pass filter, fitted as a negative 1/tau^2 nuisance), which a quantization term "
                             "of either sign would trade against; quantization needs the PSD's f^2 rise")
            continue
        if name in detected:
            j = names_r.index(name)
            lo, _ = _profile_limit(ch, red, j, DCHI2_CI68, sd[j], upper=False)
            hi, _ = _profile_limit(ch, red, j, DCHI2_CI68, sd[j], upper=True)
            value[name] = math.sqrt(float(x[j]))
            ci68[name] = (math.sqrt(max(lo, 0.0)), math.sqrt(hi))
            status[name], message[name] = "fitted", None
            continue
        # undetected: profile bound in the model of the detected terms plus this one
        wk = _refit(ch, full, [nm for nm in names if nm in red.design.names or nm == name], red)
        j = wk.design.names.index(name)
        s_k = math.sqrt(max(float(ch.gls.fisher_cov(wk.design.A, np.maximum(wk.x, 1e-300))[j, j]), 0.0))
        ub, vec = _profile_limit(ch, wk, j, DCHI2_UB95, s_k, upper=True)
        hi68, _ = _profile_limit(ch, wk, j, DCHI2_CI68, s_k, upper=True)
        if not math.isfinite(ub):
            raise FitError(f"term {name}: the data put no finite upper bound on it")
        value[name] = math.sqrt(ub)
        ci68[name] = (0.0, math.sqrt(min(hi68, ub)))
        status[name] = "upper-bound"
        message[name] = why_unseen(name, ch.kind, ub, ch.tau, _rest_model(ch, wk, vec, j), ch.nu, lrt[name])

    bounded = [nm for nm in FIT_TERMS if status.get(nm) == "upper-bound"]
    bounds_info: dict[str, dict[str, float]] = {nm: {"alone": value[nm]} for nm in bounded}
    joint: dict[str, float] = {}
    if bounded:
        lam = _joint_bound_scale(ch, red, {nm: value[nm] ** 2 for nm in bounded})
        for nm in bounded:
            joint[nm] = math.sqrt(lam) * value[nm]
            bounds_info[nm]["joint"] = joint[nm]
            bounds_info[nm]["scale_theta"] = lam
            if lam < 1.0:
                others = ", ".join(o for o in bounded if o != nm)
                message[nm] = (f"{message[nm]}; used at {joint[nm]:.4g} (joint_bound: {100 * lam:.3g} % of its own "
                               f"bound in theta{', together with ' + others if others else ''}), so that the model "
                               "with the fitted terms at their estimates and every bound at its joint value stays "
                               "within Delta chi^2 = 2.71 of the best fit")
        notes.append("upper bounds are profile bounds (Delta chi^2 = 2.71, the detected terms refitted); the model "
                     f"uses {', '.join(bounded)} at {100 * lam:.3g} % of their own bounds (theta, joint_bound) so "
                     "that, with the fitted terms at their estimates, it stays within Delta chi^2 = 2.71 of the "
                     "best fit")

    names = names_r
    full = red
    gm_out = []
    for k, tc in enumerate(full.tau_c):
        j = names.index(f"gm{k}")
        s2 = float(x[j])
        sig = lrt[f"gm{k}"] > LRT_DETECT
        if sig:
            lo, _ = _profile_limit(ch, full, j, DCHI2_CI68, sd[j], upper=False)
            hi, _ = _profile_limit(ch, full, j, DCHI2_CI68, sd[j], upper=True)
            ub = hi
        else:
            lo = 0.0
            hi, _ = _profile_limit(ch, full, j, DCHI2_CI68, sd[j], upper=True)
            ub, _ = _profile_limit(ch, full, j, DCHI2_UB95, sd[j], upper=True)
        s_ltc = _log_tau_c_sd(ch, full, k)
        gm_out.append({
            "sigma": math.sqrt(max(s2, 0.0)),
            "sigma_ci68": (math.sqrt(max(lo, 0.0)), math.sqrt(hi)),
            "sigma_ub95": math.sqrt(ub),
            "tau_c_s": tc,
            "tau_c_ci68": (tc * math.exp(-s_ltc), tc * math.exp(s_ltc)),
            "z": math.sqrt(lrt[f"gm{k}"]),
            "lrt": lrt[f"gm{k}"],
            "significant": bool(sig),
        })

    lines_out = []
    for k, ln in enumerate(ch.lines):
        j = names.index(f"line{k}")
        lines_out.append({
            "frequency_hz": float(ln.frequency_hz),
            "amplitude_given": float(getattr(ln, "amplitude", math.nan)),
            "amplitude": math.sqrt(max(float(x[j]), 0.0)),
            "lrt": lrt[f"line{k}"],
            "detected": bool(lrt[f"line{k}"] > LRT_DETECT),
        })
    filt = None
    if use_filter:
        j = names.index("filter")
        c = float(x[j])
        filt = {
            "c_s2": c,
            "lrt": lrt["filter"],
            "m1": c / 1.5,
            "deficit_first_tau": float(c / ch.tau[0] ** 2 / (model[0] + c / ch.tau[0] ** 2)),
            "note": ("a negative c/tau^2 AVAR term (the sensor's low-pass filter; c = 1.5 M1, M1 the first "
                     "absolute moment of the rate autocovariance): a nuisance, never reported as Q, and "
                     "left out of the model used for synthesis and prediction"),
        }
    dof = _dof(ch, full)
    kept = [nm for nm in FIT_TERMS if nm in detected]
    kept_idx = [names.index(k) for k in kept]
    theta = x[kept_idx].copy()
    theta_cov = cov[np.ix_(kept_idx, kept_idx)].copy()
    return AvarFit(
        terms=ch.terms, value=value, ci68=ci68, status=status, message=message,
        gauss_markov=tuple(gm_out), kept=tuple(kept), theta=theta, theta_cov=theta_cov,
        tau_s=ch.tau, avar=ch.avar, model_avar=model, edf=ch.nu, alpha=ch.alpha,
        chi2=full.chi2, dof=dof, reduced_chi2=full.chi2 / dof if dof > 0 else math.nan, n_iter=full.n_iter,
        converged=True,
        notes=tuple(notes), delta=delta, chi2_no_delta=chi2_0, lrt=lrt, lines=tuple(lines_out), bounds=bounds_info,
        joint_bound=joint,
        short_tau_filter=filt, columns=tuple(names), theta_all=x.copy(),
        design=full.design.A.copy(), sigma=ch.sigma0.copy(), y_log=ch.gls.y.copy(),
    )


def _select(ch: _Channel, full: _Fit) -> tuple[dict[str, float], list[str], _Fit, list[str]]:
    """Likelihood ratio of every column against the full model (one frozen covariance), the
    detected IEEE terms, and the model of the detected terms plus the nuisance, line and GM
    columns, fitted once. Returns (lrt, detected, reduced fit, notes)."""
    names = full.design.names
    lrt: dict[str, float] = {}
    for j, nm in enumerate(names):
        if full.x[j] <= 0:
            lrt[nm] = 0.0
            continue
        f0, _ = _profile(ch, full, j, 0.0, full.x)
        lrt[nm] = max(f0 - full.chi2, 0.0)
    ieee = [nm for nm in names if nm in FIT_TERMS]
    detected = [nm for nm in ieee if lrt[nm] > LRT_DETECT]
    notes = list(ch.notes)
    if ieee and not detected:
        best = max(ieee, key=lambda nm: lrt[nm])
        detected = [best]
        notes.append(f"no term is detected (every likelihood ratio < 2.71); {best} is kept as the fitted term")
    keep = [nm for nm in names if nm not in FIT_TERMS or nm in detected]
    return lrt, detected, _refit(ch, full, keep), notes


def _joint_bound_scale(ch: _Channel, red: _Fit, theta_ub: dict[str, float]) -> float:
    """Largest lam in (0, 1] such that the fitted model ``red`` *as it stands* (its columns at
    their estimates, as synth and predict hold them) plus every bounded term at lam * its own
    profile bound (theta) is within Delta chi^2 = 2.71 of the best fit, and so is every
    smaller lam.

    Each own bound refits the detected terms (they shrink to make room for the term), so the
    bounds put on top of the unchanged estimates overshoot the data where the bounded terms
    dominate (the longest taus): the ADIS16405 gyros' used model reached 2-4x the measured
    ADEV at 650-2600 s. lam is one parameter along a direction the own bounds fix, hence
    the one-sided 95 % point of chi^2_1."""
    assert ch.gls is not None
    cols = _columns(ch.tau, ch.m, ch.fs, list(theta_ub), (), (), False)
    off_unit = cols.A @ np.array([theta_ub[nm] for nm in cols.names])
    base = red.design.A @ red.x
    target = red.chi2 + DCHI2_UB95

    def excess(lam: float) -> float:
        return ch.gls.chi2_of(base + lam * off_unit) - target  # type: ignore[union-attr]

    if excess(1.0) <= 0 and all(excess(v) <= 0 for v in np.geomspace(1e-6, 1.0, 25)[:-1]):
        return 1.0
    lo = 0.0
    for v in np.geomspace(1e-9, 1.0, 37):  # first exceedance going up from 0
        if excess(float(v)) > 0:
            return float(brentq(excess, lo, float(v), xtol=1e-9, rtol=1e-6)) if lo > 0 or excess(0.0) <= 0 else 0.0
        lo = float(v)
    return 1.0


def _refit(ch: _Channel, full: _Fit, keep: Sequence[str], warm: _Fit | None = None) -> _Fit:
    """The model of the columns ``keep`` (GM correlation times as in ``full``) under the frozen
    covariance, warm-started from ``warm`` (default ``full``)."""
    src = warm or full
    d = full.design.sub([nm for nm in full.design.names if nm in keep])
    x0 = np.array([src.x[src.design.names.index(nm)] if nm in src.design.names else 0.0 for nm in d.names])
    f = ch.fit(d, x0)
    f.tau_c = full.tau_c
    return f


def _rest_model(ch: _Channel, full: _Fit, vec: NDArray[np.float64], j: int):  # type: ignore[no-untyped-def]
    """AVAR(tau) of the bounding model ``vec`` without column j (IEEE and GM columns only)."""
    names = full.design.names
    keep = [n for n in names if (n in FIT_TERMS or n.startswith("gm")) and n != names[j]]
    coef = np.array([vec[names.index(n)] for n in keep])
    ieee = [n for n in keep if n in FIT_TERMS]
    tcs = [full.tau_c[int(n[2:])] for n in keep if n.startswith("gm")]

    def rest(grid: NDArray[np.float64]) -> NDArray[np.float64]:
        return _columns(grid, np.ones(grid.size, dtype=np.int64), ch.fs, ieee, (), tcs, False).A @ coef

    return rest


def _log_tau_c_sd(ch: _Channel, full: _Fit, k: int) -> float:
    """sd of log tau_c from the curvature of the profile chi^2 (others refitted)."""
    h = 0.05

    def chi2_at(s: float) -> float:
        tcs = list(full.tau_c)
        tcs[k] = tcs[k] * math.exp(s)
        d = _columns(ch.tau, ch.m, ch.fs, [n for n in full.design.names if n in FIT_TERMS], ch.lines, tcs,
                     "filter" in full.design.names)
        return ch.fit(d, full.x).chi2

    c2 = (chi2_at(h) - 2 * full.chi2 + chi2_at(-h)) / h**2
    return math.sqrt(2.0 / c2) if c2 > 0 else math.inf


def estimate(
    data: ChannelData,
    *,
    terms: Sequence[str] = FIT_TERMS,
    gauss_markov: int = 0,
    correlated: bool = True,
    edf_func: EdfFunc | None = None,
) -> AvarFit:
    """The Allan-variance fit as an estimator (the package's estimator signature):
    :func:`fit_avar` on ``data``'s Allan-variance points and spectral lines."""
    return fit_avar(data.tau_s, data.avar, data.m, data.n_samples, terms=terms, gauss_markov=gauss_markov,
                    lines=data.lines, kind=data.kind, correlated=correlated, edf_func=edf_func)
