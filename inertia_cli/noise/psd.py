"""Welch power spectral density of rate channels, **two-sided** (docs/conventions.md).

S(f) is defined on -fs/2..fs/2 and the variance of the signal is the integral of S over that
whole band; we report it at the non-negative frequencies only. With this convention white rate
noise of IEEE Std 952 coefficient N (sigma_A(1 s) = N) has S = N^2, i.e. white noise of
per-sample standard deviation s at rate fs has S = s^2 / fs. A one-sided PSD (what
``scipy.signal.welch`` returns by default) is twice as large; we never output one.

Power-law noise S ~ f^beta reads as a straight line of slope beta on log-log axes; each
result carries the least-squares slope per frequency decade (white rate noise 0, rate random
walk -2, quantization +2, flicker -1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InsufficientDataError, UsageError
from ..model import Recording

__all__ = ["PSD_SCHEMA", "ChannelPsd", "PsdResult", "welch_psd", "decade_slopes", "compute_psd"]

#: JSON schema name of :meth:`PsdResult.to_dict`.
PSD_SCHEMA = "inertia.psd/1"


@dataclass(frozen=True)
class ChannelPsd:
    """Two-sided PSD of one channel.

    Attributes
    ----------
    unit : str
        ``"(rad/s)^2/Hz"`` or ``"(m/s^2)^2/Hz"``.
    f_hz : (k,) float64 [Hz]
        Frequencies 0 .. fs/2.
    psd : (k,) float64 [unit]
        Two-sided density.
    decade_lo_hz, decade_hi_hz, slope : (d,) float64
        Log-log least-squares slope of the PSD in each frequency decade [lo, hi) holding at
        least 3 bins.
    """

    unit: str
    f_hz: NDArray[np.float64]
    psd: NDArray[np.float64]
    decade_lo_hz: NDArray[np.float64]
    decade_hi_hz: NDArray[np.float64]
    slope: NDArray[np.float64]

    def to_dict(self) -> dict[str, Any]:
        """The channel object of the ``inertia.psd/1`` JSON (SI units)."""
        return {
            "unit": self.unit,
            "f_hz": self.f_hz.tolist(),
            "psd": self.psd.tolist(),
            "slopes": [
                {"f_lo_hz": float(a), "f_hi_hz": float(b), "slope": float(s)}
                for a, b, s in zip(self.decade_lo_hz, self.decade_hi_hz, self.slope)
            ],
        }


@dataclass(frozen=True)
class PsdResult:
    """Two-sided Welch PSD of the channels of a recording."""

    sample_rate_hz: float
    n_samples: int
    segment_samples: int
    channels: dict[str, ChannelPsd] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """``{"schema": "inertia.psd/1", "convention": "two-sided", ...}`` in SI units."""
        return {
            "schema": PSD_SCHEMA,
            "convention": "two-sided",
            "sample_rate_hz": self.sample_rate_hz,
            "n_samples": self.n_samples,
            "segment_samples": self.segment_samples,
            "channels": {k: v.to_dict() for k, v in self.channels.items()},
        }


def _default_segment(n: int) -> int:
    """Largest power of two <= n / 8 (about 15 half-overlapping Hann segments), >= 16."""
    return int(max(16, 2 ** int(math.floor(math.log2(max(n / 8.0, 16.0))))))


def welch_psd(
    rate: NDArray[np.float64], sample_rate_hz: float, *, segment_samples: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two-sided Welch PSD (Hann window, 50 % overlap, mean removed per segment).

    Parameters
    ----------
    rate : (n,) float64 [unit]
    sample_rate_hz : float [Hz]
    segment_samples : int, optional
        Segment length (default: the largest power of two <= n / 8).

    Returns
    -------
    f_hz : (k,) float64 [Hz]
    psd : (k,) float64 [unit^2/Hz]
        Two-sided: white noise of per-sample std s gives s^2 / fs.
    """
    from scipy.signal import welch

    y = np.asarray(rate, dtype=np.float64)
    if y.ndim != 1:
        raise UsageError(f"rate: expected a 1-D array, got shape {y.shape}")
    n = y.size
    seg = _default_segment(n) if segment_samples is None else int(segment_samples)
    if seg < 8 or seg > n:
        raise InsufficientDataError(f"segment_samples={seg}: need 8 <= segment <= n = {n}")
    f, p1 = welch(y, fs=float(sample_rate_hz), window="hann", nperseg=seg, noverlap=seg // 2,
                  detrend="constant", scaling="density", return_onesided=True)
    p2 = p1 / 2.0  # one-sided doubles every bin but DC and Nyquist
    p2[0] = p1[0]
    if seg % 2 == 0:
        p2[-1] = p1[-1]
    return f, p2


def decade_slopes(
    f_hz: NDArray[np.float64], psd: NDArray[np.float64], *, min_bins: int = 3
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Least-squares slope of log10(psd) versus log10(f) in each decade [10^k, 10^(k+1)) Hz."""
    ok = (f_hz > 0) & (psd > 0) & np.isfinite(psd)
    f, p = f_hz[ok], psd[ok]
    if f.size == 0:
        empty = np.zeros(0)
        return empty, empty.copy(), empty.copy()
    lo_k, hi_k = int(math.floor(math.log10(f[0]))), int(math.floor(math.log10(f[-1])))
    los, his, slopes = [], [], []
    for k in range(lo_k, hi_k + 1):
        sel = (f >= 10.0**k) & (f < 10.0 ** (k + 1))
        if sel.sum() < min_bins:
            continue
        lf, lp = np.log10(f[sel]), np.log10(p[sel])
        lf_c = lf - lf.mean()
        slopes.append(float(np.einsum("i,i->", lf_c, lp - lp.mean()) / np.einsum("i,i->", lf_c, lf_c)))
        los.append(10.0**k)
        his.append(10.0 ** (k + 1))
    return np.array(los), np.array(his), np.array(slopes)


def compute_psd(
    recording: Recording, *, channels: Sequence[str] | None = None, segment_samples: int | None = None
) -> PsdResult:
    """Two-sided Welch PSD with per-decade slopes of every (selected) channel.

    Parameters
    ----------
    recording : Recording
    channels : sequence of str, optional
        Default: all channels.
    segment_samples : int, optional
        Welch segment length (default: largest power of two <= n / 8).
    """
    names = list(recording.channel_names) if channels is None else [c for c in recording.channel_names if c in channels]
    if not names or (channels is not None and set(channels) - set(names)):
        raise UsageError(f"channels={channels!r}: not in the recording (it has {', '.join(recording.channel_names)})")
    fs = recording.sample_rate_hz
    seg = _default_segment(recording.n_samples) if segment_samples is None else int(segment_samples)
    out: dict[str, ChannelPsd] = {}
    for nm in names:
        f, p = welch_psd(recording.channels[nm], fs, segment_samples=seg)
        lo, hi, sl = decade_slopes(f, p)
        out[nm] = ChannelPsd(f"({recording.unit_of(nm)})^2/Hz", f, p, lo, hi, sl)
    return PsdResult(sample_rate_hz=fs, n_samples=recording.n_samples, segment_samples=seg, channels=out)
