"""Platform physics: sensor readings, torquing through the gyros, gimbal-motor stepping.

The truth attitude of every Monte Carlo run is a direction-cosine matrix C = C_p^n, array of
shape (runs, 3, 3). Propagation is non-linear (rotation exponentials), vectorised over runs;
callers loop over time. Frames and angles: ``docs/conventions.md``; model: ``docs/alignment.md``
(design note sections 1.1, 2.1-2.3).

Sensor model (both triads sit in the IMU block, which is mounted on the platform):

* accelerometers ``f~ = T_a C^T f^n + b_a + n_a``,
* gyros          ``w~ = T_g w_ip^p + b_g + n_g``,

with ``T = (I + diag(scale)) (I + Theta)``; ``Theta[i, j] = theta_ij`` are the paper's five
small IMU-to-platform mounting angles (theta_xy, theta_xz, theta_yx, theta_zy, theta_zx;
theta_yz = 0 defines the block frame), i.e. sensor axis i is sensitive along
``e_i + sum_j theta_ij e_j``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..units import ARCSEC_TO_RAD, DEG_TO_RAD
from .earth import Site
from .rotation import exp_so3

__all__ = [
    "MOUNTING_ANGLE_NAMES",
    "SensorErrors",
    "GimbalActuator",
    "accel_reading",
    "gyro_reading_geo_held",
    "torqued_rate",
    "propagate_torqued",
]

Array = NDArray[np.float64]

#: The paper's five IMU-to-platform mounting angles, in the order of :attr:`SensorErrors.mounting_rad`.
MOUNTING_ANGLE_NAMES: tuple[str, ...] = ("xy", "xz", "yx", "zy", "zx")
_MOUNT_INDEX = {"xy": (0, 1), "xz": (0, 2), "yx": (1, 0), "zy": (2, 1), "zx": (2, 0)}


def _vec3(v: object, name: str) -> Array:
    a = np.asarray(v, dtype=float)
    if a.ndim not in (1, 2) or a.shape[-1] != 3 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be 3 finite numbers (or one triple per run), got {v!r}")
    return a


@dataclass(frozen=True)
class SensorErrors:
    """Deterministic sensor errors of the IMU block (SI).

    Parameters
    ----------
    gyro_bias_rad_s : (3,) or (runs, 3) [rad/s]
        Constant gyro biases along platform x (East), y (North), z (Up); one triple per run is
        allowed when the runners are called directly.
    accel_bias_m_s2 : (3,) or (runs, 3) [m/s^2]
        Constant accelerometer biases.
    gyro_scale : (3,) [-]
        Gyro scale-factor errors dS/S (also the torquer scale error of the torqued mode).
    accel_scale : (3,) [-]
        Accelerometer scale-factor errors.
    mounting_rad : (5,) [rad]
        theta_xy, theta_xz, theta_yx, theta_zy, theta_zx (see module docstring).
    """

    gyro_bias_rad_s: Array = field(default_factory=lambda: np.zeros(3))
    accel_bias_m_s2: Array = field(default_factory=lambda: np.zeros(3))
    gyro_scale: Array = field(default_factory=lambda: np.zeros(3))
    accel_scale: Array = field(default_factory=lambda: np.zeros(3))
    mounting_rad: Array = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self) -> None:
        for name in ("gyro_bias_rad_s", "accel_bias_m_s2"):
            object.__setattr__(self, name, _vec3(getattr(self, name), name))
        for name in ("gyro_scale", "accel_scale"):
            a = _vec3(getattr(self, name), name)
            if a.shape != (3,):
                raise ValueError(f"{name} must be 3 numbers, got shape {a.shape}")
            object.__setattr__(self, name, a)
        m = np.asarray(self.mounting_rad, dtype=float)
        if m.shape != (5,) or not np.all(np.isfinite(m)):
            raise ValueError(f"mounting_rad must be 5 finite angles, got {self.mounting_rad!r}")
        object.__setattr__(self, "mounting_rad", m)

    @property
    def mounting_matrix(self) -> Array:
        """``I + Theta`` of the IMU block, shape (3, 3)."""
        t = np.eye(3)
        for name, angle in zip(MOUNTING_ANGLE_NAMES, self.mounting_rad):
            t[_MOUNT_INDEX[name]] += angle
        return t

    @property
    def accel_matrix(self) -> Array:
        """T_a = (I + diag(accel_scale)) (I + Theta), shape (3, 3)."""
        return np.diag(1.0 + self.accel_scale) @ self.mounting_matrix

    @cached_property
    def accel_matrix_t(self) -> Array:
        """Transpose of :attr:`accel_matrix` (cached; used in the inner loops)."""
        return self.accel_matrix.T.copy()

    @cached_property
    def gyro_matrix_t(self) -> Array:
        """Transpose of :attr:`gyro_matrix` (cached)."""
        return self.gyro_matrix.T.copy()

    @property
    def gyro_matrix(self) -> Array:
        """T_g = (I + diag(gyro_scale)) (I + Theta), shape (3, 3)."""
        return np.diag(1.0 + self.gyro_scale) @ self.mounting_matrix


def accel_reading(c: Array, site: Site, errors: SensorErrors, noise_m_s2: Array | None = None) -> Array:
    """Accelerometer triad reading at rest, ``T_a C^T [0,0,g] + b_a (+ noise)``.

    Parameters
    ----------
    c : (runs, 3, 3)
        Platform attitude C_p^n.
    noise_m_s2 : (runs, 3) or None [m/s^2]

    Returns
    -------
    (runs, 3) [m/s^2]
    """
    f_p = site.g * c[:, 2, :]  # C^T [0, 0, g] is g times the third row of C
    out = f_p @ errors.accel_matrix_t + errors.accel_bias_m_s2
    return out if noise_m_s2 is None else out + noise_m_s2


def gyro_reading_geo_held(c: Array, site: Site, errors: SensorErrors, noise_rad_s: Array | None = None) -> Array:
    """Gyro triad reading of a platform held fixed to the base (omega_np = 0), shape (runs, 3) [rad/s].

    The platform then turns with the Earth: w_ip^p = C^T omega_ie^n.
    """
    w_p = np.einsum("rji,j->ri", c, site.omega_ie_n)
    out = w_p @ errors.gyro_matrix_t + errors.gyro_bias_rad_s
    return out if noise_rad_s is None else out + noise_rad_s


def torqued_rate(cmd_rad_s: Array, gyro_matrix_inv: Array, gyro_bias_rad_s: Array, noise_rad_s: Array | None) -> Array:
    """Inertial rate of a platform stabilised on its gyros and torqued with ``cmd``.

    The stabilisation loop nulls (gyro output - torquing command), so
    ``w_ip = T_g^{-1} (cmd - b_g - n_g)``: a gyro bias b_g drifts the platform at -b_g
    (design note section 0), a scale error acts as the torquer scale error.
    """
    d = cmd_rad_s - gyro_bias_rad_s
    if noise_rad_s is not None:
        d = d - noise_rad_s
    return d @ gyro_matrix_inv.T


def propagate_torqued(c: Array, w_ip_rad_s: Array, earth_step: Array, dt_s: float) -> Array:
    """One non-linear attitude step: ``C <- exp(-[w_ie dt x]) C exp([w_ip dt x])``.

    Parameters
    ----------
    c : (runs, 3, 3)
    w_ip_rad_s : (runs, 3) platform inertial rate in platform axes [rad/s]
    earth_step : (3, 3) ``exp(-[omega_ie^n dt x])`` (precomputed)
    dt_s : float [s]
    """
    body = c @ exp_so3(w_ip_rad_s * dt_s)
    # earth_step @ body for every run as one (3, 3) x (3, 3 runs) product
    runs = body.shape[0]
    return (earth_step @ body.transpose(1, 0, 2).reshape(3, 3 * runs)).reshape(3, runs, 3).transpose(1, 0, 2)


@dataclass(frozen=True)
class GimbalActuator:
    """Gimbal torque motor + gear stepping the platform (design note section 2.1).

    A commanded rotation increment (about the current platform axes) is executed as a
    coordinated move: all axes follow the same normalised trapezoidal profile, whose duration
    is set by the largest axis component under the rate and acceleration limits. The executed
    increment is ``(1 + scale_error) * step + e`` with ``e ~ N(0, error_sigma_rad^2)`` per axis
    (backlash, resolution). Between steps the gimbal servo holds the platform fixed to the
    base (geo-held mode).

    Parameters
    ----------
    rate_max_rad_s : float [rad/s]
    accel_max_rad_s2 : float [rad/s^2]
    scale_error : float [-]
    error_sigma_rad : float [rad]
    """

    rate_max_rad_s: float = 1.0 * DEG_TO_RAD
    accel_max_rad_s2: float = 2.0 * DEG_TO_RAD
    scale_error: float = 1e-3
    error_sigma_rad: float = 3.0 * ARCSEC_TO_RAD

    def duration_s(self, step_rad: Array) -> Array:
        """Move duration [s] for increments ``step_rad`` (..., 3)."""
        d = np.max(np.abs(step_rad), axis=-1)
        v, a = self.rate_max_rad_s, self.accel_max_rad_s2
        trap = d / v + v / a
        tri = 2.0 * np.sqrt(d / a)
        return np.where(d > v * v / a, trap, tri)

    def profile(self, step_rad: Array, tau_s: Array) -> Array:
        """Fraction (0..1) of the move completed ``tau_s`` after its start.

        ``step_rad`` (runs, 3), ``tau_s`` (runs, m) -> (runs, m).
        """
        d = np.max(np.abs(step_rad), axis=-1)[:, None]
        v, a = self.rate_max_rad_s, self.accel_max_rad_s2
        trap = d > v * v / a
        t_acc = np.where(trap, v / a, np.sqrt(d / a))
        v_pk = a * t_acc
        total = np.where(trap, d / v + v / a, 2.0 * t_acc)
        tau = np.clip(tau_s, 0.0, total)
        pos = np.where(
            tau < t_acc,
            0.5 * a * tau**2,
            np.where(tau <= total - t_acc, 0.5 * a * t_acc**2 + v_pk * (tau - t_acc), d - 0.5 * a * (total - tau) ** 2),
        )
        return np.where(d > 0, pos / np.where(d > 0, d, 1.0), 1.0)

    def execute(self, step_rad: Array, unit_error: Array | None) -> Array:
        """Executed increments [rad] (runs, 3) for commanded ``step_rad`` (runs, 3).

        ``unit_error`` (runs, 3) are standard-normal draws (from each run's own stream), scaled
        here by ``error_sigma_rad``; ``None`` executes without random error.
        """
        out = (1.0 + self.scale_error) * step_rad
        if unit_error is not None and self.error_sigma_rad > 0:
            out = out + self.error_sigma_rad * unit_error
        return out
