"""PSD fit (noise/fit/psd.py), spectral lines in the fit, the Allan/PSD cross-check (issue 10).

Truth: records synthesized by the team synthesizer with known coefficients (its AVAR and PSD
are exact, docs/noise-model.md 4.1), closed forms, and the ADIS16405 records (skipped when
../shared is absent)."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from inertia_cli.errors import InsufficientDataError, UsageError
from inertia_cli.model import Recording
from inertia_cli.noise.fit import fit_noise_model
from inertia_cli.noise.fit.cross_check import cross_check
from inertia_cli.noise.fit.psd import fit_channel_spectrum, material_lines, slope_variance
from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term
from inertia_cli.noise.spectral_pass import SpectralAccumulator, spectra_of_recording
from inertia_cli.noise.synth import synthesize_channel, synthesize_recording

FS = 100.0
TRUTH = {"gyro": {"N": 2e-3, "B": 5e-4, "K": 3e-5}, "accel": {"N": 1e-3, "B": 2e-4, "K": 1e-5}}
LINE_HZ, LINE_AMP = 7.3, 2e-3


@pytest.fixture(scope="module")
def six_hours():
    """6 h at 100 Hz, N + B + K on every axis, a 7.3 Hz sinusoid of peak amplitude 2e-3 rad/s
    (a tenth of the per-sample white noise) added to gyro_x; both fits of it."""
    model = NoiseModel.merge(NoiseModel.from_coefficients("gyro", **TRUTH["gyro"]),
                             NoiseModel.from_coefficients("accel", **TRUTH["accel"]))
    rec = synthesize_recording(model, 6 * 3600.0, FS, rng=np.random.default_rng(20261010), noise_only=True)
    chans = dict(rec.channels)
    t = np.arange(rec.n_samples) / FS
    chans["gyro_x"] = chans["gyro_x"] + LINE_AMP * np.sin(2 * np.pi * LINE_HZ * t + 0.4)
    rec = Recording.from_uniform(chans, FS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        default = fit_noise_model(rec)
        psd = fit_noise_model(rec, method="psd")
    return rec, default, psd


def test_psd_fit_recovers_n_b_k_of_six_hours(six_hours) -> None:
    """Issue 10 acceptance: median ratio to truth over the six axes within 5 % (N), 25 % (B),
    35 % (K). Measured spread of one channel's ratio (60 channels, docs/psd-fit.md): sd
    0.0007 (N), 0.045 (B), 0.18 (K); the median of six has about 1.25 sd / sqrt(6): 0.0004,
    0.023, 0.09, so the issue's thresholds are > 100, 11 and 3.8 of those (the seed is
    fixed). Upper-bound terms enter with their bound (K is fitted on 2 of the 6 axes here)."""
    _, _, psd = six_hours
    for term, tol in (("N", 0.05), ("B", 0.25), ("K", 0.35)):
        ratios = [ch.terms[term].value / TRUTH[ch.kind][term] for ch in psd.channels.values()]
        assert abs(np.median(ratios) - 1) < tol, (term, ratios)
    for name, ch in psd.channels.items():
        assert ch.fit["method"] == "psd"
        assert ch.terms["N"].status == "fitted" and ch.terms["B"].status == "fitted", name
        assert ch.terms["Q"].status == "upper-bound" and ch.terms["R"].status == "upper-bound", name
        for t in ch.terms.values():
            assert math.isfinite(t.value) and (t.ci68 is None or all(math.isfinite(c) for c in t.ci68))


def test_7p3_hz_line_found_and_no_more_than_one_spurious(six_hours) -> None:
    """Within 1 % in frequency and 15 % in amplitude; at most one other line over the six
    channels (family-wise false-alarm rate 1 % per channel, so 0.06 expected)."""
    _, default, _ = six_hours
    gx = default.channels["gyro_x"].lines
    near = [ln for ln in gx if abs(ln.frequency_hz - LINE_HZ) < 0.01 * LINE_HZ]
    assert len(near) == 1, gx
    ln = near[0]
    assert ln.kind == "line"
    assert abs(ln.amplitude / LINE_AMP - 1) < 0.15, ln
    assert ln.p_value < 1e-6 and ln.amplitude_ci68[0] <= ln.amplitude <= ln.amplitude_ci68[1]
    spurious = sum(len(ch.lines) for ch in default.channels.values()) - 1
    assert spurious <= 1, {n: ch.lines for n, ch in default.channels.items()}
    # the line is reported in the JSON and survives a file round trip
    d = json.loads(json.dumps(default.to_dict()))
    assert d["channels"]["gyro_x"]["lines"][0]["frequency_hz"] == pytest.approx(ln.frequency_hz)
    assert NoiseModel.from_dict(d) == default


def test_cross_check_agrees_on_exact_model_data(six_hours) -> None:
    """On synthesized data the Allan and PSD fits must agree on N, B and K on every axis
    (|z| <= 3; measured false-disagreement rate < 1 % per term, docs/psd-fit.md)."""
    _, default, psd = six_hours
    for name, ch in default.channels.items():
        cc = ch.cross_check
        assert cc is not None and set(cc) >= {"N", "B", "K"}, name
        for term in ("N", "B", "K"):
            e = cc[term]
            assert e["agree"], (name, term, e)
            assert e["psd"] == pytest.approx(psd.channels[name].terms[term].value, rel=1e-9)
            assert e["ratio"] == pytest.approx(e["psd"] / e["avar"])
            assert set(e) >= {"avar", "psd", "ratio", "agree"}


def test_cross_check_flags_a_disagreement() -> None:
    """The test itself: two fitted values 10 % apart with 1 % intervals disagree; an upper
    bound far above a fitted value agrees; two bounds agree."""
    def ch(n, n_ci, k, k_status):
        return ChannelNoise("gyro", {"N": Term(n, n_ci, "fitted"), "K": Term(k, (0.0, k), k_status)})

    a = ch(1.0, (0.99, 1.01), 1e-3, "upper-bound")
    b = ch(1.1, (1.09, 1.11), 1e-5, "fitted")
    cc = cross_check(a, b)
    assert not cc["N"]["agree"] and cc["N"]["z"] > 3
    assert cc["K"]["agree"] and cc["K"]["avar_status"] == "upper-bound"
    assert set(cc) == {"N", "K"}  # absent terms are left out
    assert cross_check(a, a)["N"]["agree"]


def test_too_short_record_gives_bounds_with_reasons_never_nan() -> None:
    """2 min at 100 Hz of white + flicker + random walk: the long-tau terms are bounds with a
    message, every number finite, the JSON has no NaN."""
    ch = ChannelNoise("gyro", {"N": Term(2e-3), "B": Term(5e-4), "K": Term(3e-5)})
    y = synthesize_channel(ch, 12_000, FS, rng=np.random.default_rng(5))
    rec = Recording.from_uniform({"gyro_x": y}, FS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = fit_noise_model(rec, method="psd")
    c = m.channels["gyro_x"]
    assert c.terms["N"].status == "fitted"
    for t in ("K", "R", "Q"):
        assert c.terms[t].status == "upper-bound" and c.terms[t].message, t
    assert "record too short" in c.terms["K"].message
    assert "NaN" not in json.dumps(m.to_dict())
    for t in c.terms.values():
        assert math.isfinite(t.value)
    tiny = Recording.from_uniform({"gyro_x": y[:20]}, FS)
    with pytest.raises(InsufficientDataError):
        fit_noise_model(tiny, method="psd")


def test_sensor_low_pass_filter_neither_biases_n_nor_fakes_q() -> None:
    """White noise through an MA(1) output filter, b = 0.18 (the ADIS16405's: its PSD falls to
    (1 - b)^2 / (1 + b)^2 = 0.48 of the low-frequency level at Nyquist, research note s. 5.2).

    N must be the low-frequency level sigma (1 + b) / sqrt(fs) (1e6 samples give it to 0.1 %;
    0.5 % asked), Q an upper bound, and the filter nuisance must give the Nyquist deficit
    1 - 0.48 = 0.517 (its scatter is ~0.01; 0.03 asked)."""
    b, sigma, n = 0.18, 0.02, 1_000_000
    e = np.random.default_rng(9).normal(size=n + 1) * sigma
    y = e[1:] + b * e[:-1]
    acc = SpectralAccumulator(FS, n)
    acc.update(y)
    fit = fit_channel_spectrum(acc.finish()[0])
    n_true = sigma * (1 + b) / math.sqrt(FS)
    assert fit.value["N"] / n_true == pytest.approx(1.0, abs=0.005)
    assert fit.status["Q"] == "upper-bound" and "low-pass" in fit.message["Q"]
    deficit = 4.0 * fit.filter_theta * FS / fit.value["N"] ** 2
    assert deficit == pytest.approx(1 - (1 - b) ** 2 / (1 + b) ** 2, abs=0.03)
    assert any("low-pass" in note for note in fit.notes)
    assert fit.fit_info()["filter_nuisance"] > 0


def test_a_steeper_roll_off_is_left_out() -> None:
    """A 6th-order low-pass at 30 Hz (not MA(1)-shaped) is cut off by the roll-off rule: the
    top octave is left out and N stays within 1 % of the white level."""
    from scipy.signal import butter, sosfiltfilt

    n, sigma = 1_000_000, 0.02
    e = np.random.default_rng(4).normal(size=n) * sigma
    y = sosfiltfilt(butter(6, 30.0, fs=FS, output="sos"), e)
    acc = SpectralAccumulator(FS, n)
    acc.update(y)
    fit = fit_channel_spectrum(acc.finish()[0])
    assert fit.value["N"] / (sigma / math.sqrt(FS)) == pytest.approx(1.0, abs=0.01)
    assert fit.f_max_hz <= 25.0 and fit.status["Q"] == "upper-bound"
    assert any("left out of the fit" in note for note in fit.notes)


def test_ramp_from_the_rate_slope(rng) -> None:
    """R is the least-squares slope of the rate: a ramp of 2e-6 per s under white noise (se of
    the slope sqrt(12 N^2 / T^3) = 2.9e-8 here) is fitted within 3 se, and N is untouched."""
    n, N = 360_000, 2e-3
    t = np.arange(n) / FS
    acc = SpectralAccumulator(FS, n, line_alpha=None)
    acc.update(N * math.sqrt(FS) * rng.normal(size=n) + 2e-6 * t)
    fit = fit_channel_spectrum(acc.finish()[0], terms=("N", "R"))
    se = math.sqrt(12 * N**2 / (n / FS) ** 3)
    assert fit.slope_se == pytest.approx(se, rel=0.05)
    assert fit.status["R"] == "fitted" and abs(fit.value["R"] - 2e-6) < 3 * se
    assert fit.value["N"] / N == pytest.approx(1.0, abs=0.01)  # the ramp's f^-2 is neither N nor K


def test_no_ramp_false_detection_rate(rng) -> None:
    """Without a ramp R is ``fitted`` only when |slope| >= 1.96 se: in 5 % of records.
    Over 200 white-noise records of 2^14 samples, the count of false R is binomial(200, 0.05):
    mean 10, sd 3.1; allowed 0-22 (4 sd). Every bound is finite and positive."""
    n, N = 1 << 14, 2e-3
    y = N * math.sqrt(FS) * rng.normal(size=(n, 200))
    acc = SpectralAccumulator(FS, n, line_alpha=None)
    acc.update(y)
    fitted = 0
    for spec in acc.finish():
        fit = fit_channel_spectrum(spec, terms=("N", "R"))
        fitted += fit.status["R"] == "fitted"
        assert math.isfinite(fit.value["R"]) and fit.value["R"] > 0
    assert fitted <= 22, fitted


def test_slope_variance_closed_forms() -> None:
    """Var of the least-squares slope over T: 12 N^2/T^3 (white), 6 K^2/(5 T) (random walk:
    the Wiener-process result), both from the same spectral integral the code uses."""
    T = 1000.0
    assert slope_variance(T, N=1.0) == pytest.approx(12 / T**3, rel=1e-12)
    assert slope_variance(T, K=1.0) == pytest.approx(6 / (5 * T), rel=1e-4)
    # flicker: scale-free, Var ~ B^2 / T^2
    assert slope_variance(4 * T, B=1.0) == pytest.approx(slope_variance(T, B=1.0) / 16, rel=1e-12)


def test_accumulator_in_chunks_equals_one_pass(rng) -> None:
    ch = ChannelNoise("gyro", {"N": Term(1e-3), "K": Term(1e-4)})
    y = synthesize_channel(ch, 200_000, FS, rng=rng, n_series=2).T
    rec = Recording.from_uniform({"gyro_x": y[:, 0], "gyro_y": y[:, 1]}, FS)
    chunked = spectra_of_recording(rec, ["gyro_x", "gyro_y"], chunk_samples=33_333)
    whole = spectra_of_recording(rec, ["gyro_x", "gyro_y"], chunk_samples=200_000)
    for name in ("gyro_x", "gyro_y"):
        a, b = fit_channel_spectrum(chunked[name]), fit_channel_spectrum(whole[name])
        for t in ("N", "K", "B"):
            assert a.value[t] == pytest.approx(b.value[t], rel=1e-4)
        assert chunked[name].slope == pytest.approx(whole[name].slope, rel=1e-9, abs=1e-15)
        assert chunked[name].mean == pytest.approx(float(np.mean(rec.channels[name])), rel=1e-12, abs=1e-15)


def test_material_lines_selects_lines_that_move_the_allan_curve() -> None:
    """A line is passed to the Allan fit when its AVAR bump is >= 5 % of the noise AVAR."""
    from inertia_cli.noise.lines import SpectralLine

    n, N = 400_000, 2e-3
    t = np.arange(n) / FS
    y = N * math.sqrt(FS) * np.random.default_rng(2).normal(size=n)
    y = y + 0.02 * np.sin(2 * np.pi * 0.5 * t) + 0.002 * np.sin(2 * np.pi * 20.0 * t)
    acc = SpectralAccumulator(FS, n)
    acc.update(y)
    fit = fit_channel_spectrum(acc.finish()[0])
    freqs = sorted(round(ln.frequency_hz, 1) for ln in fit.spectral_lines)
    assert freqs == [0.5, 20.0]
    # 0.5 Hz, 0.02: bump 0.525 x 4e-4 against N^2/tau = 4e-6 / 0.74 s -> 40x; 20 Hz, 0.002: 0.5 %
    assert [round(ln.frequency_hz, 1) for ln in material_lines(fit)] == [0.5]
    assert isinstance(fit.spectral_lines[0], SpectralLine)


def test_method_psd_needs_the_samples_and_refuses_gauss_markov(six_hours) -> None:
    from inertia_cli.noise.allan import compute_allan

    rec, _, _ = six_hours
    with pytest.raises(UsageError, match="gauss-markov"):
        fit_noise_model(rec, method="psd", gauss_markov=1)
    small = Recording.from_uniform({"gyro_x": rec.channels["gyro_x"][:50_000]}, FS)
    with pytest.raises(UsageError, match="recording"):
        fit_noise_model(compute_allan(small), method="psd")


def test_psd_model_is_taken_by_synth(six_hours, tmp_path) -> None:
    """The PSD fit writes the same inertia.noise-model/1 JSON: it loads and synthesizes."""
    from inertia_cli.noise.model import load_noise_model, save_noise_model

    _, _, psd = six_hours
    p = save_noise_model(psd, tmp_path / "psd.json")
    back = load_noise_model(p)
    assert back == psd
    rec = synthesize_recording(back, 60.0, FS, rng=np.random.default_rng(1), noise_only=True)
    assert rec.n_samples == 6000


# -----------------------------------------------------------------------------------------
# Monte Carlo (slow)
# -----------------------------------------------------------------------------------------


@pytest.mark.slow
def test_psd_intervals_coverage_and_cross_check_false_alarms() -> None:
    """60 records of 1 h at 100 Hz (N = 2e-3, B = 5e-4, K = 1e-4, all visible), both fits.

    Coverage of the 68 % intervals (upper-bound terms by their [0, ci68] interval): measured
    over 300 channels 66 / 66 / 54 % for N / B / K (docs/psd-fit.md). With 60 records a
    proportion near 0.62 has sd 0.063: each term must lie in [0.40, 0.85] (3.5 sd below the
    lowest measured value) and the pooled 180 intervals in [0.52, 0.78]. Cross-check: the
    false-disagreement rate over the 180 (term, record) pairs must be <= 3/180 (the |z| > 3
    test ignores the positive correlation of the two fits, so it is rare).
    """
    truth = {"N": 2e-3, "B": 5e-4, "K": 1e-4}
    ch = ChannelNoise("gyro", {k: Term(v) for k, v in truth.items()})
    n = 360_000
    inside = {k: [] for k in truth}
    disagree = 0
    for seed in range(6):
        y = synthesize_channel(ch, n, FS, rng=np.random.default_rng(100 + seed), n_series=10)
        for s in range(10):
            rec = Recording.from_uniform({"gyro_x": y[s]}, FS)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = fit_noise_model(rec, terms=("N", "B", "K"), line_alpha=None)
            c = m.channels["gyro_x"]
            for k, v in truth.items():
                lo, hi = c.cross_check[k]["psd_ci68"]
                inside[k].append(lo <= v <= hi)
                disagree += not c.cross_check[k]["agree"]
    for k in truth:
        assert 0.40 <= np.mean(inside[k]) <= 0.85, (k, np.mean(inside[k]))
    pooled = np.mean([x for v in inside.values() for x in v])
    assert 0.52 <= pooled <= 0.78, pooled
    assert disagree <= 3, disagree


def _real_data_dir():  # type: ignore[no-untyped-def]
    """../shared/data/real beside the repository, else /work/shared/data/real; None if absent."""
    from pathlib import Path

    for base in (Path(__file__).resolve().parents[2].parent / "shared", Path("/work/shared")):
        if (base / "data" / "real").is_dir():
            return base / "data" / "real"
    return None


@pytest.mark.slow
def test_adis16405_psd_n_within_15_percent_of_allan_and_lines() -> None:
    """ADIS16405 units 2 and 3: N from the PSD within 15 % of N from the Allan fit on every
    channel; the gyro_z hump near 20 Hz and an accelerometer line near 0.55 Hz on every
    accelerometer axis (research note s. 5.1: 0.565 Hz on unit 2)."""
    from inertia_cli.io import read_recording

    real = _real_data_dir()
    if real is None:
        pytest.skip("the shared real-data folder is not available")
    for unit in (2, 3):
        path = real / f"adis16405_imu{unit}.csv.gz"
        if not path.exists():
            pytest.skip(f"{path} is not available")
        rec = read_recording(path, columns="gyro_x=gx_deg_s,gyro_y=gy_deg_s,gyro_z=gz_deg_s,accel_x=ax_g,"
                             "accel_y=ay_g,accel_z=az_g", gyro_unit="deg/s", accel_unit="g", quiet=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = fit_noise_model(rec)
        for name, ch in m.channels.items():
            ratio = ch.cross_check["N"]["ratio"]
            assert 0.85 < ratio < 1.15, (unit, name, ratio)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p = fit_noise_model(rec, method="psd")
        # the sensor's output filter and the 20 Hz hump must not pass for quantization
        assert all(ch.terms["Q"].status == "upper-bound" for ch in p.channels.values()), unit
        gz = m.channels["gyro_z"].lines
        assert any(15 < ln.frequency_hz < 25 and ln.kind == "hump" for ln in gz), gz
        for name in ("accel_x", "accel_y", "accel_z"):
            assert any(0.5 < ln.frequency_hz < 0.6 for ln in m.channels[name].lines), (unit, name)
