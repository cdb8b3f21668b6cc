"""Multiscale PSD estimator (noise/logpsd.py, noise/welch_stream.py): expected ordinates, dof,
chunking. Truth: the synthesizer's exact processes (docs/noise-model.md 4.1), closed forms and
an independent frequency-domain integral."""

from __future__ import annotations

import numpy as np
import pytest

from inertia_cli.errors import InsufficientDataError
from inertia_cli.noise.logpsd import MultiscalePsd, _unit_ordinates, default_segment_samples, ramp_ordinates, term_ordinates
from inertia_cli.noise.model import ChannelNoise, Term
from inertia_cli.noise.synth import synthesize_channel
from inertia_cli.noise.welch_stream import average_dof, hann

FS = 100.0


@pytest.mark.parametrize("term,value", [("N", 1e-3), ("Q", 1e-5), ("B", 1e-3), ("K", 1e-4)])
def test_expected_ordinates_match_the_synthesized_process(term: str, value: float) -> None:
    """Each level's Welch average over 48 series of 2^16 samples against term_ordinates.

    The level mean over its ordinates (k from the level's band) and the series has relative
    standard error 1/sqrt(sum of dof); |ratio - 1| < 4 se at every level with >= 15 segments
    (a false failure about once in 1e4 levels). At level 0 the se is ~0.1 %, so a wrong scale,
    a missing fs factor or a point-sampled (not interval-averaged) K or B model fails.
    """
    n, series = 1 << 16, 48
    ch = ChannelNoise("gyro", {term: Term(value)})
    y = synthesize_channel(ch, n, FS, rng=np.random.default_rng(7), n_series=series)
    acc = MultiscalePsd(FS)
    acc.update(y.T)
    res = acc.finish()
    checked = 0
    for lv in res.levels:
        if lv.n_segments < 15:
            continue
        k = np.arange(lv.k_lo, lv.k_hi)
        e = term_ordinates(term, 256, lv.sample_rate_hz, lv.level)[k] * value**2
        ratio = float(np.mean(lv.psd[:, k] / e))
        se = np.sqrt(2.0 / (average_dof(256, lv.n_segments, k) * series))
        assert abs(ratio - 1.0) < 4 * se + 1e-3, (term, lv.level, ratio, se)
        checked += 1
    assert checked >= 5


def test_flicker_ordinates_equal_the_frequency_domain_integral() -> None:
    """B's ordinates (structure function + window autocorrelation) against
    E|X_k|^2 = int |W(u_k - v)|^2 S_d(v) dv computed directly (midpoint rule, 2^15 points:
    128 per ordinate spacing; measured agreement 1e-9 at 2^20 points, 1e-6 asked here)."""
    from inertia_cli.noise.spectra import averaged_flicker_discrete_psd

    L = 256
    w = hann(L)
    P = 1 << 15
    v = (np.arange(P) + 0.5) / P - 0.5
    sd = averaged_flicker_discrete_psd(np.abs(v))
    t = np.arange(L)
    e = _unit_ordinates(L)["B"]
    for k in (2, 40):
        acc = 0.0
        for i in range(0, P, 1 << 14):
            W = np.exp(-2j * np.pi * np.outer(k / L - v[i:i + (1 << 14)], t)) @ w
            acc += float(np.sum(np.abs(W) ** 2 * sd[i:i + (1 << 14)])) / P
        assert acc / float(w @ w) == pytest.approx(e[k], rel=1e-6), k


def test_white_noise_closed_form_and_two_sided_convention() -> None:
    """White rate noise N: every ordinate k >= 2 of level 0 is exactly N^2 (conventions.md);
    at the deeper levels, in the band they use, N^2 to the decimation filter's passband
    flatness (2.4e-4 in power per stage, 6e-4 after 20)."""
    for fs in (1.0, 100.0, 400.0):
        np.testing.assert_allclose(term_ordinates("N", 256, fs)[2:], 1.0, rtol=1e-12)
        for level in (1, 5, 20):
            e = term_ordinates("N", 256, fs / 2**level, level)
            np.testing.assert_allclose(e[32:64], 1.0, atol=1e-3)


def test_streamed_decimation_is_the_filtered_stream(rng) -> None:
    """The polyphase half-band decimator, fed in chunks of any size, equals
    convolve(x, h, 'valid')[::2] (the filter is symmetric, 23 taps, unit DC gain)."""
    from inertia_cli.noise.logpsd import _Decimator, decimation_filter

    h = decimation_filter()
    assert h.size == 23 and h.sum() == pytest.approx(1.0) and np.allclose(h, h[::-1])
    x = rng.normal(size=(2, 10_001))
    ref = np.stack([np.convolve(r, h, mode="valid")[::2] for r in x])
    for step in (1, 2, 23, 777, 10_001):
        d = _Decimator()
        out = np.concatenate([d(x[:, a:a + step]) for a in range(0, x.shape[1], step)], axis=1)
        np.testing.assert_allclose(out, ref, atol=1e-14)


def test_decimation_filter_protects_the_next_level() -> None:
    """A line at 0.45 fs (above the band level 1 uses, in the range that would alias into it)
    does not reach level 1: its ordinates stay at the white level."""
    n, fs = 1 << 18, FS
    rng = np.random.default_rng(8)
    y = rng.normal(size=n) + 30.0 * np.sin(2 * np.pi * 0.45 * fs * np.arange(n) / fs)
    acc = MultiscalePsd(fs)
    acc.update(y)
    lv1 = acc.finish().levels[1]
    k = np.arange(lv1.k_lo, lv1.k_hi)
    # the sinusoid carries 450x the white power; an alias at -81 dB would add 0.4 %
    assert np.mean(lv1.psd[0, k]) / (1.0 / fs) == pytest.approx(1.0, abs=0.02)


def test_ramp_ordinates_are_the_welch_of_a_ramp() -> None:
    """A pure ramp r t gives r^2 x ramp_ordinates at every level (deterministic, same in every segment)."""
    r, n = 3e-4, 1 << 14
    y = r * np.arange(n) / FS
    acc = MultiscalePsd(FS)
    acc.update(y - y[0])
    for lv in acc.finish().levels:
        # the segment FFTs are single precision: their rounding error is white at ~1e-15 of the
        # stream's power (here dominated by the ramp's offset, 0.05, against a ramp of 1e-3
        # within a segment), so only the ordinates holding >= 1e-5 of the ramp's power are exact
        k = np.arange(2, 11)
        np.testing.assert_allclose(lv.psd[0, k], r**2 * ramp_ordinates(256, lv.sample_rate_hz)[k], rtol=1e-3)


def test_chunking_does_not_change_the_estimate(rng) -> None:
    y = rng.normal(size=(50_001, 2)).cumsum(axis=0) * 1e-3 + rng.normal(size=(50_001, 2))
    whole = MultiscalePsd(FS)
    whole.update(y)
    parts = MultiscalePsd(FS)
    for a, b in [(0, 1), (1, 7777), (7777, 7778), (7778, 31_000), (31_000, 50_001)]:
        parts.update(y[a:b])
    A, B = whole.finish(), parts.finish()
    assert len(A.levels) == len(B.levels)
    for la, lb in zip(A.levels, B.levels):
        assert la.n_segments == lb.n_segments
        np.testing.assert_allclose(la.psd, lb.psd, rtol=1e-5)  # single-precision segment FFTs


def test_bins_reach_from_about_1_over_t_to_nyquist() -> None:
    n = 1 << 18
    acc = MultiscalePsd(FS)
    acc.update(np.random.default_rng(1).normal(size=n))
    b = acc.finish().binned(0)
    T = n / FS
    assert 1.0 / T < b.f_lo_hz.min() < 5.0 / T
    assert b.f_hi_hz.max() > 0.98 * FS / 2
    assert np.all(np.diff(b.f_hz) > 0) and np.all(b.dof >= 2)


def test_dof_and_neighbour_correlation_against_simulation() -> None:
    """Var(ln bin) = psi'(nu/2) and the modelled correlation of neighbouring bins (within and
    across levels) against 300 white + flicker + random-walk series of 2^14 samples.

    Pooled over ~70 bins, the mean of Var_emp / psi' has a standard error of about
    sqrt(2/300)/sqrt(70) ~ 0.01; 0.90-1.10 allows the small-dof bins' non-Gaussian logs.
    A correlation from 300 series has se 0.06, their mean over ~70 neighbour pairs 0.007:
    it must match the model's within 0.04.
    """
    from scipy.special import polygamma

    ch = ChannelNoise("gyro", {"N": Term(2e-3), "B": Term(5e-4), "K": Term(3e-4)})
    y = synthesize_channel(ch, 1 << 14, FS, rng=np.random.default_rng(3), n_series=300)
    acc = MultiscalePsd(FS)
    acc.update(y.T)
    res = acc.finish()
    bins = [res.binned(c) for c in range(300)]
    Z = np.log(np.array([b.psd for b in bins]))
    b0 = bins[0]
    ratio = Z.var(axis=0) / polygamma(1, b0.dof / 2)
    assert 0.90 < float(np.mean(ratio)) < 1.10, ratio
    emp = np.corrcoef(Z.T)
    off_model, off_emp = np.diag(b0.corr, 1), np.diag(emp, 1)
    assert abs(float(np.mean(off_emp - off_model))) < 0.04, (off_emp.mean(), off_model.mean())
    assert float(np.mean(off_model)) > 0.05  # neighbours are correlated and the model says so


def test_too_short_records() -> None:
    with pytest.raises(InsufficientDataError):
        default_segment_samples(20)
    assert default_segment_samples(100) == 32
    acc = MultiscalePsd(FS, segment_samples=256)
    acc.update(np.zeros(100))
    with pytest.raises(InsufficientDataError, match="segment"):
        acc.finish()
