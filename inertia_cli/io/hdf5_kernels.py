"""Compiled helper of :mod:`.hdf5_chunks` (imported lazily: it loads numba)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def unshuffle8(src, n, out):  # pragma: no cover - compiled
    """Undo the HDF5 byte-shuffle filter for 8-byte little-endian elements: byte b of element i
    is src[b n + i]; ``out`` is the (n,) uint64 view of the result."""
    for i in range(n):
        v = np.uint64(0)
        for b in range(8):
            v |= np.uint64(src[b * n + i]) << np.uint64(8 * b)
        out[i] = v
