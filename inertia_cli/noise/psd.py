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

__all__ = ["PSD_SCHEMA", "ChannelPsd", "PsdResult", "welch_psd", "decade_slopes", "compute_psd", "WelchAccumulator",
           "compute_psd_streamed"]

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


#: Longest default Welch segment (samples): keeps the PSD's memory and its output (seg / 2 + 1
#: bins per channel, ~25 MB of CSV for six channels) bounded on long records; 2^18 at 400 Hz
#: resolves 1.5 mHz (periods to 650 s; longer ones are the Allan deviation's).
MAX_DEFAULT_SEGMENT = 1 << 18


def _default_segment(n: int) -> int:
    """Largest power of two <= n / 8 (about 15 half-overlapping Hann segments), >= 16, and at most
    :data:`MAX_DEFAULT_SEGMENT` (more segments on long records)."""
    return int(min(MAX_DEFAULT_SEGMENT, max(16, 2 ** int(math.floor(math.log2(max(n / 8.0, 16.0)))))))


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
    spectra: dict[str, NDArray[np.float64]] = {}
    f = np.zeros(0)
    for nm in names:
        f, spectra[nm] = welch_psd(recording.channels[nm], fs, segment_samples=seg)
    units = {nm: recording.unit_of(nm) for nm in names}
    return psd_result(names, units, fs, recording.n_samples, seg, f, spectra)


class WelchAccumulator:
    """:func:`welch_psd` of several channels over one pass of a :class:`~inertia_cli.io.stream.ChunkStream`.

    The same estimate as ``scipy.signal.welch`` (Hann window, 50 % overlap, mean removed per
    segment, segments from the start of the record, an incomplete last one dropped), two-sided,
    holding one segment per channel. Chunks need no overlap: the half segment carried from one
    segment to the next is kept here.
    """

    def __init__(self, names: Sequence[str], sample_rate_hz: float, n_samples: int, *,
                 segment_samples: int | None = None) -> None:
        from scipy.signal import get_window

        self.names = list(names)
        self.fs = float(sample_rate_hz)
        self.n = int(n_samples)
        seg = _default_segment(self.n) if segment_samples is None else int(segment_samples)
        if seg < 8 or seg > self.n:
            raise InsufficientDataError(f"segment_samples={seg}: need 8 <= segment <= n = {self.n}")
        self.seg = seg
        self.step = seg - seg // 2  # scipy: noverlap = seg // 2
        self.win = get_window("hann", seg)
        self.scale = 1.0 / (self.fs * float(np.sum(self.win**2)))
        self.buf = np.empty((len(self.names), seg))
        self.fill = 0
        self.total = np.zeros((len(self.names), seg // 2 + 1))
        self.count = 0

    def update(self, chunk: Any) -> None:
        y = chunk.rates(self.names)
        pos = 0
        k = y.shape[1]
        while pos < k:
            take = min(self.seg - self.fill, k - pos)
            self.buf[:, self.fill : self.fill + take] = y[:, pos : pos + take]
            self.fill += take
            pos += take
            if self.fill == self.seg:
                for i in range(len(self.names)):  # one channel at a time: small temporaries
                    row = self.buf[i]
                    spec = np.fft.rfft((row - row.mean()) * self.win)
                    self.total[i] += spec.real**2 + spec.imag**2
                self.count += 1
                keep = self.seg - self.step
                self.buf[:, :keep] = self.buf[:, self.step :]
                self.fill = keep

    def finish(self, stream: Any = None) -> tuple[NDArray[np.float64], dict[str, NDArray[np.float64]]]:
        """``(f_hz, {channel: two-sided psd})``."""
        if self.count == 0:
            raise InsufficientDataError(f"segment_samples={self.seg}: no complete segment in {self.n} samples")
        f = np.fft.rfftfreq(self.seg, 1.0 / self.fs)
        p = self.total * (self.scale / self.count)
        return f, {nm: p[i] for i, nm in enumerate(self.names)}


def psd_result(names: Sequence[str], units: dict[str, str], fs: float, n: int, seg: int,
               f: NDArray[np.float64], spectra: dict[str, NDArray[np.float64]]) -> PsdResult:
    """A :class:`PsdResult` with the per-decade slopes of each spectrum."""
    out: dict[str, ChannelPsd] = {}
    for nm in names:
        lo, hi, sl = decade_slopes(f, spectra[nm])
        out[nm] = ChannelPsd(f"({units[nm]})^2/Hz", f, spectra[nm], lo, hi, sl)
    return PsdResult(sample_rate_hz=fs, n_samples=n, segment_samples=seg, channels=out)


def compute_psd_streamed(stream: Any, *, channels: Sequence[str] | None = None,
                         segment_samples: int | None = None) -> PsdResult:
    """:func:`compute_psd` over one pass of a stream of known length (bounded memory)."""
    from ..io.stream import run_pass
    from ..model import SI_UNIT, channel_kind

    names = list(stream.channels) if channels is None else [c for c in stream.channels if c in channels]
    if not names or (channels is not None and set(channels) - set(names)):
        raise UsageError(f"channels={channels!r}: not in the recording (it has {', '.join(stream.channels)})")
    acc = WelchAccumulator(names, stream.sample_rate_hz, stream.n_samples, segment_samples=segment_samples)
    run_pass(stream, [acc])
    f, spectra = acc.finish(stream)
    units = {nm: SI_UNIT[channel_kind(nm)] for nm in names}
    return psd_result(names, units, stream.sample_rate_hz, int(stream.n_samples), acc.seg, f, spectra)
