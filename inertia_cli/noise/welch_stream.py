"""Streaming Hann-Welch periodograms: segment power accumulated chunk by chunk.

The building block of the multiscale PSD (:mod:`~inertia_cli.noise.logpsd`) and of the line
detector (:mod:`~inertia_cli.noise.lines`). A :class:`WelchStream` receives a rate stream in
chunks of any size (``update(chunk)``, chunk shape ``(n,)`` or ``(n, C)``), cuts it into
segments of ``L`` samples at a hop of ``L/2`` (50 % overlap, counted from the first sample of
the stream, so the result does not depend on how the stream was chunked), applies the periodic Hann window and hands the DFTs of the windowed segments to a
callback. Ordinates are in the two-sided convention of ``docs/conventions.md``:

    P_k = |sum_t w_t y_t e^{-2 pi i k t / L}|^2 / (fs sum_t w_t^2)    [unit^2/Hz],

so white noise of IEEE coefficient N gives E[P_k] = N^2 and the integral of the two-sided
density over -fs/2..fs/2 is the variance.

Degrees of freedom. Under local whiteness two periodogram ordinates of segments s, s' at
ordinates k, k' have correlation |rho(s' - s, k' - k)|^2 with
rho(d, j) = sum_t w_t w_{t + d L/2} e^{-2 pi i j t/L} / sum_t w_t^2 (Percival & Walden 1993,
sec. 6.17). Segments more than one hop apart do not overlap. :func:`average_dof` turns this
into the equivalent chi-square degrees of freedom of the mean of any set of ordinates over S
segments (for one ordinate: 2S / (1 + 2 (1 - 1/S) / 36), i.e. about 1.9 S).
"""

from __future__ import annotations

from collections.abc import Callable
import math
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

__all__ = ["WelchStream", "power_sum", "hann", "window_correlation", "average_dof", "pair_covariance", "cross_level_covariance"]

#: Values per batch of windowed segments handed to the FFT (bounds the temporary memory).
_BATCH_VALUES = 1 << 20


@lru_cache(maxsize=16)
def hann(L: int) -> NDArray[np.float64]:
    """Periodic Hann window of length L (its DFT vanishes at every ordinate |k| >= 2)."""
    w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(L) / L)
    w.setflags(write=False)
    return w


@lru_cache(maxsize=16)
def window_correlation(L: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """|rho(0, j)|^2 and |rho(1, j)|^2 for j = 0 .. L-1 (periodic in j; module docstring)."""
    w = hann(L)
    s2 = float(np.dot(w, w))
    r0 = np.abs(np.fft.fft(w * w)) ** 2 / s2**2
    prod = np.zeros(L)
    prod[: L // 2] = w[: L // 2] * w[L // 2:]
    r1 = np.abs(np.fft.fft(prod)) ** 2 / s2**2
    r0.setflags(write=False)
    r1.setflags(write=False)
    return r0, r1


def pair_covariance(L: int, n_segments: int, ka: NDArray[np.int64], kb: NDArray[np.int64]) -> float:
    """Cov(mean_a, mean_b) / (E_a E_b) of two ordinate sets' Welch means (local whiteness).

    ``ka``, ``kb`` are ordinate indices of one Welch average over ``n_segments`` segments;
    the result is (S sum |rho(0, .)|^2 + 2 (S - 1) sum |rho(1, .)|^2) / (S^2 |a| |b|), the sums
    over all pairs (k in a, k' in b). Ordinates are paired only with their mirror-free
    neighbours (0 < k < L/2), which is where the fits use them.
    """
    r0, r1 = window_correlation(L)
    d = (np.asarray(kb)[None, :] - np.asarray(ka)[:, None]) % L
    S = int(n_segments)
    tot = S * float(r0[d].sum()) + 2.0 * (S - 1) * float(r1[d].sum())
    return tot / (S * S * len(ka) * len(kb))


def cross_level_covariance(L: int, n_seg_a: int, n_seg_b: int, ka: NDArray[np.int64], kb: NDArray[np.int64]) -> float:
    """Cov / (E_a E_b) of a bin at level j (ordinates ``ka``, S_a segments) and one at level j+1.

    Level j+1 is level j averaged over sample pairs, so its segment s' (2L level-j samples)
    overlaps the level-j segments starting at -L/2 .. 2L (hop L/2). Each periodogram is
    |<f, x>|^2 of a linear functional f of the level-j samples; under local whiteness two of
    them correlate as |<f_a, f_b>|^2 / (|f_a|^2 |f_b|^2). Summed over the overlapping segment
    pairs (about 6 per level-(j+1) segment) and the ordinate pairs, divided by S_a S_b |a| |b|.
    """
    w = hann(L)
    t = np.arange(2 * L)
    wb = w[t // 2] / 2.0
    phase_b = np.exp(1j * 2.0 * np.pi * np.outer(np.asarray(kb), t // 2) / L)  # conj of e^{-i w' tau}
    fb = wb[None, :] * phase_b  # (|b|, 2L), conjugated
    fb /= math.sqrt(float(np.dot(wb, wb)))
    tot = 0.0
    wa_norm = math.sqrt(float(np.dot(w, w)))
    for s in range(-1, 5):
        sh = s * (L // 2)
        lo, hi = max(0, sh), min(2 * L, sh + L)
        if hi <= lo:
            continue
        tt = np.arange(lo, hi)
        fa = w[tt - sh][None, :] * np.exp(-1j * 2.0 * np.pi * np.outer(np.asarray(ka), tt - sh) / L) / wa_norm
        ip = fa @ fb[:, lo:hi].T  # (|a|, |b|)
        tot += float(np.sum(np.abs(ip) ** 2))
    return tot * int(n_seg_b) / (int(n_seg_a) * int(n_seg_b) * len(ka) * len(kb))


def average_dof(L: int, n_segments: int, k: NDArray[np.int64]) -> float:
    """Equivalent chi-square dof 2 / (Var/E^2) of the mean of ordinates ``k`` over S segments."""
    return 2.0 / pair_covariance(L, n_segments, k, k)


def power_sum(X: NDArray[np.complexfloating]) -> NDArray[np.float64]:
    """sum over the segment axis of |X|^2 (X of shape (C, s, K)), as float64 (C, K)."""
    real = np.float32 if X.dtype == np.complex64 else np.float64
    v = np.ascontiguousarray(X).view(real)  # (C, s, 2K): re, im interleaved
    v = v * v
    p = v.sum(axis=1).astype(np.float64)  # <= ~10^3 segments a batch: float32 sums are exact to ~1e-5
    return p.reshape(p.shape[0], -1, 2).sum(axis=2)


class WelchStream:
    """Cut a stream into half-overlapping Hann segments and pass their spectra on.

    Parameters
    ----------
    segment_samples : int
        Segment length L (even, >= 8).
    sample_rate_hz : float [Hz]
        Sample rate of the stream (sets the density scale :attr:`scale`).
    sink : callable
        ``sink(X, first_segment)`` with ``X`` of shape (C, s, L//2 + 1), the DFTs of the
        windowed segments of s consecutive segments, and ``first_segment`` the index of the
        first of them in the stream. The two-sided periodogram is ``scale * |X|^2``
        [unit^2/Hz] (:func:`power_sum` sums it over segments in one pass).

    The segments' means are not removed: at the ordinates k >= 2 that the fits use, the
    periodic Hann window's DFT vanishes, so a constant contributes nothing (callers subtract
    one reference value from the stream to keep the numbers small).
    """

    def __init__(self, segment_samples: int, sample_rate_hz: float,
                 sink: Callable[[NDArray[np.complex128], int], None]) -> None:
        L = int(segment_samples)
        if L < 8 or L % 2:
            raise ValueError(f"segment_samples={segment_samples}: expected an even integer >= 8")
        self.L = L
        self.hop = L // 2
        self.fs = float(sample_rate_hz)
        self.sink = sink
        self._w = hann(L)
        self._w32 = self._w.astype(np.float32)
        #: periodogram scale: P_k = scale |X_k|^2 [unit^2/Hz per unit^2]
        self.scale = 1.0 / (self.fs * float(np.dot(self._w, self._w)))
        self._buf: NDArray[np.float64] | None = None  # samples from the next segment start on
        self.n_segments = 0
        self.n_seen = 0

    def update(self, chunk: NDArray[np.float64]) -> None:
        """Add the next samples, shape (n,) or (n, C) (C fixed by the first chunk)."""
        x = np.asarray(chunk, dtype=np.float64)
        self.update_rows(np.ascontiguousarray((x[:, None] if x.ndim == 1 else x).T))

    def update_rows(self, x: NDArray[np.float64]) -> None:
        """Add the next samples given channel by channel, shape (C, n), C-contiguous."""
        self.n_seen += x.shape[1]
        buf = x if self._buf is None or self._buf.shape[1] == 0 else np.concatenate([self._buf, x], axis=1)
        L, hop = self.L, self.hop
        n_full = 0 if buf.shape[1] < L else (buf.shape[1] - L) // hop + 1
        if n_full:
            from scipy import fft as sfft

            view = np.lib.stride_tricks.sliding_window_view(buf, L, axis=1)  # (C, n-L+1, L)
            per = max(1, _BATCH_VALUES // (L * buf.shape[0]))
            for s0 in range(0, n_full, per):
                s1 = min(n_full, s0 + per)
                # single precision: the rounding error is white at ~1e-15 of the signal power
                # (the stream is referenced to its first sample), far below any statistic here
                src = view[:, s0 * hop:(s1 - 1) * hop + 1:hop]
                seg = np.empty(src.shape, dtype=np.float32)
                np.multiply(src, self._w32, out=seg, casting="unsafe")  # (a preallocated out is 4x faster)
                X = sfft.rfft(seg, axis=2, workers=2, overwrite_x=True)  # (C, s, K)
                self.sink(X, self.n_segments + s0)
            self.n_segments += n_full
        self._buf = buf[:, n_full * hop:].copy()
