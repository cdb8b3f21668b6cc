"""Spectral line detector (noise/lines.py): detection, amplitude, kind, false-alarm rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from inertia_cli.errors import InputDataError, InsufficientDataError
from inertia_cli.noise.lines import LineDetector, SpectralLine, detect_lines, line_segment_samples
from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term
from inertia_cli.noise.synth import synthesize_channel

FS = 100.0


def test_sinusoid_frequency_amplitude_and_kind(rng) -> None:
    """A 7.3 Hz sinusoid of peak amplitude A = N (a tenth of the per-sample noise) in 2 h of
    white noise: the excess-power estimate of A has a relative sd of about 0.5 % here (the
    background's scatter over five ordinates against a line 15x above it); 3 % is asked. The
    frequency resolution is fs / L = 0.012 Hz; the centroid is asked within 0.2 % (0.015 Hz)."""
    N, n = 2e-3, 720_000
    t = np.arange(n) / FS
    y = N * math.sqrt(FS) * rng.normal(size=n) + N * np.sin(2 * np.pi * 7.3 * t + 1.0)
    lines = detect_lines(y, FS)
    assert len(lines) == 1, lines
    ln = lines[0]
    assert ln.kind == "line"
    assert ln.frequency_hz == pytest.approx(7.3, rel=2e-3)
    assert ln.amplitude == pytest.approx(N, rel=0.03)
    assert ln.rms == pytest.approx(ln.amplitude / math.sqrt(2))
    assert ln.f_lo_hz < 7.3 < ln.f_hi_hz and ln.p_value < 1e-12 and ln.snr > 5


def test_narrow_band_noise_is_a_hump(rng) -> None:
    """AR(2) noise resonant at 20 Hz with a 1 Hz bandwidth (like the ADIS16405 gyro z hump) is
    found and called a hump; its 'amplitude' is the equivalent sinusoid's, sqrt(2) x its rms.
    The excess is summed only where it stands 2 sd above the background, so the Lorentzian
    skirts of a hump are missed: measured 17 % low in amplitude here (docs/psd-fit.md: hump
    amplitudes are low by up to ~20 %). Asked: between 0.7 and 1.0 of the AR(2) rms x sqrt 2."""
    from scipy.signal import lfilter

    n = 720_000
    r, f0 = math.exp(-math.pi * 1.0 / FS), 20.0
    a = [1.0, -2 * r * math.cos(2 * math.pi * f0 / FS), r * r]
    drive = 0.002 * rng.normal(size=n)
    hump = lfilter([1.0], a, drive)
    y = 0.02 * rng.normal(size=n) + hump
    lines = detect_lines(y, FS)
    humps = [ln for ln in lines if abs(ln.frequency_hz - f0) < 1.0]
    assert len(humps) == 1 and humps[0].kind == "hump", lines
    # variance of the AR(2) process, from its impulse response
    h = lfilter([1.0], a, np.r_[1.0, np.zeros(20_000)])
    rms = 0.002 * math.sqrt(float(np.sum(h**2)))
    assert 0.7 < humps[0].amplitude / math.sqrt(2) / rms <= 1.0


def test_clean_channels_give_no_line() -> None:
    """White, flicker and random-walk channels of 2^20 samples (one seed each): no line."""
    for terms in ({"N": 1e-3}, {"N": 1e-3, "B": 3e-3}, {"N": 1e-3, "K": 5e-4}):
        y = synthesize_channel(ChannelNoise("gyro", {k: Term(v) for k, v in terms.items()}), 1 << 20, FS,
                               rng=np.random.default_rng(11))
        assert detect_lines(y, FS) == [], terms


def test_chunked_detector_equals_one_call(rng) -> None:
    n = 300_000
    y = rng.normal(size=(n, 2)) + 0.05 * np.sin(2 * np.pi * 3.0 * np.arange(n) / FS)[:, None]
    L = line_segment_samples(n, FS)
    whole = LineDetector(FS, L)
    whole.update(y)
    parts = LineDetector(FS, L)
    for a in range(0, n, 77_777):
        parts.update(y[a:a + 77_777])
    A, B = whole.finish(), parts.finish()
    assert len(A[0]) == len(B[0]) == 1
    assert A[0][0].frequency_hz == pytest.approx(B[0][0].frequency_hz, rel=1e-9)
    assert A[0][0].amplitude == pytest.approx(B[0][0].amplitude, rel=1e-5)


def test_segment_length_and_short_records() -> None:
    assert line_segment_samples(2_160_000, 100.0) == 8192  # ~100 s
    assert line_segment_samples(4_320_000, 400.0) == 32768
    assert line_segment_samples(10_000, 100.0) == 512  # at most n/16
    with pytest.raises(InsufficientDataError):
        line_segment_samples(200, 100.0)


def test_spectral_line_json_round_trip_and_strict_parsing() -> None:
    ln = SpectralLine(19.7, 6e-3, "hump", 1e-20, 11.3, 17.2, 22.1, (5.9e-3, 6.1e-3), 0.3)
    d = ln.to_dict()
    assert d["rms"] == pytest.approx(6e-3 / math.sqrt(2))
    assert SpectralLine.from_dict(d) == ln
    ch = ChannelNoise("gyro", {"N": Term(1e-3)}, lines=(ln,), cross_check={"N": {"avar": 1e-3, "psd": 1e-3,
                                                                                 "ratio": 1.0, "agree": True}})
    back = NoiseModel.from_dict(NoiseModel({"gyro_z": ch}).to_dict())
    assert back.channels["gyro_z"].lines == (ln,) and back.channels["gyro_z"].cross_check["N"]["agree"]
    with pytest.raises(InputDataError, match="frequency_hz"):
        SpectralLine.from_dict({"amplitude": 1.0})
    with pytest.raises(InputDataError, match="unknown key"):
        SpectralLine.from_dict({"frequency_hz": 1.0, "amplitude": 1.0, "phase": 0})
    with pytest.raises(InputDataError, match="amplitude"):
        SpectralLine(1.0, -1.0)
    with pytest.raises(InputDataError, match="kind"):
        SpectralLine(1.0, 1.0, "tone")  # type: ignore[arg-type]
    with pytest.raises(InputDataError, match="lines"):
        NoiseModel.from_dict({"schema": "inertia.noise-model/1",
                              "channels": {"gyro_x": {"kind": "gyro", "terms": {"N": 1e-3}, "lines": {}}}})


@pytest.mark.slow
def test_false_alarm_rate_over_many_clean_channels() -> None:
    """Family-wise false-alarm rate, alpha = 1 %, over 300 clean channels of 2^18 samples:
    white, flicker + white, random walk + white, N + B + K, and white noise rounded like a MEMS
    ADC (LSB = 1 and 2.5 x the noise sd). Measured over 2400 channels (docs/psd-fit.md):
    0.25-1.0 % per type, 0.5 % pooled. Allowed: at most 8 of the 300 (a rate of 1 % gives 3,
    sd 1.7; 8 is 3 sd above)."""
    n, N = 1 << 18, 1e-3
    sig = N * math.sqrt(FS)
    rng = np.random.default_rng(2024)
    kinds = [{"N": N}, {"N": N, "B": 3 * N}, {"N": N, "K": 0.5 * N}, {"N": N, "B": 0.3 * N, "K": 0.03 * N}]
    false = 0
    total = 0
    for terms in kinds:
        ys = synthesize_channel(ChannelNoise("gyro", {k: Term(v) for k, v in terms.items()}), n, FS,
                                rng=rng, n_series=50)
        for y in ys:
            false += len(detect_lines(y, FS)) > 0
            total += 1
    white = synthesize_channel(ChannelNoise("gyro", {"N": Term(N)}), n, FS, rng=rng, n_series=100)
    for k, y in enumerate(white):
        lsb = sig if k < 50 else 2.5 * sig
        false += len(detect_lines(np.round(y / lsb) * lsb, FS)) > 0
        total += 1
    assert total == 300
    assert false <= 8, false
