"""One pass over a recording for the spectral statistics: multiscale PSD, lines, mean, slope.

Every statistic the PSD fit (:mod:`inertia_cli.noise.fit.psd`) and the line report need is
accumulated chunk by chunk (``update(chunk)`` / ``finish()``), so that a long recording never
has to be in memory at once: the octave-pyramid Welch PSD (:mod:`~inertia_cli.noise.logpsd`),
the line detector's spectrum (:mod:`~inertia_cli.noise.lines`), the mean and the
least-squares slope of the rate against time (sums of y and t y, t the sample index).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import InsufficientDataError
from .lines import LINE_ALPHA, LineDetector, SpectralLine, line_segment_samples
from .logpsd import LogPsd, MultiscalePsd, default_segment_samples

__all__ = ["ChannelSpectrum", "SpectralAccumulator", "spectra_of_recording", "CHUNK_SAMPLES"]

#: Samples per chunk when a recording in memory is passed through the accumulators.
CHUNK_SAMPLES = 1 << 18


@dataclass(frozen=True)
class ChannelSpectrum:
    """Everything the PSD fit needs of one channel (the output of :class:`SpectralAccumulator`)."""

    psd: LogPsd
    channel: int
    lines: tuple[SpectralLine, ...]
    mean: float
    slope: float  # least-squares rate slope [unit/s]
    n_samples: int
    sample_rate_hz: float

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.sample_rate_hz


class SpectralAccumulator:
    """One pass over a recording in chunks: multiscale PSD, lines, mean and time slope.

    Parameters
    ----------
    sample_rate_hz : float [Hz]
    n_samples : int
        The record length (chooses the segment lengths; the chunks must add up to it).
    line_alpha : float or None
        Family-wise false-alarm probability of the line detector; None: no line detection.
    """

    def __init__(self, sample_rate_hz: float, n_samples: int, *, line_alpha: float | None = LINE_ALPHA) -> None:
        self.fs = float(sample_rate_hz)
        self.n_expected = int(n_samples)
        self.psd = MultiscalePsd(self.fs, segment_samples=default_segment_samples(self.n_expected))
        self.lines: LineDetector | None = None
        if line_alpha is not None and self.n_expected >= 4 * 64:
            self.lines = LineDetector(self.fs, line_segment_samples(self.n_expected, self.fs), alpha=line_alpha)
        self._n = 0
        self._ref: NDArray[np.float64] | None = None
        self._sy: NDArray[np.float64] | None = None
        self._sty: NDArray[np.float64] | None = None

    def update(self, chunk: NDArray[np.float64]) -> None:
        """Add the next samples, shape (n,) or (n, C) [unit]."""
        x = np.asarray(chunk, dtype=np.float64)
        self.update_rows((x[:, None] if x.ndim == 1 else x).T)

    def update_rows(self, rows: NDArray[np.float64]) -> None:
        """Add the next samples given channel by channel, shape (C, n) [unit]."""
        x = np.asarray(rows, dtype=np.float64)
        if x.shape[1] == 0:
            return
        if self._ref is None:
            self._ref = x[:, 0].copy()
            self._sy = np.zeros(x.shape[0])
            self._sty = np.zeros(x.shape[0])
        # the spectra see the stream minus its first sample (segment means are not removed:
        # a constant does not reach the ordinates k >= 2 used, but it would cost precision)
        d = x - self._ref[:, None]
        tau = np.arange(x.shape[1], dtype=np.float64)
        sy = d.sum(axis=1)
        self._sty += self._n * sy + d @ tau  # type: ignore[operator]
        self._sy += sy  # type: ignore[operator]
        self._n += x.shape[1]
        self.psd.update_rows(d)
        if self.lines is not None:
            self.lines.update_rows(d)

    def finish(self) -> list[ChannelSpectrum]:
        """One :class:`ChannelSpectrum` per column."""
        if self._n == 0:
            raise InsufficientDataError("no samples were given")
        psd = self.psd.finish()
        lines = self.lines.finish() if self.lines is not None else [[] for _ in range(self._sy.size)]  # type: ignore[union-attr]
        n = float(self._n)
        t_mean = (n - 1.0) / 2.0
        stt = n * (n * n - 1.0) / 12.0
        out = []
        for c in range(self._sy.size):  # type: ignore[union-attr]
            sy, sty = float(self._sy[c]), float(self._sty[c])  # type: ignore[index]
            slope = (sty - t_mean * sy) / stt * self.fs
            out.append(ChannelSpectrum(psd, c, tuple(lines[c]), float(self._ref[c]) + sy / n, slope,  # type: ignore[index]
                                       self._n, self.fs))
        return out


def spectra_of_recording(
    recording: object,
    channels: Sequence[str],
    *,
    line_alpha: float | None = LINE_ALPHA,
    chunk_samples: int = CHUNK_SAMPLES,
) -> dict[str, ChannelSpectrum]:
    """:class:`ChannelSpectrum` of the named channels of a :class:`~inertia_cli.model.Recording`.

    The channels are passed through one :class:`SpectralAccumulator` in chunks of
    ``chunk_samples`` rows (the same numbers as one call on the whole record).
    """
    names = list(channels)
    rec = recording
    n = rec.n_samples  # type: ignore[attr-defined]
    acc = SpectralAccumulator(rec.sample_rate_hz, n, line_alpha=line_alpha)  # type: ignore[attr-defined]
    cols = [rec.channels[c] for c in names]  # type: ignore[attr-defined]
    for i in range(0, n, int(chunk_samples)):
        acc.update_rows(np.stack([c[i:i + chunk_samples] for c in cols]))
    return dict(zip(names, acc.finish()))
