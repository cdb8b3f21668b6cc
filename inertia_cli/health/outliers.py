"""Outliers: robust z of each sample against its block's median, Bonferroni over the samples.

Per frame (:data:`~inertia_cli.health.blocks.FRAME_SAMPLES`) the local level is the median of
each block (of every :data:`MEDIAN_STRIDE`-th sample) and the noise scale 1.4826 MAD of the
other samples from their block medians (:func:`sigma_mad`, interpolated within a quantization
level for quantized data). A sample is a candidate when it lies beyond the threshold times its
block's relative noise level (:func:`block_levels`); :class:`OutlierCandidates` keeps them
across frames and :meth:`OutlierCandidates.select` applies the channel's final threshold
(:func:`outlier_threshold`, from its length). ``docs/health.md`` (Outliers) has the why.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..distributions import MAD_TO_SIGMA, normal_isf
from .blocks import BLOCK_SAMPLES
from .result import ALPHA, N_LISTED, Outlier

__all__ = [
    "CANDIDATE_Z",
    "CLEAN_Z",
    "MAX_BLOCK_LEVEL",
    "MAX_CANDIDATES",
    "MEDIAN_STRIDE",
    "MIN_OUTLIER_LSB",
    "OutlierCandidates",
    "block_levels",
    "candidates",
    "local_levels",
    "lsb_of",
    "on_grid",
    "outlier_threshold",
    "sigma_mad",
]

#: A block's median is taken over every MEDIAN_STRIDE-th of its samples; the frame's MAD over
#: the deviations of the samples half-way between those (1/8 of the frame).
MEDIAN_STRIDE: int = 4
#: A block's noise level (from its squared differences) relative to the frame's is trusted up to
#: this factor: a sample in a noisier block is judged against a larger sigma, but a burst of
#: spikes cannot raise its own threshold more than this.
MAX_BLOCK_LEVEL: float = 3.0
#: The lowest outlier threshold (robust z), for the shortest records; candidates are kept above
#: the threshold of the samples seen so far (the final one, from the channel's length, is higher).
CANDIDATE_Z: float = 4.0
#: Samples beyond this robust z are replaced by their block median in the block sums that the
#: step and stationarity tests use (5 sigma: 6e-7 of Gaussian samples, no effect on them).
CLEAN_Z: float = 5.0
#: An outlier must also lie this many quantization steps (LSB) from the local median: a signal
#: below one LSB toggling between two levels is not a spike.
MIN_OUTLIER_LSB: float = 2.0
#: Outlier candidates kept per channel; beyond it the candidate floor rises (counts become
#: lower bounds, and say so).
MAX_CANDIDATES: int = 1 << 20
_MEAN_ABS_TO_SIGMA = math.sqrt(math.pi / 2.0)


def outlier_threshold(n_samples: int) -> float:
    """Family-wise robust-z threshold of a channel of ``n_samples``: Phi^-1(1 - ALPHA / (2 n)),
    at least CANDIDATE_Z (a Bonferroni bound over the samples; 5.8 for 10^6 samples)."""
    return max(normal_isf(ALPHA / (2.0 * max(n_samples, 1))), CANDIDATE_Z)


class OutlierCandidates:
    """The outlier candidates of one channel, kept across frames (at most :data:`MAX_CANDIDATES`).

    ``floor`` is the robust z (relative to the block level) a sample must pass to be kept; it
    rises beyond MAX_CANDIDATES, and the final count is then a lower bound.
    """

    def __init__(self) -> None:
        self.idx: list[NDArray[np.int64]] = []
        self.z: list[NDArray[np.float32]] = []  # deviation / the frame's sigma
        self.lev: list[NDArray[np.float32]] = []  # the block's noise level relative to the frame's
        self.t: list[NDArray[np.float64]] = []
        self.v: list[NDArray[np.float64]] = []
        self.n = 0
        self.floor = CANDIDATE_Z

    def add(self, idx: NDArray[np.int64], z: NDArray[np.float64], lev: NDArray[np.float64],
            t: NDArray[np.float64], v: NDArray[np.float64], floor: float) -> None:
        """Keep the samples (index, z, level, time, value) with |z| > ``floor`` * level."""
        keep = np.abs(z) > floor * lev
        self.idx.append(idx[keep])
        self.z.append(z[keep].astype(np.float32))
        self.lev.append(lev[keep].astype(np.float32))
        self.t.append(t[keep])
        self.v.append(v[keep])
        self.n += int(keep.sum())
        if self.n > MAX_CANDIDATES:  # raise the floor: keep the larger half
            za = np.abs(np.concatenate(self.z)) / np.concatenate(self.lev)
            self.floor = float(np.median(za))
            sel = za > self.floor
            self.idx = [np.concatenate(self.idx)[sel]]
            self.z = [np.concatenate(self.z)[sel]]
            self.lev = [np.concatenate(self.lev)[sel]]
            self.t = [np.concatenate(self.t)[sel]]
            self.v = [np.concatenate(self.v)[sel]]
            self.n = int(sel.sum())

    def select(self, n_samples: int) -> tuple[float, NDArray[np.int64], tuple[Outlier, ...], bool]:
        """The outliers of a channel of ``n_samples``: (threshold z, sorted read-only indices, the
        :data:`~inertia_cli.health.result.N_LISTED` worst, whether the count is a lower bound)."""
        k = outlier_threshold(n_samples)
        idx = np.concatenate(self.idx) if self.idx else np.empty(0, dtype=np.int64)
        z = np.concatenate(self.z) if self.z else np.empty(0, dtype=np.float32)
        lev = np.concatenate(self.lev) if self.lev else np.empty(0, dtype=np.float32)
        sel = np.abs(z) > max(k, self.floor) * lev
        order = np.argsort(-np.abs(z[sel]), kind="stable")[:N_LISTED]
        ts = np.concatenate(self.t)[sel] if self.t else np.empty(0)
        vs = np.concatenate(self.v)[sel] if self.v else np.empty(0)
        worst = tuple(Outlier(int(idx[sel][i]), float(ts[i]), float(vs[i]), float(z[sel][i])) for i in order)
        flagged = np.sort(idx[sel]).astype(np.int64)
        flagged.flags.writeable = False
        return k, flagged, worst, self.floor > k


def local_levels(blocks: NDArray[np.float64], lsb: float) -> tuple[NDArray[np.float64], float]:
    """The median of each block (row of ``blocks``, of every MEDIAN_STRIDE-th sample) and the
    frame's robust sigma: :func:`sigma_mad` of the deviations of the samples half-way between
    those from their block median (so that the median's own error is part of it); ``lsb`` > 0
    for quantized data."""
    sub = blocks[:, ::MEDIAN_STRIDE].copy()  # a fresh array, partitioned in place
    h = sub.shape[1] // 2
    sub.partition(h, axis=1)
    med = sub[:, h]
    other = np.abs(blocks[:, MEDIAN_STRIDE // 2:: 2 * MEDIAN_STRIDE] - med[:, None]).ravel()
    return med, sigma_mad(other, lsb)


def candidates(x: NDArray[np.float64], blocks: NDArray[np.float64], med: NDArray[np.float64], thr: float,
               scale: float, m: int) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Samples farther than ``thr`` from their block median: (index in the frame, block, z)."""
    sus = np.flatnonzero((blocks.max(axis=1) - med > thr) | (med - blocks.min(axis=1) > thr))
    dev = blocks[sus] - med[sus, None]
    r, c = np.nonzero(np.abs(dev) > thr)
    blk = sus[r]
    idx = blk * blocks.shape[1] + c
    z = dev[r, c] / scale
    tail = x[m:] if m else x[:0]
    if tail.size:  # the tail after the last whole block: that block's median
        dt = tail - med[-1]
        ct = np.flatnonzero(np.abs(dt) > thr)
        blk = np.concatenate((blk, np.full(ct.size, med.size - 1)))
        idx = np.concatenate((idx, m + ct))
        z = np.concatenate((z, dt[ct] / scale))
    return idx, blk, z


def block_levels(dx: NDArray[np.float64], d2: NDArray[np.float64] | None, idx: NDArray[np.int64],
                 blk: NDArray[np.int64], nb: int, m: int) -> NDArray[np.float64]:
    """Noise level of each candidate's block relative to the frame, between 1 and MAX_BLOCK_LEVEL.

    From the block's squared first differences without those that touch a candidate (so a
    spike does not raise its own threshold), over the median block's.
    """
    lev = np.ones(idx.size)
    if d2 is None or nb < 2:
        return lev
    typical = float(np.partition(d2, nb // 2)[nb // 2]) / BLOCK_SAMPLES
    if typical <= 0:
        return lev
    touched = np.unique(np.concatenate((idx, idx + 1)))
    touched = touched[touched < m]
    tb = touched // BLOCK_SAMPLES
    minus = np.bincount(tb, weights=dx[touched] ** 2, minlength=nb)
    count = BLOCK_SAMPLES - np.bincount(tb, minlength=nb)
    inside = blk < nb
    b = np.minimum(blk, nb - 1)
    rel = (d2[b] - minus[b]) / np.maximum(count[b], 1) / typical
    lev[inside] = np.sqrt(np.clip(rel[inside], 1.0, MAX_BLOCK_LEVEL ** 2))
    return lev


def sigma_mad(adev: NDArray[np.float64], lsb: float) -> float:
    """Robust sigma (1.4826 MAD) from absolute deviations from a local median (``adev`` is
    reordered in place).

    For quantized data (``lsb`` > 0) the median is interpolated within its quantization level
    (the samples at a level stand for a uniform spread over it); otherwise the MAD of
    quantized data is biased by up to LSB / 2. A zero MAD (more than half the samples at their
    block median: coarse quantization) falls back to the mean absolute deviation.
    """
    half = adev.size // 2
    adev.partition(half)  # in place: the caller's temporary
    mad = float(adev[half])
    if lsb > 0 and mad > 0:
        tol = 1e-3 * lsb  # deviations of one level differ by rounding only
        at = int(np.count_nonzero(np.abs(adev - mad) <= tol))
        if at > 1:
            below = int(np.count_nonzero(adev < mad - tol))
            mad += lsb * ((half + 0.5 - below) / at - 0.5)
    if mad > 0:
        return MAD_TO_SIGMA * mad
    return _MEAN_ABS_TO_SIGMA * float(adev.mean())


def on_grid(y: NDArray[np.float64], lsb: float) -> bool:
    """True when the samples sit on a grid of step ``lsb`` (quantized data)."""
    r = (y - y[0]) / lsb
    return bool(np.all(np.abs(r - np.round(r)) < 1e-3))


def lsb_of(y: NDArray[np.float64]) -> float:
    """The smallest non-zero difference between consecutive samples: the quantization step of
    quantized data (tiny for unquantized data)."""
    d = np.abs(np.diff(y))
    d = d[d > 0]
    return float(d.min()) if d.size else 0.0

