"""Stable JSON rendering.

Output is deterministic: keys keep the order in which results build them (``"schema"``
first), floats are written with ``repr`` precision, NaN and infinities become ``null``, numpy
scalars and arrays become numbers and lists, dataclasses become objects.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from enum import Enum
from pathlib import PurePath
from typing import Any

import numpy as np

from ..io.textfile import utf8_safe

__all__ = ["to_jsonable", "dumps_json"]


def to_jsonable(obj: Any) -> Any:
    """Convert ``obj`` into plain JSON types (dict, list, str, int, float, bool, None)."""
    if obj is None or isinstance(obj, bool):
        return obj
    if isinstance(obj, str):
        return utf8_safe(obj)  # file names that are not UTF-8 (issue 14, defect 3)
    if isinstance(obj, Enum):
        return to_jsonable(obj.value)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()] if obj.ndim else to_jsonable(obj.item())
    if isinstance(obj, PurePath):
        return utf8_safe(str(obj))
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        if hasattr(obj, "to_dict"):
            return to_jsonable(obj.to_dict())
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {utf8_safe(str(k)): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        seq = sorted(obj) if isinstance(obj, (set, frozenset)) else obj
        return [to_jsonable(v) for v in seq]
    raise TypeError(f"cannot render {type(obj).__name__} as JSON")


def dumps_json(obj: Any, *, indent: int | None = 2) -> str:
    """Render ``obj`` as deterministic JSON text (with a trailing newline)."""
    return json.dumps(to_jsonable(obj), indent=indent, allow_nan=False, ensure_ascii=False) + "\n"
