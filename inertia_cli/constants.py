"""Physical constants, each with its unit and source. SI units throughout."""

from __future__ import annotations

#: Earth rotation rate [rad/s]. WGS84 / IERS nominal value (NIMA TR8350.2, 3.2.4).
OMEGA_IE_RAD_S: float = 7.292115e-5

#: Standard gravity [m/s^2]. CGPM 1901 conventional value; used as "1 g" in unit conversions
#: and as the default local gravity magnitude of the simulations.
G0_M_S2: float = 9.80665

#: Mean Earth radius [m] used in the leveling (Schuler) loops (IUGG mean radius R1, rounded).
EARTH_RADIUS_M: float = 6.371e6

#: WGS84 semi-major axis [m] (NIMA TR8350.2, table 3.1).
WGS84_A_M: float = 6378137.0

#: WGS84 first eccentricity squared [-] (NIMA TR8350.2, table 3.3).
WGS84_E2: float = 6.69437999014e-3

#: Schuler angular frequency sqrt(g/R) [rad/s] with the two constants above (period 84.4 min).
SCHULER_RAD_S: float = (G0_M_S2 / EARTH_RADIUS_M) ** 0.5

# =========================================================================================
# WGS84 normal gravity (issue 5: ins/earth.py, Somigliana closed form)
# =========================================================================================
#: WGS84 normal gravity at the equator [m/s^2] (NIMA TR8350.2, table 3.4).
WGS84_GAMMA_E_M_S2: float = 9.7803253359

#: WGS84 Somigliana constant k = (b gamma_p)/(a gamma_e) - 1 [-] (NIMA TR8350.2, eq. 4-1).
WGS84_SOMIGLIANA_K: float = 1.931852652458e-3
