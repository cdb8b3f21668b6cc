"""Verdicts: is a channel aligned, and if not, why (``docs/alignment.md``, "Verdicts").

An aligner's channel is **aligned** when at least ``confidence`` (default 95 %) of the Monte
Carlo runs entered the +/- tube and stayed in it until t_max (enter-and-stay time not
censored), counting a run that never left its initial error as not aligned. Otherwise it is

* **not achievable** when the sensor is the limit: the bound of the aligner's information set
  (:class:`~inertia_cli.ins.bound.AlignmentBound`) is itself outside the tube, so no aligner on
  this hardware could do it (``limited_by = "sensor"``);
* **not aligned** when the aligner is the limit: the bound is inside the tube, this aligner is
  not (``limited_by = "aligner"``; also used when no bound is known, ``limited_by = None``).

The reason says it in plain words: how many runs made it, the final RMS error against the
truth compared with the tube and with the bound, and who is the limit. The dominant noise term
is the largest share of the bound's error budget at t_max (``"from": "bound budget"``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..units import RAD_TO_DEG
from .bound import CHANNELS, AlignmentBound, dominant_dict
from .metrics import TimeSummary

__all__ = ["aligner_verdict", "stuck_runs", "STUCK_FRACTION", "VERDICTS", "ratio_text", "RATIO_CAP",
           "attach_mc_attribution", "classify"]

#: Verdict values of an aligner's channel (stable; documented in docs/alignment.md).
VERDICTS: tuple[str, str, str] = ("aligned", "not aligned", "not achievable")
#: Ratios above this are printed as "> 100" (against a tiny bound they carry no information).
RATIO_CAP = 100.0


def ratio_text(ratio: float | None, fmt: str = "{:.2f}") -> str:
    """A ratio for tables and reasons: "-" when there is none, "> 100" above :data:`RATIO_CAP`."""
    if ratio is None:
        return "-"
    return f"> {RATIO_CAP:g}" if ratio > RATIO_CAP else fmt.format(ratio)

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


def classify(times: TimeSummary, confidence: float, bound_achievable: bool | None) -> tuple[str, str | None, float]:
    """``(verdict, limited_by, aligned_fraction)`` of one channel (module docstring):
    ``bound_achievable`` is whether the bound of the aligner's hardware is inside the tube
    (None: no bound known)."""
    runs = times.runs
    aligned_runs = runs - times.censored
    frac = aligned_runs / runs if runs else 0.0
    aligned = frac >= confidence - 1e-12 if runs > 1 else aligned_runs == 1
    if aligned:
        return "aligned", None, frac
    if bound_achievable is None:
        return "not aligned", None, frac
    return ("not aligned", "aligner", frac) if bound_achievable else ("not achievable", "sensor", frac)


def aligner_verdict(
    channel: str,
    times: TimeSummary,
    stuck: int,
    final_rms_rad: float,
    bound: AlignmentBound | None,
    tolerance_rad: float,
    confidence: float,
) -> dict[str, Any]:
    """Verdict of one aligner's channel: ``{"verdict", "limited_by", "reason", "aligned_fraction",
    "bound_ratio", "dominant_term"}`` (module docstring).

    ``times`` must count stuck runs as censored; ``final_rms_rad`` is the RMS over runs of the
    final error against the truth. ``bound_ratio`` is None when the bound is numerically zero
    (no sensor noise, :meth:`~inertia_cli.ins.bound.AlignmentBound.degenerate`).
    """
    runs = times.runs
    aligned_runs = runs - times.censored
    i = CHANNELS.index(channel)
    verdict, limited_by, frac = classify(times, confidence, None if bound is None else bool(bound.achievable()[i]))
    aligned = verdict == "aligned"
    tol = tolerance_rad * RAD_TO_DEG
    rms = final_rms_rad * RAD_TO_DEG
    pct = f"{100 * confidence:.0f} %"
    degenerate = bound is not None and bound.degenerate(i)
    b_std = None if bound is None else float(bound.final_std_rad[i]) * RAD_TO_DEG
    ratio = None if (not b_std or degenerate) else rms / b_std
    which = "" if bound is None else f"{bound.information} "
    if degenerate:
        vs_bound = f", no ratio to the {which}bound: it is numerically zero without sensor noise"
    elif ratio is None:
        vs_bound = ""
    else:
        vs_bound = f", {ratio_text(ratio)} x the {which}bound {_g(b_std)} deg"  # type: ignore[arg-type]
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
            if limited_by == "sensor":
                reason += ". " + bound.limit_reason(i)
            else:
                reason += (f". The aligner is the limit, not the sensor: an optimal aligner on the same hardware "
                           f"({which}bound) would be inside the tube ({_g(bound.k * b_std)} deg at {pct})")  # type: ignore[operator]
    dom = None
    if bound is not None:
        src, share, _ = bound.dominant(i)
        if src is not None:
            dom = dominant_dict(src, share)
    return {
        "verdict": verdict,
        "limited_by": limited_by,
        "reason": reason,
        "aligned_fraction": frac,
        "bound_ratio": ratio,
        "dominant_term": dom,
    }


def attach_mc_attribution(alignment: dict[str, Any], contributions: dict[str, Any]) -> None:
    """Add the Monte Carlo attribution of the heading error (``heading_contributions`` of
    :mod:`inertia_cli.lot.predict`) to an ``inertia.alignment/1`` dict, in place, as each
    aligner's ``channels.heading.dominant_term_mc`` (``"from": "Monte Carlo re-runs"``).

    The bound budget's ``dominant_term`` is kept: the two answer different questions (what
    limits an optimal aligner on this hardware; what drives this aligner's error), and both
    are shown, labelled.
    """
    for name, c in (contributions.get("aligners") or {}).items():
        dom = c.get("dominant")
        ch = alignment.get("aligners", {}).get(name, {}).get("channels", {}).get("heading")
        if ch is None:
            continue
        item = next((t for t in c.get("terms", []) if t["term"] == dom), None) if dom else None
        ch["dominant_term_mc"] = None if item is None else {
            "source": dom, "name": item.get("name") or dom,
            "description": f"{item.get('name') or dom} ({dom}, all axes; Monte Carlo re-runs with that term only)",
            "share": item.get("share"), "status": item.get("status"), "from": "Monte Carlo re-runs"}
