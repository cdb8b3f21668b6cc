"""Unit conversion constants: ``X_TO_Y`` multiplies a value in X to give it in Y.

This is the one place where display units are defined. Inside the library every
quantity is SI (rad, rad/s, m/s, m/s^2, s, Hz); conversions happen only at the edges
(readers, reports, CLI options), always through these names.
"""

from __future__ import annotations

import math

from .constants import G0_M_S2

# --- angle -------------------------------------------------------------------------------
#: degree -> radian
DEG_TO_RAD: float = math.pi / 180.0
#: radian -> degree
RAD_TO_DEG: float = 180.0 / math.pi
#: arc minute -> radian
ARCMIN_TO_RAD: float = DEG_TO_RAD / 60.0
#: arc second -> radian
ARCSEC_TO_RAD: float = DEG_TO_RAD / 3600.0

# --- time --------------------------------------------------------------------------------
#: hour -> second
HOUR_TO_S: float = 3600.0
#: sqrt(hour) -> sqrt(second)
RTHOUR_TO_RTS: float = 60.0

# --- angular rate ------------------------------------------------------------------------
#: deg/s -> rad/s
DPS_TO_RAD_S: float = DEG_TO_RAD
#: deg/h -> rad/s
DPH_TO_RAD_S: float = DEG_TO_RAD / HOUR_TO_S
#: rad/s -> deg/h
RAD_S_TO_DPH: float = 1.0 / DPH_TO_RAD_S

# --- acceleration ------------------------------------------------------------------------
#: g (standard gravity) -> m/s^2
G_TO_M_S2: float = G0_M_S2
#: milli-g -> m/s^2
MG_TO_M_S2: float = 1e-3 * G0_M_S2
#: micro-g -> m/s^2
UG_TO_M_S2: float = 1e-6 * G0_M_S2

# =========================================================================================
# Input units of recordings (issue 2: io). The one table of unit names the readers accept.
# =========================================================================================
#: Gyro input units: name -> (factor to SI, is_increment). A rate unit gives [rad/s]; an
#: increment unit (angle per sample, delta-theta) gives [rad] per sample, turned into a rate by
#: multiplying by the sample rate (docs/conventions.md, "Rate versus increment input").
GYRO_INPUT_UNITS: dict[str, tuple[float, bool]] = {
    "rad/s": (1.0, False),
    "deg/s": (DPS_TO_RAD_S, False),
    "deg/h": (DPH_TO_RAD_S, False),
    "rad": (1.0, True),
    "deg": (DEG_TO_RAD, True),
    "arcsec": (ARCSEC_TO_RAD, True),
}
#: Accelerometer input units: name -> (factor to SI, is_increment). Rates give [m/s^2];
#: the increment unit ``m/s`` (delta-v per sample) gives [m/s] per sample.
ACCEL_INPUT_UNITS: dict[str, tuple[float, bool]] = {
    "m/s^2": (1.0, False),
    "g": (G_TO_M_S2, False),
    "mg": (MG_TO_M_S2, False),
    "ug": (UG_TO_M_S2, False),
    "m/s": (1.0, True),
}
#: Time-column units: name -> factor to [s].
TIME_INPUT_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
#: Accepted spellings of the unit names above (matched case-sensitively after stripping).
INPUT_UNIT_ALIASES: dict[str, str] = {
    "m/s2": "m/s^2",
    "m/s**2": "m/s^2",
    "m/s/s": "m/s^2",
    "rad/sec": "rad/s",
    "dps": "deg/s",
    "deg/sec": "deg/s",
    "dph": "deg/h",
    "deg/hr": "deg/h",
    "µg": "ug",
    "sec": "s",
    "µs": "us",
}
