"""Frames and blocks: the units the health screen works in, and the per-block sums it keeps.

The screen cuts a channel into frames of :data:`FRAME_SAMPLES` (the outlier test's scale) and
each frame into blocks of :data:`BLOCK_SAMPLES` (the local median, and the unit of the block
series the step and stationarity tests work on). :class:`BlockSums` keeps, per block, the sum
of the (cleaned) samples, the sum of squared first differences, their count, the block's start
time and first index: at most :data:`MAX_BLOCKS` rows, neighbouring blocks being merged in
pairs beyond that, so memory stays bounded whatever the record length.

:class:`FineSums` keeps the same sums per sub-block of :data:`SUB_BLOCK_SAMPLES` for the first
:data:`FINE_MAX_SAMPLES` samples only: the stationarity test of a record shorter than that works
on them (``docs/health.md``, Non-stationarity), so that it runs on records of a few ten-thousand
samples; a longer record has enough 256-sample blocks and the sub-blocks are dropped.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["BLOCK_SAMPLES", "FINE_MAX_SAMPLES", "FRAME_BLOCKS", "FRAME_SAMPLES", "MAX_BLOCKS", "SUB_BLOCK_SAMPLES",
           "BlockSums", "FineSums", "row_dots"]

#: Samples per block: the local median of the outlier test and the unit of the block series
#: that the step and stationarity tests work on.
BLOCK_SAMPLES: int = 256
#: Blocks per frame: the robust noise scale (MAD) of the outlier test is the median of its
#: sub-frames' scales.
FRAME_BLOCKS: int = 128
FRAME_SAMPLES: int = BLOCK_SAMPLES * FRAME_BLOCKS
#: Per-block sums kept per channel (blocks merge in pairs beyond it).
MAX_BLOCKS: int = 1 << 16
#: Samples per sub-block: the block series of the stationarity test on records shorter than
#: FINE_MAX_SAMPLES (it divides BLOCK_SAMPLES, so the tau grid 16 * 4^k samples is the same).
SUB_BLOCK_SAMPLES: int = 16
#: Sub-block sums are kept while the record is shorter than this: from 2^19 samples on, the
#: 256-sample blocks give each of the stationarity test's 16 half segments at least 128 blocks,
#: i.e. two block taus (1 and 4 blocks) with 32 clusters each.
FINE_MAX_SAMPLES: int = 1 << 19


class BlockSums:
    """Per-block sums of a channel at a resolution of ``BLOCK_SAMPLES * 2**level`` samples."""

    def __init__(self) -> None:
        self.level = 0
        self.parts: list[NDArray[np.float64]] = []  # rows: sum x (cleaned), sum dx^2, n dx, t0, index0
        self.n = 0
        self.carry: NDArray[np.float64] | None = None  # a partial block: sums, and base blocks in it
        self.carry_n = 0

    def add(self, rows: NDArray[np.float64]) -> None:
        """Append base blocks (shape (k, 5)); the resolution may coarsen on the way."""
        if self.level == 0 and self.carry is None:  # no merging yet: store as they are
            self._store(rows)
            return
        while rows.shape[0]:
            group = 1 << self.level
            if self.carry is not None or rows.shape[0] < group:
                take = min(group - self.carry_n, rows.shape[0])
                part = _merge_rows(rows[0], rows[1:take])
                self.carry = part if self.carry is None else _merge_rows(self.carry, part[None, :])
                self.carry_n += take
                rows = rows[take:]
                if self.carry_n == group:
                    row, self.carry, self.carry_n = self.carry, None, 0
                    self._store(row[None, :])
            else:
                whole = (rows.shape[0] // group) * group
                r = rows[:whole].reshape(-1, group, 5)
                merged = r.sum(axis=1)
                merged[:, 3:] = r[:, 0, 3:]  # start time and index of the first base block
                rows = rows[whole:]
                self._store(merged)

    def _store(self, rows: NDArray[np.float64]) -> None:
        self.parts.append(rows)
        self.n += rows.shape[0]
        if self.n > MAX_BLOCKS:
            allr = np.concatenate(self.parts)
            even = allr.shape[0] // 2 * 2
            r = allr[:even].reshape(-1, 2, 5)
            merged = r.sum(axis=1)
            merged[:, 3:] = r[:, 0, 3:]
            self.level += 1
            self.parts, self.n = [merged], merged.shape[0]
            if even < allr.shape[0]:  # the odd block becomes the start of the next one
                left = allr[-1].copy()
                self.carry = left if self.carry is None else _merge_rows(left, self.carry[None, :])
                self.carry_n = (1 << (self.level - 1)) + self.carry_n

    def table(self) -> NDArray[np.float64]:
        return np.concatenate(self.parts) if self.parts else np.empty((0, 5))


class FineSums:
    """Per-sub-block sums (of the cleaned samples, and of their squared first differences) of
    the first :data:`FINE_MAX_SAMPLES` samples of a channel; ``active`` turns False (and the
    sums are dropped) once the channel is longer.

    Sub-block k holds samples ``[k * SUB_BLOCK_SAMPLES, (k + 1) * SUB_BLOCK_SAMPLES)``; the
    first one has no first difference of its first sample (``n_d2`` counts them).
    """

    def __init__(self) -> None:
        self.active = True
        self.sums: list[NDArray[np.float64]] = []
        self.d2: list[NDArray[np.float64]] = []
        self.n = 0  # sub-blocks

    def add(self, x_clean: NDArray[np.float64], dx: NDArray[np.float64], i0: int) -> None:
        """Sub-blocks of one frame (cleaned samples ``x_clean``, their differences ``dx``, the
        frame's first sample index ``i0``, a multiple of SUB_BLOCK_SAMPLES)."""
        if not self.active:
            return
        if i0 + x_clean.size >= FINE_MAX_SAMPLES:
            self.active, self.sums, self.d2, self.n = False, [], [], 0
            return
        k = x_clean.size // SUB_BLOCK_SAMPLES
        if k == 0:
            return
        m = k * SUB_BLOCK_SAMPLES
        self.sums.append(x_clean[:m].reshape(k, SUB_BLOCK_SAMPLES) @ np.ones(SUB_BLOCK_SAMPLES))
        self.d2.append(row_dots(dx[:m].reshape(k, SUB_BLOCK_SAMPLES)))
        self.n += k

    def arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Sums of samples, sums of squared differences and their counts, per sub-block."""
        sums = np.concatenate(self.sums) if self.sums else np.empty(0)
        d2 = np.concatenate(self.d2) if self.d2 else np.empty(0)
        nd2 = np.full(sums.size, float(SUB_BLOCK_SAMPLES))
        if nd2.size:
            nd2[0] -= 1  # the first sample has no predecessor
        return sums, d2, nd2


def _merge_rows(first: NDArray[np.float64], more: NDArray[np.float64]) -> NDArray[np.float64]:
    out = first.copy()
    if more.shape[0]:
        out[:3] += more[:, :3].sum(axis=0)
    return out



def row_dots(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sum of squares of each row (numpy >= 2: one pass, no temporary)."""
    if hasattr(np, "vecdot"):
        return np.vecdot(a, a)
    return np.einsum("ij,ij->i", a, a)  # pragma: no cover - numpy 1.26

