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

import os

# OpenMP threads that spin between parallel regions steal the core from the other thread (the
# HDF5 decoder, another job) on a busy machine: with the default policy the engine's short,
# interruptible kernel calls ran 3x slower at load 6 on two cores. Passive waiting costs
# nothing measurable on an idle machine. Must be set before numba starts its OpenMP runtime.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

#: phase points per tile of the overlapping kernels (8 bytes each, per stream and channel).
TILE_POINTS = 16384

#: reassociation lets LLVM vectorise the sums (several partial accumulators), contraction
#: allows fused multiply-adds; neither loses accuracy (the results agree with a plain
#: left-to-right numpy sum to ~1e-14, tested).
_FAST = {"reassoc", "contract"}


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


@njit(cache=True, nogil=True, fastmath=_FAST)
def _window(xc, m, j):  # pragma: no cover - compiled
    s = 0.0
    for i in range(j, j + m):
        s += xc[i + 2 * m] - 2.0 * xc[i + m] + xc[i]
    return s


# =========================================================================================
# range kernels: the same sums over a window of terms, on a buffer of the phase
# =========================================================================================
# ``x`` is a (C, L) buffer holding the phase points with global indices x0 .. x0 + L - 1 (a
# whole record, or the recent history of a stream); ``lo``/``hi`` give, per averaging factor,
# the global range of terms to add. Used by :mod:`.allan_engine` for streamed records and, in
# pieces of bounded work (so that Ctrl-C is answered between calls), for in-memory ones.


@njit(cache=True, parallel=True, nogil=True)
def range_sums(x, x0, ms, d, lo, hi, tile, acc):  # pragma: no cover - compiled
    """acc[k] plus, per k, the sum over global i in [lo[k], hi[k]) of the squared d-th
    overlapping difference at lag ms[k] (d = 2 Allan, 3 Hadamard). Returns (K, C).

    Tiles are the multiples of ``tile`` of the global index and their partial sums are added
    to ``acc`` in order: a record summed in consecutive calls gets exactly the sums of one call.
    """
    c_count = x.shape[0]
    k_count = ms.shape[0]
    a = (lo.min() // tile) * tile
    b = hi.max()
    out = acc.copy()
    if b <= a:
        return out
    n_tiles = (b - a + tile - 1) // tile
    part = np.zeros((n_tiles, k_count, c_count))
    for t in prange(n_tiles):
        t_lo = a + t * tile
        t_hi = min(t_lo + tile, b)
        for c in range(c_count):
            xc = x[c]
            for k in range(k_count):
                lo_k = max(t_lo, lo[k])
                hi_k = min(t_hi, hi[k])
                if hi_k <= lo_k:
                    continue
                if d == 2:
                    part[t, k, c] = _sum_d2(xc, lo_k - x0, hi_k - x0, ms[k])
                else:
                    part[t, k, c] = _sum_d3(xc, lo_k - x0, hi_k - x0, ms[k])
    for t in range(n_tiles):
        for k in range(k_count):
            for c in range(c_count):
                out[k, c] += part[t, k, c]  # in tile order (adding the zeros of skipped tiles is exact)
    return out


@njit(cache=True, parallel=True, nogil=True)
def strided_range_sums(x, x0, ms, d, lo, hi, acc):  # pragma: no cover - compiled
    """acc plus the non-overlapping terms i = 0, m, 2m, ... with lo[k] <= i < hi[k] (global),
    added in order."""
    c_count = x.shape[0]
    k_count = ms.shape[0]
    out = acc.copy()
    for p in prange(k_count * c_count):
        k = p // c_count
        c = p % c_count
        m = ms[k]
        i = ((lo[k] + m - 1) // m) * m
        s = out[k, c]
        while i < hi[k]:
            j = i - x0
            if d == 2:
                v = x[c, j + 2 * m] - 2.0 * x[c, j + m] + x[c, j]
            else:
                v = x[c, j + 3 * m] - 3.0 * x[c, j + 2 * m] + 3.0 * x[c, j + m] - x[c, j]
            s += v * v
            i += m
        out[k, c] = s
    return out


@njit(cache=True, nogil=True, fastmath=_FAST)
def _slide_from(xc, m, a, b, w, s):  # pragma: no cover - compiled
    """Windows a .. b-1 (buffer indices): W_t = W_{t-1} + T_{t-1}, s += W_t^2; returns (s, W_{b-1})."""
    p = xc[a - 1 : b - 1]
    q = xc[a - 1 + m : b - 1 + m]
    r = xc[a - 1 + 2 * m : b - 1 + 2 * m]
    u = xc[a - 1 + 3 * m : b - 1 + 3 * m]
    for t in range(b - a):
        w += u[t] - 3.0 * r[t] + 3.0 * q[t] - p[t]
        s += w * w
    return s, w


@njit(cache=True, parallel=True, nogil=True)
def modified_range(x, x0, ms, j_lo, j_hi, w_prev, b_prev, acc):  # pragma: no cover - compiled
    """Modified Allan, windows j in [j_lo[k], j_hi[k]) (global starts); W_j = sum_{i=j}^{j+m-1} D_i.

    Windows come in blocks of max(65536, 8 m) starts, each beginning from a freshly summed
    window (rounding cannot accumulate over the record); a block's sum of W_j^2 is added to the
    total when the block ends (or the record does). State carried between calls: ``w_prev``
    (W_{j_lo - 1}), ``b_prev`` (the open block's partial sum), updated in place. Returns acc
    plus the closed blocks' sums (K, C).
    """
    c_count = x.shape[0]
    k_count = ms.shape[0]
    out = acc.copy()
    for p in prange(k_count * c_count):
        k = p // c_count
        c = p % c_count
        xc = x[c]
        m = ms[k]
        block = max(65536, 8 * m)
        w = w_prev[k, c]
        bsum = b_prev[k, c]
        s = out[k, c]
        j = j_lo[k]
        while j < j_hi[k]:
            end = min((j // block + 1) * block, j_hi[k])
            if j % block == 0:
                w = _window(xc, m, j - x0)
                bsum = w * w
                j += 1
            if end > j:
                bsum, w = _slide_from(xc, m, j - x0, end - x0, w, bsum)
            j = end
            if j % block == 0:  # the block is complete
                s += bsum
                bsum = 0.0
        out[k, c] = s
        w_prev[k, c] = w
        b_prev[k, c] = bsum
    return out


@njit(cache=True, parallel=True, nogil=True)
def strip_sums(xs, a_arr, d, g, r0, t_arr):  # pragma: no cover - compiled
    """Overlapping sums of long taus m_k = a_k g from a strip of rows of the phase.

    ``xs`` is (C, P, w) with xs[c, p, r] = x[c, p g + r0 + r]; term i = p g + r0 + r of tau k
    is added when i < t_arr[k] (its number of terms), so every row it reads holds data.
    """
    c_count, p_count, w = xs.shape
    k_count = a_arr.shape[0]
    out = np.zeros((k_count, c_count))
    for q in prange(k_count * c_count):
        k = q // c_count
        c = q % c_count
        a = a_arr[k]
        s = 0.0
        for p in range(p_count - d * a):
            rmax = min(w, t_arr[k] - (p * g + r0))
            if rmax <= 0:
                break
            r_0 = xs[c, p]
            r_1 = xs[c, p + a]
            r_2 = xs[c, p + 2 * a]
            if d == 2:
                for r in range(rmax):
                    v = r_2[r] - 2.0 * r_1[r] + r_0[r]
                    s += v * v
            else:
                r_3 = xs[c, p + 3 * a]
                for r in range(rmax):
                    v = r_3[r] - 3.0 * r_2[r] + 3.0 * r_1[r] - r_0[r]
                    s += v * v
        out[k, c] = s
    return out


@njit(cache=True, nogil=True)
def modified_cursor(pa, pb, pc, pd, w, comp, s):  # pragma: no cover - compiled
    """Far modified Allan: slide W over windows whose T_{t} = pd - 3 pc + 3 pb - pa (rows of
    one channel, aligned); Kahan-compensated W (no block restarts on this path). Returns
    (s, w, comp) after the windows."""
    for t in range(pa.shape[0]):
        v = (pd[t] - 3.0 * pc[t] + 3.0 * pb[t] - pa[t]) - comp
        nw = w + v
        comp = (nw - w) - v
        w = nw
        s += w * w
    return s, w, comp


@njit(cache=True, nogil=True)
def phase_continue(y, mean, tau0, s, comp, out):  # pragma: no cover - compiled
    """out[i] = tau0 * (Kahan running sum after y[i]) continuing from state (s, comp); returns it."""
    for i in range(y.shape[0]):
        v = (y[i] - mean) - comp
        t = s + v
        comp = (t - s) - v
        s = t
        out[i] = s * tau0
    return s, comp
