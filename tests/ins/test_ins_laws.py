"""Steady-state physics laws, noise off, both aligners, several latitudes incl. southern.

Closed forms (design note 1.3-1.4, sign per docs/conventions.md: pitch = alpha_E, roll =
alpha_N; a gyro bias b drifts a torqued platform at -b, a rate gyro in geo-held mode reads it):

* north accelerometer bias b:  pitch = -b / g
* east accelerometer bias b:   roll = +b / g, and heading = (b / g) tan L (the tilt leaks
  into the east gyro through Omega_U)
* east gyro bias d:            heading = -d / (Omega cos L)
* north / vertical gyro biases and a vertical accelerometer bias leave the three channels
  unchanged up to the O(eps_U / sigma) term of the gyrocompass loop (< 1 % here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from inertia_cli.constants import OMEGA_IE_RAD_S
from inertia_cli.ins.earth import Site
from inertia_cli.ins.metrics import window_stats
from inertia_cli.ins.optimization import OptimizationParams, run_optimization
from inertia_cli.ins.platform import GimbalActuator, SensorErrors
from inertia_cli.ins.rotation import dcm_from_angles
from inertia_cli.ins.two_stage import TwoStageParams, run_two_stage
from inertia_cli.units import DPH_TO_RAD_S

B_ACC = 5e-4  # m/s^2 -> tilt 5.1e-5 rad (10.5 arcsec)
D_GYRO = 0.02 * DPH_TO_RAD_S  # -> heading 1.9e-3 rad at 45 deg
# per-run cases: accel bias (E, N, U), gyro bias (E, N, U)
CASES = {
    "north_accel": ([0, B_ACC, 0], [0, 0, 0]),
    "east_accel": ([B_ACC, 0, 0], [0, 0, 0]),
    "east_gyro": ([0, 0, 0], [D_GYRO, 0, 0]),
    "other_axes": ([0, 0, B_ACC], [0, D_GYRO, D_GYRO]),
}


def _errors() -> SensorErrors:
    acc = np.array([c[0] for c in CASES.values()], dtype=float)
    gyr = np.array([c[1] for c in CASES.values()], dtype=float)
    return SensorErrors(accel_bias_m_s2=acc, gyro_bias_rad_s=gyr)


def _expected(site: Site) -> np.ndarray:
    g, lat = site.g, site.lat_rad
    hd = D_GYRO / (OMEGA_IE_RAD_S * math.cos(lat))
    return np.array([
        [-B_ACC / g, 0.0, 0.0],
        [0.0, B_ACC / g, B_ACC / g * math.tan(lat)],
        [0.0, 0.0, -hd],
        [0.0, 0.0, 0.0],
    ])


def _check(steady: np.ndarray, site: Site) -> None:
    exp = _expected(site)
    tilt_scale, head_scale = B_ACC / site.g, D_GYRO / (OMEGA_IE_RAD_S * math.cos(site.lat_rad))
    scale = np.array([tilt_scale, tilt_scale, head_scale])
    for i, name in enumerate(CASES):
        for ch in range(3):
            if exp[i, ch] != 0.0:
                assert steady[i, ch] == pytest.approx(exp[i, ch], rel=0.05), (name, ch)
            else:  # not disturbed beyond the documented couplings
                assert abs(steady[i, ch]) < 0.01 * scale[ch], (name, ch, steady[i, ch])


@pytest.mark.parametrize("lat_deg", [45.0, -35.0, 60.0])
def test_two_stage_bias_laws(lat_deg: float) -> None:
    site = Site(math.radians(lat_deg))
    c0 = np.broadcast_to(dcm_from_angles(np.radians([4.0, 4.0, -4.0])), (len(CASES), 3, 3))
    tr = run_two_stage(c0, site, _errors(), TwoStageParams(), dt_s=0.1, n_steps=10000)
    mean, _ = window_stats(tr.time_s, tr.angles_rad, (850.0, 1000.0))
    _check(mean, site)


@pytest.mark.parametrize("lat_deg", [45.0, -35.0, -60.0, 10.0])
@pytest.mark.parametrize("optimizer", ["bfgs", "pr"])
def test_optimization_bias_laws(lat_deg: float, optimizer: str) -> None:
    site = Site(math.radians(lat_deg))
    c0 = np.broadcast_to(dcm_from_angles(np.radians([4.0, 4.0, -4.0])), (len(CASES), 3, 3))
    params = OptimizationParams(optimizer=optimizer, actuator=GimbalActuator(error_sigma_rad=0.0))  # type: ignore[arg-type]
    tr = run_optimization(c0, site, _errors(), params, dt_s=0.1, n_steps=6000)
    mean, _ = window_stats(tr.time_s, tr.angles_rad, (300.0, 600.0))
    _check(mean, site)
