"""Classical two-stage aligner: third-order leveling, then gyrocompassing (design note 1.3-1.5).

The platform is stabilised on its gyros and turned by torquing them
(:func:`inertia_cli.ins.platform.torqued_rate`); the truth attitude is propagated non-linearly.
The loop states are the first integrators of the horizontal accelerometers V (x = East,
y = North), the level integrators I and the azimuth state zeta. Commands in platform axes are
``w_cmd = [0, Omega_N, Omega_U] + u`` (Earth rate pre-compensated with the nominal azimuth):

* stage 1 (leveling, both axes third order):
  ``u_x = -K V_y - I_y``, ``u_y = K V_x + I_x``, ``u_z = 0``,
  ``dV/dt = f~_xy - k1 V``, ``dI/dt = k3 V``;
* hand-over: the north channel is re-initialised (V_y = I_y = zeta = 0), the east channel
  keeps its states;
* stage 2 (gyrocompass): east channel third order with the stage-2 sigma,
  ``u_x = -Kz V_y``, ``u_z = zeta``, ``dzeta/dt = (kz3 / Omega_N) V_y - kz4 zeta``.

Gains from a bandwidth sigma and damping xi (PSINS ``gcctrl`` pole placement):
``k1 = 3 sigma, 1 + k2 = sigma^2 (2 + 1/xi^2) / w_s^2, k3 = sigma^3 / (g xi^2)`` and
``kz1 = kz4 = 2 sigma, 1 + kz2 = 4 sigma^2 / w_s^2, kz3 = 4 sigma^4 / g``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..units import DEG_TO_RAD
from .earth import Site
from .platform import SensorErrors, accel_reading, propagate_torqued, torqued_rate
from .rotation import angles_from_dcm, exp_so3, rot_z

__all__ = ["TwoStageParams", "LevelGains", "AzimuthGains", "level_gains", "azimuth_gains", "run_two_stage", "TwoStageTrajectory"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TwoStageParams:
    """Parameters of the two-stage aligner (defaults: design note section 7).

    Parameters
    ----------
    sigma_level_per_s : float [1/s]
        Bandwidth sigma of the stage-1 third-order leveling loops (0.021: T_d = 299 s).
    sigma_gyrocompass_per_s : float [1/s]
        Bandwidth of the stage-2 loops (0.027: T_d = 233 s).
    damping : float [-]
        Damping ratio xi of the level loops (sqrt(2)/2).
    handover : "time" or "criterion"
        Stage hand-over at ``handover_s``, or when the low-passed accelerometer tilt indication
        ``|f~_h| / g`` (time constant ``criterion_tau_s``) has stayed below
        ``criterion_tilt_rad`` for ``criterion_hold_s``, not before ``criterion_min_s``.
    psi0_estimate : bool
        At the hand-over, estimate the heading from the stage-1 level commands, which in steady
        state supply the Earth rate in platform axes: ``psi0 = atan2(u_x, Omega_N + u_y)`` with
        ``u_x = -K V_y - I_y``, ``u_y = K V_x + I_x`` (the paper's ``psi0 = arctan(V_y / V_x)``
        step in third-order form), and turn the platform by ``-psi0`` about its vertical. Valid
        only after the leveling transient has died (>= 300 s with the defaults).
    """

    sigma_level_per_s: float = 0.021
    sigma_gyrocompass_per_s: float = 0.027
    damping: float = math.sqrt(0.5)
    handover: Literal["time", "criterion"] = "time"
    handover_s: float = 250.0
    criterion_tilt_rad: float = 0.02 * DEG_TO_RAD
    criterion_tau_s: float = 10.0
    criterion_hold_s: float = 20.0
    criterion_min_s: float = 60.0
    psi0_estimate: bool = False

    def __post_init__(self) -> None:
        if not (self.sigma_level_per_s > 0 and self.sigma_gyrocompass_per_s > 0):
            raise ValueError("two-stage sigmas must be > 0")
        if not 0 < self.damping < 1:
            raise ValueError(f"damping must be in (0, 1), got {self.damping}")
        if self.handover not in ("time", "criterion"):
            raise ValueError(f"handover must be 'time' or 'criterion', got {self.handover!r}")
        if self.handover_s < 0:
            raise ValueError(f"handover_s must be >= 0, got {self.handover_s}")


@dataclass(frozen=True)
class LevelGains:
    """Third-order level-loop gains: k1 [1/s], K = (1 + k2)/R [1/(m s)... rad/s per m/s], k3 [1/(m s)]."""

    k1: float
    one_plus_k2: float
    k3: float
    radius_m: float

    @property
    def K(self) -> float:  # noqa: N802 - the textbook name
        return self.one_plus_k2 / self.radius_m


@dataclass(frozen=True)
class AzimuthGains:
    """Gyrocompass (north/azimuth) loop gains kz1 [1/s], 1 + kz2 [-], kz3 [1/(m s^2)... ], kz4 [1/s]."""

    kz1: float
    one_plus_kz2: float
    kz3: float
    kz4: float
    radius_m: float

    @property
    def Kz(self) -> float:  # noqa: N802
        return self.one_plus_kz2 / self.radius_m


def level_gains(sigma_per_s: float, site: Site, damping: float = math.sqrt(0.5)) -> LevelGains:
    """Third-order level loop with poles at -sigma and -sigma (1 +/- j sqrt(1/xi^2 - 1)).

    Characteristic polynomial ``s^3 + k1 s^2 + w_s^2 (1 + k2) s + g k3`` (design note 1.3).
    """
    ws2 = site.g / site.radius_m
    return LevelGains(
        k1=3.0 * sigma_per_s,
        one_plus_k2=sigma_per_s**2 * (2.0 + 1.0 / damping**2) / ws2,
        k3=sigma_per_s**3 / (site.g * damping**2),
        radius_m=site.radius_m,
    )


def azimuth_gains(sigma_per_s: float, site: Site) -> AzimuthGains:
    """Gyrocompass gains giving the double pair ``(s^2 + 2 sigma s + 2 sigma^2)^2`` (design note 1.4)."""
    ws2 = site.g / site.radius_m
    return AzimuthGains(
        kz1=2.0 * sigma_per_s,
        one_plus_kz2=4.0 * sigma_per_s**2 / ws2,
        kz3=4.0 * sigma_per_s**4 / site.g,
        kz4=2.0 * sigma_per_s,
        radius_m=site.radius_m,
    )


@dataclass(frozen=True)
class TwoStageTrajectory:
    """Truth error history of the two-stage aligner.

    Attributes
    ----------
    time_s : (n+1,) [s]
    angles_rad : (runs, n+1, 3) [rad]  (pitch, roll, heading)
    handover_s : (runs,) [s]  start of gyrocompassing (``inf`` if it never started)
    psi0_rad : (runs,) [rad]  heading estimate used at the hand-over (NaN when not used)
    """

    time_s: Array
    angles_rad: Array
    handover_s: Array
    psi0_rad: Array


def run_two_stage(
    c0: Array,
    site: Site,
    errors: SensorErrors,
    params: TwoStageParams,
    *,
    dt_s: float,
    n_steps: int,
    gyro_noise_rad_s: Array | None = None,
    accel_noise_m_s2: Array | None = None,
    groups: NDArray[np.intp] | None = None,
) -> TwoStageTrajectory:
    """Simulate the two-stage aligner for all runs at once.

    Parameters
    ----------
    c0 : (runs, 3, 3)
        Initial platform attitude C_p^n.
    dt_s : float [s]
        Step of the truth and of the controller (forward Euler for the loop states).
    n_steps : int
    gyro_noise_rad_s, accel_noise_m_s2 : (>= n_steps, runs, 3) or None
        Additive sensor noise per sample, time-major (the same arrays drive the optimization
        aligner: common random numbers).
    groups : (runs,) int or None
        Runs that are separate simulations walked together (``simulate_alignment``'s run sets):
        run r belongs to group ``groups[r]`` (0, 1, ...). While some runs are in stage 2 and
        others not, a group whose runs are all in stage 2 keeps the scalar-gain update of a walk
        of that group alone, so every group's numbers are those of its own walk, bit for bit.
        ``None``: one group.
    """
    c = np.array(c0, dtype=float, copy=True)
    runs = c.shape[0]
    g = site.g
    om_n, om_u = site.omega_n, site.omega_u
    lg1 = level_gains(params.sigma_level_per_s, site, params.damping)
    lg2 = level_gains(params.sigma_gyrocompass_per_s, site, params.damping)
    az = azimuth_gains(params.sigma_gyrocompass_per_s, site)
    earth_step = exp_so3(-site.omega_ie_n * dt_s)
    tg_inv = np.linalg.inv(errors.gyro_matrix)
    bias_g = errors.gyro_bias_rad_s
    w_nom = np.array([0.0, om_n, om_u])

    v = np.zeros((runs, 2))
    integ = np.zeros((runs, 2))
    zeta = np.zeros(runs)
    stage2 = np.zeros(runs, dtype=bool)
    handover = np.full(runs, np.inf)
    psi0 = np.full(runs, np.nan)
    lp_tilt: Array | None = None
    below_s = np.zeros(runs)

    out = np.empty((runs, n_steps + 1, 3))
    out[:, 0] = angles_from_dcm(c)
    time_s = np.arange(n_steps + 1) * dt_s
    for k in range(n_steps):
        t = k * dt_s
        na = None if accel_noise_m_s2 is None else accel_noise_m_s2[k]
        ng = None if gyro_noise_rad_s is None else gyro_noise_rad_s[k]
        f = accel_reading(c, site, errors, na)
        # ---- stage hand-over ----------------------------------------------------------
        if params.handover == "time":
            start = (~stage2) & (t >= params.handover_s)
        else:
            tilt = np.hypot(f[:, 0], f[:, 1]) / g
            lp_tilt = tilt if lp_tilt is None else lp_tilt + (tilt - lp_tilt) * (dt_s / params.criterion_tau_s)
            below_s = np.where(lp_tilt < params.criterion_tilt_rad, below_s + dt_s, 0.0)
            start = (~stage2) & (below_s >= params.criterion_hold_s) & (t >= params.criterion_min_s)
        if start.any():
            handover[start] = t
            if params.psi0_estimate:
                ux = -lg1.K * v[start, 1] - integ[start, 1]
                uy = lg1.K * v[start, 0] + integ[start, 0]
                est = np.arctan2(ux, om_n + uy)
                psi0[start] = est
                c[start] = c[start] @ rot_z(-est)
            # the north channel is re-initialised as the gyrocompass loop (V_y = I_y = zeta = 0);
            # carrying the leveling transient's V_y over would kick the azimuth integrator
            v[start, 1] = 0.0
            integ[start, 1] = 0.0
            zeta[start] = 0.0
            stage2 |= start
        # ---- loop states (forward Euler) ------------------------------------------------
        u = np.empty((runs, 3))
        n2 = int(np.count_nonzero(stage2))
        if n2 in (0, runs):  # every run in the same stage: scalar gains (the common case)
            if n2:
                v[:, 0] += (f[:, 0] - lg2.k1 * v[:, 0]) * dt_s
                v[:, 1] += (f[:, 1] - az.kz1 * v[:, 1]) * dt_s
                integ[:, 0] += lg2.k3 * v[:, 0] * dt_s
                zeta = (zeta + v[:, 1] * (az.kz3 * dt_s / om_n)) / (1.0 + az.kz4 * dt_s)
                u[:, 0] = -az.Kz * v[:, 1]
                u[:, 1] = lg2.K * v[:, 0] + integ[:, 0]
                u[:, 2] = zeta
            else:
                v += (f[:, :2] - lg1.k1 * v) * dt_s
                integ += lg1.k3 * v * dt_s
                u[:, 0] = -lg1.K * v[:, 1] - integ[:, 1]
                u[:, 1] = lg1.K * v[:, 0] + integ[:, 0]
                u[:, 2] = 0.0
        else:
            k1x = np.where(stage2, lg2.k1, lg1.k1)
            k1y = np.where(stage2, az.kz1, lg1.k1)
            v[:, 0] += (f[:, 0] - k1x * v[:, 0]) * dt_s
            v[:, 1] += (f[:, 1] - k1y * v[:, 1]) * dt_s
            integ[:, 0] += np.where(stage2, lg2.k3, lg1.k3) * v[:, 0] * dt_s
            integ[:, 1] = np.where(stage2, 0.0, integ[:, 1] + lg1.k3 * v[:, 1] * dt_s)
            z_mixed = (zeta + v[:, 1] * az.kz3 * dt_s / om_n) / (1.0 + az.kz4 * dt_s)
            if groups is not None:  # a group all in stage 2 keeps its walk's scalar-gain rounding
                n_g = np.bincount(groups)
                in2 = np.bincount(groups, weights=stage2, minlength=n_g.size)
                uniform = (in2 == n_g)[groups]
                if uniform.any():
                    z_mixed = np.where(uniform, (zeta + v[:, 1] * (az.kz3 * dt_s / om_n)) / (1.0 + az.kz4 * dt_s),
                                       z_mixed)
            zeta = np.where(stage2, z_mixed, 0.0)
            u[:, 0] = np.where(stage2, -az.Kz * v[:, 1], -lg1.K * v[:, 1] - integ[:, 1])
            u[:, 1] = np.where(stage2, lg2.K, lg1.K) * v[:, 0] + integ[:, 0]
            u[:, 2] = zeta
        w_ip = torqued_rate(w_nom + u, tg_inv, bias_g, ng)
        c = propagate_torqued(c, w_ip, earth_step, dt_s)
        out[:, k + 1] = angles_from_dcm(c)
    return TwoStageTrajectory(time_s=time_s, angles_rad=out, handover_s=handover, psi0_rad=psi0)
