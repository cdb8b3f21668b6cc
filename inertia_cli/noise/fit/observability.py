"""Why a term is not observable: the wording of ``upper-bound`` messages."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from .common import avar_basis

__all__ = ["why_unseen", "REGION"]


#: The name of each term's region of the Allan curve, by sensor kind.
REGION = {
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


def why_unseen(
    name: str,
    kind: str | None,
    theta_ub: float,
    tau_s: NDArray[np.float64],
    rest_avar: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    edf: NDArray[np.float64],
    lrt: float,
) -> str:
    """Explain why term ``name`` is not observable.

    A term whose AVAR grows faster with tau than every other term (K, R) is limited by the
    record length; one that falls faster (Q) by the sample rate; B and N by the terms around
    them. The message quotes the tau beyond (below) which the term at its 95 % upper bound
    ``theta_ub`` (squared coefficient) would exceed ``rest_avar`` (the rest of the model, a
    function of tau), the degrees of freedom the record has there, and the likelihood-ratio
    statistic ``lrt`` of the term (detected above 2.71).
    """
    region = REGION[(name, kind or "gyro")]
    tau = np.asarray(tau_s, dtype=np.float64)
    t_min, t_max = float(tau[0]), float(tau[-1])
    grid = np.logspace(math.log10(t_min) - 4, math.log10(t_max) + 4, 801)
    term = theta_ub * avar_basis(grid, [name])[:, 0]
    dom = term > rest_avar(grid)
    test = f"likelihood ratio {lrt:.2f} < 2.71, the 5 % point of the boundary law"
    if not np.any(dom):
        return (f"not detected ({test}); masked by the other terms at every tau: even at its 95 % "
                f"upper bound the {region} never dominates the model")
    t_lo, t_hi = float(grid[dom][0]), float(grid[dom][-1])
    if name in ("K", "R"):
        if t_lo > t_max:
            where = f"beyond the longest tau, {t_max:.4g} s"
        else:
            nu = float(np.exp(np.interp(math.log(t_lo), np.log(tau), np.log(edf))))
            where = f"where the record gives about {nu:.2g} degrees of freedom or fewer"
        return (f"record too short to reach the {region} ({test}): at its 95 % upper bound the term "
                f"would exceed the rest of the model only beyond tau = {t_lo:.4g} s, {where}")
    if name == "Q":
        return (f"sample rate too low to see the {region} ({test}): at its 95 % upper bound the term "
                f"would exceed the rest of the model only below tau = {t_hi:.4g} s (shortest tau {t_min:.4g} s)")
    return f"not detected ({test}): the {region} is masked by the neighbouring terms"
