"""Linear (small-angle) error model of the stationary platform with the two-stage loops.

Independent test oracle for the non-linear simulator (design note 1.2-1.4). State
``x = [a_E, a_N, a_U, V_E, V_N, I_E, I_N, zeta]`` (angles in rad, V in m/s), inputs
``w = [eps_E, eps_N, eps_U, nabla_E, nabla_N]`` (platform drift rate = -gyro bias [rad/s] and
accelerometer bias [m/s^2]); the platform error obeys ``da/dt = a x omega_ie^n + eps + u``.
Propagation: analog loops (matrix exponential) or the simulator's digital controller.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from .earth import Site
from .two_stage import TwoStageParams, azimuth_gains, level_gains

__all__ = ["two_stage_matrices", "simulate_linear_two_stage", "linear_readings"]

Array = NDArray[np.float64]


def two_stage_matrices(site: Site, params: TwoStageParams, stage: int) -> tuple[Array, Array]:
    """Continuous-time ``(A, B)`` of stage 1 or 2: ``dx/dt = A x + B w``; shapes (8, 8), (8, 5)."""
    g, on, ou = site.g, site.omega_n, site.omega_u
    a = np.zeros((8, 8))
    b = np.zeros((8, 5))
    ae, an, au, ve, vn, ie, in_, z = range(8)
    a[ae, an], a[ae, au] = ou, -on
    a[an, ae] = -ou
    a[au, ae] = on
    a[ve, an] = -g
    a[vn, ae] = g
    b[ae, 0] = b[an, 1] = b[au, 2] = 1.0
    b[ve, 3] = b[vn, 4] = 1.0
    if stage == 1:
        lg = level_gains(params.sigma_level_per_s, site, params.damping)
        a[ve, ve] = a[vn, vn] = -lg.k1
        a[ae, vn], a[ae, in_] = -lg.K, -1.0
        a[an, ve], a[an, ie] = lg.K, 1.0
        a[ie, ve] = a[in_, vn] = lg.k3
    elif stage == 2:
        lg = level_gains(params.sigma_gyrocompass_per_s, site, params.damping)
        az = azimuth_gains(params.sigma_gyrocompass_per_s, site)
        a[ve, ve], a[vn, vn] = -lg.k1, -az.kz1
        a[ae, vn] = -az.Kz
        a[an, ve], a[an, ie] = lg.K, 1.0
        a[au, z] = 1.0
        a[ie, ve] = lg.k3
        a[z, vn], a[z, z] = az.kz3 / on, -az.kz4
    else:
        raise ValueError(f"stage must be 1 or 2, got {stage}")
    return a, b


def simulate_linear_two_stage(
    x0: Array, w: Array, site: Site, params: TwoStageParams, *, dt_s: float, n_steps: int,
    controller: str = "discrete",
) -> Array:
    """States (n_steps+1, 8) of the linear two-stage model, hand-over by time at ``params.handover_s``.

    ``w`` (5,) is a constant input. At the hand-over V_N, I_N and zeta are reset to 0 (as in the
    simulator).

    ``controller="continuous"``: the analog loops, exact matrix exponential of (A, B).
    ``controller="discrete"``: a digital controller at ``dt_s`` (readings from the current
    angles, forward Euler for V and I, backward Euler for zeta, command held over the step),
    with the angle dynamics ``da/dt = a x omega_ie + eps + u`` integrated exactly over each
    step - the same discretisation the non-linear simulator uses, so the two differ only by
    the non-linear terms.
    """
    out = np.empty((n_steps + 1, 8))
    x = np.array(x0, dtype=float)
    out[0] = x
    w = np.asarray(w, dtype=float)
    if controller == "continuous":
        disc = {}
        for stage in (1, 2):
            a, b = two_stage_matrices(site, params, stage)
            m = np.zeros((13, 13))
            m[:8, :8], m[:8, 8:] = a * dt_s, b * dt_s
            e = expm(m)
            disc[stage] = (e[:8, :8], e[:8, 8:])
        stage = 1
        for k in range(n_steps):
            if stage == 1 and k * dt_s >= params.handover_s:
                stage = 2
                x[4] = x[6] = x[7] = 0.0
            ad, bd = disc[stage]
            x = ad @ x + bd @ w
            out[k + 1] = x
        return out
    if controller != "discrete":
        raise ValueError(f"controller must be 'discrete' or 'continuous', got {controller!r}")
    g, on, ou = site.g, site.omega_n, site.omega_u
    a_aa = np.array([[0.0, ou, -on], [-ou, 0.0, 0.0], [on, 0.0, 0.0]])
    m = np.zeros((6, 6))
    m[:3, :3], m[:3, 3:] = a_aa * dt_s, np.eye(3) * dt_s
    e = expm(m)
    phi, gam = e[:3, :3], e[:3, 3:]
    lg1 = level_gains(params.sigma_level_per_s, site, params.damping)
    lg2 = level_gains(params.sigma_gyrocompass_per_s, site, params.damping)
    az = azimuth_gains(params.sigma_gyrocompass_per_s, site)
    eps, nab = w[:3], w[3:]
    stage2 = False
    for k in range(n_steps):
        if not stage2 and k * dt_s >= params.handover_s:
            stage2 = True
            x[4] = x[6] = x[7] = 0.0
        al = x[:3]
        f = np.array([-g * al[1], g * al[0]]) + nab
        k1x, k1y = (lg2.k1, az.kz1) if stage2 else (lg1.k1, lg1.k1)
        x[3] += (f[0] - k1x * x[3]) * dt_s
        x[4] += (f[1] - k1y * x[4]) * dt_s
        x[5] += (lg2.k3 if stage2 else lg1.k3) * x[3] * dt_s
        if stage2:
            x[6] = 0.0
            x[7] = (x[7] + x[4] * az.kz3 * dt_s / on) / (1.0 + az.kz4 * dt_s)
            u = np.array([-az.Kz * x[4], lg2.K * x[3] + x[5], x[7]])
        else:
            x[6] += lg1.k3 * x[4] * dt_s
            u = np.array([-lg1.K * x[4] - x[6], lg1.K * x[3] + x[5], 0.0])
        x[:3] = phi @ al + gam @ (eps + u)
        out[k + 1] = x
    return out


def linear_readings(alpha_rad: Array, site: Site, accel_bias_m_s2: Array, gyro_bias_rad_s: Array) -> tuple[Array, Array]:
    """Small-angle readings of a geo-held platform with error ``alpha`` (..., 3) (pitch, roll, heading).

    ``f = [-g a_N, g a_E, g] + b_a`` and ``w = [W_N a_U - W_U a_N, W_N + W_U a_E, W_U - W_N a_E] + b_g``.
    """
    a = np.asarray(alpha_rad, dtype=float)
    g, on, ou = site.g, site.omega_n, site.omega_u
    f = np.stack([-g * a[..., 1], g * a[..., 0], np.full(a.shape[:-1], g)], -1) + accel_bias_m_s2
    w = np.stack([on * a[..., 2] - ou * a[..., 1], on + ou * a[..., 0], ou - on * a[..., 0]], -1) + gyro_bias_rad_s
    return f, w
