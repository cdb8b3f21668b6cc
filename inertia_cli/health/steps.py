"""Bias steps: the difference of the block means either side of each block boundary, at octave
window lengths, against the Allan deviation at that scale.

:func:`detect_steps` works on the block series that
:class:`~inertia_cli.health.blocks.BlockSums` keeps (outliers already replaced by their block
median). ``docs/health.md`` (Bias steps) has the why.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..distributions import t_isf
from .result import ALPHA, Step

__all__ = ["STEP_MIN_WINDOWS", "STEP_MIN_Z", "detect_steps"]

#: Steps: the longest window tested is record / STEP_MIN_WINDOWS (enough windows to know the
#: Allan variance at that scale).
STEP_MIN_WINDOWS: int = 64
#: Steps: a step must also stand at least this many standard deviations above the noise at its
#: scale ("far above"; real records resolve smaller ones that do not matter for a fit).
STEP_MIN_Z: float = 6.0


def detect_steps(y: NDArray[np.float64], a1: NDArray[np.float64], t_blk: NDArray[np.float64],
                 i_blk: NDArray[np.int64], tau_b: float) -> tuple[tuple[Step, ...], tuple[float, ...]]:
    """Bias steps in the block means ``y`` (block length ``tau_b`` [s]).

    At each window length L (octaves, up to len(y) / STEP_MIN_WINDOWS blocks) and each block
    boundary, d = mean(next L blocks) - mean(previous L blocks). For stationary noise of any
    kind E[d^2] = 2 AVAR(L tau_b), so z = d / sqrt(mean d^2) is a standard score; the mean is
    taken with the positions already detected left out, and d is first divided by the local
    white-noise level (from ``a1``, the per-block Allan variance at one sample) so that a noise
    level that changes does not make steps. The threshold is the Student t quantile (the
    variance is estimated from M / (2L) - 1 independent differences) at ALPHA / (2 K), K the
    number of positions over all windows (Bonferroni), and at least STEP_MIN_Z. Detections
    within a window of a larger one are the same step.
    """
    m = y.size
    scales = []
    L = 1
    while m >= STEP_MIN_WINDOWS * L:
        scales.append(L)
        L *= 2
    if not scales:
        return (), ()
    a_glob = float(a1.mean())
    c = np.concatenate(([0.0], np.cumsum(y - y.mean())))
    ca = np.concatenate(([0.0], np.cumsum(a1)))
    n_pos = sum(m - 2 * L + 1 for L in scales)
    hits: list[tuple[float, int, int, float]] = []
    for L in scales:
        s = (c[L:] - c[:-L]) / L
        d = s[L:] - s[:-L]  # boundary at block k + L
        q = (ca[2 * L:] - ca[: -2 * L]) / (2 * L) / a_glob if a_glob > 0 else np.ones_like(d)
        u = d / np.sqrt(np.maximum(q, 1e-12))
        crit = max(t_isf(ALPHA / (2.0 * n_pos), m / (2.0 * L) - 1.0), STEP_MIN_Z)
        keep = np.ones(u.size, dtype=bool)
        v = 0.0
        for _ in range(4):  # leave out the positions near detections, until that settles
            v = float(np.mean(u[keep] ** 2)) if keep.any() else 0.0
            if v <= 0:
                break
            z = u / math.sqrt(v)
            new = ~_dilate(np.abs(z) > crit, L)
            if np.array_equal(new, keep):
                break
            keep = new
        if v <= 0:
            continue
        for k in np.flatnonzero(np.abs(z) > crit):
            hits.append((float(abs(z[k])), L, int(k + L), float(d[k])))
    hits.sort(key=lambda h: -h[0])
    found: list[tuple[int, int, float, float]] = []  # (block, L, size, z)
    for zabs, L, blk, size in hits:
        if any(abs(blk - b) <= max(L, L2) for b, L2, _, _ in found):
            continue
        found.append((blk, L, size, zabs if size >= 0 else -zabs))
    found.sort()
    steps = tuple(Step(int(i_blk[b]), float(t_blk[b]), size, z, L * tau_b) for b, L, size, z in found)
    return steps, tuple(L * tau_b for L in scales)


def _dilate(mask: NDArray[np.bool_], r: int) -> NDArray[np.bool_]:
    """Positions within ``r`` of a True."""
    c = np.concatenate(([0], np.cumsum(mask)))
    n = mask.size
    lo = np.clip(np.arange(n) - r, 0, n)
    hi = np.clip(np.arange(n) + r + 1, 0, n)
    return (c[hi] - c[lo]) > 0

