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
    "m/s²": "m/s^2",
    "°/s": "deg/s",
    "°/h": "deg/h",
    "°": "deg",
    "sec": "s",
    "µs": "us",
}


# =========================================================================================
# noise-model display units (issue 4, synth): IEEE Std 952 coefficients
# =========================================================================================
# SI units of the coefficients (docs/conventions.md): gyro Q rad, N rad/s^0.5, B rad/s,
# K rad/s^1.5, R rad/s^2; accelerometer Q m/s, N m/s^1.5, B m/s^2, K m/s^2.5, R m/s^3.
# A two-sided density in (rad/s)/sqrt(Hz) is the same number as N in rad/s^0.5 (Kalibr's
# "noise density"), and (rad/s^2)/sqrt(Hz) the same number as K in rad/s^1.5 (Kalibr's
# "random walk"); likewise for accelerometers.

#: deg/sqrt(h) -> rad/s^0.5 (angle random walk N)
DEG_RTH_TO_RAD_RTS: float = DEG_TO_RAD / RTHOUR_TO_RTS
#: deg/h/sqrt(h) -> rad/s^1.5 (rate random walk K)
DPH_RTH_TO_RAD_S_RTS: float = DPH_TO_RAD_S / RTHOUR_TO_RTS
#: deg/h^2 -> rad/s^2 (rate ramp R)
DPH2_TO_RAD_S2: float = DEG_TO_RAD / HOUR_TO_S**2
#: micro-radian -> radian
URAD_TO_RAD: float = 1e-6
#: m/s/sqrt(h) -> m/s^1.5 (velocity random walk N)
M_S_RTH_TO_M_S_RTS: float = 1.0 / RTHOUR_TO_RTS
#: m/s/h^1.5 -> m/s^2.5 (acceleration random walk K)
M_S_H15_TO_M_S25: float = 1.0 / HOUR_TO_S**1.5

#: Display units of each noise-model quantity: (kind, quantity) -> ((unit, unit -> SI factor), ...).
#: The first unit is the default used in tables; quantities are the IEEE terms "Q N B K R",
#: "bias" and the Gauss-Markov "gm_sigma" and "gm_tau_c".
NOISE_DISPLAY_UNITS: dict[tuple[str, str], tuple[tuple[str, float], ...]] = {
    ("gyro", "Q"): (("arcsec", ARCSEC_TO_RAD), ("urad", URAD_TO_RAD), ("rad", 1.0)),
    ("gyro", "N"): (
        ("deg/sqrt(h)", DEG_RTH_TO_RAD_RTS),
        ("deg/h/sqrt(Hz)", DPH_TO_RAD_S),
        ("deg/s/sqrt(Hz)", DPS_TO_RAD_S),
        ("rad/s/sqrt(Hz)", 1.0),
    ),
    ("gyro", "B"): (("deg/h", DPH_TO_RAD_S), ("deg/s", DPS_TO_RAD_S), ("rad/s", 1.0)),
    ("gyro", "K"): (("deg/h/sqrt(h)", DPH_RTH_TO_RAD_S_RTS), ("rad/s^2/sqrt(Hz)", 1.0)),
    ("gyro", "R"): (("deg/h^2", DPH2_TO_RAD_S2), ("rad/s^2", 1.0)),
    ("gyro", "bias"): (("deg/h", DPH_TO_RAD_S), ("deg/s", DPS_TO_RAD_S), ("rad/s", 1.0)),
    ("gyro", "gm_sigma"): (("deg/h", DPH_TO_RAD_S), ("deg/s", DPS_TO_RAD_S), ("rad/s", 1.0)),
    ("gyro", "gm_tau_c"): (("s", 1.0),),
    ("accel", "Q"): (("m/s", 1.0), ("mm/s", 1e-3)),
    ("accel", "N"): (("m/s/sqrt(h)", M_S_RTH_TO_M_S_RTS), ("ug/sqrt(Hz)", UG_TO_M_S2), ("m/s^2/sqrt(Hz)", 1.0)),
    ("accel", "B"): (("ug", UG_TO_M_S2), ("mg", MG_TO_M_S2), ("m/s^2", 1.0)),
    ("accel", "K"): (("ug/sqrt(s)", UG_TO_M_S2), ("m/s/h^1.5", M_S_H15_TO_M_S25), ("m/s^3/sqrt(Hz)", 1.0)),
    ("accel", "R"): (("ug/s", UG_TO_M_S2), ("m/s^3", 1.0)),
    ("accel", "bias"): (("ug", UG_TO_M_S2), ("mg", MG_TO_M_S2), ("m/s^2", 1.0)),
    ("accel", "gm_sigma"): (("ug", UG_TO_M_S2), ("mg", MG_TO_M_S2), ("m/s^2", 1.0)),
    ("accel", "gm_tau_c"): (("s", 1.0),),
}


def _noise_unit_factor(kind: str, quantity: str, unit: str | None) -> tuple[str, float]:
    from .errors import UnitError

    choices = NOISE_DISPLAY_UNITS.get((kind, quantity))
    if choices is None:
        raise UnitError(
            f"no display units for {kind!r} {quantity!r}: kind is 'gyro' or 'accel', quantity one of "
            "Q, N, B, K, R, bias, gm_sigma, gm_tau_c"
        )
    if unit is None:
        return choices[0]
    for u, f in choices:
        if u == unit:
            return u, f
    raise UnitError(
        f"unit {unit!r} for {kind} {quantity}: expected one of {', '.join(u for u, _ in choices)}"
    )


def to_display(kind: str, quantity: str, value_si: float, unit: str | None = None) -> tuple[float, str]:
    """Convert a noise-model quantity from SI to a display unit (default: the first listed).

    Returns ``(value, unit)``. Example: ``to_display("gyro", "N", 2.9089e-6)`` gives
    about ``(0.01, "deg/sqrt(h)")``.
    """
    u, f = _noise_unit_factor(kind, quantity, unit)
    return value_si / f, u


def from_display(kind: str, quantity: str, value: float, unit: str | None = None) -> float:
    """Convert a noise-model quantity from a display unit (default: the first listed) to SI."""
    _, f = _noise_unit_factor(kind, quantity, unit)
    return value * f


# --- alignment (issue 5) -----------------------------------------------------------------
#: part per million -> dimensionless fraction (scale-factor errors)
PPM_TO_UNIT: float = 1e-6
