"""Fused numba kernels of the deviation engine (imported lazily by :mod:`.allan`).

Everything works on one phase array ``x`` of shape (N, C): N = n + 1 phase points of C
channels, row-major, so a pass over the data reads all channels of a row together. The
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

#: rows per tile of the overlapping kernels (x 8 bytes x C channels per stream).
TILE_ROWS = 8192


@njit(cache=True, nogil=True)
def phase_from_rate(y, mean, tau0, out, col):  # pragma: no cover - compiled
    """out[0, col] = 0, out[i + 1, col] = tau0 * sum_{k<=i} (y[k] - mean), Kahan-compensated."""
    s = 0.0
    comp = 0.0
    out[0, col] = 0.0
    for i in range(y.shape[0]):
        v = (y[i] - mean) - comp
        t = s + v
        comp = (t - s) - v
        s = t
        out[i + 1, col] = s * tau0


@njit(cache=True, parallel=True, nogil=True)
def overlapping_sums(x, ms, d, tile):  # pragma: no cover - compiled
    """Sums over i of the squared d-th differences (d = 2 Allan, 3 Hadamard) at stride 1.

    Returns (K, C): for each m in ``ms`` and channel c, sum_{i=0}^{N-d*m-1} D_i^2 with
    D_i = x[i+2m] - 2 x[i+m] + x[i] (d = 2) or x[i+3m] - 3 x[i+2m] + 3 x[i+m] - x[i] (d = 3).
    """
    n, c_count = x.shape
    k_count = ms.shape[0]
    n_tiles = (n + tile - 1) // tile
    part = np.zeros((n_tiles, k_count, c_count))
    for t in prange(n_tiles):
        lo = t * tile
        acc = np.zeros(c_count)
        for k in range(k_count):
            m = ms[k]
            hi = min(lo + tile, n - d * m)
            if hi <= lo:
                continue
            acc[:] = 0.0
            if c_count == 1:
                s = 0.0
                if d == 2:
                    for i in range(lo, hi):
                        v = x[i + 2 * m, 0] - 2.0 * x[i + m, 0] + x[i, 0]
                        s += v * v
                else:
                    for i in range(lo, hi):
                        v = x[i + 3 * m, 0] - 3.0 * x[i + 2 * m, 0] + 3.0 * x[i + m, 0] - x[i, 0]
                        s += v * v
                acc[0] = s
            elif d == 2:
                for i in range(lo, hi):
                    for c in range(c_count):
                        v = x[i + 2 * m, c] - 2.0 * x[i + m, c] + x[i, c]
                        acc[c] += v * v
            else:
                for i in range(lo, hi):
                    for c in range(c_count):
                        v = x[i + 3 * m, c] - 3.0 * x[i + 2 * m, c] + 3.0 * x[i + m, c] - x[i, c]
                        acc[c] += v * v
            for c in range(c_count):
                part[t, k, c] = acc[c]
    out = np.zeros((k_count, c_count))
    for t in range(n_tiles):
        for k in range(k_count):
            for c in range(c_count):
                out[k, c] += part[t, k, c]
    return out


@njit(cache=True, parallel=True, nogil=True)
def strided_sums(x, ms, d):  # pragma: no cover - compiled
    """Non-overlapping version: i = 0, m, 2m, ... (stride m), same differences."""
    n, c_count = x.shape
    k_count = ms.shape[0]
    out = np.zeros((k_count, c_count))
    for k in prange(k_count):
        m = ms[k]
        for c in range(c_count):
            s = 0.0
            i = 0
            while i + d * m < n:
                if d == 2:
                    v = x[i + 2 * m, c] - 2.0 * x[i + m, c] + x[i, c]
                else:
                    v = x[i + 3 * m, c] - 3.0 * x[i + 2 * m, c] + 3.0 * x[i + m, c] - x[i, c]
                s += v * v
                i += m
            out[k, c] = s
    return out


@njit(cache=True, nogil=True)
def _window(x, m, c, j):  # pragma: no cover - compiled
    s = 0.0
    for i in range(j, j + m):
        s += x[i + 2 * m, c] - 2.0 * x[i + m, c] + x[i, c]
    return s


@njit(cache=True, parallel=True, nogil=True)
def modified_sums(x, ms):  # pragma: no cover - compiled
    """Modified Allan: sum over j = 0..N-3m of (sum_{i=j}^{j+m-1} D_i)^2, D_i the 2nd difference.

    The window sum slides (add D_{j+m}, drop D_j) and is recomputed from scratch every
    max(65536, 8 m) steps so rounding cannot accumulate.
    """
    n, c_count = x.shape
    k_count = ms.shape[0]
    out = np.zeros((k_count, c_count))
    for p in prange(k_count * c_count):
        k = p // c_count
        c = p % c_count
        m = ms[k]
        last = n - 3 * m  # last window start
        if last < 0:
            continue
        resync = max(65536, 8 * m)
        w = _window(x, m, c, 0)
        s = w * w
        since = 0
        for j in range(1, last + 1):
            since += 1
            if since >= resync:
                w = _window(x, m, c, j)
                since = 0
            else:
                a = j + m - 1
                b = j - 1
                w += (x[a + 2 * m, c] - 2.0 * x[a + m, c] + x[a, c]) - (
                    x[b + 2 * m, c] - 2.0 * x[b + m, c] + x[b, c]
                )
            s += w * w
        out[k, c] = s
    return out
