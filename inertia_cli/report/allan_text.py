"""Text renderings of an :class:`~inertia_cli.noise.allan.AllanResult` (render only).

* :func:`render_allan` - the table ``inertia allan`` prints, in SI or, with
  ``display_units``, in conventional units (deg/h for gyros, ug or mg for accelerometers);
* :func:`allan_csv` - the CSV file (``-o allan.csv``): one row per channel and tau, always SI.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..model import channel_kind
from ..units import MG_TO_M_S2, RAD_S_TO_DPH, UG_TO_M_S2

__all__ = ["deviation_display_unit", "render_allan", "allan_csv", "psd_csv", "CSV_COLUMNS"]

#: Columns of :func:`allan_csv`.
CSV_COLUMNS = ("channel", "unit", "tau_s", "dev", "dev_lo", "dev_hi", "n_terms", "alpha", "edf")

_ESTIMATOR_NAME = {
    "oadev": "overlapping Allan deviation",
    "adev": "Allan deviation (non-overlapping)",
    "mdev": "modified Allan deviation",
    "ohdev": "overlapping Hadamard deviation",
    "hdev": "Hadamard deviation (non-overlapping)",
}


def deviation_display_unit(kind: str, dev_si: Any) -> tuple[str, float]:
    """Conventional unit of a deviation and the factor SI -> that unit.

    Gyros: deg/h. Accelerometers: ug, or mg when the largest deviation exceeds 1 mg.
    """
    if kind == "gyro":
        return "deg/h", RAD_S_TO_DPH
    top = float(np.nanmax(np.asarray(dev_si, dtype=np.float64))) if np.size(dev_si) else 0.0
    if top > MG_TO_M_S2:
        return "mg", 1.0 / MG_TO_M_S2
    return "ug", 1.0 / UG_TO_M_S2


def _g(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.5g}"


def render_allan(result: Any, *, display_units: bool = False) -> str:
    """The printed table: per channel, tau, deviation, CI bounds, terms, alpha and EDF."""
    lines = [
        f"{_ESTIMATOR_NAME.get(result.estimator, result.estimator)} ({result.estimator}), "
        f"{result.n_samples} samples at {result.sample_rate_hz:g} Hz, "
        f"{100 * result.ci_level:.1f} % confidence intervals (Greenhall EDF, chi-square)",
        "units: " + ("display (deg/h, ug/mg); JSON and CSV stay SI" if display_units else "SI (--display-units for deg/h, ug)"),
    ]
    for name, ch in result.channels.items():
        unit, f = deviation_display_unit(channel_kind(name), ch.dev) if display_units else (ch.unit, 1.0)
        lines.append("")
        lines.append(f"{name} [{unit}]")
        lines.append(f"{'tau_s':>12} {'dev':>12} {'dev_lo':>12} {'dev_hi':>12} {'n_terms':>10} {'alpha':>5} {'edf':>10}")
        for k in range(ch.tau_s.size):
            lines.append(
                f"{_g(ch.tau_s[k]):>12} {_g(ch.dev[k] * f):>12} {_g(ch.dev_lo[k] * f):>12} "
                f"{_g(ch.dev_hi[k] * f):>12} {int(ch.n_terms[k]):>10} {int(ch.alpha[k]):>5} {_g(ch.edf[k]):>10}"
            )
    return "\n".join(lines) + "\n"


def allan_csv(result: Any) -> str:
    """CSV text (SI units, ``repr`` precision): one row per channel and tau, :data:`CSV_COLUMNS`."""
    rows = [",".join(CSV_COLUMNS)]
    for name, ch in result.channels.items():
        for k in range(ch.tau_s.size):
            rows.append(
                f"{name},{ch.unit},{float(ch.tau_s[k])!r},{float(ch.dev[k])!r},{float(ch.dev_lo[k])!r},"
                f"{float(ch.dev_hi[k])!r},{int(ch.n_terms[k])},{int(ch.alpha[k])},{float(ch.edf[k])!r}"
            )
    return "\n".join(rows) + "\n"


def psd_csv(result: Any) -> str:
    """CSV text of a :class:`~inertia_cli.noise.psd.PsdResult`: channel, unit, f_hz, psd (two-sided, SI)."""
    rows = ["channel,unit,f_hz,psd_two_sided"]
    for name, ch in result.channels.items():
        for f, p in zip(ch.f_hz, ch.psd):
            rows.append(f"{name},{ch.unit},{float(f)!r},{float(p)!r}")
    return "\n".join(rows) + "\n"
