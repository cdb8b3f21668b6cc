"""Optimization aligner: the tilt is set by the accelerometers and the heading by the gyros, for
every direction method.

Regression for a bug where the quasi-Newton methods (BFGS, the default, and DFP) and, less,
Fletcher-Reeves / Polak-Ribiere learned tilt-heading cross terms from gyro-noise-dominated
gradient changes and a single line search along the mixed direction: with white gyro noise
only (0.002 deg/sqrt(h)) the tilt std was 0.036 deg instead of the 0.0008-deg actuator floor
and the tilt left the tube in some runs. Truths used here: the Hessian of the objective near
the optimum (design note 3.2), the actuator execution error (3", the optimization aligner's
floor, docs/alignment.md), the per-cycle information limit of the accelerometers
``N_a / (g sqrt(T_avg))``, and the documented tan L coupling of an east-accelerometer error
into heading.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from inertia_cli.ins.optimization import OPTIMIZERS, _j_at
from inertia_cli.ins.platform import SensorErrors, accel_reading, gyro_reading_geo_held
from inertia_cli.ins.rotation import dcm_from_angles
from inertia_cli.ins.scenario import NoiseSpec, Scenario
from inertia_cli.ins.simulate import simulate_alignment
from inertia_cli.noise.model import NoiseModel
from inertia_cli.units import DEG_RTH_TO_RAD_RTS, DEG_TO_RAD


def _run(noise: NoiseSpec, method: str, *, lat_deg: float = 45.0, runs: int = 6, t_max_s: float = 500.0,
         window_s: tuple[float, float] = (200.0, 500.0), seed: int = 1):
    sc = Scenario(runs=runs, t_max_s=t_max_s, steady_window_s=window_s, aligner="optimization", noise=noise,
                  lat_rad=lat_deg * DEG_TO_RAD)
    sc = replace(sc, optimization=replace(sc.optimization, optimizer=method))
    return sc, simulate_alignment(sc, seed=seed).aligners["optimization"]


def test_hessian_of_the_objective_is_block_diagonal_near_the_optimum() -> None:
    # readings of a platform 0.2 deg off in heading, 20" in tilt, east gyro offset by 0.1 deg
    # of heading-equivalent noise: the tilt block is 2 I (J_L = sin^2 tilt), the heading block
    # 2 mu (w_N / W_N)^2, and the level compensation makes w_E^l roll-invariant, so the
    # tilt-heading cross terms are of the order of the residual tilt (1e-4 rad; measured
    # 1.0e-4), 2e-4 of the diagonal; within the tilt block the off-diagonal term is of the order
    # of the heading residual (5e-3 rad)
    sc = Scenario()
    site = sc.site
    c = dcm_from_angles(np.array([[1e-4, -1e-4, 0.2 * DEG_TO_RAD]]))
    f = accel_reading(c, site, SensorErrors())
    w = gyro_reading_geo_held(c, site, SensorErrors()) + np.array([[0.1 * DEG_TO_RAD * site.omega_n, 0.0, 0.0]])
    heading = np.array([True])
    h = 1e-4
    hess = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            ei, ej = np.eye(3)[i] * h, np.eye(3)[j] * h
            jpp, jpm, jmp, jmm = (_j_at(f, w, heading, site.omega_n, 1.0, (si * ei + sj * ej)[None])[0]
                                  for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)))
            hess[i, j] = (jpp - jpm - jmp + jmm) / (4 * h * h)
    np.testing.assert_allclose(np.diag(hess), [2.0, 2.0, 2.0], rtol=2e-3)
    np.testing.assert_allclose(hess, hess.T, atol=1e-6)
    assert np.max(np.abs(hess[:2, 2])) < 1e-3
    assert abs(hess[0, 1]) < 2.0 * (0.3 * DEG_TO_RAD)


@pytest.mark.parametrize("color", ["white", "red"])
@pytest.mark.parametrize("method", OPTIMIZERS)
def test_gyro_noise_does_not_reach_the_tilt(method: str, color: str) -> None:
    # gyro noise only: the accelerometers alone set the tilt, so every method's tilt std stays
    # at the actuator floor sigma_e = 3" (each step leaves its execution error; measured here
    # 0.88-1.09 sigma_e). 6 runs x ~9 cycles per axis: relative standard error of the std
    # ~ 10 %, so 1.5 sigma_e is > 4 standard errors above the floor. Before the fix (same
    # runs, worse axis): white BFGS 36, DFP 27, FR 7.1, PR 1.3 sigma_e; red BFGS 21, DFP 14,
    # PR 11, FR 10 sigma_e; SD and HS 0.9.
    if color == "white":
        noise = NoiseSpec(kind="model", model=NoiseModel.from_coefficients("gyro", N=0.002 * DEG_RTH_TO_RAD_RTS))
    else:  # random-walk gyro drift (paper normalisation B, level 1), accelerometers clean
        noise = NoiseSpec(kind="color", color="red", accel_level_m_s2=0.0)
    sc, res = _run(noise, method)
    floor = sc.optimization.actuator.error_sigma_rad
    tilt_std = res.steady_std_rad()[:2]
    assert np.all(tilt_std < 1.5 * floor), (tilt_std / floor)
    # and the tilt aligns as without noise (53.5 s), in every run
    assert not res.censored[:, :2].any()
    assert np.all(res.t_align_s[:, :2] < 60.0)


@pytest.mark.parametrize("lat_deg", [45.0, -60.0])
@pytest.mark.parametrize("method", OPTIMIZERS)
def test_accelerometer_noise_sets_tilt_and_reaches_heading_through_tan_lat(method: str, lat_deg: float) -> None:
    # accelerometer noise only (white, N_a = 5e-3 m/s/sqrt(s), 6x the actuator floor per cycle):
    # each heading cycle reads the tilt with std s_a = N_a / (g sqrt(T_avg_H)); the heading
    # step levels the east gyro with the measured roll, so the heading error is -tan L times
    # the roll error (docs/alignment.md, steady state) plus the actuator's own error:
    # sigma_psi^2 = (tan L s_a)^2 + sigma_e^2. 8 runs x ~13 cycles: standard error ~ 7 %.
    n_a = 5e-3
    noise = NoiseSpec(kind="model", model=NoiseModel.from_coefficients("accel", N=n_a))
    sc, res = _run(noise, method, lat_deg=lat_deg, runs=8, t_max_s=600.0, window_s=(200.0, 600.0))
    g = sc.site.g
    s_a = n_a / (g * math.sqrt(sc.optimization.resolved().avg_heading_s))
    sig_e = sc.optimization.actuator.error_sigma_rad
    std = res.steady_std_rad()
    # tilt: the accelerometer limit (a full correction each cycle for SD and QN; the CG beta
    # term smooths or lags by up to ~20 % in one axis, measured), never the heading's noise
    assert np.all(std[:2] > 0.8 * s_a) and np.all(std[:2] < 1.35 * math.hypot(s_a, sig_e)), std[:2] / s_a
    expected_psi = math.hypot(abs(math.tan(sc.lat_rad)) * s_a, sig_e)
    assert std[2] == pytest.approx(expected_psi, rel=0.2), (std[2] / expected_psi)
