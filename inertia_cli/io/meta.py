"""Recording metadata <-> flat key/value attributes (HDF5 group attributes, CSV ``# key: value``).

Keys (see ``docs/data-format.md``): ``sensor_id``, ``lot``, ``serial``, ``source`` (strings),
``input_units`` and ``attributes`` (JSON objects as text), ``sample_rate_hz`` (number),
``gap_count`` (integer). Absent values are simply not written.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from ..errors import InputDataError
from ..model import RecordingMeta
from .textfile import utf8_safe

__all__ = ["FORMAT_NAME", "META_KEYS", "attr_text", "meta_to_attrs", "meta_from_attrs"]

#: Value of the ``format`` attribute / first comment line written by our writers.
FORMAT_NAME = "inertia.recording/1"
#: The string-valued metadata keys.
META_KEYS: tuple[str, ...] = ("sensor_id", "lot", "serial", "source")


def meta_to_attrs(meta: RecordingMeta) -> dict[str, str]:
    """Flatten ``meta`` into string attributes (JSON text for the two mappings)."""
    out: dict[str, str] = {}
    for key in META_KEYS:
        v = getattr(meta, key)
        if v is not None:
            out[key] = utf8_safe(str(v))  # a source path may hold bytes that are not UTF-8
    out["input_units"] = json.dumps(dict(meta.input_units), sort_keys=True)
    out["attributes"] = json.dumps(dict(meta.attributes), sort_keys=True, allow_nan=False)
    return out


def attr_text(v: Any) -> str:
    """An attribute value (str, bytes or numpy scalar) as text."""
    if isinstance(v, bytes):
        return v.decode("utf-8", errors="replace")
    if hasattr(v, "item"):  # numpy scalar
        v = v.item()
        if isinstance(v, bytes):
            return v.decode("utf-8", errors="replace")
    return str(v)


def _json_object(v: Any, key: str, where: str) -> dict[str, Any]:
    try:
        obj = json.loads(attr_text(v))
    except ValueError as exc:
        raise InputDataError(f"{where}: metadata {key!r} is not valid JSON ({exc}); expected a JSON object") from None
    if not isinstance(obj, dict):
        raise InputDataError(f"{where}: metadata {key!r} must be a JSON object, got {type(obj).__name__}")
    return obj


def meta_from_attrs(attrs: Mapping[str, Any], *, where: str) -> tuple[dict[str, Any], float | None, int]:
    """Parse attributes; return (RecordingMeta keyword arguments, sample_rate_hz or None, gap_count).

    Unknown keys go into ``attributes`` as strings (numbers stay numbers).
    """
    kw: dict[str, Any] = {}
    attributes: dict[str, Any] = {}
    rate: float | None = None
    gap_count = 0
    for key, v in attrs.items():
        if key in META_KEYS:
            kw[key] = attr_text(v)
        elif key == "input_units":
            kw["input_units"] = {str(k): str(u) for k, u in _json_object(v, key, where).items()}
        elif key == "attributes":
            attributes.update(_json_object(v, key, where))
        elif key == "sample_rate_hz":
            try:
                rate = float(attr_text(v)) if isinstance(v, (str, bytes)) else float(v)
            except (TypeError, ValueError):
                raise InputDataError(f"{where}: metadata sample_rate_hz={v!r} is not a number") from None
            if not (math.isfinite(rate) and rate > 0):
                raise InputDataError(f"{where}: metadata sample_rate_hz={rate!r}; expected a positive number")
        elif key == "gap_count":
            try:
                gap_count = int(attr_text(v))
            except ValueError:
                raise InputDataError(f"{where}: metadata gap_count={v!r} is not an integer") from None
        elif key == "format":
            continue
        else:
            val = v.item() if hasattr(v, "item") and getattr(v, "ndim", 0) == 0 else v
            attributes[str(key)] = val if isinstance(val, (int, float)) and not isinstance(val, bool) else attr_text(val)
    kw["attributes"] = attributes
    return kw, rate, gap_count
