"""Rotation helpers vectorised over Monte Carlo runs (leading axes are runs / samples).

Attitude of the platform p relative to ENU n is the direction-cosine matrix ``C`` = C_p^n
(``v_n = C @ v_p``). The three error angles are those of ``docs/conventions.md``:
``C = R_z(heading) R_x(pitch) R_y(roll)`` (pitch about East, roll about North, heading about Up),
which to first order is ``C = I + [alpha x]`` with ``alpha = (pitch, roll, heading)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["skew", "exp_so3", "log_so3", "dcm_from_angles", "angles_from_dcm", "rot_x", "rot_y"]

Array = NDArray[np.float64]


def skew(v: Array) -> Array:
    """Cross-product matrix ``[v x]``; ``v`` shape (..., 3) -> (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def exp_so3(rotvec_rad: Array) -> Array:
    """Rotation matrix of a rotation vector (Rodrigues), shape (..., 3) -> (..., 3, 3).

    ``R = I + s [v x] + c [v x]^2`` with s = sin(a)/a, c = (1 - cos a)/a^2; accurate for any
    angle (below 1e-4 rad the series of s and c is used). Written component-wise: it is the
    inner step of the simulators.
    """
    v = np.asarray(rotvec_rad, dtype=float)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    xx, yy, zz = x * x, y * y, z * z
    a2 = xx + yy + zz
    small = a2 < 1e-8
    if small.all():
        s = 1.0 - a2 / 6.0
        c = 0.5 - a2 / 24.0
    else:
        a = np.sqrt(a2)
        a_safe = np.where(small, 1.0, a)
        s = np.where(small, 1.0 - a2 / 6.0, np.sin(a_safe) / a_safe)
        c = np.where(small, 0.5 - a2 / 24.0, (1.0 - np.cos(a_safe)) / (a_safe * a_safe))
    out = np.empty(v.shape[:-1] + (3, 3))
    cxy, cxz, cyz = c * x * y, c * x * z, c * y * z
    sx, sy, sz = s * x, s * y, s * z
    out[..., 0, 0] = 1.0 - c * (yy + zz)
    out[..., 0, 1] = cxy - sz
    out[..., 0, 2] = cxz + sy
    out[..., 1, 0] = cxy + sz
    out[..., 1, 1] = 1.0 - c * (xx + zz)
    out[..., 1, 2] = cyz - sx
    out[..., 2, 0] = cxz - sy
    out[..., 2, 1] = cyz + sx
    out[..., 2, 2] = 1.0 - c * (xx + yy)
    return out


def log_so3(r: Array) -> Array:
    """Rotation vector of rotation matrices (inverse of :func:`exp_so3` for angles < pi),
    shape (..., 3, 3) -> (..., 3).

    ``theta = arccos((tr R - 1) / 2)``, ``v = theta / (2 sin theta) (R32 - R23, R13 - R31, R21 - R12)``
    (the series 1/2 + theta^2/12 of theta / (2 sin theta) below 1e-4 rad).
    """
    r = np.asarray(r, dtype=float)
    w = np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], -1)
    cos_t = np.clip(0.5 * (r[..., 0, 0] + r[..., 1, 1] + r[..., 2, 2] - 1.0), -1.0, 1.0)
    theta = np.arccos(cos_t)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    f = np.where(small, 0.5 + theta * theta / 12.0, safe / (2.0 * np.sin(safe)))
    return w * f[..., None]


def rot_x(a: Array) -> Array:
    """Active rotation about x by angle ``a`` [rad], shape (...) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(a: Array) -> Array:
    """Active rotation about y by angle ``a`` [rad], shape (...) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(a: Array) -> Array:
    """Active rotation about z by angle ``a`` [rad], shape (...) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def dcm_from_angles(angles_rad: Array) -> Array:
    """C_p^n from error angles ``(pitch, roll, heading)`` [rad], shape (..., 3) -> (..., 3, 3)."""
    a = np.asarray(angles_rad, dtype=float)
    return rot_z(a[..., 2]) @ rot_x(a[..., 0]) @ rot_y(a[..., 1])


def angles_from_dcm(c: Array) -> Array:
    """Error angles ``(pitch, roll, heading)`` [rad] of C_p^n, shape (..., 3, 3) -> (..., 3).

    Inverse of :func:`dcm_from_angles` for |pitch| < 90 deg.
    """
    c = np.asarray(c, dtype=float)
    pitch = np.arcsin(np.clip(c[..., 2, 1], -1.0, 1.0))
    roll = np.arctan2(-c[..., 2, 0], c[..., 2, 2])
    heading = np.arctan2(-c[..., 0, 1], c[..., 1, 1])
    return np.stack([pitch, roll, heading], -1)
