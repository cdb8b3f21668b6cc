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

# --- alignment (issue 5) -----------------------------------------------------------------
#: part per million -> dimensionless fraction (scale-factor errors)
PPM_TO_UNIT: float = 1e-6
