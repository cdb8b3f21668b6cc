"""Fast reading of chunked HDF5 datasets: raw chunks decoded in parallel, outside the HDF5 library.

For a 1-D little-endian float64 dataset whose filter pipeline is (byte shuffle, then) deflate
or nothing - what ``inertia ingest`` and every mainstream writer produce - the chunks' file
offsets are taken once from the HDF5 chunk index, and each chunk is read with ``os.pread``,
inflated with ``zlib`` and un-shuffled by a small compiled loop. All three release the GIL, so
the chunks of a block are decoded on two threads while the caller works on the previous block
(h5py's own read is single-threaded and about 4x slower). Anything else (other filters, dtypes,
sparse or unallocated chunks, 2-D datasets) falls back to h5py slicing, with the same values.
"""

from __future__ import annotations

import os
import sys
import zlib
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["FastDataset", "read_block", "decode_pool"]

try:  # ISA-L's inflate is about twice as fast as zlib's (same streams, same results)
    from isal.isal_zlib import decompress as _inflate
    from isal.isal_zlib import error as _InflateError
except ImportError:  # pragma: no cover - isal is a dependency; zlib is the fallback
    _inflate = zlib.decompress
    _InflateError = zlib.error

#: Decoded chunks kept per dataset for random access (4 x 512 KiB).
CACHE_CHUNKS = 4
_SHUFFLE = 2
_DEFLATE = 1
_POOL: ThreadPoolExecutor | None = None


def decode_pool() -> ThreadPoolExecutor:
    """The module's decoding threads (two: the machines this tool targets have few cores to spare)."""
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=2, thread_name_prefix="inertia-h5")
    return _POOL


#: Datasets of at least this many samples are un-shuffled by the compiled loop. Numpy's eight
#: strided byte copies take ~0.18 ms per 64 Ki-sample chunk, the compiled loop ~0.04 ms, but
#: loading it costs ~0.08 s once even with numba already started (measured): the loop pays
#: off from ~560 chunks, 3.7e7 samples.
COMPILED_MIN_SAMPLES = 1 << 25


def _unshuffle(raw: bytes, n: int, compiled: bool) -> NDArray[np.float64]:
    src = np.frombuffer(raw, dtype=np.uint8)
    if not compiled:
        # byte b of element i is src[b n + i]: one strided copy per byte plane (2x faster than
        # a transposed copy of the whole (8, n) block)
        planes = src.reshape(8, n)
        out8 = np.empty((n, 8), dtype=np.uint8)
        for b in range(8):
            out8[:, b] = planes[b]
        return out8.view("<f8").ravel()
    from .hdf5_kernels import unshuffle8

    out = np.empty(n, dtype="<f8")
    unshuffle8(src, n, out.view(np.uint64))
    return out


class FastDataset:
    """Parallel raw-chunk reader of one eligible dataset (see :meth:`open`)."""

    def __init__(self, fd: int, chunk: int, n: int, offsets: NDArray[np.int64], sizes: NDArray[np.int64],
                 shuffle: bool, deflate: bool) -> None:
        self.fd = fd
        self.chunk = chunk
        self.n = n
        self.offsets = offsets
        self.sizes = sizes
        self.shuffle = shuffle
        self.deflate = deflate
        self._cache: dict[int, NDArray[np.float64]] = {}  # the last few decoded chunks (random access)

    @classmethod
    def open(cls, ds: Any, fd: int) -> FastDataset | None:
        """A reader for ``ds`` (an h5py Dataset) reading file descriptor ``fd``, or None."""
        try:
            if ds.ndim != 1 or ds.dtype.str != "<f8" or ds.chunks is None or ds.shape[0] == 0:
                return None
            plist = ds.id.get_create_plist()
            filters = [plist.get_filter(i)[0] for i in range(plist.get_nfilters())]
            if filters not in ([], [_DEFLATE], [_SHUFFLE, _DEFLATE]):
                return None
            if ds.id.get_offset() is not None:  # contiguous storage has an offset; chunked does not
                return None
            chunk = int(ds.chunks[0])
            n = int(ds.shape[0])
            n_chunks = -(-n // chunk)
            if ds.id.get_num_chunks() != n_chunks:  # sparse: unallocated chunks read as fill value
                return None
            offsets = np.empty(n_chunks, dtype=np.int64)
            sizes = np.empty(n_chunks, dtype=np.int64)
            for i in range(n_chunks):
                info = ds.id.get_chunk_info(i)
                if info.filter_mask != 0 or info.chunk_offset[0] != i * chunk:
                    return None
                offsets[i] = info.byte_offset
                sizes[i] = info.size
        except (AttributeError, TypeError, ValueError, RuntimeError, OSError):  # h5py's errors derive from these
            return None
        return cls(fd, chunk, n, offsets, sizes, _SHUFFLE in filters, _DEFLATE in filters)

    def decode(self, i: int) -> NDArray[np.float64]:
        """The values of chunk ``i`` (a full chunk of ``self.chunk`` samples)."""
        raw = os.pread(self.fd, int(self.sizes[i]), int(self.offsets[i]))
        if len(raw) != self.sizes[i]:
            raise OSError(f"short read of HDF5 chunk {i}")
        if self.deflate:
            try:
                raw = _inflate(raw)
            except (_InflateError, zlib.error) as exc:
                raise OSError(f"corrupt HDF5 chunk {i} ({exc})") from None
        if len(raw) != 8 * self.chunk:
            raise OSError(f"HDF5 chunk {i} decodes to {len(raw)} bytes, expected {8 * self.chunk}")
        if self.shuffle:
            return _unshuffle(raw, self.chunk, self.n >= COMPILED_MIN_SAMPLES or "numba" in sys.modules)
        return np.frombuffer(raw, dtype="<f8").copy()

    def submit(self, s: int, e: int, *, cache: bool = False) -> list[tuple[int, Any]]:
        """Start decoding the chunks covering samples [s, e) (``cache``: keep the last
        :data:`CACHE_CHUNKS` decoded chunks, for random access in small windows)."""
        pool = decode_pool()
        out: list[tuple[int, Any]] = []
        for i in range(s // self.chunk, -(-e // self.chunk)):
            hit = self._cache.get(i) if cache else None
            out.append((i, hit if hit is not None else pool.submit(self.decode, i)))
        return out

    def gather(self, s: int, e: int, futures: list[tuple[int, Any]], *, cache: bool = False) -> NDArray[np.float64]:
        out = np.empty(e - s, dtype=np.float64)
        for i, fut in futures:
            a = fut.result() if isinstance(fut, Future) else fut
            if cache:
                self._cache.pop(i, None)
                self._cache[i] = a
                while len(self._cache) > CACHE_CHUNKS:
                    self._cache.pop(next(iter(self._cache)))
            c0 = i * self.chunk
            lo, hi = max(s, c0), min(e, c0 + self.chunk)
            out[lo - s : hi - s] = a[lo - c0 : hi - c0]
        return out

    def read(self, s: int, e: int, *, cache: bool = False) -> NDArray[np.float64]:
        """Samples [s, e) as float64."""
        return self.gather(s, e, self.submit(s, e, cache=cache), cache=cache)


def read_block(readers: Sequence[FastDataset], s: int, e: int) -> list[NDArray[np.float64]]:
    """Samples [s, e) of several datasets, all their chunks decoded in parallel."""
    futs = [r.submit(s, e) for r in readers]
    return [r.gather(s, e, f) for r, f in zip(readers, futs)]
