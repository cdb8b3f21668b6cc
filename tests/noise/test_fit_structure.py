"""Structure the five power laws lack, and the statistics of the log-AVAR fit.

Independent truths: the sinusoid AVAR closed form (IEEE Std 952 Annex C, discrete form)
against allantools on a synthesized tone; a first-order moving-average filter whose AVAR
deficit is known in closed form (sigma^2 = N^2/tau - 1.5 M1/tau^2, M1/N^2 = 2 b tau0/(1+b)^2,
research note s. 5.2); Monte Carlo of white noise and random walks drawn with numpy for the
chi-square calibration and the correlation between points.
"""

from __future__ import annotations

import math
import warnings
from types import SimpleNamespace

import allantools
import numpy as np
import pytest

from inertia_cli.noise.allan import allan_deviation
from inertia_cli.noise.fit import fit_avar, fit_noise_model, sinusoid_avar
from inertia_cli.noise.model import NoiseModel
from inertia_cli.noise.synth import synthesize_channel
from inertia_cli.noise.taus import tau_grid


def test_sinusoid_avar_is_the_allan_variance_of_a_sampled_tone() -> None:
    """A 7.3 Hz tone of unit peak amplitude sampled at 100 Hz: allantools' overlapping AVAR
    (an independent implementation) over 2^17 samples equals the discrete Annex C form within
    1 % wherever it is not near a zero of sin^4 (there the record's phase terms dominate)."""
    fs, n, f0 = 100.0, 2**17, 7.3
    y = np.sin(2 * np.pi * f0 * np.arange(n) / fs + 0.4)
    m = np.array([1, 2, 3, 4, 5, 8, 16, 32, 64])
    _, dev, _, _ = allantools.oadev(y, rate=fs, data_type="freq", taus=m / fs)
    expected = sinusoid_avar(m, fs, f0)
    big = expected > 0.05 * expected.max()
    np.testing.assert_allclose(dev[big] ** 2, expected[big], rtol=0.01)
    # the continuous form is its limit for f0 << fs
    np.testing.assert_allclose(sinusoid_avar(np.array([1000]), 1e6, 7.3),
                               np.sin(np.pi * 7.3e-3) ** 4 / (np.pi * 7.3e-3) ** 2, rtol=1e-4)


def _tone_record(seed: int, n: int = 2**21):  # type: ignore[no-untyped-def]
    fs, N, B, A, f0 = 100.0, 0.04, 0.008, 0.5, 20.0
    g = np.random.default_rng(seed)
    ch = NoiseModel.from_coefficients("gyro", N=N, B=B)["gyro_x"]
    y = synthesize_channel(ch, n, fs, rng=g, include_bias=False) + A * np.sin(2 * np.pi * f0 * np.arange(n) / fs + g.uniform(0, 6.3))
    return y, fs, N, B, A, f0


@pytest.mark.slow
def test_a_given_line_is_modelled_and_an_unmodelled_one_is_flagged() -> None:
    """Research note s. 5.1 case: 20 Hz tone (peak 0.5) + white N = 0.04 + flicker B = 0.008 at
    100 Hz, 2^21 samples. With the line given (as the PSD detector reports it), N is within
    1 % and B within 3 of its own standard errors of the truth and the amplitude within 3 %
    (note: N 1.000 +- 0.001, B 1.006 +- 0.049, Omega0 exact). Without it the plain 5-term fit
    is poor and says so, and its N is biased (note: +27 % without a filter term). By default
    the PSD line detector (noise.lines) finds the tone and the fit is adequate."""
    from inertia_cli.model import Recording

    y, fs, N, B, A, f0 = _tone_record(3)
    n = y.size
    m = tau_grid("octave", n, fs, "oadev")
    dev, _ = allan_deviation(y, fs, m)
    f = fit_avar(m / fs, dev**2, m, n, lines=[SimpleNamespace(frequency_hz=f0, amplitude=A)])
    assert f.value["N"] == pytest.approx(N, rel=0.01)
    lo, hi = f.ci68["B"]
    assert abs(f.value["B"] - B) < 3 * (hi - lo) / 2, (f.value["B"], f.ci68["B"])
    assert f.lines[0]["amplitude"] == pytest.approx(A, rel=0.03) and f.lines[0]["detected"]
    rec = Recording(np.arange(n) / fs, {"gyro_x": y}, fs)
    with pytest.warns(Warning, match="poor fit"):
        plain = fit_noise_model(rec, line_alpha=None, cross_check=False)  # no line search
    ch = plain.channels["gyro_x"]
    assert ch.adequacy["verdict"] == "poor" and ch.adequacy["reason"]
    assert abs(ch.value("N") / N - 1) > 0.03
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a modelled line leaves nothing to warn about
        good = fit_noise_model(rec, lines={"gyro_x": [SimpleNamespace(frequency_hz=f0, amplitude=A)]})
    assert good.channels["gyro_x"].adequacy["verdict"] == "adequate"
    assert good.channels["gyro_x"].fit["lines"][0]["amplitude"] == pytest.approx(A, rel=0.03)
    # by default the PSD line detector finds the tone and hands it to the Allan fit
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        auto = fit_noise_model(rec).channels["gyro_x"]
    assert auto.adequacy["verdict"] == "adequate", auto.adequacy["reason"]
    (ln,) = auto.fit["lines"]
    assert ln["frequency_hz"] == pytest.approx(f0, rel=0.01) and ln["amplitude"] == pytest.approx(A, rel=0.05)
    assert auto.value("N") == pytest.approx(N, rel=0.01)


def test_low_pass_filter_is_a_nuisance_term_and_n_stays_unbiased() -> None:
    """MA(1)-filtered white noise (b = 0.18, N = 0.04, normalised so that the white level is
    N^2) plus flicker, 2^20 samples at 100 Hz: the fit uses the negative 1/tau^2 nuisance, its
    coefficient is 1.5 M1 = 3 b tau0 N^2/(1+b)^2 within 3 %, Q is absent with the reason and N
    is within 0.5 % (its own 68 % interval is ~0.1 %). Without the nuisance N comes out ~4 %
    low. Plain white noise never switches the nuisance on (5 records)."""
    fs, n, N, B, b = 100.0, 2**20, 0.04, 0.004, 0.18
    m = tau_grid("octave", n, fs, "oadev")
    ch = NoiseModel.from_coefficients("gyro", B=B)["gyro_x"]
    g = np.random.default_rng(1)
    e = g.standard_normal(n + 1) * N * math.sqrt(fs)
    y = (e[1:] + b * e[:-1]) / (1 + b) + synthesize_channel(ch, n, fs, rng=g, include_bias=False)
    dev, _ = allan_deviation(y, fs, m)
    f = fit_avar(m / fs, dev**2, m, n)
    assert f.short_tau_filter is not None
    assert f.short_tau_filter["c_s2"] == pytest.approx(3 * b / fs * N**2 / (1 + b) ** 2, rel=0.03)
    assert f.status["Q"] == "absent" and "filter" in f.message["Q"]
    assert f.value["N"] == pytest.approx(N, rel=0.005)
    no = fit_avar(m / fs, dev**2, m, n, filter_nuisance=False)
    assert no.value["N"] < 0.98 * N
    for s in range(5):
        w = np.random.default_rng(100 + s).standard_normal(2**16) * N * math.sqrt(fs)
        mm = tau_grid("octave", w.size, fs, "oadev")
        dw, _ = allan_deviation(w, fs, mm)
        assert fit_avar(mm / fs, dw**2, mm, w.size, terms=("Q", "N")).short_tau_filter is None


@pytest.mark.slow
def test_chi2_and_gauss_sd_are_calibrated_on_exact_model_data() -> None:
    """White + random walk, 1 h at 20 Hz, 80 records: the frozen covariance describes the points,
    so chi^2 at the fit averages its dof (14; the mean of 80 chi^2_14 has sd 0.6, 3 sd allowed)
    and the scatter of theta over records matches the median Gauss sd within 25 % (an sd from
    80 records is known to 8 %). Before the finite-record damping of the correlation the
    chi^2 mean was 17.5 and the discrepancy floor switched on in 9 % of records."""
    fs, n, N, K = 20.0, 72000, 2e-3, 2e-4
    m = tau_grid("octave", n, fs, "oadev")
    g = np.random.default_rng(21)
    chi2, dof, th, sd, delta = [], [], [], [], []
    for _ in range(80):
        y = N * math.sqrt(fs) * g.standard_normal(n) + np.cumsum(g.standard_normal(n)) * K / math.sqrt(fs)
        dev, _ = allan_deviation(y, fs, m)
        f = fit_avar(m / fs, dev**2, m, n, terms=("N", "K"))
        chi2.append(f.chi2_no_delta)
        dof.append(f.dof)
        delta.append(f.delta > 0)
        if f.kept == ("N", "K"):
            th.append(f.theta)
            sd.append(np.sqrt(np.diag(f.theta_cov)))
    assert abs(np.mean(chi2) - np.mean(dof)) < 3 * math.sqrt(2 * np.mean(dof) / 80), (np.mean(chi2), np.mean(dof))
    ratio = np.std(th, axis=0, ddof=1) / np.median(sd, axis=0)
    assert np.all((ratio > 0.75) & (ratio < 1.25)), ratio
    assert np.mean(delta) <= 0.06  # the floor's chi^2 test rejects at 1 %; 5 of 80 is 3 sd above


def test_finite_record_correlation_at_the_longest_taus() -> None:
    """Correlation of ln AVAR between the last octave points of 8192-sample records (r = terms
    per averaging length 14, 6, 2, 0): the damped model within the Monte Carlo error of 600
    records (se ~0.04; 0.12 allowed, 3 se), for white noise and a random walk; the undamped
    large-record form is off by 0.24-0.29 at the last pair."""
    from inertia_cli.noise.fit import AvarProblem
    from inertia_cli.noise.fit.log_gls import finite_record_correlation
    from inertia_cli.noise.fit.common import default_edf

    n = 2**13
    m = tau_grid("octave", n, 1.0, "oadev")
    g = np.random.default_rng(5)
    for name, gen in (("N", lambda: g.standard_normal(n)), ("K", lambda: np.cumsum(g.standard_normal(n)))):
        prob = AvarProblem(m / 1.0, np.ones(m.size), m, n, default_edf(), "gyro", True)
        P = prob.correlation((name,), np.array([1.0]), ())
        Pw = finite_record_correlation(P, m, n)
        Y = np.array([np.log(allan_deviation(gen(), 1.0, m)[0] ** 2) for _ in range(600)])
        E = np.corrcoef(Y.T)
        np.testing.assert_allclose(np.diag(Pw, 1)[-4:], np.diag(E, 1)[-4:], atol=0.12)
        assert abs(np.diag(P, 1)[-1] - np.diag(E, 1)[-1]) > 0.15
