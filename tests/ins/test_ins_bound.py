"""The alignment bound against closed forms (research note optimal-alignment-and-bound.md, 2 and 6).

Every expected value below is a formula derived independently of the code (Cramer-Rao for a
constant in white noise, least-squares slope, the Riccati steady state of a random walk in
white noise, the unobservable floors), or the platform simulator itself for the signs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from inertia_cli.ins.bound import covariance_recursion, error_budget, scenario_bound
from inertia_cli.ins.earth import Site
from inertia_cli.ins.error_model import build_error_model, flicker_poles
from inertia_cli.ins.platform import propagate_torqued
from inertia_cli.ins.rotation import dcm_from_angles, exp_so3, log_so3
from inertia_cli.ins.scenario import NoiseSpec, Scenario
from inertia_cli.noise.model import GaussMarkov, NoiseModel
from inertia_cli.units import DEG_RTH_TO_RAD_RTS, DEG_TO_RAD, DPH_TO_RAD_S, UG_TO_M_S2

SITE = Site(45.0 * DEG_TO_RAD)
N_NAV = 0.002 * DEG_RTH_TO_RAD_RTS  # 0.002 deg/sqrt(h)


def _ch(kind: str, **coef: float):  # one channel of a model with the given SI coefficients
    return NoiseModel.from_coefficients(kind, **coef).channels[f"{kind}_x"]


def _bound(gyro, accel, *, prior_deg=4.0, t_s=900.0, dt=0.1, site=SITE, **kw):
    n = int(round(t_s / dt))
    m = build_error_model(site, dt_s=dt, n_steps=n, gyro=[gyro] * 3, accel=[accel] * 3,
                          prior_rad=(prior_deg * DEG_TO_RAD,) * 3, **kw)
    return m, covariance_recursion(m, n)


def test_white_gyro_heading_bound_is_the_cramer_rao_limit_with_prior() -> None:
    # constant observed in white noise: 1/sigma^2 = 1/sigma_0^2 + (Omega cos L)^2 t / N^2 (note 2);
    # accelerometers at the numerical floor. Research note: the covariance matched to 0.04 %.
    _, cov = _bound(_ch("gyro", N=N_NAV), None)
    s0 = 4.0 * DEG_TO_RAD
    for t in (60.0, 300.0, 900.0):
        expected = 1.0 / math.sqrt(1.0 / s0**2 + SITE.omega_n**2 * t / N_NAV**2)
        assert cov.std_rad[int(t * 10), 2] == pytest.approx(expected, rel=5e-3), t


def test_with_velocity_random_walk_two_leveling_time_constants_are_lost() -> None:
    # note 2: sigma^2 ~ N^2 / (Omega_N^2 (t - 2 tau_f)), tau_f = N_a / (g N_g) = 17 s for
    # 10 ug/sqrt(Hz): within 1 % for t >= 5 tau_f (prior large enough not to matter: 20 deg)
    n_a = 10 * UG_TO_M_S2
    _, cov = _bound(_ch("gyro", N=N_NAV), _ch("accel", N=n_a), prior_deg=20.0)
    tau_f = n_a / (SITE.g * N_NAV)
    assert tau_f == pytest.approx(17.2, rel=0.01)
    for t in (120.0, 300.0, 900.0):
        ratio = cov.std_rad[int(t * 10), 2] ** 2 * (t - 2 * tau_f) * SITE.omega_n**2 / N_NAV**2
        assert ratio == pytest.approx(1.0, abs=0.01), t


def test_accelerometer_limited_heading_is_a_least_squares_slope() -> None:
    # t << tau_f: heading from the slope of the tilt, sigma^2 = 12 N_a^2 / (g^2 Omega_N^2 t^3)
    # (the slope of a line with unknown intercept in white noise), with the prior added in
    # information; within 2 % (discrete sampling: relative O(1/n^2)).
    n_a = 1e-3
    _, cov = _bound(_ch("gyro", N=1e-12), _ch("accel", N=n_a), prior_deg=20.0, t_s=30.0)
    s0 = 20.0 * DEG_TO_RAD
    for t in (10.0, 20.0, 30.0):
        info = SITE.g**2 * SITE.omega_n**2 * t**3 / (12.0 * n_a**2)
        assert cov.std_rad[int(t * 10), 2] == pytest.approx((1 / s0**2 + info) ** -0.5, rel=0.02), t


def test_tilt_steady_state_is_the_riccati_solution() -> None:
    # random walk (gyro N) observed in white noise (accelerometer N / g): P = N_g N_a / g;
    # research note 6: 1.38e-4 deg for the nav pair. dt / tau_f = 0.6 % discretization.
    n_a = 10 * UG_TO_M_S2
    _, cov = _bound(_ch("gyro", N=N_NAV), _ch("accel", N=n_a))
    expected = math.sqrt(N_NAV * n_a / SITE.g)
    assert np.degrees(expected) == pytest.approx(1.38e-4, rel=0.01)
    assert cov.std_rad[-1, :2] == pytest.approx([expected, expected], rel=0.02)


def test_unobservable_floors_from_constant_biases() -> None:
    # note 1.2: delta_U = eps_E / (Omega cos L) + (nabla_E / g) tan L, delta_N = nabla_E / g;
    # with unknown constants of std b, nabla the floors are their stds. White noise tiny.
    b, nab = 0.01 * DPH_TO_RAD_S, 20 * UG_TO_M_S2
    _, cov = _bound(_ch("gyro", N=1e-9), _ch("accel", N=1e-8), gyro_bias_sigma_rad_s=(b, 0, 0),
                    accel_bias_sigma_m_s2=(nab, 0, 0))
    heading = math.hypot(b / SITE.omega_n, nab / SITE.g * math.tan(SITE.lat_rad))
    assert cov.std_rad[-1, 2] == pytest.approx(heading, rel=0.01)
    assert cov.std_rad[-1, 1] == pytest.approx(nab / SITE.g, rel=0.01)  # roll = delta_N


def test_gauss_markov_sum_has_the_flicker_allan_plateau() -> None:
    # IEEE 952: sigma_A = sqrt(2 ln 2 / pi) B = 0.6643 B on the plateau; one pole per decade
    # ripples by +/- 1 % (research note 3.3), so 2 % inside the band (a decade and a half from
    # its edges, where the sum rolls off). No white noise: the band reaches Nyquist.
    b = 1e-6
    sig, tau, band = flicker_poles(b, 0.0, 0.01, 200_000, 1.0)
    assert band["f_hi_hz"] == pytest.approx(50.0)
    # the low edge carries the variance of the synthesizer's lowest FFT lines: exp(-gamma) / (M dt)
    assert band["f_lo_hz"] == pytest.approx(math.exp(-np.euler_gamma) / (400_000 * 0.01), rel=0.01)
    gms = [GaussMarkov(float(s), float(t)) for s, t in zip(sig, tau)]
    for t in np.geomspace(8.0 / band["f_hi_hz"], 0.01 / band["f_lo_hz"], 12):
        adev = math.sqrt(sum(float(g.avar(t)) for g in gms))
        assert adev == pytest.approx(math.sqrt(2 * math.log(2) / math.pi) * b, rel=0.02), t


def test_budget_adds_up_to_the_bound_and_names_the_dominant_term() -> None:
    gyro = _ch("gyro", N=N_NAV, B=0.003 * DPH_TO_RAD_S, K=1e-4 * DPH_TO_RAD_S / 60.0, R=1e-3 * DPH_TO_RAD_S / 3600,
               Q=1e-6)
    accel = _ch("accel", N=10 * UG_TO_M_S2, B=10 * UG_TO_M_S2, Q=1e-5, K=1e-7)
    m, cov = _bound(gyro, accel, t_s=300.0)
    budget = error_budget(m, cov)
    # the attitude error is linear in the independent sources for fixed gains: variances add
    assert budget.sum(axis=0) == pytest.approx(cov.std_rad[-1] ** 2, rel=1e-8)
    assert np.all(budget > -1e-18)
    # white gyro noise only: the east gyro's ARW is all of the heading variance (the prior
    # is forgotten: (N / Omega_N)^2 / t against 4 deg)
    m, cov = _bound(_ch("gyro", N=N_NAV), None)
    share = error_budget(m, cov)[:, 2] / cov.std_rad[-1, 2] ** 2
    assert m.sources[int(np.argmax(share))].label == "gyro_x N" and share.max() > 0.99


@pytest.mark.parametrize("lat_deg", [45.0, -45.0])
def test_error_model_transition_against_the_platform_simulator(lat_deg: float) -> None:
    # signs: a platform torqued with exactly the Earth rate the computer expects keeps its
    # rotation-vector error rotating about omega_ie; alpha_U = +1 deg gives
    # d(alpha_E)/dt = -Omega_N * 1 deg (research note 6, pitfalls), at both latitudes.
    site = Site(lat_deg * DEG_TO_RAD)
    m = build_error_model(site, dt_s=0.1, n_steps=100, gyro=[None] * 3, accel=[None] * 3, prior_rad=(1e-3,) * 3)
    c = dcm_from_angles(np.array([[0.2, -0.3, 1.0]]) * DEG_TO_RAD)
    delta = log_so3(c)[0]
    w = np.einsum("rji,j->ri", np.eye(3)[None], site.omega_ie_n)  # C_hat = I: commands = Earth rate
    earth = exp_so3(-site.omega_ie_n * 0.1)
    for _ in range(600):
        c = propagate_torqued(c, w, earth, 0.1)
    lin = np.linalg.matrix_power(m.phi[:3, :3], 600) @ delta
    assert log_so3(c)[0] == pytest.approx(lin, rel=1e-6, abs=1e-12)
    assert (lin[0] - delta[0]) / 60.0 == pytest.approx(-site.omega_n * delta[2] + site.omega_u * delta[1], rel=0.01)


def test_scenario_bound_is_cached_and_reports_the_white_special_case() -> None:
    model = NoiseModel.merge(NoiseModel.from_coefficients("gyro", N=N_NAV),
                             NoiseModel.from_coefficients("accel", N=1e-6))
    sc = Scenario(noise=NoiseSpec(kind="model", model=model))
    a = scenario_bound(sc)
    assert scenario_bound(sc)[1] is a[1]  # same recursion reused
    d = a[2].to_dict()
    h = d["channels"]["heading"]
    assert d["screens"]["white_limit_deg"] == pytest.approx(
        math.degrees(N_NAV / (SITE.omega_n * math.sqrt(900.0))), rel=1e-9)
    assert h["std_deg"] == pytest.approx(d["screens"]["white_limit_deg"], rel=0.01)
    assert h["achievable"] and h["verdict"] == "achievable"
    assert h["dominant_term"]["source"] == "gyro_x N"
    assert len(d["curve"]["t_s"]) == len(d["curve"]["heading"]) and d["curve"]["t_s"][-1] == 900.0


def test_geo_held_bound_reads_the_gyros() -> None:
    # held fixed to the base, the gyros read omega_ie x delta + noise: the heading is the same
    # constant in white noise (1/sigma^2 = 1/sigma_0^2 + Omega_N^2 t / N^2, note 2), but without
    # going through the accelerometers, so accelerometer colour does not reach it (note 2:
    # nav grade 0.145 deg at 20 s against 0.90 deg torqued)
    s0 = 4.0 * DEG_TO_RAD
    _, cov = _bound(_ch("gyro", N=N_NAV), None, information="geo-held")
    for t in (20.0, 300.0, 900.0):
        expected = 1.0 / math.sqrt(1.0 / s0**2 + SITE.omega_n**2 * t / N_NAV**2)
        assert cov.std_rad[int(t * 10), 2] == pytest.approx(expected, rel=5e-3), t
    gyro = _ch("gyro", N=N_NAV, B=0.003 * DPH_TO_RAD_S)
    accel = _ch("accel", N=10 * UG_TO_M_S2, B=10 * UG_TO_M_S2)
    (_, geo), (_, torq) = (_bound(gyro, accel, information=i) for i in ("geo-held", "torqued"))
    assert np.degrees(geo.std_rad[200, 2]) == pytest.approx(0.145, rel=0.03)
    assert np.all(geo.std_rad[100:, 2] < torq.std_rad[100:, 2])
    with pytest.raises(ValueError, match="information"):
        build_error_model(SITE, dt_s=0.1, n_steps=10, gyro=[None] * 3, accel=[None] * 3, information="x")


@pytest.mark.parametrize("information", ["torqued", "geo-held"])
def test_compiled_recursion_and_budget_equal_the_numpy_loops(information: str) -> None:
    # issue 13: the recursion and the backward pass are a compiled kernel with a sparse phi;
    # the numpy loops (dense BLAS products) are the oracle. Every coloured term and the
    # constant biases, so every kind of shaping state is in the model; different summation
    # orders agree to rounding (about 1e-15 of each quantity's scale).
    from inertia_cli.ins.bound import covariance_recursion_numpy, error_budget_numpy

    gyro = _ch("gyro", N=N_NAV, B=0.003 * DPH_TO_RAD_S, K=1e-4 * DPH_TO_RAD_S / 60.0, R=1e-3 * DPH_TO_RAD_S / 3600,
               Q=1e-6)
    accel = _ch("accel", N=10 * UG_TO_M_S2, B=10 * UG_TO_M_S2, Q=1e-5, K=1e-7, R=1e-9)
    n = 1500
    m = build_error_model(SITE, dt_s=0.1, n_steps=n, gyro=[gyro] * 3, accel=[accel] * 3, prior_rad=(0.07,) * 3,
                          gyro_bias_sigma_rad_s=(1e-7,) * 3, accel_bias_sigma_m_s2=(1e-4,) * 3,
                          information=information)
    assert np.count_nonzero(m.phi) < m.n_states**2 / 4  # the sparse path is the one exercised
    got, want = covariance_recursion(m, n), covariance_recursion_numpy(m, n)
    np.testing.assert_allclose(got.std_rad, want.std_rad, rtol=1e-12, atol=0)
    np.testing.assert_allclose(got.gains, want.gains, rtol=0, atol=1e-12 * np.abs(want.gains).max())
    np.testing.assert_allclose(got.p_final, want.p_final, rtol=0, atol=1e-12 * np.abs(want.p_final).max())
    b_got, b_want = error_budget(m, got), error_budget_numpy(m, want)
    total = b_want.sum(axis=0)
    assert np.all(np.abs(b_got - b_want) <= 1e-12 * total)
    assert b_got.sum(axis=0) == pytest.approx(got.std_rad[-1] ** 2, rel=1e-8)
    # the numbers repeat exactly from call to call (no threads, no fast-math reordering)
    again = covariance_recursion(m, n)
    assert np.array_equal(again.std_rad, got.std_rad) and np.array_equal(again.gains, got.gains)
