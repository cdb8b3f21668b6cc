"""Frames and blocks: the units the health screen works in, and the per-block sums it keeps.

The screen cuts a channel into frames of :data:`FRAME_SAMPLES` (the outlier test's scale) and
each frame into blocks of :data:`BLOCK_SAMPLES` (the local median, and the unit of the block
series the step and stationarity tests work on). :class:`BlockSums` keeps, per block, the sum
of the (cleaned) samples, the sum of squared first differences, their count, the block's start
time and first index: at most :data:`MAX_BLOCKS` rows, neighbouring blocks being merged in
pairs beyond that, so memory stays bounded whatever the record length. Per block it also keeps
the sums of squared differences of adjacent :data:`SUB_BLOCK_SAMPLES`-sample means (and of
overlapping 4 x SUB_BLOCK_SAMPLES-sample means) inside the block: the Allan variance at those
taus within each block, so that the stationarity test sees taus shorter than a block, and runs
on records of a few ten-thousand samples (``docs/health.md``, Non-stationarity).

Row layout (:data:`N_SUMS` summed columns, then the block's first time and index): sum of the
(cleaned) samples; sum dx^2 and its count (one sample); sum of squared differences at
SUB_BLOCK_SAMPLES and its count; the same at 4 x SUB_BLOCK_SAMPLES; t0; index0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["BLOCK_SAMPLES", "FRAME_BLOCKS", "FRAME_SAMPLES", "MAX_BLOCKS", "N_COLS", "N_PAIRS_16", "N_PAIRS_64", "N_SUMS", "SUB_BLOCK_SAMPLES",
           "WITHIN_BLOCK_TAUS", "BlockSums", "row_dots", "within_block_sums"]

#: Samples per block: the local median of the outlier test and the unit of the block series
#: that the step and stationarity tests work on.
BLOCK_SAMPLES: int = 256
#: Blocks per frame: the robust noise scale (MAD) of the outlier test is the median of its
#: sub-frames' scales.
FRAME_BLOCKS: int = 128
FRAME_SAMPLES: int = BLOCK_SAMPLES * FRAME_BLOCKS
#: Per-block sums kept per channel (blocks merge in pairs beyond it).
MAX_BLOCKS: int = 1 << 16
#: The short taus of the stationarity test inside each block: 1 (the squared first
#: differences), SUB_BLOCK_SAMPLES and 4 x SUB_BLOCK_SAMPLES samples; with the block taus
#: 256 x 4^k they make the grid 1, 16 x 4^k samples.
SUB_BLOCK_SAMPLES: int = 16
WITHIN_BLOCK_TAUS: tuple[int, ...] = (1, SUB_BLOCK_SAMPLES, 4 * SUB_BLOCK_SAMPLES)
#: Differences per block at SUB_BLOCK_SAMPLES (adjacent means) and at 4 x SUB_BLOCK_SAMPLES
#: (overlapping means one window apart) that :func:`within_block_sums` sums.
N_PAIRS_16: int = BLOCK_SAMPLES // SUB_BLOCK_SAMPLES - 1
N_PAIRS_64: int = BLOCK_SAMPLES // SUB_BLOCK_SAMPLES - 2 * 4 + 1
#: Summed columns of a block row (see the module docstring), and all columns.
N_SUMS: int = 7
N_COLS: int = N_SUMS + 2


class BlockSums:
    """Per-block sums of a channel at a resolution of ``BLOCK_SAMPLES * 2**level`` samples."""

    def __init__(self) -> None:
        self.level = 0
        self.parts: list[NDArray[np.float64]] = []  # rows: N_SUMS sums, t0, index0 (module docstring)
        self.n = 0
        self.carry: NDArray[np.float64] | None = None  # a partial block: sums, and base blocks in it
        self.carry_n = 0

    def add(self, rows: NDArray[np.float64]) -> None:
        """Append base blocks (shape (k, N_COLS)); the resolution may coarsen on the way."""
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
                r = rows[:whole].reshape(-1, group, N_COLS)
                merged = r.sum(axis=1)
                merged[:, N_SUMS:] = r[:, 0, N_SUMS:]  # start time and index of the first base block
                rows = rows[whole:]
                self._store(merged)

    def _store(self, rows: NDArray[np.float64]) -> None:
        self.parts.append(rows)
        self.n += rows.shape[0]
        if self.n > MAX_BLOCKS:
            allr = np.concatenate(self.parts)
            even = allr.shape[0] // 2 * 2
            r = allr[:even].reshape(-1, 2, N_COLS)
            merged = r.sum(axis=1)
            merged[:, N_SUMS:] = r[:, 0, N_SUMS:]
            self.level += 1
            self.parts, self.n = [merged], merged.shape[0]
            if even < allr.shape[0]:  # the odd block becomes the start of the next one
                left = allr[-1].copy()
                self.carry = left if self.carry is None else _merge_rows(left, self.carry[None, :])
                self.carry_n = (1 << (self.level - 1)) + self.carry_n

    def table(self) -> NDArray[np.float64]:
        return np.concatenate(self.parts) if self.parts else np.empty((0, N_COLS))


def _merge_rows(first: NDArray[np.float64], more: NDArray[np.float64]) -> NDArray[np.float64]:
    out = first.copy()
    if more.shape[0]:
        out[:N_SUMS] += more[:, :N_SUMS].sum(axis=0)
    return out


def _within_block_matrix() -> NDArray[np.float64]:
    """(per, 1 + N_PAIRS_16 + N_PAIRS_64): from the SUB_BLOCK_SAMPLES-sample means of a block to
    its sum, the differences of adjacent means and of overlapping 4-mean windows one window
    apart (one matrix product does all three)."""
    per = BLOCK_SAMPLES // SUB_BLOCK_SAMPLES
    out = np.zeros((per, 1 + N_PAIRS_16 + N_PAIRS_64))
    out[:, 0] = SUB_BLOCK_SAMPLES
    for k in range(N_PAIRS_16):
        out[k + 1, 1 + k] += 1.0
        out[k, 1 + k] -= 1.0
    for k in range(N_PAIRS_64):
        out[k + 4:k + 8, 1 + N_PAIRS_16 + k] += 0.25
        out[k:k + 4, 1 + N_PAIRS_16 + k] -= 0.25
    return out


_WITHIN = _within_block_matrix()
_SUB_MEAN = np.full(SUB_BLOCK_SAMPLES, 1.0 / SUB_BLOCK_SAMPLES)


def within_block_sums(blocks: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                              NDArray[np.float64]]:
    """Per block (rows of ``blocks``, BLOCK_SAMPLES samples each): the sum of its samples, and the
    sums of squared differences of adjacent SUB_BLOCK_SAMPLES-sample means (N_PAIRS_16 = 15 per
    block) and of overlapping 4 x SUB_BLOCK_SAMPLES-sample means one window apart (N_PAIRS_64 =
    9 per block) [unit^2]."""
    nb = blocks.shape[0]
    per = BLOCK_SAMPLES // SUB_BLOCK_SAMPLES
    m = (blocks.reshape(nb * per, SUB_BLOCK_SAMPLES) @ _SUB_MEAN).reshape(nb, per)
    f = m @ _WITHIN
    return f[:, 0], row_dots(f[:, 1:1 + N_PAIRS_16]), row_dots(f[:, 1 + N_PAIRS_16:])


def row_dots(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sum of squares of each row (numpy >= 2: one pass, no temporary)."""
    if hasattr(np, "vecdot"):
        return np.vecdot(a, a)
    return np.einsum("ij,ij->i", a, a)  # pragma: no cover - numpy 1.26

