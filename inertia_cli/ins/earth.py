"""Site model of a stationary pad: Earth rate and gravity in the ENU frame.

Frames and signs follow ``docs/conventions.md`` (ENU, x = East, y = North, z = Up; latitude
negative south). Everything is SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..constants import EARTH_RADIUS_M, OMEGA_IE_RAD_S, WGS84_E2, WGS84_GAMMA_E_M_S2, WGS84_SOMIGLIANA_K

__all__ = ["Site", "normal_gravity_m_s2", "earth_rate_n_rad_s"]


def normal_gravity_m_s2(lat_rad: float) -> float:
    """WGS84 normal gravity on the ellipsoid (Somigliana closed form).

    Parameters
    ----------
    lat_rad : float
        Geodetic latitude [rad], negative south.

    Returns
    -------
    float
        Magnitude of gravity [m/s^2] (9.7803 at the equator, 9.8062 at 45 deg, 9.8322 at the poles).

    References
    ----------
    NIMA TR8350.2 (WGS84), eq. (4-1).
    """
    s2 = math.sin(lat_rad) ** 2
    return WGS84_GAMMA_E_M_S2 * (1.0 + WGS84_SOMIGLIANA_K * s2) / math.sqrt(1.0 - WGS84_E2 * s2)


def earth_rate_n_rad_s(lat_rad: float) -> NDArray[np.float64]:
    """Earth rate in ENU, ``[0, Omega cos L, Omega sin L]`` [rad/s], shape (3,)."""
    return np.array([0.0, OMEGA_IE_RAD_S * math.cos(lat_rad), OMEGA_IE_RAD_S * math.sin(lat_rad)])


@dataclass(frozen=True)
class Site:
    """A stationary pad.

    Parameters
    ----------
    lat_rad : float
        Geodetic latitude [rad], |L| < 80 deg (heading by gyrocompassing degrades as 1/cos L).
    g_m_s2 : float or None
        Local gravity magnitude [m/s^2]; ``None`` takes WGS84 normal gravity at ``lat_rad``.
    radius_m : float
        Earth radius used by the leveling (Schuler) loops [m].
    """

    lat_rad: float
    g_m_s2: float | None = None
    radius_m: float = EARTH_RADIUS_M

    @property
    def g(self) -> float:
        """Gravity magnitude [m/s^2]."""
        return normal_gravity_m_s2(self.lat_rad) if self.g_m_s2 is None else float(self.g_m_s2)

    @property
    def omega_n(self) -> float:
        """Horizontal (north) Earth rate Omega cos L [rad/s]."""
        return OMEGA_IE_RAD_S * math.cos(self.lat_rad)

    @property
    def omega_u(self) -> float:
        """Vertical Earth rate Omega sin L [rad/s] (negative south)."""
        return OMEGA_IE_RAD_S * math.sin(self.lat_rad)

    @property
    def omega_ie_n(self) -> NDArray[np.float64]:
        """Earth rate in ENU [rad/s], shape (3,)."""
        return earth_rate_n_rad_s(self.lat_rad)

    @property
    def f_n(self) -> NDArray[np.float64]:
        """Specific force at rest in ENU ``[0, 0, +g]`` [m/s^2], shape (3,)."""
        return np.array([0.0, 0.0, self.g])

    @property
    def schuler_rad_s(self) -> float:
        """Schuler frequency sqrt(g/R) [rad/s]."""
        return math.sqrt(self.g / self.radius_m)
