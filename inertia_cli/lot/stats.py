"""Lot statistics: median and robust spread of each coefficient across a lot, outliers flagged.

The spread is the median absolute deviation scaled to a standard deviation for Gaussian data,
``sigma_mad = 1.4826 * median(|x - median(x)|)``. It measures the sensor-to-sensor spread plus
the measurement error; with a few nearly equal values it can be far smaller than either, so a
sensor is judged against

    sigma_i = sqrt(max(sigma_mad^2 - h^2, 0) + max(h_i, h)^2)

where ``h_i`` is the half-width of sensor i's own 68 % CI (its measurement's standard error)
and ``h`` the median of the lot's half-widths: the lot's true spread (what the robust spread
holds beyond the typical measurement error, in quadrature) plus the sensor's own measurement
error, never less than the lot's typical one. With equal half-widths this is
``max(sigma_mad, h)``: a difference the measurements cannot resolve is not an outlier. A sensor
is an outlier on a coefficient when ``|x_i - median| > threshold * sigma_i`` (modified z-score,
default threshold 3.5, Iglewicz & Hoaglin, "How to Detect and Handle Outliers", ASQC 1993).

Only ``fitted`` values enter (``upper-bound`` values are bounds, not estimates, and are counted
separately); at least :data:`MIN_LOT_SENSORS` fitted values are needed to flag anything (the
MAD of fewer is too uncertain to call anyone unlike the rest). ``docs/lot.md`` (Lot statistics)
gives the rule's measured false-alarm rates (``benchmarks/lot_outliers.py``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..distributions import MAD_TO_SIGMA

__all__ = ["MAD_TO_SIGMA", "MIN_LOT_SENSORS", "ci_half_width", "lot_statistics", "robust_summary"]

#: Fewest fitted values of a coefficient for which outliers are flagged.
MIN_LOT_SENSORS: int = 5


def ci_half_width(ci68: Sequence[float] | None) -> float:
    """Half the width of a 68 % CI ``[lo, hi]`` (the estimate's standard error); NaN without one."""
    if ci68 is None or len(ci68) != 2 or ci68[0] is None or ci68[1] is None:
        return math.nan
    lo, hi = float(ci68[0]), float(ci68[1])
    return 0.5 * (hi - lo) if math.isfinite(lo) and math.isfinite(hi) and hi >= lo else math.nan


def robust_summary(values: Mapping[str, float], threshold: float = 3.5,
                   half_widths: Mapping[str, float] | None = None) -> dict[str, Any]:
    """Median, MAD-based sigma and outliers of ``values`` (sensor id -> value).

    ``half_widths`` (sensor id -> half-width of its 68 % CI, same unit; missing or NaN: not
    known) floor the spread each sensor is judged against (module docstring). Returns ``n``,
    ``median``, ``sigma_mad``, ``ci_half_width`` (the lot's median half-width ``h``, None without
    any), ``min``, ``max``, ``outliers_tested`` (False below MIN_LOT_SENSORS values or with no
    spread at all), ``outliers`` (``sensor``, ``value``, ``z`` = (value - median) / sigma_i,
    ``sigma`` = sigma_i) and ``note`` (why nothing could be flagged, else None).
    """
    ids = sorted(values)
    x = np.array([values[i] for i in ids], dtype=np.float64)
    if x.size == 0:
        return {"n": 0, "median": None, "sigma_mad": None, "ci_half_width": None, "min": None, "max": None,
                "outliers_tested": False, "outliers": [], "note": "no fitted values"}
    hw = np.array([(half_widths or {}).get(i, math.nan) for i in ids], dtype=np.float64)
    hw[~(hw >= 0)] = math.nan
    med = float(np.median(x))
    sigma = MAD_TO_SIGMA * float(np.median(np.abs(x - med)))
    known = hw[np.isfinite(hw)]
    h = float(np.median(known)) if known.size else 0.0
    own = np.where(np.isfinite(hw), np.maximum(hw, h), h)
    sig_i = np.sqrt(max(sigma * sigma - h * h, 0.0) + own * own)
    note = None
    outliers: list[dict[str, Any]] = []
    if x.size < MIN_LOT_SENSORS:
        note = f"{x.size} fitted value(s): outliers are flagged from {MIN_LOT_SENSORS} on"
    elif not np.all(sig_i > 0):
        note = "no spread (identical values, no CI): outliers not flagged"
    else:
        z = (x - med) / sig_i
        outliers = [{"sensor": i, "value": float(v), "z": float(zz), "sigma": float(s)}
                    for i, v, zz, s in zip(ids, x, z, sig_i) if abs(zz) > threshold]
    return {"n": int(x.size), "median": med, "sigma_mad": sigma, "ci_half_width": h if known.size else None,
            "min": float(x.min()), "max": float(x.max()), "outliers_tested": note is None, "outliers": outliers,
            "note": note}


def lot_statistics(sensors: Sequence[Mapping[str, Any]], threshold: float = 3.5) -> dict[str, Any]:
    """Statistics of every fitted coefficient across the lot.

    ``sensors`` are the per-sensor entries of ``inertia.qualify/1`` (with ``id`` and ``model``
    holding an ``inertia.noise-model/1`` dict or ``None``). Returns
    ``{channel: {term: {"unit", "n", "median", "sigma_mad", "ci_half_width", "min", "max",
    "outliers_tested", "outliers", "note", "n_upper_bound", "values": {id: value},
    "ci68": {id: [lo, hi] | None}}}}`` in SI, channels and terms in model order.
    """
    out: dict[str, dict[str, Any]] = {}
    collected: dict[str, dict[str, dict[str, float]]] = {}
    cis: dict[str, dict[str, dict[str, list[float] | None]]] = {}
    bounds: dict[str, dict[str, int]] = {}
    unit_of: dict[tuple[str, str], str] = {}
    for s in sensors:
        model = s.get("model")
        if not model:
            continue
        for ch, cn in model.get("channels", {}).items():
            for term, t in cn.get("terms", {}).items():
                unit_of[(ch, term)] = (cn.get("units") or {}).get(term, "")
                if t.get("status") == "fitted" and t.get("value") is not None:
                    collected.setdefault(ch, {}).setdefault(term, {})[s["id"]] = float(t["value"])
                    ci = t.get("ci68")
                    cis.setdefault(ch, {}).setdefault(term, {})[s["id"]] = (
                        [float(ci[0]), float(ci[1])] if ci is not None and None not in ci else None)
                elif t.get("status") == "upper-bound":
                    bounds.setdefault(ch, {}).setdefault(term, 0)
                    bounds[ch][term] += 1
    channels = sorted(set(collected) | set(bounds), key=_channel_order)
    for ch in channels:
        terms = sorted(set(collected.get(ch, {})) | set(bounds.get(ch, {})), key=_term_order)
        out[ch] = {}
        for term in terms:
            vals = collected.get(ch, {}).get(term, {})
            ci = cis.get(ch, {}).get(term, {})
            entry = {"unit": unit_of.get((ch, term), "")}
            entry.update(robust_summary(vals, threshold, {k: ci_half_width(v) for k, v in ci.items()}))
            entry["n_upper_bound"] = bounds.get(ch, {}).get(term, 0)
            entry["values"] = {k: vals[k] for k in sorted(vals)}
            entry["ci68"] = {k: ci.get(k) for k in sorted(vals)}
            out[ch][term] = entry
    return out


def _channel_order(name: str) -> tuple[int, str]:
    order = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")
    return (order.index(name) if name in order else len(order), name)


def _term_order(name: str) -> tuple[int, str]:
    order = ("Q", "N", "B", "K", "R")
    return (order.index(name) if name in order else len(order), name)
