"""The classic single-point read-offs of IEEE Std 952 (MATLAB example, NaveGo; survey s. 2.1).

The point whose local log-log slope is nearest to -1, -1/2, 0, +1/2, +1 gives Q = sigma
tau/sqrt(3), N = sigma sqrt(tau), B = sigma/0.664, K = sigma sqrt(3/tau), R = sigma sqrt(2)/tau.
:func:`ieee_points` works on arrays; :func:`estimate` is the package's estimator signature.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ...errors import InsufficientDataError
from .common import FIT_TERMS, avar_basis
from .result import ChannelData, ChannelFit

__all__ = ["ieee_points", "estimate"]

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

def estimate(data: ChannelData, *, terms: Sequence[str] = FIT_TERMS) -> ChannelFit:
    """:func:`ieee_points` on ``data``'s Allan deviation (and its 68 % interval) as a
    :class:`ChannelFit` (``method="ieee-points"``, no joint model)."""
    dev = np.sqrt(np.asarray(data.avar, dtype=np.float64))
    pts = ieee_points(data.tau_s, dev, data.dev_lo, data.dev_hi, terms=terms)
    return ChannelFit(
        method="ieee-points", terms=tuple(terms),
        value={k: p[0] for k, p in pts.items()}, ci68={k: p[1] for k, p in pts.items()},
        status={k: p[2] for k, p in pts.items()}, message={k: p[3] for k, p in pts.items()},
        tau_s=np.asarray(data.tau_s, dtype=np.float64), avar=np.asarray(data.avar, dtype=np.float64),
    )
