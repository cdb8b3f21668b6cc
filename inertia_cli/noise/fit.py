"""IEEE Std 952 noise-model fit on the overlapping Allan variance, with uncertainty.

Model (``docs/conventions.md``)::

    AVAR(tau) = 3 Q^2/tau^2 + N^2/tau + (2 ln 2/pi) B^2 + K^2 tau/3 + R^2 tau^2/2
                [+ sum_k AVAR_GM(tau; sigma_k, tau_c_k)]

It is linear in theta = (Q^2, N^2, B^2, K^2, R^2) (and in sigma_k^2 for fixed tau_c_k).

Estimator (``method="weighted"``)
---------------------------------
1. Overlapping AVAR at octave averaging factors m = 1, 2, 4, ... (NIST SP 1065 s. 5.2.4).
2. Generalised non-negative least squares: minimise r^T C^-1 r (r = measured - model AVAR)
   subject to theta >= 0 (Lawson-Hanson NNLS on the whitened problem). The covariance C of the
   AVAR points has
   - variances Var(AVAR_i) = 2 model_i^2 / EDF_i, EDF_i Greenhall's equivalent degrees of
     freedom (Greenhall & Riley, PTTI 2003) for the power-law exponent alpha of the term that
     dominates the *current model* at tau_i, scaled by V_dom/V_mix (large-record relative
     variances of the dominant term alone and of the whole model) where terms mix;
   - correlations from the model spectrum: for Gaussian data the AVAR estimates are quadratic
     forms, Cov(AVAR_a, AVAR_b) ~ int |H_a|^2 |H_b|^2 S^2 df. Octave points are far from
     independent (adjacent-octave correlation 0.5 for white noise, 0.9 for a random walk;
     checked against simulation in the tests); ignoring it makes the 68 % intervals cover
     the truth only ~45 % of the time (survey s. 6.2 set-up), with it ~65-70 %.
   Weights and model are iterated to a fixed point (iteratively reweighted, damped after five
   steps). Weights come from the model, not the measured values, so points that happen to
   fluctuate low do not pull the fit down.
3. Covariance of theta: (J^T C^-1 J)^-1, multiplied by max(1, reduced chi^2) (Birge ratio:
   an unmodelled effect widens the intervals instead of being ignored). 68 % interval of a
   coefficient c = sqrt(theta): [sqrt(max(theta - s, 0)), sqrt(theta + s)] (the sqrt is
   monotone, so the interval keeps the coverage of the theta interval).
4. Observability. Backward elimination: while the least significant kept term has
   theta / s < sqrt(2) (it does not lower Akaike's information criterion: for one linear
   parameter the chi^2 drop is z^2), it is removed and the rest refitted. A removed term is
   ``upper-bound``: it is refitted together with the kept ones, and its value is the one-sided
   95 % bound max(theta, 0) + 1.645 s, its ``ci68`` [0, sqrt(max(theta, 0) + s)]. The message
   says why the data cannot see it: K and R are limited by the record length (the tau beyond
   which the term at its bound would exceed the rest of the model, and the degrees of freedom
   there), Q by the sample rate, N and B by their neighbours.

Gauss-Markov terms (``gauss_markov=1|2``) are fitted by variable projection: for fixed
correlation times the model is linear (NNLS), and chi^2 is minimised over log tau_c (grid, then
Nelder-Mead), inside the same reweighting loop. Their covariance comes from the Jacobian.

``method="ieee-points"`` reproduces the classic single-point read-offs of the MATLAB example
and NaveGo (survey s. 2.1) for comparison with datasheets: the point whose local log-log slope
is nearest to -1, -1/2, 0, +1/2, +1 gives Q = sigma tau/sqrt(3), N = sigma sqrt(tau),
B = sigma/0.664, K = sigma sqrt(3/tau), R = sigma sqrt(2)/tau.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize, nnls

from ..errors import FitError, InsufficientDataError, UsageError
from .model import TERM_NAMES, ChannelNoise, GaussMarkov, NoiseModel, Term, avar_basis
from .spectra import allan_difference_gain, discrete_psd_two_sided

__all__ = [
    "FIT_TERMS",
    "TERM_ALPHA",
    "avar_basis",
    "gauss_markov_avar",
    "AvarFit",
    "fit_avar",
    "ieee_points",
    "fit_noise_model",
    "METHODS",
    "CI_METHODS",
    "check_fit_options",
]

#: Fit methods of :func:`fit_noise_model`.
METHODS: tuple[str, ...] = ("weighted", "ieee-points")

#: Term names in model order.
FIT_TERMS: tuple[str, ...] = TERM_NAMES

#: Power-law exponent alpha (S_y ~ f^alpha) used for the EDF of a point that a term dominates.
#: R (rate ramp, S ~ f^-3) has no convergent overlapping-AVAR EDF; alpha = -2 (random walk) is
#: the closest admissible value and gives the fewest degrees of freedom of all, i.e. it is the
#: conservative choice.
TERM_ALPHA: dict[str, int] = {"Q": 2, "N": 0, "B": -1, "K": -2, "R": -2}

#: one-sided 95 % normal quantile
_Z95_ONE = 1.6448536269514722

EdfFunc = Callable[[int, int, int], float]


# -----------------------------------------------------------------------------------------
# closed forms
# -----------------------------------------------------------------------------------------


def gauss_markov_avar(tau_s: NDArray[np.float64], sigma: float, tau_c_s: float) -> NDArray[np.float64]:
    """AVAR of a first-order Gauss-Markov rate process of stationary sd ``sigma`` [unit^2].

    The exact closed form of :meth:`inertia_cli.noise.model.GaussMarkov.avar`; limits
    K^2 tau/3 with K^2 = 2 sigma^2/T for tau << T and N^2/tau with N^2 = 2 sigma^2 T for
    tau >> T; peak 0.617 sigma (deviation) at tau = 1.893 T.
    """
    return GaussMarkov(float(sigma), float(tau_c_s), status="fitted").avar(tau_s)


# -----------------------------------------------------------------------------------------
# weighted NNLS core
# -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AvarFit:
    """Result of :func:`fit_avar` on one channel (plain arrays, SI).

    ``value`` / ``ci68`` / ``status`` / ``message`` are per term name (``Q N B K R``): the
    coefficient c (not c^2), its 68 % interval, ``"fitted"`` / ``"upper-bound"`` /
    ``"absent"`` and a note. ``gauss_markov`` holds dicts with ``sigma``, ``tau_c_s`` and
    their 68 % intervals. ``theta`` / ``theta_cov`` are the squared coefficients of the kept
    terms (``kept``) and their covariance.
    """

    terms: tuple[str, ...]
    value: dict[str, float]
    ci68: dict[str, tuple[float, float] | None]
    status: dict[str, str]
    message: dict[str, str | None]
    gauss_markov: tuple[dict[str, Any], ...]
    kept: tuple[str, ...]
    theta: NDArray[np.float64]
    theta_cov: NDArray[np.float64]
    tau_s: NDArray[np.float64]
    avar: NDArray[np.float64]
    model_avar: NDArray[np.float64]
    edf: NDArray[np.float64]
    alpha: NDArray[np.int64]
    chi2: float
    dof: int
    reduced_chi2: float
    n_iter: int
    converged: bool
    notes: tuple[str, ...] = field(default_factory=tuple)

    def fit_info(self) -> dict[str, Any]:
        """The ``fit`` block of the noise-model JSON (SI)."""
        return {
            "method": "weighted",
            "estimator": "oadev",
            "reduced_chi2": self.reduced_chi2,
            "chi2": self.chi2,
            "dof": self.dof,
            "n_iter": self.n_iter,
            "converged": self.converged,
            "taus_used": [float(t) for t in self.tau_s],
            "avar_measured": [float(v) for v in self.avar],
            "edf": [float(v) for v in self.edf],
            "alpha": [int(a) for a in self.alpha],
            "notes": list(self.notes),
        }


def _solve_nnls(A: NDArray[np.float64], y: NDArray[np.float64], wh: NDArray[np.float64]) -> NDArray[np.float64]:
    """argmin_{x >= 0} |wh (y - A x)|^2 (``wh`` the whitening matrix), columns scaled first."""
    if A.shape[1] == 0:
        return np.zeros(0)
    Aw = wh @ A
    scale = np.linalg.norm(Aw, axis=0)
    scale[scale == 0] = 1.0
    x, _ = nnls(Aw / scale, wh @ y, maxiter=50 * A.shape[1])
    return x / scale


def _chi2(A: NDArray[np.float64], x: NDArray[np.float64], y: NDArray[np.float64], wh: NDArray[np.float64]) -> float:
    r = wh @ (y - A @ x)
    return float(r @ r)


_SPECTRAL_CACHE: dict[tuple[Any, ...], tuple[Any, ...]] = {}


class _Problem:
    """One channel's data plus the EDF table and the spectral grid, shared by the fit steps."""

    mixture = True

    def __init__(self, tau_s, avar, m, n_samples, edf_func, kind, correlated):  # type: ignore[no-untyped-def]
        self.tau = np.asarray(tau_s, dtype=np.float64)
        self.y = np.asarray(avar, dtype=np.float64)
        self.m = np.asarray(m, dtype=np.int64)
        self.n = int(n_samples)
        self.fs = float(self.m[0] / self.tau[0])
        self.kind = kind
        self.correlated = correlated
        self._edf_func = edf_func
        self._edf: dict[int, NDArray[np.float64]] = {}
        if correlated:
            # spectral quantities depend only on (n, fs, m): shared by every channel and seed
            key = (self.n, self.fs, tuple(int(v) for v in self.m))
            cached = _SPECTRAL_CACHE.get(key)
            if cached is None:
                f, df = _freq_grid(self.n)
                h2 = allan_difference_gain(self.m[:, None], f[None, :])
                cached = (f, df, h2, {})
                if len(_SPECTRAL_CACHE) > 32:
                    _SPECTRAL_CACHE.clear()
                _SPECTRAL_CACHE[key] = cached
            self.f, self.df, self.h2, self._pairs = cached

    def edf(self, alpha: NDArray[np.int64]) -> NDArray[np.float64]:
        out = np.empty(self.tau.size)
        for a in np.unique(alpha):
            a = int(a)
            if a not in self._edf:
                vals = [float(self._edf_func(a, int(mi), self.n)) for mi in self.m]
                self._edf[a] = np.maximum(np.asarray(vals, dtype=np.float64), 0.5)
            sel = alpha == a
            out[sel] = self._edf[a][sel]
        return out

    def _pair(self, a: str, b: str) -> NDArray[np.float64]:
        key = (a, b) if a <= b else (b, a)
        M = self._pairs.get(key)
        if M is None:
            sa = _discrete_psd(self.f, self.fs, (a,), np.ones(1), ())
            sb = _discrete_psd(self.f, self.fs, (b,), np.ones(1), ())
            M = (self.h2 * (sa * sb * self.df)) @ self.h2.T
            self._pairs[key] = M
        return M

    def _gain(self, a: str) -> NDArray[np.float64]:
        """int |H_i|^2 s_a df for the unit spectrum of term a (its AVAR shape, up to a constant)."""
        key = (a, "")
        g = self._pairs.get(key)
        if g is None:
            sa = _discrete_psd(self.f, self.fs, (a,), np.ones(1), ())
            g = self.h2 @ (sa * self.df)
            self._pairs[key] = g
        return g

    def mixture_edf_factor(self, terms: Sequence[str], x: NDArray[np.float64], dominant: Sequence[str]) -> NDArray[np.float64]:
        """EDF(mixture) / EDF(dominant term alone) at each tau, from the large-record forms.

        The relative variance of an AVAR estimate is V = int |H|^4 S^2 / (int |H|^2 S)^2 (up to
        the record length, which cancels in the ratio). Greenhall's EDF is exact for one power
        law; where several terms contribute, EDF_mix = EDF_dom * V_dom / V_mix.
        """
        act = [(name, float(x[j])) for j, name in enumerate(terms) if name in _PSD_TERMS and x[j] > 0]
        k = self.tau.size
        if not self.correlated or len(act) < 2:
            return np.ones(k)
        G = np.zeros(k)
        a = np.zeros(k)
        for i, (na, xa) in enumerate(act):
            a += xa * self._gain(na)
            for nb, xb in act[i:]:
                G += (1.0 if na == nb else 2.0) * xa * xb * np.diag(self._pair(na, nb))
        v_mix = G / a**2
        out = np.ones(k)
        for i, d in enumerate(dominant):
            if d in _PSD_TERMS:
                v_dom = self._pair(d, d)[i, i] / self._gain(d)[i] ** 2
                out[i] = v_dom / v_mix[i]
        return out

    def correlation(self, terms: Sequence[str], x: NDArray[np.float64], tau_c: Sequence[float]) -> NDArray[np.float64]:
        """Correlation matrix of the AVAR estimates at the fitted taus under the current model.

        Large-record form of Cov(AVAR_a, AVAR_b) = 2 tr(Q_a S Q_b S) for the quadratic forms
        of Gaussian data: rho_ab = G_ab / sqrt(G_aa G_bb), G_ab = int |H_a|^2 |H_b|^2 S^2 df,
        H_m the transfer function of the overlapping Allan difference and S the model's
        discrete two-sided PSD. (The variances themselves come from Greenhall's EDF, which
        also holds for short records.) The rate ramp is deterministic and left out of S.
        """
        k = self.tau.size
        if not self.correlated:
            return np.eye(k)
        if tau_c:
            S = _discrete_psd(self.f, self.fs, terms, x, tau_c)
            if not np.any(S > 0):
                return np.eye(k)
            G = (self.h2 * (S**2 * self.df)) @ self.h2.T
        else:
            # S = sum_a x_a s_a, so G = sum_ab x_a x_b M_ab with M_ab cached per term pair
            act = [(name, float(x[j])) for j, name in enumerate(terms) if name in _PSD_TERMS and x[j] > 0]
            if not act:
                return np.eye(k)
            G = np.zeros((k, k))
            for i, (a, xa) in enumerate(act):
                for b, xb in act[i:]:
                    G += (1.0 if a == b else 2.0) * xa * xb * self._pair(a, b)
        d = np.sqrt(np.diag(G))
        d[d == 0] = 1.0
        P = G / np.outer(d, d)
        np.fill_diagonal(P, 1.0)
        return P


def _freq_grid(n_samples: int, per_octave: int = 256) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Frequencies [cycles/sample] in (1/(8n), 1/2] and quadrature weights.

    Octave bands sampled uniformly with ``per_octave`` points: in the band [f, 2f] this resolves
    the oscillation of |H_m|^2 (period 1/m) for every m <= per_octave/(8f), and for larger m the
    gain there is below 4/(pi m f)^2, negligible against its main lobe.
    """
    bands = []
    hi = 0.5
    while hi > 1.0 / (8.0 * n_samples):
        bands.append(np.linspace(hi / 2, hi, per_octave, endpoint=False))
        hi /= 2
    f = np.sort(np.concatenate(bands))
    return f, np.gradient(f)


#: terms with a stationary spectrum (R, a deterministic ramp, adds no estimation variance)
_PSD_TERMS = ("Q", "N", "B", "K")


def _discrete_psd(f, fs, terms, x, tau_c):  # type: ignore[no-untyped-def]
    """Two-sided PSD [unit^2 per cycle/sample] of the sampled rate under the model (no R).

    ``x`` holds the squared coefficients theta of ``terms`` then the GM sigma^2 (correlation
    times ``tau_c``); :func:`inertia_cli.noise.spectra.discrete_psd_two_sided`.
    """
    coef = {name: math.sqrt(float(x[j])) for j, name in enumerate(terms) if name in _PSD_TERMS and x[j] > 0}
    gm = [(math.sqrt(float(x[len(terms) + k])), float(tc)) for k, tc in enumerate(tau_c) if x[len(terms) + k] > 0]
    return discrete_psd_two_sided(f, fs, gauss_markov=gm, **coef)


def _whitener(prob: _Problem, terms, x, tau_c, model):  # type: ignore[no-untyped-def]
    """Matrix W with chi^2 = |W r|^2 for Var(AVAR_i) = 2 model_i^2/EDF_i and the model correlation."""
    alpha = _dominant_alpha(prob, terms, x, tau_c)
    edf = prob.edf(alpha)
    if prob.mixture and not tau_c:
        edf = edf * prob.mixture_edf_factor(terms, x, _dominant_names(prob, terms, x))
    floor = 1e-12 * float(np.max(prob.y))
    sd = np.maximum(model, floor) * np.sqrt(2.0 / edf)
    if not prob.correlated:
        return np.diag(1.0 / sd), alpha, edf
    P = prob.correlation(terms, x, tau_c)
    cov = P * np.outer(sd, sd)
    L = np.linalg.cholesky(cov + 1e-10 * np.diag(np.diag(cov)))
    return np.linalg.solve(L, np.eye(L.shape[0])), alpha, edf


def _dominant_names(prob: _Problem, terms: Sequence[str], x: NDArray[np.float64]) -> list[str]:
    comp = avar_basis(prob.tau, terms) * x[None, : len(terms)]
    return [terms[j] for j in np.argmax(comp, axis=1)] if len(terms) else []


def _gm_alpha(tau: NDArray[np.float64], tau_c: float) -> NDArray[np.int64]:
    x = tau / tau_c
    return np.where(x < 0.5, -2, np.where(x > 2.0, 0, -1)).astype(np.int64)


def _components(prob: _Problem, terms: Sequence[str], x: NDArray[np.float64], tau_c: Sequence[float]) -> NDArray[np.float64]:
    """(k, p) contributions of each kept term and GM term to the model AVAR."""
    A = _design(prob.tau, terms, tau_c)
    return A * x[None, :]


def _design(tau: NDArray[np.float64], terms: Sequence[str], tau_c: Sequence[float]) -> NDArray[np.float64]:
    cols = [avar_basis(tau, terms)]
    for tc in tau_c:
        cols.append(gauss_markov_avar(tau, 1.0, tc)[:, None])
    return np.hstack(cols)


def _dominant_alpha(prob: _Problem, terms: Sequence[str], x: NDArray[np.float64], tau_c: Sequence[float]) -> NDArray[np.int64]:
    comp = _components(prob, terms, x, tau_c)
    if comp.shape[1] == 0 or not np.any(comp > 0):
        return np.zeros(prob.tau.size, dtype=np.int64)
    dom = np.argmax(comp, axis=1)
    alphas = np.empty((prob.tau.size, comp.shape[1]), dtype=np.int64)
    for j, name in enumerate(terms):
        alphas[:, j] = TERM_ALPHA[name]
    for k, tc in enumerate(tau_c):
        alphas[:, len(terms) + k] = _gm_alpha(prob.tau, tc)
    return alphas[np.arange(prob.tau.size), dom]


def _best_tau_c(prob, terms, wh, tau_c0, n_gm):  # type: ignore[no-untyped-def]
    """Correlation times minimising chi^2 (linear part by NNLS) for fixed weights."""
    lo, hi = math.log(prob.tau[0]), math.log(prob.tau[-1])

    def cost(logtc: NDArray[np.float64]) -> float:
        logtc = np.sort(np.clip(logtc, lo, hi))
        tcs = np.exp(logtc)
        A = _design(prob.tau, terms, tcs)
        x = _solve_nnls(A, prob.y, wh)
        return _chi2(A, x, prob.y, wh)

    if tau_c0 is None:  # coarse grid first
        grid = np.linspace(lo, hi, 40 if n_gm == 1 else 16)
        if n_gm == 1:
            cands = [np.array([g]) for g in grid]
        else:
            cands = [np.array([a, b]) for i, a in enumerate(grid) for b in grid[i + 1 :]]
        start = min(cands, key=cost)
    else:
        start = np.log(np.asarray(tau_c0, dtype=np.float64))
    res = minimize(cost, start, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-10, "maxiter": 400})
    return tuple(float(v) for v in np.exp(np.sort(np.clip(res.x, lo, hi))))


def _irls(prob, terms, n_gm, *, max_iter=60, rtol=1e-6):  # type: ignore[no-untyped-def]
    """Iterate weights <- model to a fixed point. Returns (x, tau_c, wh, alpha, edf, n_iter, ok)."""
    y = prob.y
    # start: relative (1/AVAR^2) weights, i.e. a log-scale fit (nmayorov/allan-variance)
    wh = np.diag(1.0 / y)
    tau_c: tuple[float, ...] = ()
    if n_gm:
        tau_c = _best_tau_c(prob, terms, wh, None, n_gm)
    A = _design(prob.tau, terms, tau_c)
    x = _solve_nnls(A, y, wh)
    model = A @ x
    ok = False
    it = 0
    floor = 1e-12 * float(np.max(y))
    for it in range(1, max_iter + 1):
        wh, alpha, edf = _whitener(prob, terms, x, tau_c, model)
        if n_gm:
            tau_c = _best_tau_c(prob, terms, wh, tau_c, n_gm)
            A = _design(prob.tau, terms, tau_c)
        x = _solve_nnls(A, y, wh)
        new = A @ x
        change = float(np.max(np.abs(new - model) / np.maximum(model, floor)))
        # after a few plain steps, damp (weights from the mean of the last two models): the
        # plain iteration can oscillate around the fixed point when points are correlated
        model = new if it <= 5 else 0.5 * (new + model)
        if change < rtol:
            ok = True
            break
    wh, alpha, edf = _whitener(prob, terms, x, tau_c, model)
    return x, tau_c, wh, alpha, edf, it, ok


def _covariance(J: NDArray[np.float64], wh: NDArray[np.float64]) -> NDArray[np.float64]:
    Jw = wh @ J
    F = Jw.T @ Jw
    # scale for conditioning, then pseudo-invert (a singular direction gets a huge variance)
    d = np.sqrt(np.diag(F))
    d[d == 0] = 1.0
    return np.linalg.pinv(F / np.outer(d, d), rcond=1e-13) / np.outer(d, d)


_REGION = {
    ("Q", "gyro"): "quantization (angle white-noise) region",
    ("Q", "accel"): "quantization (velocity white-noise) region",
    ("N", "gyro"): "angle-random-walk region",
    ("N", "accel"): "velocity-random-walk region",
    ("B", "gyro"): "bias-instability (flicker) plateau",
    ("B", "accel"): "bias-instability (flicker) plateau",
    ("K", "gyro"): "rate-random-walk region",
    ("K", "accel"): "acceleration-random-walk region",
    ("R", "gyro"): "rate-ramp region",
    ("R", "accel"): "acceleration-ramp region",
}


def _why_unseen(name, kind, theta_ub, prob, kept, x, tau_c, edf):  # type: ignore[no-untyped-def]
    """Explain why term ``name`` is not observable.

    A term whose AVAR grows faster with tau than every other term (K, R) is limited by the
    record length; one that falls faster (Q) by the sample rate; B and N by the terms around
    them. The message quotes the tau beyond (below) which the term at its 95 % upper bound
    would exceed the rest of the model, and the degrees of freedom the record has there.
    """
    region = _REGION[(name, kind or "gyro")]
    t_min, t_max = float(prob.tau[0]), float(prob.tau[-1])
    grid = np.logspace(math.log10(t_min) - 4, math.log10(t_max) + 4, 801)
    term = theta_ub * avar_basis(grid, [name])[:, 0]
    rest = _design(grid, kept, tau_c) @ x if len(x) else np.zeros_like(grid)
    dom = term > rest
    if not np.any(dom):
        return (f"masked by the other terms at every tau: even at its 95 % upper bound the "
                f"{region} never dominates the model")
    t_lo, t_hi = float(grid[dom][0]), float(grid[dom][-1])
    logt = np.log(prob.tau)
    if name in ("K", "R"):
        if t_lo > t_max:
            where = f"beyond the longest tau, {t_max:.4g} s"
        else:
            nu = float(np.exp(np.interp(math.log(t_lo), logt, np.log(edf))))
            where = f"where the record gives about {nu:.2g} degrees of freedom or fewer"
        return (f"record too short to reach the {region}: at its 95 % upper bound the term would "
                f"exceed the rest of the model only beyond tau = {t_lo:.4g} s, {where}")
    if name == "Q":
        return (f"sample rate too low to see the {region}: at its 95 % upper bound the term would "
                f"exceed the rest of the model only below tau = {t_hi:.4g} s (shortest tau {t_min:.4g} s)")
    return (f"not detected: the {region} is masked by the neighbouring terms (the term is not "
            "significant, theta/sd < sqrt(2): it does not lower Akaike's criterion)")


@dataclass
class _State:
    x: NDArray[np.float64]
    tau_c: tuple[float, ...]
    wh: NDArray[np.float64]
    alpha: NDArray[np.int64]
    edf: NDArray[np.float64]
    n_iter: int
    ok: bool
    model: NDArray[np.float64]
    chi2: float
    dof: int
    red: float
    cov: NDArray[np.float64]
    cov_bound: NDArray[np.float64]
    z: NDArray[np.float64]


def _fit_state(prob: _Problem, kept: Sequence[str], n_gm: int, max_iter: int) -> _State:
    """IRLS fit of ``kept`` (+ GM terms) and its covariance, chi^2 and Wald z of theta."""
    x, tau_c, wh, alpha, edf, n_iter, ok = _irls(prob, kept, n_gm, max_iter=max_iter)
    A = _design(prob.tau, kept, tau_c)
    model = A @ x
    chi2 = _chi2(A, x, prob.y, wh)
    dof = prob.tau.size - (len(kept) + 2 * n_gm)
    red = chi2 / dof if dof > 0 else math.nan
    cov = _full_cov(prob, kept, x, tau_c, wh, red)
    # information on a linear term even where NNLS put it at zero (for upper bounds)
    cov_bound = _covariance(A, wh) * (max(1.0, red) if math.isfinite(red) else 1.0)
    sd = np.sqrt(np.maximum(np.diag(cov)[: len(kept)], 0.0))
    th = x[: len(kept)]
    z = np.where(th > 0, th / np.where(sd > 0, sd, np.inf), -np.inf)
    return _State(x, tau_c, wh, alpha, edf, n_iter, ok, model, chi2, dof, red, cov, cov_bound, z)


#: Allowed numbers of Gauss-Markov terms (``gauss_markov`` / ``--gauss-markov``).
GAUSS_MARKOV_COUNTS: tuple[int, ...] = (0, 1, 2)


def _check_gauss_markov(gauss_markov: Any) -> int:
    """``gauss_markov`` as an int in :data:`GAUSS_MARKOV_COUNTS`, else UsageError (exit 2)."""
    if isinstance(gauss_markov, bool) or gauss_markov not in GAUSS_MARKOV_COUNTS:
        raise UsageError(
            f"--gauss-markov / gauss_markov: {gauss_markov!r} is not allowed; expected one of "
            f"{', '.join(str(k) for k in GAUSS_MARKOV_COUNTS)}"
        )
    return int(gauss_markov)


def fit_avar(
    tau_s: NDArray[np.float64],
    avar: NDArray[np.float64],
    m: NDArray[np.int64],
    n_samples: int,
    *,
    terms: Sequence[str] = FIT_TERMS,
    gauss_markov: int = 0,
    edf_func: EdfFunc | None = None,
    kind: str | None = "gyro",
    min_z: float = math.sqrt(2.0),
    correlated: bool = True,
    max_iter: int = 60,
) -> AvarFit:
    """EDF-weighted, non-negative, iterated least-squares fit of the IEEE 952 AVAR model.

    Parameters
    ----------
    tau_s : (k,) array [s]
        Averaging times of the overlapping AVAR points, increasing.
    avar : (k,) array [unit^2]
        Measured overlapping Allan variance at ``tau_s``.
    m : (k,) int array
        Averaging factors (tau / tau0); used for the EDF.
    n_samples : int
        Length of the rate series the AVAR came from.
    terms : sequence of str
        Terms to fit (subset of ``Q N B K R``); the others are reported ``absent``.
    gauss_markov : 0, 1 or 2
        Number of first-order Gauss-Markov terms to add (nonlinear in tau_c).
    edf_func : callable(alpha, m, n_samples) -> float, optional
        Equivalent degrees of freedom of an overlapping AVAR point; default
        :func:`inertia_cli.noise.edf.equivalent_dof` (Greenhall).
    kind : "gyro" or "accel"
        Only used for the wording of messages.
    min_z : float
        A term is kept (``fitted``) only if theta / sd(theta) >= ``min_z`` in the fit that
        includes it (default sqrt(2): the term lowers Akaike's information criterion,
        chi^2 drop >= 2 for one parameter). 1.96 is a 95 % test; 1 asks only for a 68 %
        interval that excludes zero.
    correlated : bool
        Use the model's correlation between the AVAR points (generalised least squares,
        default). False gives the diagonal-weight fit of the survey s. 6.2.

    Returns
    -------
    AvarFit

    Raises
    ------
    InsufficientDataError
        Fewer AVAR points than parameters.
    FitError
        No term could be fitted.
    """
    if edf_func is None:
        from .edf import equivalent_dof

        edf_func = equivalent_dof  # type: ignore[assignment]
    tau = np.asarray(tau_s, dtype=np.float64)
    y = np.asarray(avar, dtype=np.float64)
    good = np.isfinite(y) & (y > 0) & np.isfinite(tau) & (tau > 0)
    tau, y, m_arr = tau[good], y[good], np.asarray(m)[good]
    order = np.argsort(tau)
    tau, y, m_arr = tau[order], y[order], m_arr[order]
    unknown = set(terms) - set(FIT_TERMS)
    if unknown:
        raise UsageError(f"terms: unknown {', '.join(sorted(unknown))}; expected a subset of Q, N, B, K, R")
    terms = tuple(t for t in FIT_TERMS if t in set(terms))
    _check_gauss_markov(gauss_markov)
    n_par = len(terms) + 2 * gauss_markov
    if tau.size < max(n_par, 2) + 1:
        raise InsufficientDataError(
            f"only {tau.size} usable Allan-variance points for {n_par} parameters: "
            "the record is too short for this model (use a longer record or fewer --terms)"
        )
    prob = _Problem(tau, y, m_arr, n_samples, edf_func, kind, correlated)

    # --- backward elimination of unobservable terms (Wald z of theta at each model's own
    # fixed point; z < sqrt(2) is where the term stops lowering Akaike's criterion) ----------
    kept = list(terms)
    notes: list[str] = []
    while True:
        st = _fit_state(prob, kept, gauss_markov, max_iter)
        if not kept:
            break
        z = st.z[: len(kept)]
        j = int(np.argmin(z))
        if z[j] >= min_z:
            break
        if len(kept) == 1 and gauss_markov == 0:
            if st.x[0] <= 0:
                raise FitError("no noise term could be fitted: the Allan variance is not positive")
            notes.append(f"{kept[0]} kept although not significant (z = {z[0]:.2f}): it is the only term")
            break
        kept.pop(j)
    x, tau_c, wh, alpha, edf, n_iter, ok = st.x, st.tau_c, st.wh, st.alpha, st.edf, st.n_iter, st.ok
    model, chi2, dof, red, cov = st.model, st.chi2, st.dof, st.red, st.cov
    sd = np.sqrt(np.maximum(np.diag(cov)[: len(kept)], 0.0))

    value: dict[str, float] = {}
    ci68: dict[str, tuple[float, float] | None] = {}
    status: dict[str, str] = {}
    message: dict[str, str | None] = {}
    for name in FIT_TERMS:
        if name not in terms:
            value[name], ci68[name], status[name] = 0.0, None, "absent"
            message[name] = "excluded by the user (--terms)"
            continue
        if name in kept:
            i = kept.index(name)
            th, s_ = float(x[i]), float(sd[i])
            value[name] = math.sqrt(th)
            ci68[name] = (math.sqrt(max(th - s_, 0.0)), math.sqrt(th + s_))
            status[name], message[name] = "fitted", None
            continue
        # unobservable: refit with the term added back; one-sided Gaussian bounds on theta
        with_j = [t for t in FIT_TERMS if t in kept or t == name]
        sj = _fit_state(prob, with_j, gauss_markov, max_iter)
        i = with_j.index(name)
        th = max(float(sj.x[i]), 0.0)
        s_ = math.sqrt(max(float(sj.cov_bound[i, i]), 0.0))
        ub95 = th + _Z95_ONE * s_
        value[name] = math.sqrt(ub95)
        ci68[name] = (0.0, math.sqrt(th + s_))
        status[name] = "upper-bound"
        message[name] = _why_unseen(name, kind, ub95, prob, kept, x, tau_c, edf)

    gm_out = []
    for k, tc in enumerate(tau_c):
        i = len(kept) + k
        s2 = float(x[i])
        s_s2 = math.sqrt(max(cov[i, i], 0.0))
        s_ltc = math.sqrt(max(cov[len(kept) + gauss_markov + k, len(kept) + gauss_markov + k], 0.0))
        z = s2 / s_s2 if s_s2 > 0 else (math.inf if s2 > 0 else 0.0)
        gm_out.append({
            "sigma": math.sqrt(max(s2, 0.0)),
            "sigma_ci68": (math.sqrt(max(s2 - s_s2, 0.0)), math.sqrt(s2 + s_s2)),
            "sigma_ub95": math.sqrt(max(s2, 0.0) + _Z95_ONE * s_s2),
            "tau_c_s": tc,
            "tau_c_ci68": (tc * math.exp(-s_ltc), tc * math.exp(s_ltc)),
            "z": z,
            "significant": bool(z >= min_z),
        })
    if not ok:
        notes.append(f"reweighting did not reach a fixed point in {max_iter} iterations")
    theta = x[: len(kept)].copy()
    return AvarFit(
        terms=terms, value=value, ci68=ci68, status=status, message=message,
        gauss_markov=tuple(gm_out), kept=tuple(kept), theta=theta,
        theta_cov=cov[: len(kept), : len(kept)].copy(), tau_s=tau, avar=y, model_avar=model,
        edf=edf, alpha=alpha, chi2=chi2, dof=dof, reduced_chi2=red, n_iter=n_iter,
        converged=ok, notes=tuple(notes),
    )


def _full_cov(prob, kept, x, tau_c, wh, red):  # type: ignore[no-untyped-def]
    """Covariance of (theta_kept, sigma_k^2, log tau_c_k), scaled by max(1, reduced chi^2).

    Parameters at the non-negativity bound (x = 0) are held fixed (zero rows/columns).
    """
    A = _design(prob.tau, kept, tau_c)
    cols = [A]
    for k, tc in enumerate(tau_c):
        h = 1e-4
        d = (gauss_markov_avar(prob.tau, 1.0, tc * math.exp(h)) - gauss_markov_avar(prob.tau, 1.0, tc * math.exp(-h))) / (2 * h)
        cols.append((x[len(kept) + k] * d)[:, None])
    J = np.hstack(cols)
    p = J.shape[1]
    free = np.ones(p, dtype=bool)
    free[: x.size] = x > 0
    for k in range(len(tau_c)):
        if x[len(kept) + k] <= 0:
            free[x.size + k] = False
    cov = np.zeros((p, p))
    if np.any(free):
        cov[np.ix_(free, free)] = _covariance(J[:, free], wh)
    scale = max(1.0, red) if math.isfinite(red) else 1.0
    return cov * scale


# -----------------------------------------------------------------------------------------
# classic single-point read-offs
# -----------------------------------------------------------------------------------------

#: target slope of log sigma vs log tau of each term's line
_IEEE_SLOPES: dict[str, float] = {"Q": -1.0, "N": -0.5, "B": 0.0, "K": 0.5, "R": 1.0}


def _read_off(name: str, tau_s: float, dev: float) -> float:
    """Coefficient of term ``name`` whose line passes through (tau, sigma): sigma / sqrt(basis)."""
    return dev / math.sqrt(float(avar_basis([tau_s], [name])[0, 0]))


def ieee_points(
    tau_s: NDArray[np.float64],
    dev: NDArray[np.float64],
    dev_lo: NDArray[np.float64] | None = None,
    dev_hi: NDArray[np.float64] | None = None,
    *,
    terms: Sequence[str] = FIT_TERMS,
    slope_tol: float = 0.25,
) -> dict[str, tuple[float, tuple[float, float] | None, str, str | None]]:
    """Classic single-point read-offs (MATLAB example / NaveGo; survey s. 2.1).

    For each term the grid point whose local slope d = diff(log sigma)/diff(log tau) is
    nearest the term's slope (-1, -1/2, 0, +1/2, +1) is read through the term's line:
    N = the -1/2 line at tau = 1 s, K = the +1/2 line at tau = 3 s, B = sigma/0.664 at the
    slope-0 point, Q = the -1 line at tau = sqrt(3) s, R = the +1 line at tau = sqrt(2) s.
    These are biased whenever the terms overlap (survey s. 6.2); they exist for comparison.

    If no local slope lies within ``slope_tol`` of the target, the term is reported as
    ``upper-bound`` with the value min over tau of the bound the whole curve places on it
    (each term's AVAR is at most the total), using ``dev_hi`` when given.

    Returns
    -------
    dict name -> (value, ci68 or None, status, message)
        ci68 is the read-off evaluated at ``dev_lo`` / ``dev_hi`` of the chosen point.
    """
    tau = np.asarray(tau_s, dtype=np.float64)
    s = np.asarray(dev, dtype=np.float64)
    if tau.size < 3:
        raise InsufficientDataError(f"ieee-points needs at least 3 deviation points, got {tau.size}")
    lt, ls = np.log10(tau), np.log10(s)
    d = np.diff(ls) / np.diff(lt)
    out: dict[str, tuple[float, tuple[float, float] | None, str, str | None]] = {}
    for name in FIT_TERMS:
        if name not in terms:
            out[name] = (0.0, None, "absent", "excluded by the user (--terms)")
            continue
        target = _IEEE_SLOPES[name]
        i = int(np.argmin(np.abs(d - target)))
        if abs(d[i] - target) > slope_tol:
            hi = s if dev_hi is None else np.asarray(dev_hi, dtype=np.float64)
            col = avar_basis(tau, [name])[:, 0]
            ub = float(np.min(np.sqrt(hi**2 / col)))
            out[name] = (ub, (0.0, ub), "upper-bound",
                         f"no part of the curve has slope {target:+g} (nearest {d[i]:+.2f}); "
                         "value is the bound the whole curve places on the term")
            continue
        if name == "B":  # the slope-0 point is the minimum of the curve
            i = int(np.argmin(s))
            t_i, s_i = tau[i], s[i]
        else:
            # evaluate the line through the segment midpoint (geometric mean of the two points)
            t_i = math.sqrt(tau[i] * tau[i + 1])
            s_i = math.sqrt(s[i] * s[i + 1])
        val = _read_off(name, float(t_i), float(s_i))
        ci = None
        if dev_lo is not None and dev_hi is not None:
            lo = np.asarray(dev_lo, dtype=np.float64)
            hi = np.asarray(dev_hi, dtype=np.float64)
            if name == "B":
                lo_i, hi_i = lo[i], hi[i]
            else:
                lo_i, hi_i = math.sqrt(lo[i] * lo[i + 1]), math.sqrt(hi[i] * hi[i + 1])
            ci = (_read_off(name, float(t_i), float(lo_i)), _read_off(name, float(t_i), float(hi_i)))
        out[name] = (val, ci, "fitted", None)
    return out


# -----------------------------------------------------------------------------------------
# parametric bootstrap through the team synthesizer
# -----------------------------------------------------------------------------------------


def bootstrap_intervals(
    fit: AvarFit,
    m: NDArray[np.int64],
    n_samples: int,
    sample_rate_hz: float,
    *,
    rng: np.random.Generator,
    n_boot: int = 100,
    kind: str = "gyro",
    correlated: bool = True,
) -> tuple[dict[str, tuple[float, float]], NDArray[np.float64]]:
    """68 % intervals of the fitted terms by parametric bootstrap.

    ``n_boot`` records of the same length are synthesized (:func:`inertia_cli.noise.synth.
    synthesize_channel`) from the fitted model (fitted terms only), their overlapping AVAR is
    computed at the same ``m`` and refitted with the same terms (same weighting, no
    elimination). The standard deviation s* of each theta over the replicates replaces the
    covariance one: interval [sqrt(max(theta - s*, 0)), sqrt(theta + s*)]. This captures
    what the covariance misses (non-Gaussian AVAR at long tau, the approximate correlation
    model) at the cost of n_boot syntheses.

    Returns
    -------
    (intervals by term name, (n_boot, len(kept)) array of replicate thetas)
    """
    from .allan import allan_deviation
    from .synth import synthesize_channel

    if fit.gauss_markov:
        raise UsageError("bootstrap intervals are not implemented with Gauss-Markov terms")
    if n_boot < 10:
        raise UsageError(f"n_boot={n_boot}: at least 10 replicates are needed for a standard deviation")
    kept = list(fit.kept)
    truth = ChannelNoise(kind, {k: Term(math.sqrt(float(t)), None, "given") for k, t in zip(kept, fit.theta)})  # type: ignore[arg-type]
    m = np.asarray(m, dtype=np.int64)
    tau = m / float(sample_rate_hz)
    batch = int(max(1, min(n_boot, 20_000_000 // max(int(n_samples), 1))))
    thetas = []
    done = 0
    while done < n_boot:
        k = min(batch, n_boot - done)
        y = synthesize_channel(truth, int(n_samples), float(sample_rate_hz), rng=rng, n_series=k, include_bias=False)
        dev, _ = allan_deviation(np.ascontiguousarray(y.T), float(sample_rate_hz), m)
        dev = dev.reshape(m.size, k)
        for j in range(k):
            prob = _Problem(tau, dev[:, j] ** 2, m, n_samples, _default_edf(), kind, correlated)
            x = _irls(prob, kept, 0)[0]
            thetas.append(x[: len(kept)])
        done += k
    th = np.array(thetas)
    sd = th.std(axis=0, ddof=1)
    out = {}
    for i, name in enumerate(kept):
        t0 = float(fit.theta[i])
        out[name] = (math.sqrt(max(t0 - sd[i], 0.0)), math.sqrt(t0 + sd[i]))
    return out, th


def _default_edf() -> EdfFunc:
    from .edf import equivalent_dof

    return equivalent_dof  # type: ignore[return-value]


# -----------------------------------------------------------------------------------------
# the team API: Recording or AllanResult -> NoiseModel
# -----------------------------------------------------------------------------------------


def _one_per_octave(m: NDArray[np.int64]) -> NDArray[np.intp]:
    """Indices of the averaging factors nearest (in log) to 1, 2, 4, ... (each used once)."""
    m = np.asarray(m)
    if m.size == 0:
        return np.arange(0)
    logm = np.log2(m.astype(np.float64))
    picks = []
    for k in range(int(math.floor(logm.max())) + 1):
        i = int(np.argmin(np.abs(logm - k)))
        if abs(logm[i] - k) <= 0.5 and i not in picks:
            picks.append(i)
    return np.array(sorted(picks), dtype=np.intp)


def _channel_from_fit(kind: str, fit: AvarFit, *, extra: dict[str, Any]) -> ChannelNoise:
    terms = {
        name: Term(fit.value[name], fit.ci68[name], fit.status[name], fit.message[name])  # type: ignore[arg-type]
        for name in FIT_TERMS
    }
    gms = []
    for g in fit.gauss_markov:
        if g["significant"]:
            gms.append(GaussMarkov(g["sigma"], g["tau_c_s"], g["sigma_ci68"], g["tau_c_ci68"], "fitted"))
        else:  # same observability rule as the IEEE terms: report the 95 % bound at this tau_c
            gms.append(GaussMarkov(
                g["sigma_ub95"], g["tau_c_s"], (0.0, g["sigma_ci68"][1]), g["tau_c_ci68"], "upper-bound",
                f"not detected (sigma^2/sd = {g['z']:.2f} < sqrt(2)): sigma is the 95 % upper bound "
                "at the best-fitting correlation time",
            ))
    info = fit.fit_info()
    info.update(extra)
    return ChannelNoise(kind, terms, tuple(gms), 0.0, info)  # type: ignore[arg-type]


def _channel_from_points(kind: str, pts: dict[str, Any], tau_s: NDArray[np.float64], extra: dict[str, Any]) -> ChannelNoise:
    terms = {name: Term(v, ci, st, msg) for name, (v, ci, st, msg) in pts.items()}
    info: dict[str, Any] = {"method": "ieee-points", "taus_used": [float(t) for t in tau_s]}
    info.update(extra)
    return ChannelNoise(kind, terms, (), 0.0, info)  # type: ignore[arg-type]


#: Interval methods of :func:`fit_noise_model` (``ci=`` / ``--ci``).
CI_METHODS: tuple[str, ...] = ("covariance", "bootstrap")


#: Most bootstrap replicates (issue 14, defect 11): the relative standard error of their standard
#: deviation, 1/sqrt(2 (n - 1)), is then 0.07 %, far below what the model itself is known to.
N_BOOT_MAX = 1_000_000


def check_fit_options(
    *,
    method: str = "weighted",
    gauss_markov: Any = 0,
    terms: Sequence[str] = TERM_NAMES,
    ci: str = "covariance",
    n_boot: Any = 100,
    have_rng: bool = True,
) -> int:
    """Validate the options of :func:`fit_noise_model` before any data are read or fitted.

    Returns ``gauss_markov`` as an int. Raises :class:`~inertia_cli.errors.UsageError` (exit 2)
    naming the option and its allowed values. ``have_rng=False`` refuses ``ci="bootstrap"``
    (the library call needs an ``rng``; ``api.fit`` makes one from the seed).
    """
    if method not in METHODS:
        raise UsageError(f"--method / method: {method!r} is not one of {', '.join(METHODS)}")
    gm = _check_gauss_markov(gauss_markov)
    bad = [t for t in terms if t not in FIT_TERMS]
    if bad:
        raise UsageError(f"--terms / terms: unknown {', '.join(bad)}; expected a subset of Q, N, B, K, R")
    if not list(terms) and not gm:
        raise UsageError("--terms / terms: no term to fit; expected a non-empty subset of Q, N, B, K, R (e.g. N,B,K)")
    if ci not in CI_METHODS:
        raise UsageError(f"--ci / ci: {ci!r} is not one of {', '.join(CI_METHODS)}")
    if ci == "bootstrap" and (method != "weighted" or gm or not have_rng):
        raise UsageError("--ci bootstrap needs --method weighted, --gauss-markov 0 and an rng (seed)")
    if ci == "bootstrap" and (isinstance(n_boot, bool) or int(n_boot) != n_boot or n_boot < 10):
        raise UsageError(f"--n-boot / n_boot: {n_boot!r}; expected an integer >= 10 (replicates for a standard deviation)")
    if ci == "bootstrap" and n_boot > N_BOOT_MAX:
        raise UsageError(
            f"--n-boot / n_boot: {n_boot:,} replicates; expected at most {N_BOOT_MAX:,}: their standard deviation "
            f"is then known to {100 / math.sqrt(2 * (N_BOOT_MAX - 1)):.2f} %, and each replicate synthesizes and "
            "refits the whole record on every channel (about 3 ms per channel for 12,000 samples: "
            f"{n_boot:,} would take {n_boot * 6 * 3e-3 / 86400:,.0f} days for six channels)")
    if method == "ieee-points" and gm:
        raise UsageError("--gauss-markov: only --method weighted fits Gauss-Markov terms")
    return gm


def fit_noise_model(
    recording_or_allan: Any,
    *,
    method: str = "weighted",
    gauss_markov: int = 0,
    terms: Sequence[str] = TERM_NAMES,
    rng: np.random.Generator | None = None,
    channels: Sequence[str] | None = None,
    correlated: bool = True,
    source: str | None = None,
    ci: str = "covariance",
    n_boot: int = 100,
) -> NoiseModel:
    """Fit the IEEE Std 952 noise model of every channel.

    Parameters
    ----------
    recording_or_allan : Recording or AllanResult
        A static recording (rate in SI units), or an overlapping Allan result
        (``estimator="oadev"``) computed from one. From a recording, the weighted fit uses the
        octave grid and the ieee-points read-offs a 10-per-decade grid.
    method : {"weighted", "ieee-points"}
        ``weighted``: the EDF-weighted, correlated, non-negative, iterated least-squares fit
        (module docstring). ``ieee-points``: the classic single-point read-offs.
    gauss_markov : 0, 1 or 2
        First-order Gauss-Markov terms to add (weighted method only).
    terms : sequence of str
        The IEEE terms to fit; the others are ``absent``.
    rng : numpy.random.Generator, optional
        Random source of the parametric bootstrap (``ci="bootstrap"``); required then.
    channels : sequence of str, optional
        Channels to fit (default all).
    correlated : bool
        Weighted method: use the correlation between AVAR points (default True).
    source : str, optional
        Written to the model's ``source``; default: the recording's ``meta.source`` (None for an
        AllanResult, which does not carry one).
    ci : {"covariance", "bootstrap"}
        68 % intervals of the fitted terms from the GLS covariance (default) or from a
        parametric bootstrap of ``n_boot`` records through the team synthesizer
        (:func:`bootstrap_intervals`; weighted method, no Gauss-Markov terms).

    Returns
    -------
    NoiseModel
        One :class:`ChannelNoise` per channel with ``fit`` info (method, reduced chi^2,
        taus used, ...). ``bias`` is 0: a static record's mean mixes bias with Earth rate
        and gravity; the mean is reported as ``fit["mean"]`` instead.
    """
    from ..model import Recording, channel_kind
    from .allan import AllanResult, compute_allan, deviations_from_phase, phase_from_rates
    from .taus import tau_grid

    gauss_markov = check_fit_options(method=method, gauss_markov=gauss_markov, terms=terms, ci=ci,
                                     n_boot=n_boot, have_rng=rng is not None)
    terms = tuple(terms)

    def finish(fit: AvarFit, kind: str, m_used: NDArray[np.int64], n_used: int, fs_used: float) -> tuple[AvarFit, dict[str, Any]]:
        if ci == "covariance":
            return fit, {"ci_method": "covariance"}
        intervals, _ = bootstrap_intervals(fit, m_used, n_used, fs_used, rng=rng, n_boot=n_boot,  # type: ignore[arg-type]
                                           kind=kind, correlated=correlated)
        new_ci = dict(fit.ci68)
        new_ci.update(intervals)
        return dataclasses.replace(fit, ci68=new_ci), {"ci_method": "bootstrap", "n_boot": n_boot}

    out: dict[str, ChannelNoise] = {}
    if isinstance(recording_or_allan, Recording):
        rec = recording_or_allan
        if source is None and rec.meta is not None:
            source = rec.meta.source
        names = [c for c in rec.channel_names if channels is None or c in channels]
        if channels is not None and set(channels) - set(names):
            raise UsageError(f"channels: {sorted(set(channels) - set(names))} not in the recording")
        fs, n, dur = rec.sample_rate_hz, rec.n_samples, rec.duration_s
        if rec.gaps:
            import warnings

            from ..errors import InertiaWarning

            lost = sum(g.duration_s for g in rec.gaps)
            warnings.warn(
                f"the recording has {len(rec.gaps)} sampling gap(s) ({lost:.3g} s in all); the Allan "
                "variance treats the samples as contiguous, which biases the long-tau points",
                InertiaWarning, stacklevel=2,
            )
        if method == "weighted":
            m = tau_grid("octave", n, fs, "oadev")
            x = phase_from_rates([rec.channels[c] for c in names], 1.0 / fs)
            dev, _ = deviations_from_phase(x, 1.0 / fs, m, "oadev")
            del x
            for c, name in enumerate(names):
                fit = fit_avar(m / fs, dev[:, c] ** 2, m, n, terms=terms, gauss_markov=gauss_markov,
                               kind=channel_kind(name), correlated=correlated)
                fit, extra = finish(fit, channel_kind(name), m, n, fs)
                extra["mean"] = float(np.mean(rec.channels[name]))
                out[name] = _channel_from_fit(channel_kind(name), fit, extra=extra)
        else:
            allan = compute_allan(rec, taus="log:10", channels=names)
            for name, ch in allan.channels.items():
                pts = ieee_points(ch.tau_s, ch.dev, ch.dev_lo, ch.dev_hi, terms=terms)
                out[name] = _channel_from_points(channel_kind(name), pts, ch.tau_s,
                                                 {"mean": float(np.mean(rec.channels[name]))})
    elif isinstance(recording_or_allan, AllanResult):
        al = recording_or_allan
        fs, n = al.sample_rate_hz, al.n_samples
        dur = n / fs
        names = [c for c in al.channels if channels is None or c in channels]
        if channels is not None and set(channels) - set(names):
            raise UsageError(f"channels: {sorted(set(channels) - set(names))} not in the Allan result")
        for name in names:
            ch = al.channels[name]
            if method == "weighted":
                if al.estimator != "oadev":
                    raise UsageError(f"the weighted fit needs the overlapping Allan deviation (oadev), got {al.estimator}")
                m_all = np.rint(np.asarray(ch.tau_s) * fs).astype(np.int64)
                sel = _one_per_octave(m_all)
                m = m_all[sel]
                fit = fit_avar(m / fs, np.asarray(ch.dev)[sel] ** 2, m, n, terms=terms, gauss_markov=gauss_markov,
                               kind=channel_kind(name), correlated=correlated)
                fit, extra = finish(fit, channel_kind(name), m, n, fs)
                if m.size < m_all.size:
                    extra["notes"] = list(fit.notes) + [
                        f"used {m.size} of the {m_all.size} taus of the Allan result, one per octave "
                        "(denser points are nearly collinear and add no information to the fit)"
                    ]
                out[name] = _channel_from_fit(channel_kind(name), fit, extra=extra)
            else:
                pts = ieee_points(ch.tau_s, ch.dev, ch.dev_lo, ch.dev_hi, terms=terms)
                out[name] = _channel_from_points(channel_kind(name), pts, ch.tau_s, {})
    else:
        raise UsageError(
            f"fit_noise_model: expected a Recording or an AllanResult, got {type(recording_or_allan).__name__}"
        )
    if not out:
        raise UsageError("fit_noise_model: no channel selected")
    return NoiseModel(out, fs, dur, source)


# -----------------------------------------------------------------------------------------
# fit of a recording with the diagnostics a report or plot needs
# -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FitRun:
    """Result of ``inertia fit``: the model, plus (when asked) what the plot shows.

    ``allan`` is the overlapping ADEV at the fit's octave taus with CIs whose EDF uses the
    fitted model's dominant noise; ``psd`` maps channel -> (f_hz, two-sided PSD) of the data
    (:func:`inertia_cli.noise.psd.welch_psd`: Hann window, segments of 2^k ~ n/64 samples, 50 %
    overlap; the f = 0 and Nyquist bins left out).
    :meth:`to_dict` is the model's JSON (``inertia.noise-model/1``).
    """

    model: NoiseModel
    allan: Any = None
    psd: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] | None = None

    def to_dict(self) -> dict[str, Any]:
        return self.model.to_dict()


def fit_recording(
    recording: Any,
    *,
    method: str = "weighted",
    gauss_markov: int = 0,
    terms: Sequence[str] = TERM_NAMES,
    channels: Sequence[str] | None = None,
    diagnostics: bool = False,
    source: str | None = None,
    ci: str = "covariance",
    n_boot: int = 100,
    rng: np.random.Generator | None = None,
) -> FitRun:
    """:func:`fit_noise_model` of a recording; with ``diagnostics`` also ADEV CIs and PSD."""
    model = fit_noise_model(recording, method=method, gauss_markov=gauss_markov, terms=terms,
                            channels=channels, source=source, ci=ci, n_boot=n_boot, rng=rng)
    if not diagnostics:
        return FitRun(model)
    from .allan import compute_allan

    from .psd import welch_psd

    names = list(model.channels)
    allan = compute_allan(recording, taus="octave", channels=names, noise_model=model)
    # ~64 half-overlapping segments (a smoother curve than the psd command's default); the DC
    # and Nyquist bins are left out of the plot
    seg = int(2 ** max(4, math.floor(math.log2(max(recording.n_samples // 64, 16)))))
    psd = {}
    for n in names:
        f, s = welch_psd(recording.channels[n], recording.sample_rate_hz, segment_samples=seg)
        psd[n] = (f[1:-1], s[1:-1])
    return FitRun(model, allan, psd)
