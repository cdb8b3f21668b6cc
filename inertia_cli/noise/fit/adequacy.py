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
normal quantile; otherwise ``adequate``. The reason says which taus and what the curve does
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

__all__ = ["DELTA_TOL", "assess", "concave_taus"]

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
    }
    chi2 = getattr(fit, "chi2_no_delta", None)
    dof = getattr(fit, "dof", None)
    if chi2 is not None and dof is not None and dof > 0 and math.isfinite(chi2):
        out["chi2"] = float(chi2)
        out["dof"] = int(dof)
        out["p_value"] = float(chi2_sf(chi2, dof))
    return out
