"""The streaming state of one channel: each frame through the outlier test, the run counter and
the block sums; at the end the whole-record tests on the block series.

:class:`ChannelState` is what :class:`~inertia_cli.health.HealthScreen` keeps per channel. A
frame's outliers beyond :data:`~inertia_cli.health.outliers.CLEAN_Z` are replaced by their
block median in the block sums, so that spikes make no steps and no non-stationarity.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..model import SI_UNIT, channel_kind
from .blocks import (BLOCK_SAMPLES, FRAME_SAMPLES, N_COLS, N_PAIRS_16, N_PAIRS_64, N_SUMS, WITHIN_BLOCK_TAUS, BlockSums,
                     row_dots, within_block_sums)
from .outliers import (CLEAN_Z, MIN_OUTLIER_LSB, OutlierCandidates, block_levels, candidates, local_levels, lsb_of,
                       on_grid, outlier_threshold)
from .result import ChannelHealth, StationarityTest, Step
from .runs import RunCounter
from .stationarity import stationarity_tests
from .steps import detect_steps

__all__ = ["ChannelState"]


class ChannelState:
    """Streaming state of one channel."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.blocks = BlockSums()
        self.cand = OutlierCandidates()
        self.runs = RunCounter()
        self.scale_sum = 0.0  # sum over frames of noise scale * frame length (for the average)
        self.prev_clean: float | None = None
        self.lsb = 0.0
        self.quantized = False
        self.sum_clean = 0.0
        self.shift: float | None = None
        self.vmin = math.inf
        self.vmax = -math.inf

    # --- one frame ---------------------------------------------------------------------
    def frame(self, x: NDArray[np.float64], t: NDArray[np.float64], i0: int) -> None:
        """Screen samples ``x`` (times ``t``, first sample index ``i0``): a whole frame, or the tail.

        Per block of BLOCK_SAMPLES the local median and the frame's robust sigma
        (:func:`~inertia_cli.health.outliers.local_levels`); each block's relative noise level
        from its sum of squared differences. A sample is judged against the frame's sigma times
        its block's level (between 1 and MAX_BLOCK_LEVEL): a noise level that changes within a
        frame makes no false outliers, and a burst of spikes cannot hide itself. Only blocks whose
        extremes pass the candidate threshold are looked at sample by sample.
        """
        n = x.size
        if self.shift is None:
            self.shift = float(x[0])
            self.lsb = lsb_of(x[: min(n, FRAME_SAMPLES)])
            self.quantized = self.lsb > 0 and on_grid(x[: min(n, BLOCK_SAMPLES)], self.lsb)
        nb = n // BLOCK_SAMPLES
        m = nb * BLOCK_SAMPLES
        blocks = x[:m].reshape(nb, BLOCK_SAMPLES) if nb else x[None, :]
        med, scale_f = local_levels(blocks, self.lsb if self.quantized else 0.0)
        self.scale_sum += scale_f * n
        dx = np.empty(n, dtype=np.float64)
        np.subtract(x[1:], x[:-1], out=dx[1:])
        dx[0] = 0.0 if self.prev_clean is None else x[0] - self.prev_clean
        d2 = row_dots(dx[:m].reshape(nb, BLOCK_SAMPLES)) if nb else None
        xmax, xmin = float(x.max()), float(x.min())
        self.vmin, self.vmax = min(self.vmin, xmin), max(self.vmax, xmax)
        xc = x
        # the final threshold grows with the channel's length, which is at least i0 + n: samples
        # below the threshold for that length can never be outliers
        floor = max(self.cand.floor, outlier_threshold(i0 + n))
        thr = max(floor * scale_f, MIN_OUTLIER_LSB * self.lsb)
        if scale_f > 0.0 and (xmax - float(med.min()) > thr or float(med.max()) - xmin > thr):
            idx, blk, z = candidates(x, blocks, med, thr, scale_f, m)
            if idx.size:
                lev = block_levels(dx, d2, idx, blk, nb, m)
                self.cand.add(idx + i0, z, lev, t[idx], x[idx], floor)
                clean = np.abs(z) > CLEAN_Z * lev
                if clean.any():
                    xc = x.copy()
                    ic = idx[clean]
                    xc[ic] = med[blk[clean]]
                    lo, hi = max(int(ic.min()), 1), min(int(ic.max()) + 2, n)
                    dx[lo:hi] = np.diff(xc[lo - 1:hi])
                    if ic.min() == 0:
                        dx[0] = 0.0 if self.prev_clean is None else xc[0] - self.prev_clean
                    if d2 is not None:
                        for k in np.unique(np.minimum(np.concatenate((ic, ic + 1)) // BLOCK_SAMPLES, nb - 1)):
                            seg = dx[k * BLOCK_SAMPLES:(k + 1) * BLOCK_SAMPLES]
                            d2[k] = float(seg @ seg)
        self.prev_clean = float(xc[-1])
        self.runs.update(x, t, i0)
        self._block_sums(xc, t, i0, nb, d2)

    def _block_sums(self, xc: NDArray[np.float64], t: NDArray[np.float64], i0: int, n_full: int,
                    d2: NDArray[np.float64] | None) -> None:
        n = xc.size
        assert self.shift is not None
        m = n_full * BLOCK_SAMPLES
        self.sum_clean += float(xc[m:].sum()) - (n - m) * self.shift
        if n_full == 0 or d2 is None:
            return
        rows = np.empty((n_full, N_COLS))
        sums, s16, s64 = within_block_sums(xc[:m].reshape(n_full, BLOCK_SAMPLES))
        rows[:, 0] = sums
        self.sum_clean += float(sums.sum()) - m * self.shift
        rows[:, 1] = d2
        rows[:, 2] = BLOCK_SAMPLES
        if i0 == 0:
            rows[0, 2] -= 1  # the first sample has no predecessor
        rows[:, 3] = s16
        rows[:, 4] = N_PAIRS_16
        rows[:, 5] = s64
        rows[:, 6] = N_PAIRS_64
        rows[:, N_SUMS] = t[:m:BLOCK_SAMPLES]
        rows[:, N_SUMS + 1] = i0 + np.arange(0, m, BLOCK_SAMPLES)
        self.blocks.add(rows)

    # --- the whole channel -----------------------------------------------------------
    def mean_and_white_sigma(self, n: int) -> tuple[float, float]:
        """The channel's mean (outliers cleaned) and its per-sample white-noise sigma from the
        squared first differences [SI], over ``n`` samples screened."""
        assert self.shift is not None
        mean = self.shift + self.sum_clean / n
        tab = self.blocks.table()
        a1 = tab[:, 1].sum() / (2.0 * tab[:, 2].sum()) if tab.shape[0] else (self.scale_sum / n) ** 2
        return mean, math.sqrt(a1)

    def result(self, n: int, fs: float) -> ChannelHealth:
        """The channel's health over its ``n`` samples at ``fs`` [Hz]."""
        unit = SI_UNIT[channel_kind(self.name)]
        k, flagged, worst, truncated = self.cand.select(n)
        tab = self.blocks.table()
        steps: tuple[Step, ...] = ()
        windows: tuple[float, ...] = ()
        tests: tuple[StationarityTest, ...] = ()
        if tab.shape[0]:
            b = BLOCK_SAMPLES << self.blocks.level
            y = tab[:, 0] / b
            a1 = tab[:, 1] / (2.0 * np.maximum(tab[:, 2], 1.0))
            t_blk, i_blk = tab[:, N_SUMS], tab[:, N_SUMS + 1]
            steps, windows = detect_steps(y, a1, t_blk, i_blk.astype(np.int64), b / fs)
            for s in steps:  # take the steps out before comparing segments
                y[i_blk >= s.index] -= s.size
            within = {k: (tab[:, 1 + 2 * j], tab[:, 2 + 2 * j]) for j, k in enumerate(WITHIN_BLOCK_TAUS)}
            tests = stationarity_tests(y, within, b, fs)
        runs, run_min = self.runs.classify(self.vmin, self.vmax)
        return ChannelHealth(
            channel=self.name, unit=unit, n_samples=n, noise_sigma=self.scale_sum / n if n else math.nan,
            outlier_threshold_z=k, outlier_index=flagged, worst_outliers=worst,
            outliers_truncated=truncated, steps=steps, step_windows_s=windows, stationarity=tests,
            runs=runs, n_runs=len(runs), run_min_samples=run_min,
        )
