"""Lot statistics: median and robust spread of each coefficient across a lot, outliers flagged.

The spread is the median absolute deviation scaled to a standard deviation for Gaussian data,
``sigma_mad = 1.4826 * median(|x - median(x)|)``. A sensor is an outlier on a coefficient when
its modified z-score exceeds the threshold (default 3.5, Iglewicz & Hoaglin, "How to Detect
and Handle Outliers", ASQC 1993): ``|x - median| > threshold * sigma_mad``. Only ``fitted``
values enter (``upper-bound`` values are bounds, not estimates, and are counted separately); at
least 3 fitted values and a non-zero MAD are needed to flag anything.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..distributions import MAD_TO_SIGMA

__all__ = ["MAD_TO_SIGMA", "robust_summary", "lot_statistics"]


def robust_summary(values: Mapping[str, float], threshold: float = 3.5) -> dict[str, Any]:
    """Median, MAD-based sigma and outliers of ``values`` (sensor id -> value)."""
    ids = sorted(values)
    x = np.array([values[i] for i in ids], dtype=np.float64)
    if x.size == 0:
        return {"n": 0, "median": None, "sigma_mad": None, "min": None, "max": None, "outliers": []}
    med = float(np.median(x))
    sigma = MAD_TO_SIGMA * float(np.median(np.abs(x - med)))
    outliers: list[dict[str, Any]] = []
    if x.size >= 3 and sigma > 0:
        z = (x - med) / sigma
        outliers = [{"sensor": i, "value": float(v), "z": float(zz)}
                    for i, v, zz in zip(ids, x, z) if abs(zz) > threshold]
    return {"n": int(x.size), "median": med, "sigma_mad": sigma, "min": float(x.min()), "max": float(x.max()),
            "outliers": outliers}


def lot_statistics(sensors: Sequence[Mapping[str, Any]], threshold: float = 3.5) -> dict[str, Any]:
    """Statistics of every fitted coefficient across the lot.

    ``sensors`` are the per-sensor entries of ``inertia.qualify/1`` (with ``id`` and ``model``
    holding an ``inertia.noise-model/1`` dict or ``None``). Returns
    ``{channel: {term: {"unit", "n", "median", "sigma_mad", "min", "max", "outliers",
    "n_upper_bound", "values": {id: value}}}}`` in SI, channels and terms in model order.
    """
    out: dict[str, dict[str, Any]] = {}
    collected: dict[str, dict[str, dict[str, float]]] = {}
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
                elif t.get("status") == "upper-bound":
                    bounds.setdefault(ch, {}).setdefault(term, 0)
                    bounds[ch][term] += 1
    channels = sorted(set(collected) | set(bounds), key=_channel_order)
    for ch in channels:
        terms = sorted(set(collected.get(ch, {})) | set(bounds.get(ch, {})), key=_term_order)
        out[ch] = {}
        for term in terms:
            vals = collected.get(ch, {}).get(term, {})
            entry = {"unit": unit_of.get((ch, term), "")}
            entry.update(robust_summary(vals, threshold))
            entry["n_upper_bound"] = bounds.get(ch, {}).get(term, 0)
            entry["values"] = {k: vals[k] for k in sorted(vals)}
            out[ch][term] = entry
    return out


def _channel_order(name: str) -> tuple[int, str]:
    order = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")
    return (order.index(name) if name in order else len(order), name)


def _term_order(name: str) -> tuple[int, str]:
    order = ("Q", "N", "B", "K", "R")
    return (order.index(name) if name in order else len(order), name)
