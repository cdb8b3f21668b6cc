"""Fused numba kernels of the deviation engine (imported lazily by :mod:`.allan`).

Everything works on one phase array ``x`` of shape (C, N): C channels of N = n + 1 phase
points, each channel contiguous so the inner loops vectorise. The
kernels return *sums of squares*; normalisation and square roots happen in :mod:`.allan`.

Speed comes from memory traffic, not arithmetic: the overlapping kernels cut the index
range into tiles and evaluate every averaging factor on a tile while the tile is in cache,
so the stream ``x[i]`` is read from memory once for all taus and only the far streams
``x[i + m]``, ``x[i + 2m]`` (``x[i + 3m]``) of large m come from memory again. Tiles are
spread over threads with ``prange``; per-tile partial sums are added afterwards (a pairwise
style summation, more accurate than one running sum).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

#: phase points per tile of the overlapping kernels (8 bytes each, per stream and channel).
TILE_POINTS = 16384

#: reassociation lets LLVM vectorise the sums (several partial accumulators), contraction
#: allows fused multiply-adds; neither loses accuracy (the results agree with a plain
#: left-to-right numpy sum to ~1e-14, tested).
_FAST = {"reassoc", "contract"}


@njit(cache=True, nogil=True)
def phase_from_rate(y, mean, tau0, out, row):  # pragma: no cover - compiled
    """out[row, 0] = 0, out[row, i + 1] = tau0 * sum_{k<=i} (y[k] - mean), Kahan-compensated."""
    s = 0.0
    comp = 0.0
    out[row, 0] = 0.0
    for i in range(y.shape[0]):
        v = (y[i] - mean) - comp
        t = s + v
        comp = (t - s) - v
        s = t
        out[row, i + 1] = s * tau0


@njit(cache=True, nogil=True, fastmath=_FAST)
def _sum_d2(xc, lo, hi, m):  # pragma: no cover - compiled
    # slicing first gives LLVM unit-stride loads it vectorises (7x faster than x[i + m])
    a = xc[lo:hi]
    b = xc[lo + m : hi + m]
    c = xc[lo + 2 * m : hi + 2 * m]
    s = 0.0
    for i in range(hi - lo):
        v = c[i] - 2.0 * b[i] + a[i]
        s += v * v
    return s


@njit(cache=True, nogil=True, fastmath=_FAST)
def _sum_d3(xc, lo, hi, m):  # pragma: no cover - compiled
    a = xc[lo:hi]
    b = xc[lo + m : hi + m]
    c = xc[lo + 2 * m : hi + 2 * m]
    d = xc[lo + 3 * m : hi + 3 * m]
    s = 0.0
    for i in range(hi - lo):
        v = d[i] - 3.0 * c[i] + 3.0 * b[i] - a[i]
        s += v * v
    return s


@njit(cache=True, parallel=True, nogil=True)
def overlapping_sums(x, ms, d, tile):  # pragma: no cover - compiled
    """Sums over i of the squared d-th differences (d = 2 Allan, 3 Hadamard) at stride 1.

    ``x`` is (C, N) phase. Returns (K, C): for each m in ``ms`` and channel c,
    sum_{i=0}^{N-d*m-1} D_i^2 with D_i = x[i+2m] - 2 x[i+m] + x[i] (d = 2) or
    x[i+3m] - 3 x[i+2m] + 3 x[i+m] - x[i] (d = 3).
    """
    c_count, n = x.shape
    k_count = ms.shape[0]
    n_tiles = (n + tile - 1) // tile
    part = np.zeros((n_tiles, k_count, c_count))
    for t in prange(n_tiles):
        lo = t * tile
        for c in range(c_count):
            xc = x[c]
            for k in range(k_count):
                m = ms[k]
                hi = min(lo + tile, n - d * m)
                if hi <= lo:
                    continue
                if d == 2:
                    part[t, k, c] = _sum_d2(xc, lo, hi, m)
                else:
                    part[t, k, c] = _sum_d3(xc, lo, hi, m)
    out = np.zeros((k_count, c_count))
    for t in range(n_tiles):
        for k in range(k_count):
            for c in range(c_count):
                out[k, c] += part[t, k, c]
    return out


@njit(cache=True, parallel=True, nogil=True)
def strided_sums(x, ms, d):  # pragma: no cover - compiled
    """Non-overlapping version: i = 0, m, 2m, ... (stride m), same differences; x is (C, N)."""
    c_count, n = x.shape
    k_count = ms.shape[0]
    out = np.zeros((k_count, c_count))
    for p in prange(k_count * c_count):
        k = p // c_count
        c = p % c_count
        m = ms[k]
        s = 0.0
        i = 0
        while i + d * m < n:
            if d == 2:
                v = x[c, i + 2 * m] - 2.0 * x[c, i + m] + x[c, i]
            else:
                v = x[c, i + 3 * m] - 3.0 * x[c, i + 2 * m] + 3.0 * x[c, i + m] - x[c, i]
            s += v * v
            i += m
        out[k, c] = s
    return out


@njit(cache=True, nogil=True, fastmath=_FAST)
def _window(xc, m, j):  # pragma: no cover - compiled
    s = 0.0
    for i in range(j, j + m):
        s += xc[i + 2 * m] - 2.0 * xc[i + m] + xc[i]
    return s


@njit(cache=True, nogil=True, fastmath=_FAST)
def _slide(xc, m, j0, j1, w):  # pragma: no cover - compiled
    """sum_{j=j0}^{j1-1} W_j^2 with W_{j0} = w, W_{j+1} = W_j + D_{j+m} - D_j (D the 2nd difference)."""
    a = xc[j0 + m : j1 + m]
    b = xc[j0 + 2 * m : j1 + 2 * m]
    c = xc[j0 + 3 * m : j1 + 3 * m]
    s = w * w
    for t in range(j1 - j0 - 1):
        # D_{j+m} - D_j = (x[j+3m] - 2x[j+2m] + x[j+m]) - (x[j+2m] - 2x[j+m] + x[j])
        w += c[t] - 3.0 * b[t] + 3.0 * a[t] - xc[j0 + t]
        s += w * w
    return s


@njit(cache=True, parallel=True, nogil=True)
def modified_sums(x, ms):  # pragma: no cover - compiled
    """Modified Allan: sum over j = 0..N-3m of (sum_{i=j}^{j+m-1} D_i)^2, D_i the 2nd difference.

    ``x`` is (C, N). Within blocks of max(65536, 8 m) window starts the window sum slides
    (W_{j+1} = W_j + D_{j+m} - D_j, a third difference of x); each block starts from a
    freshly summed window, so rounding cannot accumulate over the record.
    """
    c_count, n = x.shape
    k_count = ms.shape[0]
    out = np.zeros((k_count, c_count))
    for p in prange(k_count * c_count):
        k = p // c_count
        c = p % c_count
        xc = x[c]
        m = ms[k]
        count = n - 3 * m + 1  # window starts j = 0 .. n - 3m
        if count <= 0:
            continue
        block = max(65536, 8 * m)
        s = 0.0
        for j0 in range(0, count, block):
            j1 = min(j0 + block, count)
            s += _slide(xc, m, j0, j1, _window(xc, m, j0))
        out[k, c] = s
    return out
