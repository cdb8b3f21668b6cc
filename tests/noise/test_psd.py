"""Two-sided PSD convention (docs/conventions.md) and per-decade slopes."""

from __future__ import annotations

import numpy as np
import pytest

from inertia_cli.model import Recording
from inertia_cli.noise.psd import PSD_SCHEMA, compute_psd, decade_slopes, welch_psd


def test_white_noise_psd_is_variance_over_rate(rng) -> None:
    """White noise of per-sample std s at rate fs has two-sided PSD s^2 / fs (= N^2)."""
    fs, s = 200.0, 3e-3
    y = s * rng.normal(size=400_000)
    f, p = welch_psd(y, fs)
    band = (f > 0) & (f < fs / 2)
    # ~97 half-overlapping segments x ~2000 bins: the band mean is known to << 1 %
    assert np.mean(p[band]) == pytest.approx(s**2 / fs, rel=0.01)
    # Parseval over the two-sided band -fs/2..fs/2
    df = f[1] - f[0]
    assert 2.0 * np.sum(p[1:-1]) * df + (p[0] + p[-1]) * df == pytest.approx(np.var(y), rel=0.02)
    # IEEE N: sigma_A(1 s) = N = s / sqrt(fs), so PSD = N^2
    n_coef = s / np.sqrt(fs)
    assert np.median(p[band]) / n_coef**2 == pytest.approx(1.0, abs=0.05)  # chi2 median of ~97 dof


def test_decade_slopes_of_power_laws(rng) -> None:
    fs = 100.0
    white = rng.normal(size=2**18)
    walk = np.cumsum(rng.normal(size=2**18)) / fs
    fw, pw = welch_psd(white, fs)
    fr, pr = welch_psd(walk, fs, segment_samples=2**14)
    _, _, sw = decade_slopes(fw, pw)
    lo, hi, sr = decade_slopes(fr, pr)
    assert np.all(np.abs(sw) < 0.1)
    # random walk: S ~ f^-2 away from Nyquist (the discrete walk bends to sin^-2 near fs/2)
    # and from the first ~15 bins of a segment (Hann leakage of the steep low-f power)
    sel = (lo >= 0.1) & (hi <= 10.0)
    assert sel.sum() == 2
    assert np.all(np.abs(sr[sel] + 2.0) < 0.15)


def test_compute_psd_result(rng) -> None:
    y = rng.normal(size=(2, 20_000))
    rec = Recording.from_uniform({"gyro_x": y[0], "accel_z": y[1]}, 50.0)
    res = compute_psd(rec)
    d = res.to_dict()
    assert d["schema"] == PSD_SCHEMA and d["convention"] == "two-sided"
    assert d["channels"]["gyro_x"]["unit"] == "(rad/s)^2/Hz"
    assert d["channels"]["accel_z"]["unit"] == "(m/s^2)^2/Hz"
    assert res.segment_samples == 2048
    assert res.channels["gyro_x"].f_hz[-1] == pytest.approx(25.0)
