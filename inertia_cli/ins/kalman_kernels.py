"""Fused numba kernel of the Kalman aligner (imported lazily by :mod:`.kalman`).

The same steps as the numpy implementation of :func:`inertia_cli.ins.kalman.run_kalman`,
written per run with explicit 3 x 3 algebra. The runs are spread over threads with
``prange``, each run walking its whole time axis; the noise is passed run-major, so that a run
reads it contiguously. The numpy path is the oracle: both agree to rounding (tested).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True, nogil=True)
def _exp(v0, v1, v2, out):  # pragma: no cover - compiled
    """Rodrigues, as :func:`inertia_cli.ins.rotation.exp_so3` (series below 1e-4 rad)."""
    xx, yy, zz = v0 * v0, v1 * v1, v2 * v2
    a2 = xx + yy + zz
    if a2 < 1e-8:
        s = 1.0 - a2 / 6.0
        c = 0.5 - a2 / 24.0
    else:
        a = math.sqrt(a2)
        s = math.sin(a) / a
        c = (1.0 - math.cos(a)) / a2
    out[0, 0] = 1.0 - c * (yy + zz)
    out[0, 1] = c * v0 * v1 - s * v2
    out[0, 2] = c * v0 * v2 + s * v1
    out[1, 0] = c * v0 * v1 + s * v2
    out[1, 1] = 1.0 - c * (xx + zz)
    out[1, 2] = c * v1 * v2 - s * v0
    out[2, 0] = c * v0 * v2 - s * v1
    out[2, 1] = c * v1 * v2 + s * v0
    out[2, 2] = 1.0 - c * (xx + yy)


@njit(cache=True, nogil=True)
def _log(r, out):  # pragma: no cover - compiled
    """Rotation vector, as :func:`inertia_cli.ins.rotation.log_so3`."""
    w0 = r[2, 1] - r[1, 2]
    w1 = r[0, 2] - r[2, 0]
    w2 = r[1, 0] - r[0, 1]
    ct = 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)
    ct = min(1.0, max(-1.0, ct))
    if ct > 1.0 - 5e-9:  # theta < 1e-4 rad: theta / (2 sin theta) = 1/2 + theta^2 / 12, theta^2 ~ 2 (1 - cos)
        f = 0.5 + (1.0 - ct) / 6.0
    else:
        th = math.acos(ct)
        f = th / (2.0 * math.sin(th))
    out[0] = w0 * f
    out[1] = w1 * f
    out[2] = w2 * f


@njit(cache=True, nogil=True)
def _mm(a, b, out):  # pragma: no cover - compiled
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@njit(cache=True, nogil=True)
def _propagate(c, w0, w1, w2, dt, earth, tmp, tmp2):  # pragma: no cover - compiled
    """c <- earth @ c @ exp([w dt x]) in place (as :func:`inertia_cli.ins.platform.propagate_torqued`)."""
    _exp(w0 * dt, w1 * dt, w2 * dt, tmp)
    _mm(c, tmp, tmp2)
    _mm(earth, tmp2, c)


@njit(cache=True, nogil=True)
def _angles(c, out, k):  # pragma: no cover - compiled
    out[k, 0] = math.asin(min(1.0, max(-1.0, c[2, 1])))
    out[k, 1] = math.atan2(-c[2, 0], c[2, 2])
    out[k, 2] = math.atan2(-c[0, 1], c[1, 1])


@njit(cache=True, nogil=True, parallel=True)
def kalman_loop(c, c_hat, x, angles, gyro_noise, accel_noise, t_a, b_a, tg_inv, b_g, phi, h, gains, g, w_ie,
                earth, tau, u_max, dt, n_steps):  # pragma: no cover - compiled
    """Run the aligner for all runs in place: c, c_hat (runs, 3, 3), x (runs, ns), angles
    (runs, n + 1, 3); noise run-major (runs, n, 3) (zeros when absent), b_a and b_g (runs, 3)."""
    runs = c.shape[0]
    ns = x.shape[1]
    s33a = np.empty((runs, 3, 3))  # per-run scratch (no allocation in the loop)
    s33b = np.empty((runs, 3, 3))
    s3 = np.empty((runs, 2, 3))
    sx = np.empty((runs, ns))
    for r in prange(runs):
        _angles(c[r], angles[r], 0)
    for r in prange(runs):
        for k in range(n_steps):
            cr = c[r]
            ch = c_hat[r]
            xr = x[r]
            tmp = s33a[r]
            tmp2 = s33b[r]
            vec = s3[r, 0]
            xn = sx[r]
            # accelerometers: T_a C^T [0, 0, g] + b_a + n_a
            f = s3[r, 1]
            for i in range(3):
                f[i] = (t_a[i, 0] * cr[2, 0] + t_a[i, 1] * cr[2, 1] + t_a[i, 2] * cr[2, 2]) * g + b_a[r, i] \
                    + accel_noise[r, k, i]
            if k == 0:  # level C_hat on the first sample
                v0 = ch[0, 0] * f[0] + ch[0, 1] * f[1] + ch[0, 2] * f[2]
                v1 = ch[1, 0] * f[0] + ch[1, 1] * f[1] + ch[1, 2] * f[2]
                v2 = ch[2, 0] * f[0] + ch[2, 1] * f[1] + ch[2, 2] * f[2]
                nv = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
                v0, v1, v2 = v0 / nv, v1 / nv, v2 / nv
                s = math.sqrt(v1 * v1 + v0 * v0)
                if s > 0:
                    ang = math.atan2(s, v2)
                    _exp(v1 / s * ang, -v0 / s * ang, 0.0, tmp)
                    _mm(tmp, ch, tmp2)
                    ch[:, :] = tmp2
            z0 = (ch[0, 0] * f[0] + ch[0, 1] * f[1] + ch[0, 2] * f[2]) / g
            z1 = (ch[1, 0] * f[0] + ch[1, 1] * f[1] + ch[1, 2] * f[2]) / g
            for row in range(2):
                nu = z0 if row == 0 else z1
                for j in range(ns):
                    nu -= h[row, j] * xr[j]
                for j in range(ns):
                    xr[j] += nu * gains[k, row, j]
            # reset
            _exp(xr[0], xr[1], xr[2], tmp)
            _mm(tmp, ch, tmp2)
            ch[:, :] = tmp2
            xr[0] = 0.0
            xr[1] = 0.0
            xr[2] = 0.0
            # torquing onto the estimate
            _log(ch, vec)
            u0, u1, u2 = -vec[0] / tau, -vec[1] / tau, -vec[2] / tau
            un = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
            if un > u_max:
                sc = u_max / un
                u0, u1, u2 = u0 * sc, u1 * sc, u2 * sc
            wc0 = ch[0, 0] * w_ie[0] + ch[1, 0] * w_ie[1] + ch[2, 0] * w_ie[2] + u0
            wc1 = ch[0, 1] * w_ie[0] + ch[1, 1] * w_ie[1] + ch[2, 1] * w_ie[2] + u1
            wc2 = ch[0, 2] * w_ie[0] + ch[1, 2] * w_ie[1] + ch[2, 2] * w_ie[2] + u2
            d0 = wc0 - b_g[r, 0] - gyro_noise[r, k, 0]
            d1 = wc1 - b_g[r, 1] - gyro_noise[r, k, 1]
            d2 = wc2 - b_g[r, 2] - gyro_noise[r, k, 2]
            wi0 = tg_inv[0, 0] * d0 + tg_inv[0, 1] * d1 + tg_inv[0, 2] * d2
            wi1 = tg_inv[1, 0] * d0 + tg_inv[1, 1] * d1 + tg_inv[1, 2] * d2
            wi2 = tg_inv[2, 0] * d0 + tg_inv[2, 1] * d1 + tg_inv[2, 2] * d2
            _propagate(cr, wi0, wi1, wi2, dt, earth, tmp, tmp2)
            _propagate(ch, wc0, wc1, wc2, dt, earth, tmp, tmp2)
            # prediction
            for i in range(ns):
                acc = 0.0
                for j in range(ns):
                    acc += phi[i, j] * xr[j]
                xn[i] = acc
            for i in range(ns):
                xr[i] = xn[i]
            _angles(cr, angles[r], k + 1)
