"""Platform physics: frames, rotations, readings, actuator, and the non-linear simulator
against the independent linear error model (design note 1.2: agree within 1 % for small errors)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from inertia_cli.constants import OMEGA_IE_RAD_S
from inertia_cli.ins.earth import Site, normal_gravity_m_s2
from inertia_cli.ins.linear import linear_readings, simulate_linear_two_stage
from inertia_cli.ins.platform import GimbalActuator, SensorErrors, accel_reading, gyro_reading_geo_held
from inertia_cli.ins.rotation import angles_from_dcm, dcm_from_angles, exp_so3, skew
from inertia_cli.ins.two_stage import TwoStageParams, azimuth_gains, level_gains, run_two_stage
from inertia_cli.units import DPH_TO_RAD_S


def test_normal_gravity_wgs84_values() -> None:
    # NIMA TR8350.2 table 3.4: gamma_e = 9.7803253359, gamma_p = 9.8321849378 m/s^2
    assert normal_gravity_m_s2(0.0) == pytest.approx(9.7803253359, abs=1e-9)
    assert normal_gravity_m_s2(math.pi / 2) == pytest.approx(9.8321849378, abs=1e-8)
    assert normal_gravity_m_s2(-0.7) == normal_gravity_m_s2(0.7)


def test_level_north_platform_reads_earth_rate_and_gravity() -> None:
    for lat in (45.0, -33.9, 0.0):
        site = Site(math.radians(lat))
        c = np.eye(3)[None]
        assert np.linalg.det(c[0]) == pytest.approx(1.0)
        f = accel_reading(c, site, SensorErrors())[0]
        w = gyro_reading_geo_held(c, site, SensorErrors())[0]
        np.testing.assert_allclose(f, [0, 0, site.g], atol=1e-15)
        L = math.radians(lat)
        np.testing.assert_allclose(w, [0, OMEGA_IE_RAD_S * math.cos(L), OMEGA_IE_RAD_S * math.sin(L)], atol=1e-18)


def test_rotations_roundtrip_and_small_angle_convention(rng: np.random.Generator) -> None:
    ang = rng.uniform(-0.3, 0.3, size=(50, 3))
    c = dcm_from_angles(ang)
    np.testing.assert_allclose(angles_from_dcm(c), ang, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(c), 1.0, atol=1e-12)
    # C = I + [alpha x] to first order (docs/conventions.md)
    small = np.array([[1e-6, -2e-6, 3e-6]])
    np.testing.assert_allclose(dcm_from_angles(small)[0], np.eye(3) + skew(small)[0], atol=1e-11)
    v = rng.normal(size=(20, 3))
    r = exp_so3(v)
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    np.testing.assert_allclose(np.einsum("rij,rj->ri", r, v), v, atol=1e-12)  # axis is fixed


def test_readings_nonlinear_vs_linear_within_1_percent() -> None:
    site = Site(math.radians(50.0))
    ba, bg = np.array([2e-4, -1e-4, 0.0]), np.array([0.01, 0.0, 0.02]) * DPH_TO_RAD_S
    ang = np.radians([[0.5, -0.3, 0.4], [-0.2, 0.5, -0.5]])
    err = SensorErrors(accel_bias_m_s2=ba, gyro_bias_rad_s=bg)
    c = dcm_from_angles(ang)
    f = accel_reading(c, site, err)
    w = gyro_reading_geo_held(c, site, err)
    fl, wl = linear_readings(ang, site, ba, bg)
    level = np.array([0.0, 0.0, site.g])
    rate = np.array([0.0, site.omega_n, site.omega_u])
    # compare the perturbations (reading minus the level, north-aligned reading)
    np.testing.assert_allclose(f[:, :2] - level[:2], fl[:, :2] - level[:2], rtol=0.01, atol=1e-3 * 1e-2 * site.g)
    dw, dwl = w - rate, wl - rate
    assert np.max(np.abs(dw - dwl)) <= 0.01 * np.max(np.abs(dwl))


def test_two_stage_nonlinear_vs_linear_model_within_1_percent() -> None:
    site = Site(math.radians(45.0))
    params = TwoStageParams(handover_s=250.0)
    a0 = np.radians([0.5, -0.4, -0.5])
    ba = np.array([1e-4, -2e-4, 0.0])
    bg = np.array([0.02, -0.01, 0.01]) * DPH_TO_RAD_S
    tr = run_two_stage(dcm_from_angles(a0)[None], site, SensorErrors(accel_bias_m_s2=ba, gyro_bias_rad_s=bg), params,
                       dt_s=0.1, n_steps=6000)
    x0 = np.zeros(8)
    x0[:3] = a0
    w = np.array([-bg[0], -bg[1], -bg[2], ba[0], ba[1]])  # platform drift = -gyro bias
    lin = simulate_linear_two_stage(x0, w, site, params, dt_s=0.1, n_steps=6000)[:, :3]
    nl = tr.angles_rad[0]
    for ch in range(3):
        scale = np.max(np.abs(lin[:, ch]))
        assert np.max(np.abs(nl[:, ch] - lin[:, ch])) <= 0.01 * scale, ch


def test_gain_formulas_place_the_poles() -> None:
    site = Site(math.radians(45.0), g_m_s2=9.80665)
    sig = 0.021
    lg = level_gains(sig, site)
    # design note 1.5: k1 = 0.063, 1 + k2 = 1146, k3 = 1.889e-6
    assert lg.k1 == pytest.approx(0.063)
    assert lg.one_plus_k2 == pytest.approx(1146, rel=2e-3)
    assert lg.k3 == pytest.approx(1.889e-6, rel=1e-3)
    roots = np.roots([1, lg.k1, site.g * lg.K, site.g * lg.k3])
    np.testing.assert_allclose(sorted(roots.real), [-sig] * 3, rtol=1e-6)
    az = azimuth_gains(0.027, site)
    assert az.kz3 == pytest.approx(2.168e-7, rel=1e-3)
    assert az.one_plus_kz2 == pytest.approx(1894, rel=1e-3)
    poly = np.polymul([1, az.kz4, 0], [1, az.kz1, site.g * az.Kz]) + np.array([0, 0, 0, 0, site.g * az.kz3])
    np.testing.assert_allclose(np.sort_complex(np.roots(poly)).real, [-0.027] * 4, rtol=1e-3)


def test_actuator_trapezoid_profile() -> None:
    act = GimbalActuator(rate_max_rad_s=math.radians(1.0), accel_max_rad_s2=math.radians(2.0))
    steps = np.radians([[2.0, -1.0, 0.5], [0.2, 0.1, 0.0]])
    dur = act.duration_s(steps)
    # design note 2.1: Delta/w + w/a when Delta > w^2/a, else 2 sqrt(Delta/a)
    assert dur[0] == pytest.approx(2.0 / 1.0 + 1.0 / 2.0)
    assert dur[1] == pytest.approx(2 * math.sqrt(0.2 / 2.0))
    tau = np.linspace(0, 3.0, 3001)[None, :].repeat(2, 0)
    s = act.profile(steps, tau)
    assert np.all(np.diff(s, axis=1) >= -1e-12)
    assert s[:, 0] == pytest.approx([0, 0]) and s[:, -1] == pytest.approx([1, 1])
    rate = np.diff(s[0]) / np.diff(tau[0]) * math.radians(2.0)
    assert rate.max() <= math.radians(1.0) * 1.001
    exe = act.execute(steps, None)
    np.testing.assert_allclose(exe, steps * (1 + act.scale_error))
