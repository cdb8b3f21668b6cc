"""The weighted (EDF-weighted, correlated, non-negative, iteratively reweighted) Allan-variance
fit of the IEEE 952 model: :func:`fit_avar` on arrays, :func:`estimate` on a
:class:`~inertia_cli.noise.fit.result.ChannelData`.

Method (``docs/fit.md``):

1. Generalised non-negative least squares: minimise r^T C^-1 r (r = measured - model AVAR)
   subject to theta >= 0 (Lawson-Hanson NNLS on the whitened problem). The covariance C of the
   AVAR points has
   - variances Var(AVAR_i) = 2 model_i^2 / EDF_i, EDF_i Greenhall's equivalent degrees of
     freedom (Greenhall & Riley, PTTI 2003) for the power-law exponent alpha of the term that
     dominates the *current model* at tau_i, scaled by V_dom/V_mix (large-record relative
     variances of the dominant term alone and of the whole model) where terms mix;
   - correlations from the model spectrum (:class:`~.spectral.AvarProblem`).
   Weights and model are iterated to a fixed point (iteratively reweighted, damped after five
   steps). Weights come from the model, not the measured values, so points that happen to
   fluctuate low do not pull the fit down.
2. Covariance of theta: (J^T C^-1 J)^-1, multiplied by max(1, reduced chi^2) (Birge ratio).
   68 % interval of a coefficient c = sqrt(theta): [sqrt(max(theta - s, 0)), sqrt(theta + s)].
3. Observability. Backward elimination: while the least significant kept term has
   theta / s < sqrt(2), it is removed and the rest refitted. A removed term is
   ``upper-bound``: it is refitted together with the kept ones, and its value is the one-sided
   95 % bound max(theta, 0) + 1.645 s, its ``ci68`` [0, sqrt(max(theta, 0) + s)]
   (:mod:`.observability` words the reason).

Gauss-Markov terms (``gauss_markov=1|2``) are fitted by variable projection: for fixed
correlation times the model is linear (NNLS), and chi^2 is minimised over log tau_c (grid, then
Nelder-Mead), inside the same reweighting loop. Their covariance comes from the Jacobian.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize, nnls

from ...errors import FitError, InsufficientDataError, UsageError
from .common import (FIT_TERMS, TERM_ALPHA, Z95_ONE, EdfFunc, avar_basis, check_gauss_markov, design_matrix,
                     gauss_markov_avar)
from .observability import why_unseen
from .result import AvarFit, ChannelData
from .spectral import AvarProblem

__all__ = ["fit_avar", "estimate", "reweighted_fit"]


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


def _whitener(prob: AvarProblem, terms, x, tau_c, model):  # type: ignore[no-untyped-def]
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


def _dominant_names(prob: AvarProblem, terms: Sequence[str], x: NDArray[np.float64]) -> list[str]:
    comp = avar_basis(prob.tau, terms) * x[None, : len(terms)]
    return [terms[j] for j in np.argmax(comp, axis=1)] if len(terms) else []


def _gm_alpha(tau: NDArray[np.float64], tau_c: float) -> NDArray[np.int64]:
    x = tau / tau_c
    return np.where(x < 0.5, -2, np.where(x > 2.0, 0, -1)).astype(np.int64)


def _components(prob: AvarProblem, terms: Sequence[str], x: NDArray[np.float64], tau_c: Sequence[float]) -> NDArray[np.float64]:
    """(k, p) contributions of each kept term and GM term to the model AVAR."""
    A = design_matrix(prob.tau, terms, tau_c)
    return A * x[None, :]


def _dominant_alpha(prob: AvarProblem, terms: Sequence[str], x: NDArray[np.float64], tau_c: Sequence[float]) -> NDArray[np.int64]:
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
        A = design_matrix(prob.tau, terms, tcs)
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


def reweighted_fit(prob, terms, n_gm, *, max_iter=60, rtol=1e-6):  # type: ignore[no-untyped-def]
    """Iterate weights <- model to a fixed point. Returns (x, tau_c, wh, alpha, edf, n_iter, ok)."""
    y = prob.y
    # start: relative (1/AVAR^2) weights, i.e. a log-scale fit (nmayorov/allan-variance)
    wh = np.diag(1.0 / y)
    tau_c: tuple[float, ...] = ()
    if n_gm:
        tau_c = _best_tau_c(prob, terms, wh, None, n_gm)
    A = design_matrix(prob.tau, terms, tau_c)
    x = _solve_nnls(A, y, wh)
    model = A @ x
    ok = False
    it = 0
    floor = 1e-12 * float(np.max(y))
    for it in range(1, max_iter + 1):
        wh, alpha, edf = _whitener(prob, terms, x, tau_c, model)
        if n_gm:
            tau_c = _best_tau_c(prob, terms, wh, tau_c, n_gm)
            A = design_matrix(prob.tau, terms, tau_c)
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


def _fit_state(prob: AvarProblem, kept: Sequence[str], n_gm: int, max_iter: int) -> _State:
    """IRLS fit of ``kept`` (+ GM terms) and its covariance, chi^2 and Wald z of theta."""
    x, tau_c, wh, alpha, edf, n_iter, ok = reweighted_fit(prob, kept, n_gm, max_iter=max_iter)
    A = design_matrix(prob.tau, kept, tau_c)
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
        from ..edf import equivalent_dof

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
    check_gauss_markov(gauss_markov)
    n_par = len(terms) + 2 * gauss_markov
    if tau.size < max(n_par, 2) + 1:
        raise InsufficientDataError(
            f"only {tau.size} usable Allan-variance points for {n_par} parameters: "
            "the record is too short for this model (use a longer record or fewer --terms)"
        )
    prob = AvarProblem(tau, y, m_arr, n_samples, edf_func, kind, correlated)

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
        ub95 = th + Z95_ONE * s_
        value[name] = math.sqrt(ub95)
        ci68[name] = (0.0, math.sqrt(th + s_))
        status[name] = "upper-bound"
        message[name] = why_unseen(name, kind, ub95, prob, kept, x, tau_c, edf)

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
            "sigma_ub95": math.sqrt(max(s2, 0.0) + Z95_ONE * s_s2),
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
    A = design_matrix(prob.tau, kept, tau_c)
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


def estimate(
    data: ChannelData,
    *,
    terms: Sequence[str] = FIT_TERMS,
    gauss_markov: int = 0,
    correlated: bool = True,
    edf_func: EdfFunc | None = None,
) -> AvarFit:
    """The weighted fit as an estimator (the package's estimator signature): :func:`fit_avar`
    on ``data``'s Allan-variance points."""
    return fit_avar(data.tau_s, data.avar, data.m, data.n_samples, terms=terms, gauss_markov=gauss_markov,
                    kind=data.kind, correlated=correlated, edf_func=edf_func)
