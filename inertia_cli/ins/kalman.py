"""Optimal (Kalman) aligner on the torqued platform (research note section 4; ``docs/alignment.md``).

The platform is stabilised on its gyros and torqued, exactly as for the two-stage aligner
(:func:`inertia_cli.ins.platform.torqued_rate`, same sensor model). The computer keeps a
reference attitude ``C_hat`` (its model of C_p^n) and propagates it with exactly the rates it
commands, ``C_hat <- exp(-[w_ie dt x]) C_hat exp([w_cmd dt x])``; the truth obeys the same law
with the gyro errors added. The left error ``C C_hat^T = exp([delta x])`` then follows the
linear model of :mod:`inertia_cli.ins.error_model` however hard the platform is torqued.

One step (every accelerometer sample):

1. measurement ``z = (C_hat f~)_(E,N) / g``; at the first sample ``C_hat`` is first levelled
   analytically on it (the rotation taking the measured gravity direction to the vertical):
   exact at any tilt, it carries the 4-degree start without linearisation error and leaves
   the filter with the information of its first (linear) update;
2. Kalman update with the gains of :func:`inertia_cli.ins.bound.covariance_recursion` (the
   covariance does not depend on the data, so one recursion serves every run: the bound);
3. reset: ``C_hat <- exp([delta_hat x]) C_hat``, ``delta_hat <- 0`` (the sensor-error states
   are physical and are kept);
4. torquing: ``w_cmd = C_hat^T w_ie + u``, ``u = -log(C_hat) / max(tau_c, dt)`` limited to
   ``rate_max``: the platform is turned onto the estimate (the tube test measures the platform);
   the command enters ``C_hat`` too, so the estimation error is unchanged (certainty
   equivalence);
5. prediction of the state with the model's transition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..units import DEG_TO_RAD
from .bound import CovarianceRun
from .earth import Site
from .error_model import LinearErrorModel
from .platform import SensorErrors, accel_reading, propagate_torqued, torqued_rate
from .rotation import angles_from_dcm, exp_so3, log_so3

__all__ = ["KalmanParams", "KalmanTrajectory", "run_kalman", "level_on_gravity"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class KalmanParams:
    """Parameters of the Kalman aligner (defaults: research note section 4.2).

    Parameters
    ----------
    tau_c_s : float [s]
        Time constant of the torquing that turns the platform onto the estimate; at most one
        step (the default, 0.1 s at 10 Hz) is dead-beat: each step's correction is executed in
        the next step, so the platform carries the estimate's error and no torquing lag (with
        2 s the tilt RMS was 2.2x the bound, measured; the heading is unaffected).
    rate_max_rad_s : float [rad/s]
        Largest torquing rate (1 deg/s, the gimbal rate limit of the optimization aligner).
    poles_per_decade : float
        Gauss-Markov poles per decade of the flicker approximation (1; the research note
        finds the heading bound within 2 % of 3 poles per decade).
    prior_rad : (3,) [rad] or None
        Initial attitude std (pitch, roll, heading) the filter and the bound assume; ``None``
        takes the size of the scenario's initial errors, at least the tube half-width.
    """

    tau_c_s: float = 0.1
    rate_max_rad_s: float = 1.0 * DEG_TO_RAD
    poles_per_decade: float = 1.0
    prior_rad: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tau_c_s) and self.tau_c_s > 0):
            raise ValueError(f"kalman.tau_c_s must be > 0, got {self.tau_c_s!r}")
        if not (math.isfinite(self.rate_max_rad_s) and self.rate_max_rad_s > 0):
            raise ValueError(f"kalman.rate_max_deg_s must be > 0, got {self.rate_max_rad_s!r}")
        if not (math.isfinite(self.poles_per_decade) and 0.25 <= self.poles_per_decade <= 10):
            raise ValueError(f"kalman.poles_per_decade must be within 0.25..10, got {self.poles_per_decade!r}")
        if self.prior_rad is not None and (len(self.prior_rad) != 3 or not all(
                math.isfinite(p) and p > 0 for p in self.prior_rad)):
            raise ValueError(f"kalman.prior_deg must be 3 values > 0, got {self.prior_rad!r}")


@dataclass(frozen=True)
class KalmanTrajectory:
    """Truth error history of the Kalman aligner.

    Attributes
    ----------
    time_s : (n+1,) [s]
    angles_rad : (runs, n+1, 3) [rad]  (pitch, roll, heading)
    nees : (runs,)  normalised estimation error squared of the attitude at t_max,
        ``e^T P^-1 e`` with e the error of the filter's estimate (3 degrees of freedom)
    """

    time_s: Array
    angles_rad: Array
    nees: Array


def level_on_gravity(c_hat: Array, f_p: Array) -> Array:
    """``C_hat`` rotated by the smallest rotation that takes ``C_hat f`` onto the vertical.

    ``c_hat`` (runs, 3, 3), ``f_p`` (runs, 3) specific force in platform axes.
    """
    v = np.einsum("rij,rj->ri", c_hat, f_p)
    v = v / np.linalg.norm(v, axis=1, keepdims=True)
    axis = np.cross(v, np.array([0.0, 0.0, 1.0]))
    s = np.linalg.norm(axis, axis=1, keepdims=True)
    ang = np.arctan2(s[:, 0], v[:, 2])
    rotvec = np.where(s > 0, axis / np.where(s > 0, s, 1.0), 0.0) * ang[:, None]
    return exp_so3(rotvec) @ c_hat


def run_kalman(
    c0: Array,
    site: Site,
    errors: SensorErrors,
    params: KalmanParams,
    model: LinearErrorModel,
    cov: CovarianceRun,
    *,
    dt_s: float,
    n_steps: int,
    gyro_noise_rad_s: Array | None = None,
    accel_noise_m_s2: Array | None = None,
    backend: Literal["auto", "numba", "numpy"] = "auto",
) -> KalmanTrajectory:
    """Simulate the Kalman aligner for all runs at once (module docstring).

    Parameters
    ----------
    c0 : (runs, 3, 3)  initial platform attitude C_p^n
    model, cov : the error model and its covariance recursion (gains) at ``dt_s``
    dt_s : float [s]
    n_steps : int
    gyro_noise_rad_s, accel_noise_m_s2 : (>= n_steps, runs, 3) or None, time-major
        The same noise arrays the other aligners get (common random numbers).
    backend : "auto" (numba when installed), "numba" or "numpy"
        The fused numba kernel (:mod:`.kalman_kernels`) or the vectorised numpy loop; they
        agree to rounding (tested).
    """
    if abs(model.dt_s - dt_s) > 1e-12 * dt_s or cov.gains.shape[0] < n_steps:
        raise ValueError("run_kalman: the error model and gains must be built for this dt and length")
    c = np.array(c0, dtype=float, copy=True)
    runs = c.shape[0]
    g = site.g
    c_hat = np.broadcast_to(np.eye(3), (runs, 3, 3)).copy()
    x = np.zeros((runs, model.n_states))
    phi_t = model.phi.T.copy()
    h = model.h
    gains = cov.gains
    earth_step = exp_so3(-site.omega_ie_n * dt_s)
    w_ie = site.omega_ie_n
    tg_inv = np.linalg.inv(errors.gyro_matrix)
    bias_g = errors.gyro_bias_rad_s
    u_max = params.rate_max_rad_s
    tau = max(params.tau_c_s, dt_s)
    out = np.empty((runs, n_steps + 1, 3))
    if _use_numba(backend):
        from .kalman_kernels import kalman_loop

        zeros = None
        if gyro_noise_rad_s is None or accel_noise_m_s2 is None:
            zeros = np.zeros((n_steps, runs, 3))
        # run-major copies: the kernel walks time within a run (contiguous reads)
        gn = np.ascontiguousarray((gyro_noise_rad_s[:n_steps] if gyro_noise_rad_s is not None else zeros).transpose(1, 0, 2))
        an = np.ascontiguousarray((accel_noise_m_s2[:n_steps] if accel_noise_m_s2 is not None else zeros).transpose(1, 0, 2))
        kalman_loop(c, c_hat, x, out, gn, an, errors.accel_matrix, np.broadcast_to(errors.accel_bias_m_s2, (runs, 3)).copy(),
                    tg_inv, np.broadcast_to(bias_g, (runs, 3)).copy(), model.phi, h, gains, g, w_ie, earth_step,
                    tau, u_max, dt_s, n_steps)
        return _finish(c, c_hat, x, cov, out, n_steps, dt_s)
    out[:, 0] = angles_from_dcm(c)
    for k in range(n_steps):
        na = None if accel_noise_m_s2 is None else accel_noise_m_s2[k]
        ng = None if gyro_noise_rad_s is None else gyro_noise_rad_s[k]
        f = accel_reading(c, site, errors, na)
        if k == 0:
            c_hat = level_on_gravity(c_hat, f)
        z = np.einsum("rij,rj->ri", c_hat[:, :2, :], f) / g
        for row in range(2):
            nu = z[:, row] - x @ h[row]
            x += nu[:, None] * gains[k, row][None, :]
        c_hat = exp_so3(x[:, :3]) @ c_hat
        x[:, :3] = 0.0
        u = log_so3(c_hat) * (-1.0 / tau)
        un = np.linalg.norm(u, axis=1, keepdims=True)
        u = u * np.minimum(1.0, u_max / np.maximum(un, 1e-300))
        w_cmd = np.einsum("rji,j->ri", c_hat, w_ie) + u
        c = propagate_torqued(c, torqued_rate(w_cmd, tg_inv, bias_g, ng), earth_step, dt_s)
        c_hat = propagate_torqued(c_hat, w_cmd, earth_step, dt_s)
        x = x @ phi_t
        out[:, k + 1] = angles_from_dcm(c)
    return _finish(c, c_hat, x, cov, out, n_steps, dt_s)


def _finish(c: Array, c_hat: Array, x: Array, cov: CovarianceRun, out: Array, n_steps: int,
            dt_s: float) -> KalmanTrajectory:
    # consistency: the filter's error of the attitude at t_max against its covariance
    delta = log_so3(c @ np.transpose(c_hat, (0, 2, 1)))
    err = delta - x[:, :3]
    p = cov.p_final[:3, :3]
    nees = np.einsum("ri,ij,rj->r", err, np.linalg.inv(p), err)
    return KalmanTrajectory(time_s=np.arange(n_steps + 1) * dt_s, angles_rad=out, nees=nees)


def _use_numba(backend: str) -> bool:
    if backend == "numpy":
        return False
    if backend not in ("auto", "numba"):
        raise ValueError(f"backend={backend!r}: expected 'auto', 'numba' or 'numpy'")
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is a dependency; the numpy loop is the fallback
        if backend == "numba":
            raise
        return False
    return True
