"""Optimization-based aligner (design note section 3): averaging cycles and gimbal steps.

One physical cycle: hold the platform fixed to the base (geo-held, gimbal servo) for
``settle_s``, average the six readings over ``avg_level_s`` (LEVEL phase) or ``avg_heading_s``
(HEADING phase), then compute a rotation step about the platform axes by minimising a
normalised objective on *predicted* readings and execute it with the gimbal motors
(:class:`inertia_cli.ins.platform.GimbalActuator`). The gyros are rate-sensing (FOG) and read
the Earth-rate projection while the platform is held.

Objective (dimensionless, both terms ~ angle^2)::

    J(d) = (f_x^2 + f_y^2) / |f|^2  +  heading * mu * (w_E^l / Omega_N)^2
    f = R(d)^T f_mean,  w = R(d)^T w_mean,   w_E^l = cos(gamma) w_x + sin(gamma) w_z,
    gamma = atan2(-f_x, f_z)  (east gyro in the frame levelled by the predicted f)

Gradient by central differences (h = 1e-6 rad) on the predicted J. The Hessian of J is
block-diagonal near the optimum: the tilt block (platform x, y) comes from the accelerometers
through J_L (2 I), the heading block (z) from the east gyro through J_H (2 mu); the level
compensation makes w_E^l invariant to roll, so the cross terms are products of residual
errors. The direction and the line search therefore work block by block (:data:`BLOCKS`):
direction by steepest descent (``sd``), conjugate gradient (``fr`` Fletcher-Reeves, ``pr``
Polak-Ribiere+, ``hs`` Hestenes-Stiefel; beta per block; restart every ``cg_restart`` cycles
and at the phase switch) or quasi-Newton (``dfp``, ``bfgs``; block-diagonal inverse Hessian,
H0 = I, each block updated with its own secant pair, update skipped when
y.s <= 1e-12 |s||y|); every block direction that is not a sufficient descent direction (CG:
-d.g < 0.1 |g|^2, QN: d.g >= 0) is replaced by -g; virtual golden-section line search over
+/- ``line_search_rad`` along the tilt direction, then along the heading direction from the
tilted point (costs no platform time; no heading search in the LEVEL phase, where J does not
depend on heading); step clipped to the trust radius. LEVEL -> HEADING when the predicted
residual tilt is below ``tilt_gate_rad``. Stop rule (paper eq. 7): in the HEADING phase every channel of the step
(the angle change between neighbouring cycles) is below its ``step_tol_rad``, or t >= t_max.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..units import DEG_TO_RAD
from .earth import Site
from .platform import GimbalActuator, SensorErrors, accel_reading, gyro_reading_geo_held
from .rotation import angles_from_dcm, exp_so3

__all__ = ["OPTIMIZERS", "PRIORITY_PRESETS", "OptimizationParams", "OptimizationTrajectory", "run_optimization", "objective",
           "max_cycles"]

Array = NDArray[np.float64]
Optimizer = Literal["sd", "fr", "pr", "hs", "dfp", "bfgs"]
OPTIMIZERS: tuple[str, ...] = ("sd", "fr", "pr", "hs", "dfp", "bfgs")

#: Documented parameter sets of ``priority`` (settle, averaging level/heading [s], trust radius [rad]).
PRIORITY_PRESETS: dict[str, dict[str, float]] = {
    "speed": {"settle_s": 1.0, "avg_level_s": 10.0, "avg_heading_s": 20.0, "trust_radius_rad": 2.0 * DEG_TO_RAD},
    "balance": {"settle_s": 1.0, "avg_level_s": 15.0, "avg_heading_s": 30.0, "trust_radius_rad": 2.0 * DEG_TO_RAD},
    "accuracy": {"settle_s": 1.0, "avg_level_s": 30.0, "avg_heading_s": 60.0, "trust_radius_rad": 2.0 * DEG_TO_RAD},
}


@dataclass(frozen=True)
class OptimizationParams:
    """Parameters of the optimization aligner; ``None`` fields come from ``priority``.

    Parameters
    ----------
    optimizer : "sd" | "fr" | "pr" | "hs" | "dfp" | "bfgs"
    priority : "speed" | "accuracy" | "balance"
        Selects :data:`PRIORITY_PRESETS` for the fields left ``None``.
    settle_s, avg_level_s, avg_heading_s : float [s]
        Hold before averaging (motor settling), averaging windows of the two phases.
    trust_radius_rad : float [rad]
        Maximum step per cycle.
    tilt_gate_rad : float [rad]
        Predicted residual tilt below which the HEADING phase starts (0.1 deg).
    step_tol_rad : (3,) [rad]
        Per-channel (pitch, roll, heading) stop tolerances on the step (0.3 arcmin = tube / 10).
    line_search_rad : float [rad]
        Half-width of the virtual line search (10 deg).
    heading_weight : float [-]
        mu, weight of the heading term.
    cg_restart : int
        Conjugate-gradient restart period [cycles].
    keep_cycling : bool
        After the stop rule fires, keep cycling (monitoring the steady state) instead of
        freezing the platform.
    actuator : GimbalActuator
    """

    optimizer: Optimizer = "bfgs"
    priority: Literal["speed", "accuracy", "balance"] = "balance"
    settle_s: float | None = None
    avg_level_s: float | None = None
    avg_heading_s: float | None = None
    trust_radius_rad: float | None = None
    tilt_gate_rad: float = 0.1 * DEG_TO_RAD
    step_tol_rad: tuple[float, float, float] = (0.005 * DEG_TO_RAD,) * 3
    line_search_rad: float = 10.0 * DEG_TO_RAD
    heading_weight: float = 1.0
    cg_restart: int = 3
    keep_cycling: bool = True
    actuator: GimbalActuator = field(default_factory=GimbalActuator)

    def __post_init__(self) -> None:
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {'|'.join(OPTIMIZERS)}, got {self.optimizer!r}")
        if self.priority not in PRIORITY_PRESETS:
            raise ValueError(f"priority must be one of {'|'.join(PRIORITY_PRESETS)}, got {self.priority!r}")

    def resolved(self) -> "OptimizationParams":
        """A copy with every ``None`` field filled from the priority preset."""
        preset = PRIORITY_PRESETS[self.priority]
        kw = {k: v for k, v in preset.items() if getattr(self, k) is None}
        out = replace(self, **kw)
        for name in ("settle_s", "avg_level_s", "avg_heading_s", "trust_radius_rad"):
            value = getattr(out, name)
            if not (value is not None and value >= 0 and math.isfinite(value)):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if out.avg_level_s <= 0 or out.avg_heading_s <= 0:  # type: ignore[operator]
            raise ValueError("averaging windows must be > 0 s")
        return out


@dataclass(frozen=True)
class OptimizationTrajectory:
    """Truth error history of the optimization aligner.

    Attributes
    ----------
    time_s : (n+1,) [s]
    angles_rad : (runs, n+1, 3) [rad]  (pitch, roll, heading)
    declared_s : (runs,) [s]  time the stop rule fired (NaN: never)
    heading_phase_s : (runs,) [s]  start of the HEADING phase (NaN: never)
    cycles : (runs,) number of executed cycles
    """

    time_s: Array
    angles_rad: Array
    declared_s: Array
    heading_phase_s: Array
    cycles: NDArray[np.int64]


def _rotate_t(rot: Array, v: Array) -> Array:
    """``R^T v`` for stacks: rot (..., 3, 3), v (..., 3)."""
    return np.einsum("...ji,...j->...i", rot, v)


def objective(f: Array, w: Array, heading: Array, omega_n: float, mu: float = 1.0) -> Array:
    """Normalised objective J of predicted readings ``f`` [m/s^2], ``w`` [rad/s] (..., 3) -> (...)."""
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    jl = (fx * fx + fy * fy) / (fx * fx + fy * fy + fz * fz)
    gam = np.arctan2(-fx, fz)
    we = np.cos(gam) * w[..., 0] + np.sin(gam) * w[..., 2]
    return jl + np.where(heading, mu * (we / omega_n) ** 2, 0.0)


def _j_at(f: Array, w: Array, heading: Array, omega_n: float, mu: float, rotvec: Array) -> Array:
    rot = exp_so3(rotvec)
    return objective(_rotate_t(rot, f), _rotate_t(rot, w), heading, omega_n, mu)


def _gradient(f: Array, w: Array, heading: Array, omega_n: float, mu: float, h: float = 1e-6) -> Array:
    grad = np.empty(f.shape)
    for i in range(3):
        e = np.zeros(f.shape)
        e[:, i] = h
        grad[:, i] = (_j_at(f, w, heading, omega_n, mu, e) - _j_at(f, w, heading, omega_n, mu, -e)) / (2 * h)
    return grad


def _line_search(f: Array, w: Array, heading: Array, omega_n: float, mu: float, dhat: Array, half: float,
                 origin: Array | None = None) -> Array:
    """Golden-section minimum of J(origin + alpha dhat) over alpha in [-half, half]; (runs,) [rad]."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    x0 = np.zeros(f.shape) if origin is None else origin
    lo = np.full(f.shape[0], -half)
    hi = np.full(f.shape[0], half)
    x1 = hi - ratio * (hi - lo)
    x2 = lo + ratio * (hi - lo)
    j1 = _j_at(f, w, heading, omega_n, mu, x0 + x1[:, None] * dhat)
    j2 = _j_at(f, w, heading, omega_n, mu, x0 + x2[:, None] * dhat)
    for _ in range(48):  # interval 20 deg * 0.618^48 ~ 3e-11 rad
        left = j1 < j2  # the minimum lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        xn = np.where(left, hi - ratio * (hi - lo), lo + ratio * (hi - lo))
        jn = _j_at(f, w, heading, omega_n, mu, x0 + xn[:, None] * dhat)
        x1, j1, x2, j2 = (
            np.where(left, xn, x2), np.where(left, jn, j2), np.where(left, x1, xn), np.where(left, j1, jn)
        )
    return 0.5 * (lo + hi)


#: Blocks of the step (platform axes): tilt (x, y) is set by the accelerometers through J_L,
#: heading (z) by the east gyro through J_H. The Hessian of J is block-diagonal near the optimum
#: (2 I for the tilt, 2 mu (w_N / Omega_N)^2 for the heading; the cross terms are products of
#: the residual errors), so every direction method works block by block.
BLOCKS: tuple[tuple[int, ...], ...] = ((0, 1), (2,))


def _block_direction(method: str, g: Array, g_prev: Array, d_prev: Array, s_prev: Array, hmat: Array,
                     fresh: Array) -> tuple[Array, Array]:
    """Direction (runs, k) and inverse-Hessian block (runs, k, k) of one block (see :func:`_direction`)."""
    if method == "sd":
        return -g, hmat
    if method in ("fr", "pr", "hs"):
        y = g - g_prev
        gg_prev = np.einsum("ri,ri->r", g_prev, g_prev)
        if method == "fr":
            num, den = np.einsum("ri,ri->r", g, g), gg_prev
        elif method == "pr":
            num, den = np.einsum("ri,ri->r", g, y), gg_prev
        else:
            num, den = np.einsum("ri,ri->r", g, y), np.einsum("ri,ri->r", d_prev, y)
        beta = np.where(np.abs(den) > 0, num / np.where(np.abs(den) > 0, den, 1.0), 0.0)
        if method == "pr":
            beta = np.maximum(beta, 0.0)
        beta = np.where(fresh, 0.0, beta)
        d = -g + beta[:, None] * d_prev
        # sufficient-descent safeguard (-d.g >= 0.1 |g|^2, equality with an exact line search):
        # a clipped (trust-radius) step leaves g parallel to g_prev, where HS gives d = 0
        bad = -np.einsum("ri,ri->r", d, g) < 0.1 * np.einsum("ri,ri->r", g, g)
        return np.where(bad[:, None], -g, d), hmat
    # quasi-Newton
    k = g.shape[1]
    eye = np.broadcast_to(np.eye(k), hmat.shape)
    hmat = np.where(fresh[:, None, None], eye, hmat)
    y = g - g_prev
    s = s_prev
    ys = np.einsum("ri,ri->r", y, s)
    ok = ~fresh & (ys > 1e-12 * np.linalg.norm(s, axis=1) * np.linalg.norm(y, axis=1))
    if ok.any():
        hs, ys_, ss, yy = hmat[ok], ys[ok], s[ok], y[ok]
        if method == "bfgs":
            rho = 1.0 / ys_
            a = np.eye(k) - rho[:, None, None] * np.einsum("ri,rj->rij", ss, yy)
            new = a @ hs @ np.swapaxes(a, 1, 2) + rho[:, None, None] * np.einsum("ri,rj->rij", ss, ss)
        else:  # dfp
            hy = np.einsum("rij,rj->ri", hs, yy)
            yhy = np.einsum("ri,ri->r", yy, hy)
            new = hs + np.einsum("ri,rj->rij", ss, ss) / ys_[:, None, None] - np.einsum("ri,rj->rij", hy, hy) / yhy[:, None, None]
        hmat = hmat.copy()
        hmat[ok] = new
    d = -np.einsum("rij,rj->ri", hmat, g)
    bad = np.einsum("ri,ri->r", d, g) >= 0
    hmat = np.where(bad[:, None, None], eye, hmat)
    return np.where(bad[:, None], -g, d), hmat


def _direction(method: str, g: Array, g_prev: Array, d_prev: Array, s_prev: Array, hmat: Array,
               has_prev: Array, restart: Array) -> tuple[Array, Array]:
    """New search direction (runs, 3) and updated inverse-Hessian estimate (runs, 3, 3).

    Every method runs separately on each of :data:`BLOCKS`: its own CG beta, its own secant
    pair (s, y) restricted to the block, and an inverse-Hessian estimate that stays
    block-diagonal. A full 3x3 quasi-Newton update with the gyro-noise-dominated heading part
    of y_k learns tilt-heading cross terms, which then turn each cycle's noisy heading gradient
    into a tilt step (tilt std 0.036 deg instead of the 0.0008-deg actuator floor with white
    gyro noise, found in testing); CG's beta mixes the blocks the same way.
    """
    fresh = ~has_prev | restart
    d = np.empty_like(g)
    hnew = np.zeros_like(hmat)
    for blk in BLOCKS:
        ix = np.asarray(blk)
        sub = np.ix_(np.arange(g.shape[0]), ix, ix)
        d[:, ix], hnew[sub] = _block_direction(method, g[:, ix], g_prev[:, ix], d_prev[:, ix], s_prev[:, ix],
                                               hmat[sub], fresh)
    return d, hnew


def _ffill_time(hist: Array) -> Array:
    """Forward-fill NaN samples along axis 1 (time) of (runs, n, 3)."""
    valid = ~np.isnan(hist[:, :, 0])
    idx = np.where(valid, np.arange(hist.shape[1])[None, :], 0)
    np.maximum.accumulate(idx, axis=1, out=idx)
    return np.take_along_axis(hist, idx[:, :, None], axis=1)


def run_optimization(
    c0: Array,
    site: Site,
    errors: SensorErrors,
    params: OptimizationParams,
    *,
    dt_s: float,
    n_steps: int,
    gyro_noise_rad_s: Array | None = None,
    accel_noise_m_s2: Array | None = None,
    actuator_unit_errors: Array | None = None,
) -> OptimizationTrajectory:
    """Simulate the optimization aligner for all runs at once (runs advance asynchronously).

    Parameters
    ----------
    c0 : (runs, 3, 3)
        Initial attitude C_p^n.
    dt_s : float [s]
        Sample interval of the readings (and of the recorded truth history).
    n_steps : int
    gyro_noise_rad_s, accel_noise_m_s2 : (>= n_steps, runs, 3) or None, time-major
        The same noise arrays as the two-stage aligner gets (common random numbers).
    actuator_unit_errors : (runs, max_cycles, 3) or None
        Standard-normal draws for the execution error of each cycle's step; ``None`` executes
        steps without random error. At least :func:`max_cycles` cycles are needed.
    """
    p = params.resolved()
    act = p.actuator
    c = np.array(c0, dtype=float, copy=True)
    runs = c.shape[0]
    omega_n, mu = site.omega_n, p.heading_weight
    n_settle = int(round(p.settle_s / dt_s))  # type: ignore[operator]
    n_lev = max(1, int(round(p.avg_level_s / dt_s)))  # type: ignore[operator]
    n_head = max(1, int(round(p.avg_heading_s / dt_s)))  # type: ignore[operator]
    tol = np.asarray(p.step_tol_rad, dtype=float)

    def cumulative(noise: Array | None) -> Array | None:
        if noise is None:
            return None
        cs = np.zeros((n_steps + 1, runs, 3))
        np.cumsum(noise[:n_steps], axis=0, dtype=float, out=cs[1:])
        return cs

    cs_a, cs_g = cumulative(accel_noise_m_s2), cumulative(gyro_noise_rad_s)

    pos = np.zeros(runs, dtype=np.int64)
    heading = np.zeros(runs, dtype=bool)
    active = np.ones(runs, dtype=bool)
    declared = np.full(runs, np.nan)
    heading_start = np.full(runs, np.nan)
    cycles = np.zeros(runs, dtype=np.int64)
    g_prev = np.zeros((runs, 3))
    d_prev = np.zeros((runs, 3))
    s_prev = np.zeros((runs, 3))
    hmat = np.broadcast_to(np.eye(3), (runs, 3, 3)).copy()
    has_prev = np.zeros(runs, dtype=bool)
    since_restart = np.zeros(runs, dtype=np.int64)

    hist = np.full((runs, n_steps + 1, 3), np.nan)
    hist[:, 0] = angles_from_dcm(c)
    while active.any():
        idx = np.nonzero(active)[0]
        n_avg = np.where(heading[idx], n_head, n_lev)
        a0 = pos[idx] + n_settle
        a1 = a0 + n_avg
        fits = a1 <= n_steps
        active[idx[~fits]] = False
        idx, a0, a1, n_avg = idx[fits], a0[fits], a1[fits], n_avg[fits]
        if idx.size == 0:
            break
        ci = c[idx]
        fbar = accel_reading(ci, site, errors)
        wbar = gyro_reading_geo_held(ci, site, errors)
        if cs_a is not None:
            fbar = fbar + (cs_a[a1, idx] - cs_a[a0, idx]) / n_avg[:, None]
        if cs_g is not None:
            wbar = wbar + (cs_g[a1, idx] - cs_g[a0, idx]) / n_avg[:, None]
        hd = heading[idx]
        grad = _gradient(fbar, wbar, hd, omega_n, mu)
        restart = np.zeros(idx.size, dtype=bool)
        if p.optimizer in ("fr", "pr", "hs"):
            restart = since_restart[idx] % max(1, p.cg_restart) == 0
        d, hnew = _direction(p.optimizer, grad, g_prev[idx], d_prev[idx], s_prev[idx], hmat[idx], has_prev[idx], restart)
        hmat[idx] = hnew
        d[:, 2] = np.where(hd, d[:, 2], 0.0)  # J_L does not depend on heading: nothing to search
        # virtual line search block by block (tilt, then heading from the tilted point): one
        # search along the joint direction sets a single step length from the heading term,
        # which dominates J in steady state, and so scales the tilt correction by the ratio of
        # the two blocks' curvature estimates - heading noise would leak into the tilt again
        step = np.zeros_like(d)
        for blk in BLOCKS:
            db = np.zeros_like(d)
            db[:, blk] = d[:, blk]
            dn = np.linalg.norm(db, axis=1)
            moving = dn > 0
            dhat = db / np.where(moving, dn, 1.0)[:, None]
            alpha = _line_search(fbar, wbar, hd, omega_n, mu, dhat, p.line_search_rad, origin=step)
            step = step + np.where(moving[:, None], alpha[:, None] * dhat, 0.0)
        sn = np.linalg.norm(step, axis=1)
        step = step * np.minimum(1.0, p.trust_radius_rad / np.where(sn > 0, sn, 1.0))[:, None]  # type: ignore[operator]
        # phase switch on the predicted residual tilt after the step
        rot = exp_so3(step)
        f_pred = _rotate_t(rot, fbar)
        tilt_pred = np.sqrt((f_pred[:, 0] ** 2 + f_pred[:, 1] ** 2) / np.einsum("ri,ri->r", f_pred, f_pred))
        switch = ~hd & (tilt_pred < p.tilt_gate_rad)
        # stop rule: angle change between neighbouring cycles below the per-channel tolerances
        stop = hd & np.all(np.abs(step) < tol, axis=1) & np.isnan(declared[idx])
        # execute with the gimbal motors
        ue = None if actuator_unit_errors is None else actuator_unit_errors[idx, cycles[idx]]
        exe = act.execute(step, ue)
        dur = act.duration_s(exe)
        n_move = np.ceil(dur / dt_s - 1e-9).astype(np.int64)
        m_max = int(n_move.max()) if n_move.size else 0
        if m_max > 0:
            j = np.arange(1, m_max + 1)
            frac = act.profile(exe, np.minimum(j[None, :] * dt_s, dur[:, None]))
            path = ci[:, None] @ exp_so3(frac[:, :, None] * exe[:, None, :])
            ang = angles_from_dcm(path)
            sample = a1[:, None] + j[None, :]
            ok = (j[None, :] <= n_move[:, None]) & (sample <= n_steps)
            rr = np.broadcast_to(idx[:, None], sample.shape)
            hist[rr[ok], sample[ok]] = ang[ok]
        c[idx] = ci @ exp_so3(exe)
        pos[idx] = a1 + n_move
        cycles[idx] += 1
        end_s = pos[idx] * dt_s
        declared[idx[stop]] = end_s[stop]
        heading_start[idx[switch]] = end_s[switch]
        # memory for the next direction, transported into the new platform axes
        rt = exp_so3(exe)
        g_prev[idx] = _rotate_t(rt, grad)
        d_prev[idx] = _rotate_t(rt, d)
        s_prev[idx] = exe
        hmat[idx] = np.swapaxes(rt, 1, 2) @ hmat[idx] @ rt
        has_prev[idx] = ~switch
        since_restart[idx] = np.where(switch, 0, since_restart[idx] + 1)
        heading[idx] |= switch
        if not p.keep_cycling:
            active[idx[stop]] = False
        active[idx[pos[idx] >= n_steps]] = False
    hist = _ffill_time(hist)
    return OptimizationTrajectory(
        time_s=np.arange(n_steps + 1) * dt_s, angles_rad=hist, declared_s=declared,
        heading_phase_s=heading_start, cycles=cycles,
    )


def max_cycles(params: OptimizationParams, t_max_s: float) -> int:
    """Upper bound on the number of cycles within ``t_max_s`` (for pre-drawn actuator errors)."""
    p = params.resolved()
    per = p.settle_s + min(p.avg_level_s, p.avg_heading_s)  # type: ignore[operator,type-var]
    return int(t_max_s / max(per, 1e-9)) + 2
