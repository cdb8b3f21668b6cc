"""Noise-model fit: closed forms, Monte Carlo against known truth, statuses, read-offs.

Independent truths used here: the IEEE 952 closed-form AVAR curves (exact input must give the
exact coefficients back), the published Gauss-Markov peak constants (0.617 sigma at
1.893 T_c), allantools.oadev (frequency data) as the Allan-variance oracle, and white noise /
random walks drawn with numpy whose coefficients are known by construction.
"""

from __future__ import annotations

import math
from pathlib import Path

import allantools
import numpy as np
import pytest
from allantools import ci as at_ci

from inertia_cli.errors import InsufficientDataError
from inertia_cli.noise.fit import avar_basis, fit_avar, gauss_markov_avar, ieee_points

TWO_LN2_PI = 2 * math.log(2) / math.pi


def edf_allantools(alpha: int, m: int, n: int) -> float:
    """Greenhall EDF of the overlapping AVAR, from allantools (independent of our edf.py).

    allantools leaves one case (alpha = +2 at the longest taus) unimplemented; there it falls
    back to its simple (Howe) EDF.
    """
    try:
        return float(at_ci.edf_greenhall(alpha=alpha, d=2, m=m, N=n, overlapping=True, modified=False))
    except NotImplementedError:
        return float(at_ci.edf_simple(n, m, alpha))


def octave_m(n: int) -> np.ndarray:
    m = 2 ** np.arange(0, int(np.log2((n - 1) / 2)) + 1)
    return m[2 * m < n]


def oavar(y: np.ndarray, fs: float, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    tau, dev, _, _ = allantools.oadev(y, rate=fs, data_type="freq", taus=m / fs)
    return tau, dev**2


def closed_form(tau, Q=0.0, N=0.0, B=0.0, K=0.0, R=0.0):  # type: ignore[no-untyped-def]
    return 3 * Q**2 / tau**2 + N**2 / tau + TWO_LN2_PI * B**2 + K**2 * tau / 3 + R**2 * tau**2 / 2


# --------------------------------------------------------------------------------------
# closed forms
# --------------------------------------------------------------------------------------


def test_basis_matches_ieee952_curve() -> None:
    tau = np.logspace(-2, 4, 13)
    c = dict(Q=1e-6, N=2e-3, B=5e-4, K=3e-5, R=1e-7)
    A = avar_basis(tau)
    theta = np.array([c[k] ** 2 for k in "QNBKR"])
    np.testing.assert_allclose(A @ theta, closed_form(tau, **c), rtol=1e-14)


def test_gauss_markov_avar_peak_and_limits() -> None:
    sigma, tc = 1e-4, 50.0
    tau = np.logspace(-1, 4, 20001) * tc / 10
    adev = np.sqrt(gauss_markov_avar(tau, sigma, tc))
    i = int(np.argmax(adev))
    # published constants (survey 2.0, IEEE 952 Annex C): peak 0.617 sigma at 1.893 T_c
    assert tau[i] / tc == pytest.approx(1.893, rel=2e-3)
    assert adev[i] / sigma == pytest.approx(0.6174, rel=1e-3)
    # tau << T: rate random walk K^2 tau/3 with K^2 = 2 sigma^2/T (also checks the series branch)
    small = np.array([1e-6, 1e-3, 5e-2]) * tc
    np.testing.assert_allclose(gauss_markov_avar(small, sigma, tc), 2 * sigma**2 / tc * small / 3, rtol=0.04)
    # tau >> T: white noise N^2/tau with N^2 = 2 sigma^2 T
    big = np.array([1e3, 1e5]) * tc
    np.testing.assert_allclose(gauss_markov_avar(big, sigma, tc), 2 * sigma**2 * tc / big, rtol=2e-3)
    # the two branches of the shape function join continuously at x = 1e-2
    x = np.array([1e-2 * (1 - 1e-9), 1e-2 * (1 + 1e-9)]) * tc
    v = gauss_markov_avar(x, sigma, tc)
    assert v[0] == pytest.approx(v[1], rel=1e-7)


def test_exact_curve_gives_exact_coefficients() -> None:
    fs, n = 100.0, 2_160_000
    m = octave_m(n)
    tau = m / fs
    truth = dict(N=2e-3, B=5e-4, K=3e-5)
    # an exact curve is not a noisy estimate: fitted without the log-bias correction
    fit = fit_avar(tau, closed_form(tau, **truth), m, n, edf_func=edf_allantools, bias_correct=False)
    for k, v in truth.items():
        assert fit.status[k] == "fitted"
        assert fit.value[k] == pytest.approx(v, rel=1e-6)
    assert fit.status["Q"] == "upper-bound" and fit.status["R"] == "upper-bound"
    assert fit.reduced_chi2 < 1e-10
    assert fit.converged


def test_absent_terms_and_validation() -> None:
    fs, n = 100.0, 100_000
    m = octave_m(n)
    tau = m / fs
    fit = fit_avar(tau, closed_form(tau, N=1e-3), m, n, terms=("N",), edf_func=edf_allantools)
    assert fit.status["N"] == "fitted"
    assert all(fit.status[k] == "absent" for k in "QBKR")
    assert fit.value["B"] == 0.0 and fit.ci68["B"] is None
    with pytest.raises(ValueError, match="gauss_markov"):
        fit_avar(tau, closed_form(tau, N=1e-3), m, n, gauss_markov=3, edf_func=edf_allantools)
    with pytest.raises(InsufficientDataError):
        fit_avar(tau[:3], closed_form(tau[:3], N=1e-3), m[:3], n, edf_func=edf_allantools)


# --------------------------------------------------------------------------------------
# Monte Carlo with numpy-generated white noise and random walk (no flicker needed)
# --------------------------------------------------------------------------------------


def _white_plus_rw(rng: np.random.Generator, n: int, fs: float, N: float, K: float) -> np.ndarray:
    # white rate noise of density N: per-sample sd N sqrt(fs); rate random walk of density K:
    # increments of sd K / sqrt(fs) (docs/conventions.md)
    return N * math.sqrt(fs) * rng.standard_normal(n) + np.cumsum(rng.standard_normal(n)) * K / math.sqrt(fs)


def test_white_plus_random_walk_recovered_with_honest_intervals(rng: np.random.Generator) -> None:
    fs, n = 100.0, 2**19  # 87 min
    N, K = 2e-3, 1e-4
    m = octave_m(n)
    seeds = rng.spawn(24)
    ratios, inside = [], []
    for g in seeds:
        tau, av = oavar(_white_plus_rw(g, n, fs, N, K), fs, m)
        fit = fit_avar(tau, av, m, n, terms=("N", "B", "K"), edf_func=edf_allantools)
        assert fit.status["N"] == "fitted" and fit.status["K"] == "fitted"
        ratios.append((fit.value["N"] / N, fit.value["K"] / K))
        inside.append([fit.ci68[k][0] <= v <= fit.ci68[k][1] for k, v in (("N", N), ("K", K))])
    r = np.array(ratios)
    cover = np.mean(inside, axis=0)
    # relative sd of N is ~1e-3 and of K ~0.15 here; 4 standard errors of the mean over 24
    assert abs(r[:, 0].mean() - 1) < 4 * 1e-3 / math.sqrt(24) + 1e-4
    assert abs(r[:, 1].mean() - 1) < 4 * 0.15 / math.sqrt(24)
    # 68 % intervals: binomial(24, 0.68) lies in [0.45, 0.9] with probability > 0.99
    assert np.all((cover >= 0.45) & (cover <= 0.9)), cover


def test_correlation_model_matches_monte_carlo() -> None:
    """The GLS correlation between octave AVAR points agrees with simulation (white, RW)."""
    from inertia_cli.noise.fit import _Problem

    n, reps = 2**13, 800
    m = octave_m(n)[:9]
    g = np.random.default_rng(5)
    for terms, x, gen in (
        (("N",), np.array([1.0]), lambda: g.standard_normal(n)),
        (("K",), np.array([1.0]), lambda: np.cumsum(g.standard_normal(n))),
    ):
        prob = _Problem(m / 1.0, np.ones(m.size), m, n, edf_allantools, "gyro", True)
        P = prob.correlation(terms, x, ())
        sims = np.array([oavar(gen(), 1.0, m)[1] for _ in range(reps)])
        E = np.corrcoef(sims.T)
        # adjacent octaves: 0.5 (white) and 0.9 (random walk); Monte Carlo se ~ (1-rho^2)/sqrt(reps)
        np.testing.assert_allclose(np.diag(P, 1)[1:], np.diag(E, 1)[1:], atol=0.1)
        np.testing.assert_allclose(np.diag(P, 2)[1:], np.diag(E, 2)[1:], atol=0.12)


def test_short_record_gives_upper_bound_for_k(rng: np.random.Generator) -> None:
    fs, n = 100.0, 2 * 60 * 100  # 2 minutes; K = 3e-5 dominates N = 2e-3 beyond sqrt(3) N/K = 115 s
    N, K = 2e-3, 3e-5
    m = octave_m(n)
    for g in rng.spawn(5):
        tau, av = oavar(_white_plus_rw(g, n, fs, N, K), fs, m)
        fit = fit_avar(tau, av, m, n, edf_func=edf_allantools)
        assert fit.status["N"] == "fitted"
        assert fit.status["K"] == "upper-bound"
        assert "record too short to reach the rate-random-walk region" in fit.message["K"]
        # the bound is a bound: above the truth it cannot see, and finite
        assert math.isfinite(fit.value["K"]) and fit.value["K"] > 0
        assert fit.ci68["K"][0] == 0.0 and fit.ci68["K"][1] <= fit.value["K"]


def test_accel_wording() -> None:
    fs, n = 100.0, 120_000
    m = octave_m(n)
    tau = m / fs
    fit = fit_avar(tau, closed_form(tau, N=1e-3), m, n, edf_func=edf_allantools, kind="accel")
    assert "acceleration-random-walk" in fit.message["K"]


# --------------------------------------------------------------------------------------
# Gauss-Markov
# --------------------------------------------------------------------------------------


def test_gauss_markov_fit_on_closed_form() -> None:
    fs, n = 100.0, 2_000_000
    m = octave_m(n)
    tau = m / fs
    sigma, tc, N = 2e-4, 30.0, 1e-3
    av = N**2 / tau + gauss_markov_avar(tau, sigma, tc)
    fit = fit_avar(tau, av, m, n, terms=("N",), gauss_markov=1, edf_func=edf_allantools, bias_correct=False)
    (gm,) = fit.gauss_markov
    assert gm["sigma"] == pytest.approx(sigma, rel=1e-3)
    assert gm["tau_c_s"] == pytest.approx(tc, rel=1e-3)
    assert fit.value["N"] == pytest.approx(N, rel=1e-4)


# --------------------------------------------------------------------------------------
# classic read-offs
# --------------------------------------------------------------------------------------


def test_ieee_points_exact_on_single_terms_and_biased_on_overlap() -> None:
    tau = np.logspace(-2, 4, 121)  # dense grid, as the MATLAB example uses
    # white noise alone: the -1/2 line through any point is N
    pts = ieee_points(tau, np.sqrt(closed_form(tau, N=2e-3)))
    assert pts["N"][0] == pytest.approx(2e-3, rel=1e-12)
    assert pts["N"][2] == "fitted"
    # nothing slopes like +1/2: K comes back as an upper bound, not a number
    assert pts["K"][2] == "upper-bound"
    # overlapping terms: the plateau read-off overestimates B (survey 6.2: +26 % on this case)
    truth = dict(N=2e-3, B=5e-4, K=3e-5)
    pts = ieee_points(tau, np.sqrt(closed_form(tau, **truth)))
    assert 1.1 < pts["B"][0] / truth["B"] < 1.5
    fs, n = 100.0, 2_160_000
    m = octave_m(n)
    fit = fit_avar(m / fs, closed_form(m / fs, **truth), m, n, edf_func=edf_allantools, bias_correct=False)
    assert fit.value["B"] == pytest.approx(truth["B"], rel=1e-6)


# --------------------------------------------------------------------------------------
# synthesized truth through the team synthesizer (issue 4 acceptance test)
# --------------------------------------------------------------------------------------


def _synth_avar(truth: dict[str, float], n: int, fs: float, m: np.ndarray, seed: int, n_seeds: int) -> np.ndarray:
    """Overlapping AVAR at ``m`` of ``n_seeds`` synthesized series (rows), in batches."""
    from inertia_cli.noise.allan import allan_deviation
    from inertia_cli.noise.model import NoiseModel
    from inertia_cli.noise.synth import synthesize_channel

    ch = NoiseModel.from_coefficients("gyro", **truth)["gyro_x"]
    out = []
    for i, ss in enumerate(np.random.SeedSequence(seed).spawn(n_seeds)):
        y = synthesize_channel(ch, n, fs, rng=np.random.default_rng(ss), include_bias=False)
        dev, _ = allan_deviation(y, fs, m)
        out.append(dev**2)
    return np.array(out)


@pytest.mark.slow
def test_six_hours_n_b_k_bias_and_coverage_over_20_seeds() -> None:
    """Survey 6.2 case: 6 h at 100 Hz, N = 2e-3, B = 5e-4, K = 3e-5 (SI), all visible.

    Default fitter (log-AVAR GLS, covariance frozen after pass 2, docs/fit.md). Over 60 other
    seeds (benchmarks/fit_synthetic.py, 1000-1059) we measured mean ratios 1.000 / 1.016 /
    0.980 (sd 0.0013 / 0.043 / 0.166) and 68 % coverage 63 / 65 / 63 % for N / B / K (the
    replaced model-reweighted fit: 1.000 / 1.012 / 0.951, coverage 65 / 77 / 73 %).

    Mean ratios: the issue's 2 / 5 / 10 % (4.5 / 2.3 / 2.1 standard errors of a 20-seed mean).
    Coverage: the issue's 55-80 % band is applied to the 60 intervals pooled over N, B and K
    (sd of a pooled proportion near 0.65 is 0.06). Each term alone must lie in the 99 %
    binomial range of 20 draws at the coverage measured for K, 0.6: [0.35, 0.85]; a 55-80 %
    band on one term with 20 seeds would fail a correct fitter about one time in four.
    """
    from inertia_cli.noise.taus import tau_grid

    fs, n = 100.0, 6 * 3600 * 100
    truth = dict(N=2e-3, B=5e-4, K=3e-5)
    m = tau_grid("octave", n, fs, "oadev")
    avars = _synth_avar(truth, n, fs, m, seed=952, n_seeds=20)
    ratios = {k: [] for k in truth}
    inside = {k: [] for k in truth}
    for av in avars:
        fit = fit_avar(m / fs, av, m, n)
        for k, v in truth.items():
            ratios[k].append(fit.value[k] / v)
            lo, hi = fit.ci68[k]
            inside[k].append(lo <= v <= hi)
        assert fit.status["N"] == "fitted" and fit.status["B"] == "fitted"
    tol = {"N": 0.02, "B": 0.05, "K": 0.10}
    for k in truth:
        assert abs(np.mean(ratios[k]) - 1) < tol[k], (k, np.mean(ratios[k]))
        assert 0.35 <= np.mean(inside[k]) <= 0.85, (k, np.mean(inside[k]))
    pooled = np.mean([inside[k] for k in truth])
    assert 0.55 <= pooled <= 0.80, pooled


# --------------------------------------------------------------------------------------
# fit_noise_model wiring, ieee-points against the weighted fit, Gauss-Markov on data
# --------------------------------------------------------------------------------------


def _recording(truth: dict[str, float], hours: float, fs: float, seed: int, kinds=("gyro",)):  # type: ignore[no-untyped-def]
    from inertia_cli.noise.model import NoiseModel
    from inertia_cli.noise.synth import synthesize_recording

    models = [NoiseModel.from_coefficients(k, **truth) for k in kinds]
    model = NoiseModel.merge(*models) if len(models) > 1 else models[0]
    return synthesize_recording(model, hours * 3600, fs, rng=np.random.default_rng(seed), noise_only=True)


def test_fit_noise_model_same_from_recording_and_from_allan() -> None:
    from inertia_cli.noise.allan import compute_allan
    from inertia_cli.noise.fit import fit_noise_model

    rec = _recording(dict(N=2e-3, B=5e-4, K=3e-5), 1.0, 50.0, seed=3)
    a = fit_noise_model(rec, channels=["gyro_x", "gyro_z"], source="synth")
    b = fit_noise_model(compute_allan(rec, channels=["gyro_x", "gyro_z"]))
    assert a.channel_names == ("gyro_x", "gyro_z") and a.source == "synth"
    assert a.sample_rate_hz == 50.0 and a.duration_s == pytest.approx(3600.0)
    for name in a.channels:
        for t in "QNBKR":
            assert a.channels[name].terms[t].value == pytest.approx(b.channels[name].terms[t].value, rel=1e-9)
            assert a.channels[name].terms[t].status == b.channels[name].terms[t].status
        fit = a.channels[name].fit
        assert fit["method"] == "weighted" and fit["reduced_chi2"] > 0 and len(fit["taus_used"]) >= 10
    # a dense Allan grid is thinned to one tau per octave (nearly collinear points otherwise
    # make the correlation matrix singular): same points, same answer as the octave grid
    dense = fit_noise_model(compute_allan(rec, taus="log:10", channels=["gyro_x"]))
    ch = dense.channels["gyro_x"]
    assert len(ch.fit["taus_used"]) <= len(a.channels["gyro_x"].fit["taus_used"])
    assert "one per octave" in " ".join(ch.fit["notes"])
    assert ch.value("N") == pytest.approx(a.channels["gyro_x"].value("N"), rel=0.01)
    # the model JSON round-trips through the team schema
    from inertia_cli.noise.model import NoiseModel

    again = NoiseModel.from_dict(a.to_dict())
    assert again.channels["gyro_x"].terms["N"] == a.channels["gyro_x"].terms["N"]


@pytest.mark.slow
def test_ieee_points_biased_where_weighted_fit_is_not() -> None:
    """Survey 6.2: single-point slopes over-estimate B when the terms overlap."""
    from inertia_cli.noise.fit import fit_noise_model

    truth = dict(N=2e-3, B=5e-4, K=3e-5)
    rec = _recording(truth, 6.0, 100.0, seed=11)
    w = fit_noise_model(rec).channels["gyro_x"]
    p = fit_noise_model(rec, method="ieee-points").channels["gyro_x"]
    assert p.fit["method"] == "ieee-points"
    assert p.value("N") == pytest.approx(truth["N"], rel=0.01)
    # B read off the minimum carries the N and K contributions: >= 15 % high (survey: +26 %)
    assert p.value("B") / truth["B"] > 1.15
    # the joint fit is within 3 of its own standard deviations (0.05 relative, survey 6.2)
    assert abs(w.value("B") / truth["B"] - 1) < 0.15
    assert w.terms["B"].ci68[0] < p.value("B")


def test_gauss_markov_fit_on_synthesized_data() -> None:
    from inertia_cli.noise.allan import allan_deviation
    from inertia_cli.noise.model import ChannelNoise, GaussMarkov, Term
    from inertia_cli.noise.synth import synthesize_channel
    from inertia_cli.noise.taus import tau_grid

    fs, n = 50.0, 2 * 3600 * 50
    sigma, tc, N = 3e-4, 20.0, 1e-3
    ch = ChannelNoise("gyro", {"N": Term(N)}, (GaussMarkov(sigma, tc),))
    m = tau_grid("octave", n, fs, "oadev")
    y = synthesize_channel(ch, n, fs, rng=np.random.default_rng(8), include_bias=False)
    dev, _ = allan_deviation(y, fs, m)
    fit = fit_avar(m / fs, dev**2, m, n, terms=("N",), gauss_markov=1)
    (gm,) = fit.gauss_markov
    # 2 h hold ~360 correlation times: sigma to a few %, tau_c to ~10 %
    assert gm["sigma"] == pytest.approx(sigma, rel=0.1)
    assert gm["tau_c_s"] == pytest.approx(tc, rel=0.3)
    assert gm["sigma_ci68"][0] < gm["sigma"] < gm["sigma_ci68"][1]
    assert gm["significant"]
    assert fit.value["N"] == pytest.approx(N, rel=0.02)


# --------------------------------------------------------------------------------------
# CLI wiring (numerics are tested above)
# --------------------------------------------------------------------------------------


def test_cli_fit_outputs_and_exit_codes(cli, fixtures_dir, tmp_path) -> None:  # type: ignore[no-untyped-def]
    import json

    src = fixtures_dir / "recordings" / "static_imu_bench.csv"
    out, yaml, png = tmp_path / "model.json", tmp_path / "imu.yaml", tmp_path / "fit.png"
    r = cli("fit", src, "-o", out, "--export", "kalibr", "--export-file", yaml, "--plot", png, "-q")
    assert r.exit_code == 0, r.stderr
    assert "deg/sqrt(h)" in r.stdout and "upper-bound" in r.stdout
    d = json.loads(out.read_text())
    assert d["schema"] == "inertia.noise-model/1"
    assert set(d["channels"]["gyro_x"]["terms"]) == set("QNBKR")
    assert "gyroscope_noise_density" in yaml.read_text()
    assert png.stat().st_size > 10_000
    # --json on stdout equals the file
    r = cli("fit", src, "--json", "--channels", "gyro_x", "--terms", "N,B,K")
    assert r.exit_code == 0
    j = json.loads(r.stdout)
    assert list(j["channels"]) == ["gyro_x"] and j["channels"]["gyro_x"]["terms"]["Q"]["status"] == "absent"
    # existing output without --force: exit 5, file untouched
    before = out.read_text()
    assert cli("fit", src, "-o", out).exit_code == 5
    assert out.read_text() == before
    assert cli("fit", src, "--method", "slopes").exit_code == 2
    assert cli("fit", src, "--export", "kalibr").exit_code == 2
    assert cli("fit", src, "--method", "ieee-points").exit_code == 0


def test_bootstrap_agrees_with_covariance_where_the_gaussian_approximation_holds() -> None:
    """White + random walk, 1 h at 20 Hz: most points have many degrees of freedom, so the
    bootstrap sd of theta and the GLS one agree; with 40 replicates an sd is known to ~11 %,
    hence the 0.65-1.5 band (3 of its standard errors)."""
    from inertia_cli.errors import UsageError
    from inertia_cli.noise.fit import bootstrap_intervals
    from inertia_cli.noise.taus import tau_grid

    fs, n = 20.0, 72_000
    N, K = 2e-3, 2e-4
    m = tau_grid("octave", n, fs, "oadev")
    g = np.random.default_rng(21)
    tau, av = oavar(_white_plus_rw(g, n, fs, N, K), fs, m)
    fit = fit_avar(tau, av, m, n, terms=("N", "K"))
    assert fit.kept == ("N", "K")
    intervals, th = bootstrap_intervals(fit, m, n, fs, rng=np.random.default_rng(2), n_boot=40)
    assert th.shape == (40, 2)
    sd_boot = th.std(axis=0, ddof=1)
    sd_cov = np.sqrt(np.diag(fit.theta_cov))
    assert np.all((sd_boot / sd_cov > 0.65) & (sd_boot / sd_cov < 1.5)), sd_boot / sd_cov
    # replicates are centred on the fitted values (the fit is unbiased on its own model)
    assert np.all(np.abs(th.mean(axis=0) / fit.theta - 1) < 3 * sd_boot / fit.theta / math.sqrt(40) + 1e-3)
    lo, hi = intervals["N"]
    assert lo < fit.value["N"] < hi
    with pytest.raises(UsageError):
        bootstrap_intervals(fit, m, n, fs, rng=np.random.default_rng(2), n_boot=3)


def test_fit_noise_model_option_errors() -> None:
    from inertia_cli.errors import UsageError
    from inertia_cli.noise.fit import fit_noise_model

    rec = _recording(dict(N=2e-3), 0.2, 50.0, seed=1)
    with pytest.raises(UsageError, match="bootstrap"):
        fit_noise_model(rec, ci="bootstrap")
    with pytest.raises(UsageError, match="method"):
        fit_noise_model(rec, method="slopes")
    with pytest.raises(UsageError, match="terms"):
        fit_noise_model(rec, terms=("N", "X"))
    with pytest.raises(UsageError, match="channels"):
        fit_noise_model(rec, channels=["accel_x"])
    with pytest.raises(UsageError, match="Gauss-Markov"):
        fit_noise_model(rec, method="ieee-points", gauss_markov=1)
    m = fit_noise_model(rec, ci="bootstrap", rng=np.random.default_rng(0), n_boot=12)
    assert m.channels["gyro_x"].fit["ci_method"] == "bootstrap"


def test_gaps_are_warned_about() -> None:
    from inertia_cli.errors import InertiaWarning
    from inertia_cli.model import Gap, Recording
    from inertia_cli.noise.fit import fit_noise_model

    fs, n = 10.0, 20_000
    t = np.arange(n) / fs
    t[10_000:] += 5.0  # a 5 s hole
    y = 1e-3 * math.sqrt(fs) * np.random.default_rng(4).standard_normal(n)
    rec = Recording(t, {"gyro_x": y}, fs, gaps=(Gap(10_000, float(t[9_999]), 5.1),))
    with pytest.warns(InertiaWarning, match="gap"):
        m = fit_noise_model(rec, terms=("N",))
    assert m.channels["gyro_x"].value("N") == pytest.approx(1e-3, rel=0.05)


def test_invalid_option_values_are_usage_errors(cli, fixtures_dir) -> None:  # type: ignore[no-untyped-def]
    """Every bad option value is a UsageError (exit 2) that names the option and the allowed
    values, before any computing; never a bare ValueError (exit 70)."""
    from inertia_cli.errors import ExitCode, UsageError
    from inertia_cli.noise.fit import fit_noise_model

    src = fixtures_dir / "recordings" / "static_imu_bench.csv"
    for gm in ("5", "-1", "3"):
        r = cli("fit", src, "--gauss-markov", gm, "-q")
        assert r.exit_code == ExitCode.USAGE, r.stderr
        assert "--gauss-markov" in r.stderr and "0, 1, 2" in r.stderr
    r = cli("fit", src, "--ci", "bootstrap", "--n-boot", "3", "-q")
    assert r.exit_code == ExitCode.USAGE and "n_boot" in r.stderr
    # option values are checked before the input is read (a missing file would be exit 3)
    for args, text in ((("--gauss-markov", "5"), "--gauss-markov"), (("--method", "slopes"), "weighted, ieee-points"),
                       (("--terms", "N,X"), "--terms"), (("--ci", "jackknife"), "covariance, bootstrap"),
                       (("--method", "ieee-points", "--gauss-markov", "1"), "--gauss-markov")):
        r = cli("fit", "no-such-file.csv", *args, "-q")
        assert r.exit_code == ExitCode.USAGE and text in r.stderr, (args, r.stderr)
    rec = _recording(dict(N=2e-3), 0.2, 50.0, seed=1)
    with pytest.raises(UsageError, match="gauss_markov"):
        fit_noise_model(rec, gauss_markov=True)
    fs, n = 100.0, 100_000
    m = octave_m(n)
    tau = m / fs
    # fit_avar used to drop unknown names silently
    with pytest.raises(UsageError, match="terms: unknown X"):
        fit_avar(tau, closed_form(tau, N=1e-3), m, n, terms=("N", "X"), edf_func=edf_allantools)
    with pytest.raises(UsageError, match="0, 1, 2"):
        fit_avar(tau, closed_form(tau, N=1e-3), m, n, gauss_markov=5, edf_func=edf_allantools)
    with pytest.raises(UsageError, match="expected one of Q, N, B, K, R"):
        avar_basis(tau, ["N", "W"])


def test_cli_fit_checks_every_output_before_reading_or_computing(cli, fixtures_dir, tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """--plot with an unsupported suffix used to fail inside matplotlib after the fit (exit 70).
    Now every output is checked first: the fit is never called (it would raise here)."""
    import inertia_cli.api

    def no_fit(*a, **k):  # type: ignore[no-untyped-def]
        raise AssertionError("the fit ran although an output cannot be written")

    monkeypatch.setattr(inertia_cli.api, "fit", no_fit)
    src = fixtures_dir / "recordings" / "static_imu_bench.csv"
    existing = tmp_path / "exists.json"
    existing.write_text("{}")
    cases = [
        (("--plot", tmp_path / "x.xyz"), 2, ".png, .svg, .pdf"),
        (("--plot", tmp_path / "noplot"), 2, "no suffix"),
        (("--plot", tmp_path / "nodir" / "p.png"), 5, "does not exist"),
        (("-o", existing), 5, "--force"),
        (("-o", tmp_path / "nodir" / "m.json"), 5, "does not exist"),
        (("--export", "kalibr", "--export-file", existing), 5, "--force"),
        (("--export", "yaml", "--export-file", tmp_path / "i.yaml"), 2, "kalibr, openvins, matlab, csv"),
        (("-o", tmp_path / "a.json", "--export", "csv", "--export-file", tmp_path / "a.json"), 2, "same file"),
    ]
    for args, code, text in cases:
        for inp in (src, tmp_path / "missing.csv"):  # checked before the input is even read
            r = cli("fit", inp, *args, "-q")
            assert r.exit_code == code, (args, r.stderr)
            assert text in r.stderr, (args, r.stderr)
    assert existing.read_text() == "{}"
    assert not list(tmp_path.glob("*.xyz")) and not (tmp_path / "i.yaml").exists()


def test_one_avar_basis_and_no_private_imports() -> None:
    """The IEEE 952 basis is written once (noise.model.avar_basis, public); fit uses that one
    and, like the other fit/synth modules and their api functions, imports no private name
    (``_x``) from another module."""
    import ast

    import inertia_cli
    from inertia_cli.noise import fit as fit_mod
    from inertia_cli.noise import model as model_mod

    assert fit_mod.avar_basis is model_mod.avar_basis
    tau = np.array([0.5, 2.0, 40.0])
    ch = model_mod.ChannelNoise("gyro", {k: model_mod.Term(v) for k, v in dict(Q=1e-3, N=2e-3, B=3e-4, K=5e-5, R=1e-6).items()})
    np.testing.assert_allclose(ch.avar(tau), closed_form(tau, 1e-3, 2e-3, 3e-4, 5e-5, 1e-6), rtol=1e-14)
    np.testing.assert_allclose(ch.avar(tau.reshape(3, 1)).ravel(), ch.avar(tau), rtol=0)
    pkg = Path(inertia_cli.__file__).parent
    mine = [str(f.relative_to(pkg)) for f in sorted((pkg / "noise" / "fit").glob("*.py"))]
    mine += ["noise/synth.py", "noise/model.py", "noise/export.py", "report/fit_plot.py",
            "report/text.py", "api.py"]
    for rel in mine:
        for node in ast.walk(ast.parse((pkg / rel).read_text())):
            if not isinstance(node, ast.ImportFrom) or node.level == 0:
                continue
            if rel == "api.py" and node.module not in ("noise.fit", "noise.synth", "noise.model", "noise.export"):
                continue  # other sections of api.py belong to other owners
            private = [a.name for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
            assert not private, f"{rel}:{node.lineno} imports private {private} from {node.module}"


def test_fit_noise_model_source_comes_from_the_recording() -> None:
    """fit_noise_model(recording) used to leave the model's source null."""
    import dataclasses

    from inertia_cli.model import RecordingMeta
    from inertia_cli.noise.fit import fit_noise_model

    rec = _recording(dict(N=2e-3), 0.1, 50.0, seed=2)
    rec = dataclasses.replace(rec, meta=RecordingMeta(source="bench/run7.h5"))
    assert fit_noise_model(rec, terms=("N",)).source == "bench/run7.h5"
    assert fit_noise_model(rec, terms=("N",), source="given").source == "given"
    assert fit_noise_model(dataclasses.replace(rec, meta=RecordingMeta()), terms=("N",)).source is None


def test_upper_bound_value_and_ci68_follow_the_documented_rule(rng: np.random.Generator) -> None:
    """docs/noise-model.md: an upper-bound term's value is its profile 95 % bound (the largest
    value the data allow at Delta chi^2 = 2.71, the other terms refitted) and ci68 = [0, the
    profile 68 % upper end]: 0 = ci68[0] < ci68[1] <= value (the value the model uses with the
    other bounds, ``joint_bound``, is separate: tests/noise/test_fit_bounds.py). A 95 % bound on a term that is
    present but too weak to detect lies above the truth in >= 95 % of records: K = 3e-5 in
    2-minute records (unseen, test_short_record_gives_upper_bound_for_k), 20 records: at
    least 17 bounds above the truth (P(X <= 16 | n = 20, p = 0.95) = 1.6 %).
    ieee-points bounds: ci68 = [0, value]. (This replaces a check of the old Gaussian rule
    value^2 = theta + 1.645 s.)"""
    fs, n = 100.0, 2 * 60 * 100
    m = octave_m(n)
    above = 0
    for g in rng.spawn(20):
        tau, av = oavar(_white_plus_rw(g, n, fs, 2e-3, 3e-5), fs, m)
        fit = fit_avar(tau, av, m, n, edf_func=edf_allantools)
        bounds = [k for k in "QNBKR" if fit.status[k] == "upper-bound"]
        assert "K" in bounds
        for k in bounds:
            lo, hi = fit.ci68[k]
            assert lo == 0.0 and 0 < hi <= fit.value[k]
        above += fit.value["K"] >= 3e-5
    assert above >= 17, above
    pts = ieee_points(tau, np.sqrt(av), 0.9 * np.sqrt(av), 1.1 * np.sqrt(av))
    ub = [k for k, p in pts.items() if p[2] == "upper-bound"]
    assert ub  # white + random walk only: no slope -1 part (Q) at least
    for k in ub:
        assert pts[k][1] == (0.0, pts[k][0])


def test_fit_diagnostics_psd_is_the_team_welch_psd() -> None:
    """The plot's measured PSD comes from noise.psd.welch_psd (one Welch implementation), two-
    sided: white rate noise of IEEE N has S = N^2 (docs/conventions.md). 139 half-overlapping
    Hann segments give each bin ~260 degrees of freedom (relative sd 9 %); the mean over 255
    bins (neighbours correlated by the window, ~170 independent) has sd ~0.7 %: 3 % is 4 sd."""
    from inertia_cli.noise.fit import fit_recording
    from inertia_cli.noise.psd import welch_psd

    N = 2e-3
    rec = _recording(dict(N=N), 0.2, 50.0, seed=5)  # 36 000 samples
    run = fit_recording(rec, terms=("N",), diagnostics=True)
    f, s = run.psd["gyro_x"]
    f2, s2 = welch_psd(rec.channels["gyro_x"], 50.0, segment_samples=512)
    np.testing.assert_array_equal(f, f2[1:-1])
    np.testing.assert_allclose(s, s2[1:-1], rtol=1e-12)
    assert s.size == 255 and np.mean(s) / N**2 == pytest.approx(1.0, abs=0.03)
    import inertia_cli.noise.fit as fit_mod

    assert not hasattr(fit_mod, "welch_psd_two_sided")
