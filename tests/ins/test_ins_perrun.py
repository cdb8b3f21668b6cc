"""Per-run noise models (``simulate_alignment(noise_models=...)``): run r gets run r's model.

Run r's noise comes from run r's own stream whatever the models, so the per-run path is checked
exactly against single-model calls (the unchanged path) and, through common random numbers,
against the linear response of the two-stage loops; one statistical check on independent runs.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from inertia_cli.errors import UsageError
from inertia_cli.ins.scenario import NoiseSpec, Scenario
from inertia_cli.ins.simulate import simulate_alignment
from inertia_cli.lot.predict import complete_model
from inertia_cli.noise.model import GaussMarkov, NoiseModel
from inertia_cli.units import DEG_TO_RAD, RTHOUR_TO_RTS

N_SI = 2e-4 * DEG_TO_RAD / RTHOUR_TO_RTS
_FIELDS = ("t_align_s", "censored", "final_error_rad", "window_mean_rad", "window_std_rad", "history_rad")


def _six(**coef: float) -> NoiseModel:
    return complete_model(NoiseModel.from_coefficients("gyro", **coef))[0]


def _assert_runs_equal(a, b, runs_a, runs_b) -> None:
    for name in a.aligners:
        ra, rb = a.aligners[name], b.aligners[name]
        for f in _FIELDS:
            np.testing.assert_array_equal(getattr(ra, f)[runs_a], getattr(rb, f)[runs_b], err_msg=f"{name} {f}")
        for k in ra.extra:
            np.testing.assert_array_equal(ra.extra[k][runs_a], rb.extra[k][runs_b], err_msg=f"{name} {k}")


def test_per_run_models_equal_single_model_calls_run_by_run() -> None:
    # every synthesis branch: spectral (B with Q, N, K bridge), random walk, Gauss-Markov
    a = _six(N=N_SI, B=1e-7, K=1e-8, Q=1e-7)
    gm = a.channels["gyro_x"]
    b_ch = type(gm)(gm.kind, gm.terms, (GaussMarkov(2e-6, 50.0),), gm.bias, gm.fit)
    b = NoiseModel({**a.channels, "gyro_x": b_ch, "gyro_y": b_ch}, a.sample_rate_hz, a.duration_s, a.source)
    sc = Scenario(runs=4, t_max_s=200.0, noise=NoiseSpec(kind="model", model=a))
    single_a = simulate_alignment(sc, seed=13)
    single_b = simulate_alignment(sc.with_overrides(noise=NoiseSpec(kind="model", model=b)), seed=13)
    per_run = simulate_alignment(sc, seed=13, noise_models=[a, b, b, a])
    _assert_runs_equal(per_run, single_a, [0, 3], [0, 3])
    _assert_runs_equal(per_run, single_b, [1, 2], [1, 2])
    assert not np.array_equal(per_run.aligners["two-stage"].final_error_rad[1],
                              single_a.aligners["two-stage"].final_error_rad[1])
    # the single-model path is unchanged: the same model for every run reproduces it bit for bit
    same = simulate_alignment(sc, seed=13, noise_models=[a] * 4)
    _assert_runs_equal(same, single_a, slice(None), slice(None))
    assert same.white_gyro_n_rad_rt_s == single_a.white_gyro_n_rad_rt_s == N_SI


def test_twice_the_gyro_n_doubles_each_runs_heading_deviation() -> None:
    # common random numbers: white noise of 2N on run r's stream is exactly 2x that of N, so
    # the two-stage loops (linear at these small angles) double the deviation from the
    # noise-free run; observed within 3e-4 relative (the non-linearity), tolerance 2e-3
    # gyro noise only (the accelerometers' would not scale)
    m1, m2 = (NoiseModel.from_coefficients("gyro", N=n) for n in (N_SI, 2 * N_SI))
    sc = Scenario(runs=6, t_max_s=300.0, noise=NoiseSpec(kind="model", model=m1), aligner="two-stage")
    base = simulate_alignment(sc, seed=3).aligners["two-stage"].final_error_rad
    quiet = simulate_alignment(sc.with_overrides(noise=NoiseSpec(kind="none")), seed=3).aligners["two-stage"].final_error_rad
    mixed = simulate_alignment(sc, seed=3, noise_models=[m1, m2] * 3).aligners["two-stage"].final_error_rad
    ratio = (mixed - quiet) / (base - quiet)
    np.testing.assert_array_equal(ratio[0::2], 1.0)
    np.testing.assert_allclose(ratio[1::2], 2.0, rtol=2e-3)


def test_runs_with_twice_the_gyro_n_have_twice_the_heading_std() -> None:
    # independent runs, final heading error normal with std proportional to N: the variance
    # ratio / 4 is F(k-1, k-1); two-sided 99.9 % band for k = 100 runs per group: [1.43, 2.79]
    k = 100
    m1, m2 = (NoiseModel.from_coefficients("gyro", N=n) for n in (N_SI, 2 * N_SI))  # gyro noise only
    sc = Scenario(runs=2 * k, t_max_s=300.0, noise=NoiseSpec(kind="model", model=m1), aligner="two-stage")
    res = simulate_alignment(sc, seed=4, noise_models=[m1, m2] * k)
    e = res.aligners["two-stage"].final_error_rad[:, 2]
    ratio = e[1::2].std(ddof=1) / e[0::2].std(ddof=1)
    lo, hi = 2.0 * np.sqrt(stats.f.ppf([0.0005, 0.9995], k - 1, k - 1))
    assert lo < ratio < hi, (ratio, lo, hi)
    # information limit of a mixed set: RMS of the runs' N (variance is linear in N^2)
    assert res.white_gyro_n_rad_rt_s == pytest.approx(N_SI * np.sqrt(2.5), rel=1e-12)


def test_noise_models_must_have_one_model_per_run() -> None:
    sc = Scenario(runs=3, t_max_s=100.0)
    with pytest.raises(UsageError, match="one model per run"):
        simulate_alignment(sc, seed=1, noise_models=[_six(N=N_SI)] * 2)
