"""Why a term is not observable: the wording of ``upper-bound`` messages."""

from __future__ import annotations

import math

import numpy as np

from .common import avar_basis, design_matrix

__all__ = ["why_unseen"]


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


def why_unseen(name, kind, theta_ub, prob, kept, x, tau_c, edf):  # type: ignore[no-untyped-def]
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
    rest = design_matrix(grid, kept, tau_c) @ x if len(x) else np.zeros_like(grid)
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

