"""Model adequacy: does the fitted model explain the measured Allan curve? (``docs/fit.md``)

For every channel, over the taus the fit used:

- the model-to-measured ADEV ratio (worst = farthest from 1, median, min, max), of the model
  the estimator fitted (with its nuisance terms) and of the model as ``synth`` / ``predict``
  use it (upper bounds at their bounds, no nuisance terms);
- the share of taus whose 95 % chi-square interval of the measured ADEV (Greenhall EDF)
  contains the fitted model;
- the curvature test of the research note (s. 4, T3) on the residual ln(measured/model): any
  sum of non-negative power laws is convex in (ln tau, ln AVAR), so a significantly concave
  triple of neighbouring points proves structure the terms lack (a spectral line, a hump, a
  filter, an environmental cycle);
- the estimator's model-discrepancy floor delta (relative AVAR, Paule-Mandel), if it has one.

Verdict: ``poor`` when delta exceeds :data:`DELTA_TOL`, or when an innovation of the
log residual (its one-step prediction error in increasing tau, whitened by the covariance of
the points widened by DELTA_TOL^2: research note s. 4, T2) exceeds the 0.1 % family-wise
normal quantile, or when the model as synth / predict use it leaves the measured curve's
simultaneous 95 % band (:func:`used_model_check`); otherwise ``adequate``, with a
``caution`` when the used model leaves a tau's own 95 % interval by more than the tolerance. The reason says which taus and what the curve does
there. (Long records make tiny misfits significant at the shortest taus, where nu ~ 1e5;
the tolerance is what separates "explained within a few per cent" from "not explained".)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import polygamma, psi

from ..chi2 import chi2_ppf, chi2_sf, norm_isf  # scipy.stats' values, without importing it
from ..model import ChannelNoise
from .common import default_edf, slope_alpha

__all__ = ["DELTA_TOL", "assess", "concave_taus", "used_model_check", "USED_BAND_LEVEL"]

#: Largest model-discrepancy floor (relative AVAR, about half of it in ADEV) still ``adequate``.
DELTA_TOL = 0.10
#: family-wise false-alarm rate of the points test (Bonferroni over the taus)
_ALPHA_POINT = 0.001
#: family-wise false-alarm rate of the curvature test (Bonferroni over the triples)
_ALPHA_CURV = 0.0025


def _ratio_stats(ratio: NDArray[np.float64]) -> dict[str, float]:
    i = int(np.argmax(np.abs(np.log(ratio))))
    return {"worst": float(ratio[i]), "median": float(np.median(ratio)), "min": float(ratio.min()),
            "max": float(ratio.max())}


def concave_taus(tau: NDArray[np.float64], y: NDArray[np.float64], cov: NDArray[np.float64]) -> list[tuple[float, float]]:
    """(tau, z) of the points where ln AVAR is significantly concave (T3 of the research note).

    D_j = y_{j-1} - 2 y_j + y_{j+1} on a grid uniform in ln tau, Var D_j = c cov c^T; a point is
    flagged when D_j / sd < -z with z for a family-wise rate of 0.25 % over the triples.
    Only meaningful on a grid close to uniform in ln tau (octave or half-octave).
    """
    k = tau.size
    if k < 3:
        return []
    lt = np.log(tau)
    z = float(norm_isf(_ALPHA_CURV / max(k - 2, 1)))
    out = []
    for j in range(1, k - 1):
        h1, h2 = lt[j] - lt[j - 1], lt[j + 1] - lt[j]
        if not (0.6 < h1 / h2 < 1.6):
            continue
        c = np.zeros(k)
        c[j - 1], c[j], c[j + 1] = 1.0 / h1, -(1.0 / h1 + 1.0 / h2), 1.0 / h2
        v = float(c @ cov @ c)
        if v <= 0:
            continue
        s = float(c @ y) / math.sqrt(v)
        if s < -z:
            out.append((float(tau[j]), s))
    return out


#: coverage of the band the used model must stay in (simultaneous over the taus, Bonferroni):
#: a family-wise false "poor" rate of at most 1 % on exact-model data (measured: 1 of 100 and
#: 0 of 200, docs/fit.md; at 95 % it was 4 of 100 on the N + B + K case)
USED_BAND_LEVEL = 0.99


def _bound_contribution(channel: ChannelNoise, tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """AVAR of the channel's ``upper-bound`` terms as the model uses them (joint bounds) [unit^2]."""
    from ..model import avar_basis

    names = [t for t, x in channel.terms.items() if x.status == "upper-bound" and x.effective > 0]
    out = np.zeros(tau.size)
    if names:
        out += avar_basis(tau, names) @ np.array([channel.terms[t].effective ** 2 for t in names])
    for g in channel.gauss_markov:
        if g.status == "upper-bound":
            out += g.avar(tau)
    return out


def used_model_check(tau: NDArray[np.float64], meas: NDArray[np.float64], nu: NDArray[np.float64],
                     used: NDArray[np.float64], *, delta_tol: float = DELTA_TOL,
                     level: float = USED_BAND_LEVEL, n_band: int | None = None) -> dict[str, Any]:
    """Where the model as synth / predict use it leaves the measured curve.

    At each tau the chi-square interval of the measured AVAR (nu EDF), widened x/÷ (1 +
    delta_tol) (the tolerance of the verdict): ``band`` is the simultaneous ``level`` band
    (two-sided (1 - level)/k per tau, Bonferroni over the k taus: under an exact model the
    chance that any tau leaves it is at most 1 - level), ``ci95`` each tau's own 95 % interval
    (about one tau in twenty leaves it by chance: a caution, not a verdict).

    Parameters
    ----------
    tau, meas, nu, used : (k,) arrays [s], [unit^2], [-], [unit^2]
        Taus, measured AVAR, its EDF and the model's AVAR.
    n_band : int, optional
        Number of taus the band is simultaneous over (default k; :func:`assess` passes all
        the fitted taus while checking only the long ones, so the band is not narrowed by
        the choice of taus checked).

    Returns
    -------
    dict
        ``taus_outside_band`` / ``taus_outside_ci95`` (lists of taus), ``outside_band`` and
        ``outside_ci95`` (lists of ``{"tau_s", "ratio", "limit"}``: the model/measured ADEV
        and the nearer end of the widened interval, also as model/measured ADEV).
    """
    k = max(n_band if n_band is not None else tau.size, 1)
    out: dict[str, Any] = {"level": level, "delta_tol": delta_tol}
    for key, a in (("band", (1.0 - level) / (2 * k)), ("ci95", 0.025)):
        lo = nu / chi2_ppf(1.0 - a, nu) / (1.0 + delta_tol)
        hi = nu / chi2_ppf(a, nu) * (1.0 + delta_tol)
        r = used / meas
        bad = np.flatnonzero((r < lo) | (r > hi))
        out[f"taus_outside_{key}"] = [float(tau[i]) for i in bad]
        out[f"outside_{key}"] = [{"tau_s": float(tau[i]), "ratio": float(math.sqrt(r[i])),
                                  "limit": float(math.sqrt(hi[i] if r[i] > hi[i] else lo[i]))} for i in bad]
    return out


def _outside_text(rows: list[dict[str, Any]]) -> str:
    parts = [f"{r['tau_s']:.4g} s ({r['ratio']:.3g}x the measured ADEV, the interval ends at {r['limit']:.3g}x)"
             for r in rows[:6]]
    return ", ".join(parts) + (" ..." if len(rows) > 6 else "")


def _ranges(taus: list[float]) -> str:
    return ", ".join(f"{t:.3g} s" for t in taus)


def assess(fit: Any, channel: ChannelNoise, data: Any, *, delta_tol: float = DELTA_TOL) -> dict[str, Any]:
    """The ``adequacy`` block of one channel (module docstring).

    ``fit`` is an estimator's :class:`~.result.ChannelFit`; its ``model_avar`` (or, if None,
    the channel model) is compared with its measured ``avar`` at ``tau_s``, with the EDF in
    ``fit.edf`` when it has one, else Greenhall's for the measured curve's local slope with
    ``data``'s (:class:`~.result.ChannelData`) sample rate and record length.
    """
    tau = np.asarray(fit.tau_s, dtype=np.float64)
    meas = np.asarray(fit.avar, dtype=np.float64)
    model = np.asarray(fit.model_avar if fit.model_avar is not None else channel.avar(tau), dtype=np.float64)
    used = channel.avar(tau)
    edf = getattr(fit, "edf", None)
    if edf is not None:
        nu = np.asarray(edf, dtype=np.float64)
    else:
        m = np.maximum(np.rint(tau * float(data.sample_rate_hz)), 1).astype(np.int64)
        eq = default_edf()
        nu = np.array([eq(int(a), int(mi), int(data.n_samples)) for a, mi in zip(slope_alpha(tau, meas), m)])
    delta = float(getattr(fit, "delta", 0.0) or 0.0)
    half = 0.5 * nu
    bias, var = psi(half) - np.log(half), polygamma(1, half)
    ok = (model > 0) & (meas > 0)
    ratio = np.sqrt(np.where(ok, model, np.nan) / meas)
    ratio_used = np.sqrt(np.maximum(used, 1e-300) / meas)
    # 95 % chi-square interval of the measured AVAR: meas * nu / chi2_{0.975}, meas * nu / chi2_{0.025}
    lo = meas * nu / chi2_ppf(0.975, nu)
    hi = meas * nu / chi2_ppf(0.025, nu)
    inside = (model >= lo) & (model <= hi)
    r = np.log(np.where(ok, model, np.nan)) - (np.log(meas) - bias)
    sigma = getattr(fit, "sigma", None)
    cov = np.asarray(sigma) if sigma is not None else np.diag(var)
    # innovations: one-step prediction errors of the residual in increasing tau (Cholesky of the
    # covariance widened by the tolerance), iid N(0, 1) if the model explains the curve
    k = tau.size
    z_point = float(norm_isf(_ALPHA_POINT / (2 * max(k, 1))))
    L = np.linalg.cholesky(cov + delta_tol**2 * np.eye(k))
    e = np.linalg.solve(L, np.where(ok, r, 0.0))
    miss = ~ok | (np.abs(e) > z_point)
    # curvature of the residual: concavity the fitted model (whose nuisance terms may bend it)
    # does not follow
    concave = concave_taus(tau, np.where(ok, -r, 0.0), cov)

    reasons = []
    if delta > delta_tol:
        reasons.append(f"the terms miss the measured curve by about {100 * delta / 2:.3g} % in ADEV beyond its "
                       f"statistical scatter (discrepancy floor delta = {100 * delta:.3g} % of AVAR > "
                       f"{100 * delta_tol:.3g} %)")
    if np.any(miss):
        idx = np.flatnonzero(miss)
        parts = [f"{tau[i]:.3g} s (model {ratio[i]:.3g}x the measured ADEV)" for i in idx[:6]]
        reasons.append(f"the model leaves the measured curve at {len(idx)} tau(s): " + ", ".join(parts)
                       + (" ..." if idx.size > 6 else ""))
    if reasons and concave:
        reasons.append("the measured curve is concave at " + _ranges([t for t, _ in concave])
                       + ": a bump that no sum of power-law terms can follow (a spectral line, a narrow-band "
                       "hump, a filter or an environmental cycle; the PSD tells which)")
    # the model as synth / predict use it: the fitted model (with the nuisance terms it left
    # out of the used model on purpose: the filter, the lines) plus the bounds at their joint
    # values; an estimator without a joint model is checked on the used model itself
    used_check = (model + _bound_contribution(channel, tau)) if fit.model_avar is not None else used
    # the long taus: from the used model's ADEV minimum on, where the rising terms (K, R and the
    # bounds) take over; the shorter taus are judged by delta and the innovations above
    i_min = int(np.argmin(used)) if np.all(np.isfinite(used)) else 0
    long_ = np.arange(tau.size) >= i_min
    um = used_model_check(tau[long_], meas[long_], nu[long_], np.maximum(used_check[long_], 1e-300),
                          delta_tol=delta_tol, n_band=tau.size)
    um["from_tau_s"] = float(tau[i_min])
    if um["outside_band"]:
        reasons.append("at the long taus the model as synth and predict use it (upper bounds at their joint "
                       f"bounds) leaves the measured curve's simultaneous {100 * USED_BAND_LEVEL:.3g} % band widened "
                       f"by the {100 * delta_tol:.3g} % tolerance at " + _outside_text(um["outside_band"]))
    caution = None
    if not reasons and um["outside_ci95"]:
        caution = ("at the long taus the model as synth and predict use it leaves the 95 % interval of the "
                   "measured ADEV (widened "
                   f"by the {100 * delta_tol:.3g} % tolerance) at " + _outside_text(um["outside_ci95"])
                   + "; within the simultaneous band over all taus, so not a misfit, but the prediction rests "
                   "on a model above (or below) the data there")
    verdict = "poor" if reasons else "adequate"
    out: dict[str, Any] = {
        "verdict": verdict,
        "reason": "; ".join(reasons) if reasons else None,
        "ratio": _ratio_stats(ratio[ok]) if np.any(ok) else None,
        "ratio_used_model": _ratio_stats(ratio_used),
        "share_in_ci95": float(np.mean(inside)),
        "delta_avar": delta,
        "delta_tol": delta_tol,
        "taus_outside": [float(t) for t in tau[miss]],
        "concave_taus": [float(t) for t, _ in concave],
        "n_taus": int(tau.size),
        "used_model": um,
        "caution": caution,
    }
    chi2 = getattr(fit, "chi2_no_delta", None)
    dof = getattr(fit, "dof", None)
    if chi2 is not None and dof is not None and dof > 0 and math.isfinite(chi2):
        out["chi2"] = float(chi2)
        out["dof"] = int(dof)
        out["p_value"] = float(chi2_sf(chi2, dof))
    return out
