"""Frames and blocks: the units the health screen works in, and the per-block sums it keeps.

The screen cuts a channel into frames of :data:`FRAME_SAMPLES` (the outlier test's scale) and
each frame into blocks of :data:`BLOCK_SAMPLES` (the local median, and the unit of the block
series the step and stationarity tests work on). :class:`BlockSums` keeps, per block, the sum
of the (cleaned) samples, the sum of squared first differences, their count, the block's start
time and first index: at most :data:`MAX_BLOCKS` rows, neighbouring blocks being merged in
pairs beyond that, so memory stays bounded whatever the record length.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["BLOCK_SAMPLES", "FRAME_BLOCKS", "FRAME_SAMPLES", "MAX_BLOCKS", "BlockSums", "row_dots"]

#: Samples per block: the local median of the outlier test and the unit of the block series
#: that the step and stationarity tests work on.
BLOCK_SAMPLES: int = 256
#: Blocks per frame: the robust noise scale (MAD) of the outlier test is the median of its
#: sub-frames' scales.
FRAME_BLOCKS: int = 128
FRAME_SAMPLES: int = BLOCK_SAMPLES * FRAME_BLOCKS
#: Per-block sums kept per channel (blocks merge in pairs beyond it).
MAX_BLOCKS: int = 1 << 16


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

