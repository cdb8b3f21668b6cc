"""Verdicts: is a channel aligned, and if not, why (``docs/alignment.md``, "Verdicts").

An aligner's channel is **aligned** when at least ``confidence`` (default 95 %) of the Monte
Carlo runs entered the +/- tube and stayed in it until t_max (enter-and-stay time not
censored), counting a run that never left its initial error as not aligned; otherwise it is
**not achievable** (with this sensor, scenario and aligner). The reason says it in plain words:
how many runs made it, the final RMS error against the truth compared with the tube and with
the bound, and whether the sensor (the bound itself is outside the tube) or the aligner (the
bound is inside) is the limit. The dominant noise term is the largest share of the bound's
error budget at t_max (:class:`~inertia_cli.ins.bound.AlignmentBound`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..units import RAD_TO_DEG
from .bound import CHANNELS, AlignmentBound
from .metrics import TimeSummary

__all__ = ["aligner_verdict", "stuck_runs", "STUCK_FRACTION"]

#: A run "never left its initial error" in a channel when it started outside the tube and its
#: final error differs from the initial one by less than this fraction of it.
STUCK_FRACTION = 0.5


def stuck_runs(initial_rad: NDArray[np.float64], final_rad: NDArray[np.float64], tol_rad: float) -> NDArray[np.bool_]:
    """Runs (and channels) whose error never left its initial value: started outside the tube
    and ``|e(T) - e(0)| < STUCK_FRACTION |e(0)|``. Shapes (runs, 3) -> (runs, 3)."""
    e0 = np.abs(initial_rad)
    return (e0 > tol_rad) & (np.abs(final_rad - initial_rad) < STUCK_FRACTION * e0)


def _g(x: float) -> str:
    return f"{x:.3g}"


def aligner_verdict(
    channel: str,
    times: TimeSummary,
    stuck: int,
    final_rms_rad: float,
    bound: AlignmentBound | None,
    tolerance_rad: float,
    confidence: float,
) -> dict[str, Any]:
    """Verdict of one aligner's channel: ``{"verdict", "reason", "aligned_fraction",
    "bound_ratio", "dominant_term"}`` (module docstring).

    ``times`` must count stuck runs as censored; ``final_rms_rad`` is the RMS over runs of the
    final error against the truth.
    """
    runs = times.runs
    aligned_runs = runs - times.censored
    frac = aligned_runs / runs if runs else 0.0
    aligned = frac >= confidence - 1e-12 if runs > 1 else aligned_runs == 1
    tol = tolerance_rad * RAD_TO_DEG
    rms = final_rms_rad * RAD_TO_DEG
    pct = f"{100 * confidence:.0f} %"
    i = CHANNELS.index(channel)
    b_std = None if bound is None else float(bound.final_std_rad[i]) * RAD_TO_DEG
    ratio = None if not b_std else rms / b_std
    which = "" if bound is None or bound.information == "torqued" else " of the geo-held platform (gyros read)"
    vs_bound = "" if ratio is None else f", {ratio:.2f} x the bound{which} {_g(b_std)} deg"  # type: ignore[arg-type]
    if aligned:
        t = times.p95_s if confidence <= 0.95 else None
        when = f" by {t:.0f} s (p95)" if t is not None else ""
        reason = (f"{100 * frac:.0f} % of runs in the +/-{tol:g} deg tube{when}; final RMS {_g(rms)} deg "
                  f"({rms / tol:.2f} x the tube{vs_bound})")
        if ratio is not None and runs > 1 and ratio < 1.0 - 3.0 / math.sqrt(2.0 * runs):
            reason += ("; below the bound by more than the Monte Carlo scatter: the simulated errors do not "
                       "follow the noise model the bound assumes")
    else:
        reason = (f"only {aligned_runs} of {runs} runs ({100 * frac:.0f} %) in the +/-{tol:g} deg tube at the end "
                  f"({pct} required); final RMS {_g(rms)} deg ({rms / tol:.2f} x the tube{vs_bound})")
        if stuck:
            reason += f"; {stuck} of {runs} runs never left their initial error"
        if bound is not None:
            if not bool(bound.achievable()[i]):
                reason += "; " + bound.reason(i)
            else:
                reason += (f"; an optimal aligner would be inside the tube ({_g(bound.k * b_std)} deg at {pct}): "  # type: ignore[operator]
                           "the aligner, not the sensor, is the limit")
    dom = None
    if bound is not None:
        src, share, _ = bound.dominant(i)
        if src is not None:
            dom = {"source": src.label, "description": src.description, "name": src.name, "share": share,
                   "from": "bound budget"}
    return {
        "verdict": "aligned" if aligned else "not achievable",
        "reason": reason,
        "aligned_fraction": frac,
        "bound_ratio": ratio,
        "dominant_term": dom,
    }
