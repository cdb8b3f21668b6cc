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


def test_mounting_angles_leave_the_documented_standing_errors() -> None:
    """theta_xz tilts the block's x axes toward Up: standing roll = theta_xz; theta_xy turns
    them toward North: standing heading = -theta_xy; the other three have no first-order effect."""
    from inertia_cli.ins.platform import MOUNTING_ANGLE_NAMES

    th = np.radians(20.0 / 3600.0)
    site = Site(math.radians(45.0))
    expected = {"xy": (0.0, 0.0, -th), "xz": (0.0, th, 0.0), "yx": (0.0, 0.0, 0.0), "zy": (0.0, 0.0, 0.0), "zx": (0.0, 0.0, 0.0)}
    for name in MOUNTING_ANGLE_NAMES:
        m = np.zeros(5)
        m[MOUNTING_ANGLE_NAMES.index(name)] = th
        err = SensorErrors(mounting_rad=m)
        c0 = dcm_from_angles(np.radians([[4.0, 4.0, -4.0]]))
        tro = run_optimization(c0, site, err, OptimizationParams(actuator=GimbalActuator(error_sigma_rad=0.0)),
                               dt_s=0.1, n_steps=6000)
        cases = [(tro, (300.0, 600.0))]
        if name in ("xy", "xz", "zx"):  # keep the suite fast: the loops for the two active angles + one null
            cases.append((run_two_stage(c0, site, err, TwoStageParams(), dt_s=0.1, n_steps=9000), (750.0, 900.0)))
        for tr, win in cases:
            mean, _ = window_stats(tr.time_s, tr.angles_rad, win)
            np.testing.assert_allclose(mean[0], expected[name], atol=0.02 * th, err_msg=name)


def test_two_stage_criterion_handover_and_psi0_estimate() -> None:
    site = Site(math.radians(45.0))
    c0 = dcm_from_angles(np.radians([[4.0, 4.0, -4.0]]))
    crit = run_two_stage(c0, site, SensorErrors(), TwoStageParams(handover="criterion"), dt_s=0.1, n_steps=9000)
    assert 200.0 < crit.handover_s[0] < 400.0  # hands over once the tilt indication is quiet
    assert np.all(np.abs(crit.angles_rad[0, -1]) < np.radians(0.005))
    # psi0 from the level commands after the leveling transient (design note: ~0.1 deg at 300 s)
    est = run_two_stage(c0, site, SensorErrors(), TwoStageParams(handover_s=300.0, psi0_estimate=True),
                        dt_s=0.1, n_steps=3001)
    true_heading = est.angles_rad[0, 2999, 2]
    assert abs(est.psi0_rad[0] - true_heading) < np.radians(0.3)
    assert abs(est.angles_rad[0, 3001, 2]) < np.radians(0.3)  # the platform was turned by -psi0
