"""The Kalman aligner against the bound, and the verdicts (issue 12 acceptance).

Statistics: the RMS over n runs of a Gaussian error has a relative standard error of
1/sqrt(2n) (5 % at n = 200, 7 % at 100); the mean NEES of n runs of a 3-dof chi-square has
std sqrt(6/n). Seeds are fixed, so every test is deterministic; the bands are wide enough
(>= 3 standard errors) that a correct aligner passes for any seed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from inertia_cli.ins.bound import scenario_bound
from inertia_cli.ins.kalman import run_kalman
from inertia_cli.ins.rotation import dcm_from_angles
from inertia_cli.ins.scenario import NoiseSpec, Scenario
from inertia_cli.ins.simulate import _run_noise, simulate_alignment
from inertia_cli.noise.model import NoiseModel
from inertia_cli.units import DEG_RTH_TO_RAD_RTS, DEG_TO_RAD, DPH_TO_RAD_S, MG_TO_M_S2, M_S_RTH_TO_M_S_RTS, UG_TO_M_S2

N_G = 0.002 * DEG_RTH_TO_RAD_RTS


def _model(gyro: dict[str, float], accel: dict[str, float], **gyro_kw) -> NoiseModel:
    return NoiseModel.merge(NoiseModel.from_coefficients("gyro", **gyro, **gyro_kw),
                            NoiseModel.from_coefficients("accel", **accel))


WHITE = _model({"N": N_G}, {"N": 1e-6})
FLICKER = _model({"N": N_G, "B": 0.005 * DPH_TO_RAD_S}, {"N": 1e-6})
MEMS = _model({"N": 2.0 * DEG_RTH_TO_RAD_RTS, "B": 25.0 * DPH_TO_RAD_S},
              {"N": 0.2 * M_S_RTH_TO_M_S_RTS, "B": 0.2 * MG_TO_M_S2})


def _sc(model: NoiseModel, **kw) -> Scenario:
    return Scenario(noise=NoiseSpec(kind="model", model=model), **kw)


def _heading(res, name: str) -> float:
    return float(res.aligners[name].final_rms_rad()[2])


def test_white_bound_is_within_30_percent_of_the_information_limit() -> None:
    sc = _sc(WHITE)
    bound = scenario_bound(sc)[2]
    limit = N_G / (sc.site.omega_n * math.sqrt(900.0))
    assert bound.final_std_rad[2] == pytest.approx(limit, rel=0.30)
    assert bound.final_std_rad[2] == pytest.approx(limit, rel=0.01)  # in fact: accelerometer loss 2 tau_f / t


def test_flicker_bound_lies_above_the_white_only_limit() -> None:
    sc = _sc(FLICKER)
    bound = scenario_bound(sc)[2]
    limit = N_G / (sc.site.omega_n * math.sqrt(900.0))
    assert bound.final_std_rad[2] > 1.05 * limit  # flicker adds ~0.46 B / (Omega cos L) in quadrature
    d = bound.to_dict()
    assert d["screens"]["white_limit_deg"] == pytest.approx(math.degrees(limit))
    shares = {e["source"]: e["share"] for e in d["channels"]["heading"]["budget"]}
    assert shares["gyro_x B"] > 0.1 and shares["gyro_x N"] > 0.5


@pytest.mark.slow
def test_white_noise_kalman_sits_at_the_bound_and_beats_the_paper_aligners() -> None:
    res = simulate_alignment(_sc(WHITE, runs=200, aligner="all"), seed=12)
    b = float(res.bound.final_std_rad[2])
    kal = _heading(res, "kalman")
    assert 0.75 * b <= kal <= 1.35 * b  # 200 runs: 5 % standard error
    assert kal <= 1.1 * min(_heading(res, "two-stage"), _heading(res, "optimization"))
    d = res.to_dict()
    assert d["aligners"]["kalman"]["channels"]["heading"]["verdict"] == "aligned"
    nees = d["aligners"]["kalman"]["nees_t_max"]["mean"]
    assert abs(nees - 3.0) < 3.3 * math.sqrt(6.0 / 200)  # 99.9 % band
    # the paper's loops forget data: aligner-limited, and said so
    for name in ("two-stage", "optimization"):
        ch = d["aligners"][name]["channels"]["heading"]
        assert ch["verdict"] == "not achievable" and "the aligner, not the sensor, is the limit" in ch["reason"]
        assert ch["final_error_deg"]["rms"] > 2.5 * math.degrees(b)
    # tilts: the platform carries the estimate (dead-beat torquing), at the bound too
    assert res.aligners["kalman"].final_rms_rad()[:2] == pytest.approx(res.bound.final_std_rad[:2], rel=0.25)


@pytest.mark.slow
def test_flicker_kalman_is_within_the_band_of_the_bound() -> None:
    res = simulate_alignment(_sc(FLICKER, runs=200, aligner="kalman"), seed=13)
    b = float(res.bound.final_std_rad[2])
    assert 0.7 * b <= _heading(res, "kalman") <= 1.4 * b
    nees = float(res.aligners["kalman"].extra["nees"].mean())
    assert abs(nees - 3.0) < 3.3 * math.sqrt(6.0 / 200)


@pytest.mark.slow
def test_mems_heading_is_not_achievable_for_every_aligner_with_a_reason() -> None:
    res = simulate_alignment(_sc(MEMS, runs=40, aligner="all"), seed=14)
    d = res.to_dict()
    assert d["bound"]["channels"]["heading"]["verdict"] == "not achievable"
    assert d["bound"]["screens"]["no_north_finding"]  # B = 25 deg/h > Omega cos L = 10.6 deg/h
    for name, a in d["aligners"].items():
        h = a["channels"]["heading"]
        assert h["verdict"] == "not achievable", name
        assert "east gyro bias instability 25 deg/h" in h["reason"] and "north cannot be found" in h["reason"], name
        # no run counts as aligned, and a run stuck at its initial error never shows as a small std
        assert h["aligned_fraction"] == 0.0
        assert h["final_error_deg"]["rms"] >= h["final_error_deg"]["std"] * 0.99
    # the Kalman aligner knows it cannot find north: its heading stays at the initial error
    assert d["aligners"]["kalman"]["channels"]["heading"]["stuck"] > 10


def test_no_noise_kalman_aligns_every_channel_fast() -> None:
    res = simulate_alignment(Scenario(runs=1, aligner="kalman", t_max_s=120.0), seed=1)
    d = res.to_dict()
    for ch in ("roll", "pitch", "heading"):
        c = d["aligners"]["kalman"]["channels"][ch]
        assert c["verdict"] == "aligned"
        assert c["alignment_time_s"]["median"] < 30.0  # slews at 1 deg/s, estimate in seconds
        assert abs(c["final_error_deg"]["mean"]) < 1e-4


def test_numba_kernel_equals_the_numpy_loop() -> None:
    model = _model({"N": N_G, "B": 0.003 * DPH_TO_RAD_S, "K": 1e-3 * DPH_TO_RAD_S / 60.0, "Q": 1e-6},
                   {"N": 10 * UG_TO_M_S2, "B": 10 * UG_TO_M_S2, "Q": 1e-5})
    sc = _sc(model, runs=3, t_max_s=60.0, lat_rad=-35.0 * DEG_TO_RAD)
    sc = sc.with_overrides(sensors=sc.sensors.__class__(gyro_bias_rad_s=[1e-8, -2e-8, 3e-8],
                                                        accel_bias_m_s2=[1e-5, 0, -1e-5], gyro_scale=[1e-4, 0, 0]))
    m, cov, _ = scenario_bound(sc)
    n = sc.n_steps
    gn, an = np.empty((n, 3, 3)), np.empty((n, 3, 3))
    for i, s in enumerate(np.random.SeedSequence(3).spawn(3)):
        gn[:, i], an[:, i] = _run_noise(sc, np.random.default_rng(s), n)
    c0 = np.broadcast_to(dcm_from_angles(np.radians([3.0, -2.0, 5.0])), (3, 3, 3)).copy()
    out = [run_kalman(c0, sc.site, sc.sensors, sc.kalman, m, cov, dt_s=sc.dt_s, n_steps=n, gyro_noise_rad_s=gn,
                      accel_noise_m_s2=an, backend=be) for be in ("numba", "numpy")]
    assert np.abs(out[0].angles_rad - out[1].angles_rad).max() < 1e-11
    assert out[0].nees == pytest.approx(out[1].nees, rel=1e-6)


@pytest.mark.slow
def test_full_noise_model_kalman_is_consistent_south_of_the_equator() -> None:
    # every shaping filter at once (flicker poles, random walks, ramps, Gauss-Markov,
    # quantization registers, constant biases) at L = -45 deg: the filter's own covariance
    # (the bound) describes its errors (NEES) and the RMS sits at the bound (100 runs: 7 %)
    gyro = {"N": N_G, "B": 0.003 * DPH_TO_RAD_S, "K": 2e-3 * DPH_TO_RAD_S / 60, "R": 0.01 * DPH_TO_RAD_S / 3600,
            "Q": 2e-6}
    accel = {"N": 10 * UG_TO_M_S2, "B": 10 * UG_TO_M_S2, "K": 0.5 * UG_TO_M_S2, "Q": 2e-5, "R": 0.01 * UG_TO_M_S2}
    model = _model(gyro, accel, gauss_markov=[(0.005 * DPH_TO_RAD_S, 100.0)])
    sc = _sc(model, runs=100, aligner="kalman", lat_rad=-45.0 * DEG_TO_RAD)
    sc = sc.with_overrides(sensors=sc.sensors.__class__(gyro_bias_rad_s=[0.002 * DPH_TO_RAD_S, 0, 0],
                                                        accel_bias_m_s2=[5 * UG_TO_M_S2, -5 * UG_TO_M_S2, 0]))
    res = simulate_alignment(sc, seed=15)
    ratio = res.aligners["kalman"].final_rms_rad() / res.bound.final_std_rad
    assert np.all((0.75 < ratio) & (ratio < 1.3)), ratio
    assert abs(float(res.aligners["kalman"].extra["nees"].mean()) - 3.0) < 3.3 * math.sqrt(6.0 / 100)
