"""Recording health: outliers, bias steps, non-stationarity, stuck / clipped runs, gyro units.

A streaming screen of a recording at rest, run by ``inertia info``, ``ingest``, ``fit``,
``predict`` and ``qualify`` before anything is fitted. :class:`HealthScreen` takes the chunks
the readers produce (``update(time_s, channels)``, SI units) and re-blocks them into frames of
:data:`FRAME_SAMPLES`, so its result does not depend on the chunk size and its memory is a
frame plus per-block sums (at most :data:`MAX_BLOCKS` of them per channel: blocks are merged in
pairs beyond that). :meth:`HealthScreen.finish` returns a frozen :class:`RecordingHealth`.
:func:`screen_recording` runs it over an in-memory :class:`~inertia_cli.model.Recording`;
:func:`remove_outliers` replaces the flagged samples by linear interpolation.

The checks, their statistics and false-alarm rates are documented in ``docs/health.md``;
the constants below are the single source of those numbers. Each statistical check holds a
family-wise false-alarm rate of :data:`ALPHA` per channel.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .distributions import f_sf, normal_isf, t_isf
from .model import GYRO_CHANNELS, SI_UNIT, Recording, channel_kind

__all__ = [
    "ALPHA",
    "ChannelHealth",
    "Finding",
    "HealthScreen",
    "Outlier",
    "RecordingHealth",
    "Run",
    "StationarityTest",
    "Step",
    "outlier_threshold",
    "remove_outliers",
    "screen_recording",
]

Severity = Literal["warning", "bad"]
Verdict = Literal["ok", "warning", "bad"]

#: Family-wise false-alarm rate of each of the four statistical checks (outliers, steps,
#: stationarity, stuck runs) on one channel of clean, stationary noise: a clean channel is
#: flagged by any of them with probability at most 4 ALPHA = 2 %.
ALPHA: float = 0.005
#: Samples per block: the local median of the outlier test and the unit of the block series
#: that the step and stationarity tests work on.
BLOCK_SAMPLES: int = 256
#: Blocks per frame: the robust noise scale (MAD) of the outlier test is the median of its
#: sub-frames' scales.
FRAME_BLOCKS: int = 128
FRAME_SAMPLES: int = BLOCK_SAMPLES * FRAME_BLOCKS
#: A block's median is taken over every MEDIAN_STRIDE-th of its samples; the frame's MAD over
#: the deviations of the samples half-way between those (1/8 of the frame).
MEDIAN_STRIDE: int = 4
#: A block's noise level (from its squared differences) relative to the frame's is trusted up to
#: this factor: a sample in a noisier block is judged against a larger sigma, but a burst of
#: spikes cannot raise its own threshold more than this.
MAX_BLOCK_LEVEL: float = 3.0
#: The lowest outlier threshold (robust z), for the shortest records; candidates are kept above
#: the threshold of the samples seen so far (the final one, from the channel's length, is higher).
CANDIDATE_Z: float = 4.0
#: Samples beyond this robust z are replaced by their block median in the block sums that the
#: step and stationarity tests use (5 sigma: 6e-7 of Gaussian samples, no effect on them).
CLEAN_Z: float = 5.0
#: An outlier must also lie this many quantization steps (LSB) from the local median: a signal
#: below one LSB toggling between two levels is not a spike.
MIN_OUTLIER_LSB: float = 2.0
#: Outlier candidates kept per channel; beyond it the candidate floor rises (counts become
#: lower bounds, and say so).
MAX_CANDIDATES: int = 1 << 20
#: Per-block sums kept per channel (blocks merge in pairs beyond it).
MAX_BLOCKS: int = 1 << 16
#: Steps: the longest window tested is record / STEP_MIN_WINDOWS (enough windows to know the
#: Allan variance at that scale).
STEP_MIN_WINDOWS: int = 64
#: Steps: a step must also stand at least this many standard deviations above the noise at its
#: scale ("far above"; real records resolve smaller ones that do not matter for a fit).
STEP_MIN_Z: float = 6.0
#: Stationarity: the record is cut into this many segments, each in two halves.
N_SEGMENTS: int = 8
#: Stationarity: a tau is tested when each half segment holds this many tau-long clusters.
STATIONARITY_MIN_CLUSTERS: int = 32
#: Stationarity: a significant difference between segments counts only when the estimated
#: segment-to-segment spread of ln AVAR exceeds this (0.1 = about 5 % in ADEV): a long
#: record resolves changes too small to matter for a fit.
STATIONARITY_MIN_SPREAD: float = 0.1
#: Stuck runs: the shortest run of identical samples that can be reported.
MIN_RUN_SAMPLES: int = 10
#: Stuck runs are not tested when consecutive repeats are this likely (signal below one LSB).
MAX_REPEAT_PROBABILITY: float = 0.9
#: Verdict "bad" beyond this fraction of outliers, or of samples in stuck / clipped runs.
BAD_FRACTION: float = 1e-3
#: Worst outliers, steps and runs listed per channel.
N_LISTED: int = 10
#: Runs of identical samples remembered per channel (the longest).
_MAX_RUNS = 1000
#: Run-length counts below this are too few to extrapolate the tail from.
_RUN_TAIL_COUNT = 30
_MAD_TO_SIGMA = 1.482602218505602  # 1 / Phi^-1(3/4)
_MEAN_ABS_TO_SIGMA = math.sqrt(math.pi / 2.0)


# =========================================================================================
# results
# =========================================================================================


@dataclass(frozen=True)
class Outlier:
    """A flagged sample: its index, time [s], value [SI] and robust z (deviation / noise scale)."""

    index: int
    time_s: float
    value: float
    z: float


@dataclass(frozen=True)
class Step:
    """A bias step at sample ``index`` (time ``time_s``): ``size`` [SI] = mean after - mean
    before over windows of ``window_s`` each side; ``z`` = size / its standard deviation
    sqrt(2) * ADEV(window_s)."""

    index: int
    time_s: float
    size: float
    z: float
    window_s: float


@dataclass(frozen=True)
class StationarityTest:
    """Homogeneity of the Allan variance at ``tau_s`` over the segments.

    ``f_stat`` is between- over within-segment variance of ln AVAR, ``p_value`` its F(J-1, J)
    tail probability, ``spread`` the estimated true segment-to-segment standard deviation of
    ln AVAR, ``adev_ratio`` the largest over the smallest segment ADEV, ``flagged`` whether it
    counts as non-stationary (Bonferroni over the tested taus, and ``spread`` >=
    :data:`STATIONARITY_MIN_SPREAD`).
    """

    tau_s: float
    f_stat: float
    p_value: float
    spread: float
    adev_ratio: float
    flagged: bool


@dataclass(frozen=True)
class Run:
    """A run of ``n_samples`` identical samples (``value`` [SI]) from sample ``index``:
    ``kind`` "clipped" when it sits at the channel's extreme, else "stuck"."""

    kind: Literal["stuck", "clipped"]
    index: int
    time_s: float
    n_samples: int
    value: float


@dataclass(frozen=True)
class ChannelHealth:
    """Health of one channel.

    ``outlier_index`` holds the indices of every flagged sample (read-only int64, sorted);
    ``worst_outliers`` the largest few. ``noise_sigma`` is the robust per-sample standard
    deviation (MAD about the local median) [SI], ``outlier_threshold_z`` the family-wise robust z
    threshold for this channel's length. ``stationary`` is True when no tested tau was flagged
    (also when none could be tested: ``stationarity`` is then empty).
    """

    channel: str
    unit: str
    n_samples: int
    noise_sigma: float
    outlier_threshold_z: float
    outlier_index: NDArray[np.int64]
    worst_outliers: tuple[Outlier, ...]
    outliers_truncated: bool
    steps: tuple[Step, ...]
    step_windows_s: tuple[float, ...]
    stationarity: tuple[StationarityTest, ...]
    runs: tuple[Run, ...]
    n_runs: int
    run_min_samples: int | None

    @property
    def outliers(self) -> int:
        """Number of flagged samples."""
        return int(self.outlier_index.size)

    @property
    def outlier_rate(self) -> float:
        """Flagged samples / samples."""
        return self.outliers / self.n_samples if self.n_samples else 0.0

    @property
    def stationary(self) -> bool:
        return not any(s.flagged for s in self.stationarity)

    def run_samples(self, kind: str) -> int:
        """Samples in the reported runs of one kind (``stuck`` or ``clipped``)."""
        return sum(r.n_samples for r in self.runs if r.kind == kind)

    def to_dict(self) -> dict[str, Any]:
        """JSON object (SI units), the ``channels.<ch>.health`` of ``inertia info --json``."""
        return {
            "outliers": self.outliers,
            "outlier_rate": self.outlier_rate,
            "outlier_threshold_z": self.outlier_threshold_z,
            "outliers_truncated": self.outliers_truncated,
            "worst_outliers": [vars(o) for o in self.worst_outliers],
            "noise_sigma": self.noise_sigma,
            "steps": len(self.steps),
            "step_list": [vars(s) for s in self.steps[:N_LISTED]],
            "step_windows_s": list(self.step_windows_s),
            "stationary": self.stationary,
            "stationarity_tested": bool(self.stationarity),
            "stationarity": [vars(s) for s in self.stationarity],
            "stuck_runs": sum(1 for r in self.runs if r.kind == "stuck"),
            "clipped_runs": sum(1 for r in self.runs if r.kind == "clipped"),
            "run_min_samples": self.run_min_samples,
            "runs": [vars(r) for r in self.runs[:N_LISTED]],
        }


@dataclass(frozen=True)
class Finding:
    """One thing the screen found: ``check`` is outliers, steps, stationarity, stuck, clipped or
    units; ``channel`` is None for a finding about several channels."""

    check: str
    channel: str | None
    severity: Severity
    message: str

    def to_dict(self) -> dict[str, Any]:
        return {"check": self.check, "channel": self.channel, "severity": self.severity, "message": self.message}


@dataclass(frozen=True)
class RecordingHealth:
    """The health screen of a recording: per-channel results and the findings, worst first."""

    channels: Mapping[str, ChannelHealth]
    findings: tuple[Finding, ...]
    alpha: float = ALPHA

    @property
    def verdict(self) -> Verdict:
        """``bad`` if any finding is bad, ``warning`` if any finding, else ``ok``."""
        sev = {f.severity for f in self.findings}
        return "bad" if "bad" in sev else ("warning" if sev else "ok")

    @property
    def outliers(self) -> int:
        """Flagged samples over all channels."""
        return sum(c.outliers for c in self.channels.values())

    def to_dict(self) -> dict[str, Any]:
        """The top-level ``health`` object of ``inertia info --json``."""
        return {"verdict": self.verdict, "alpha": self.alpha, "findings": [f.to_dict() for f in self.findings]}

    def summary(self) -> str:
        """One line: the verdict and the findings, for warnings and notes."""
        if not self.findings:
            return "recording health: ok"
        return f"recording health: {self.verdict}: " + "; ".join(f.message for f in self.findings)


# =========================================================================================
# the streaming accumulator
# =========================================================================================


class _Blocks:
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


class _Channel:
    """Streaming state of one channel."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.blocks = _Blocks()
        self.cand_idx: list[NDArray[np.int64]] = []
        self.cand_z: list[NDArray[np.float32]] = []  # deviation / the frame's sigma
        self.cand_lev: list[NDArray[np.float32]] = []  # the block's noise level relative to the frame's
        self.cand_t: list[NDArray[np.float64]] = []
        self.cand_v: list[NDArray[np.float64]] = []
        self.n_cand = 0
        self.cand_floor = CANDIDATE_Z
        self.scale_sum = 0.0  # sum over frames of noise scale * frame length (for the average)
        self.prev_clean: float | None = None
        self.lsb = 0.0
        self.quantized = False
        self.prev_raw: float | None = None
        self.prev_t = math.nan
        self.sum_clean = 0.0
        self.shift: float | None = None
        self.vmin = math.inf
        self.vmax = -math.inf
        # runs of identical consecutive samples: rep_runs[k] = runs with more than k repeats
        self.rep_runs = np.zeros(MIN_RUN_SAMPLES - 1, dtype=np.int64)
        self.open_len = 0  # repeats in the run still open at the end of the last frame
        self.open_start = 0
        self.open_t = 0.0
        self.open_v = 0.0
        self.long_runs: list[tuple[int, int, float, float]] = []  # (repeats, start index, time, value)

    # --- one frame ---------------------------------------------------------------------
    def frame(self, x: NDArray[np.float64], t: NDArray[np.float64], i0: int) -> None:
        """Screen samples ``x`` (times ``t``, first sample index ``i0``): a whole frame, or the tail.

        Per block of BLOCK_SAMPLES the local median (of every MEDIAN_STRIDE-th sample); the
        frame's robust sigma (1.4826 MAD of the deviations of other samples from their block
        median, so that the median's own error is part of it); each block's relative noise level
        from its sum of squared differences. A sample is judged against the frame's sigma times
        its block's level (between 1 and MAX_BLOCK_LEVEL): a noise level that changes within a
        frame makes no false outliers, and a burst of spikes cannot hide itself. Only blocks whose
        extremes pass the candidate threshold are looked at sample by sample.
        """
        n = x.size
        if self.shift is None:
            self.shift = float(x[0])
            self.lsb = _lsb(x[: min(n, FRAME_SAMPLES)])
            self.quantized = self.lsb > 0 and _on_grid(x[: min(n, BLOCK_SAMPLES)], self.lsb)
        nb = n // BLOCK_SAMPLES
        m = nb * BLOCK_SAMPLES
        blocks = x[:m].reshape(nb, BLOCK_SAMPLES) if nb else x[None, :]
        sub = blocks[:, ::MEDIAN_STRIDE].copy()  # a fresh array, partitioned in place
        h = sub.shape[1] // 2
        sub.partition(h, axis=1)
        med = sub[:, h]
        other = np.abs(blocks[:, MEDIAN_STRIDE // 2:: 2 * MEDIAN_STRIDE] - med[:, None]).ravel()
        scale_f = _sigma_mad(other, self.lsb if self.quantized else 0.0)
        self.scale_sum += scale_f * n
        dx = np.empty(n, dtype=np.float64)
        np.subtract(x[1:], x[:-1], out=dx[1:])
        dx[0] = 0.0 if self.prev_clean is None else x[0] - self.prev_clean
        d2 = _row_dots(dx[:m].reshape(nb, BLOCK_SAMPLES)) if nb else None
        xmax, xmin = float(x.max()), float(x.min())
        self.vmin, self.vmax = min(self.vmin, xmin), max(self.vmax, xmax)
        xc = x
        # the final threshold grows with the channel's length, which is at least i0 + n: samples
        # below the threshold for that length can never be outliers
        floor = max(self.cand_floor, outlier_threshold(i0 + n))
        thr = max(floor * scale_f, MIN_OUTLIER_LSB * self.lsb)
        if scale_f > 0.0 and (xmax - float(med.min()) > thr or float(med.max()) - xmin > thr):
            idx, blk, z = _candidates(x, blocks, med, thr, scale_f, m)
            if idx.size:
                lev = _block_levels(dx, d2, idx, blk, nb, m)
                self._add_candidates(idx + i0, z, lev, t[idx], x[idx], floor)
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
        self._runs(x, t, i0)
        self._block_sums(xc, t, i0, nb, d2)

    def _add_candidates(self, idx: NDArray[np.int64], z: NDArray[np.float64], lev: NDArray[np.float64],
                        t: NDArray[np.float64], v: NDArray[np.float64], floor: float) -> None:
        keep = np.abs(z) > floor * lev
        self.cand_idx.append(idx[keep])
        self.cand_z.append(z[keep].astype(np.float32))
        self.cand_lev.append(lev[keep].astype(np.float32))
        self.cand_t.append(t[keep])
        self.cand_v.append(v[keep])
        self.n_cand += int(keep.sum())
        if self.n_cand > MAX_CANDIDATES:  # raise the floor: keep the larger half
            za = np.abs(np.concatenate(self.cand_z)) / np.concatenate(self.cand_lev)
            self.cand_floor = float(np.median(za))
            sel = za > self.cand_floor
            self.cand_idx = [np.concatenate(self.cand_idx)[sel]]
            self.cand_z = [np.concatenate(self.cand_z)[sel]]
            self.cand_lev = [np.concatenate(self.cand_lev)[sel]]
            self.cand_t = [np.concatenate(self.cand_t)[sel]]
            self.cand_v = [np.concatenate(self.cand_v)[sel]]
            self.n_cand = int(sel.sum())

    def _block_sums(self, xc: NDArray[np.float64], t: NDArray[np.float64], i0: int, n_full: int,
                    d2: NDArray[np.float64] | None) -> None:
        n = xc.size
        assert self.shift is not None
        m = n_full * BLOCK_SAMPLES
        self.sum_clean += float(xc[m:].sum()) - (n - m) * self.shift
        if n_full == 0 or d2 is None:
            return
        rows = np.empty((n_full, 5))
        rows[:, 0] = xc[:m].reshape(n_full, BLOCK_SAMPLES).sum(axis=1)
        self.sum_clean += float(rows[:, 0].sum()) - m * self.shift
        rows[:, 1] = d2
        rows[:, 2] = BLOCK_SAMPLES
        if i0 == 0:
            rows[0, 2] -= 1  # the first sample has no predecessor
        rows[:, 3] = t[:m:BLOCK_SAMPLES]
        rows[:, 4] = i0 + np.arange(0, m, BLOCK_SAMPLES)
        self.blocks.add(rows)

    def _runs(self, x: NDArray[np.float64], t: NDArray[np.float64], i0: int) -> None:
        """Runs of identical consecutive samples (repeats = samples - 1), carried across frames."""
        n = x.size
        eq = np.empty(n, dtype=bool)
        eq[0] = self.prev_raw is not None and x[0] == self.prev_raw
        np.equal(x[1:], x[:-1], out=eq[1:])
        self.prev_raw = float(x[-1])
        t_prev, self.prev_t = self.prev_t, float(t[-1])
        if not eq.any():
            if self.open_len:
                self._close_run()
            return
        pos = np.flatnonzero(eq)
        brk = np.flatnonzero(np.diff(pos) != 1)
        starts = pos[np.concatenate(([0], brk + 1))]
        ends = pos[np.concatenate((brk, [pos.size - 1]))]
        lengths = ends - starts + 1
        k0 = 0
        if self.open_len:
            if starts[0] == 0:  # the open run goes on
                self.open_len += int(lengths[0])
                k0 = 1
                if ends[0] == n - 1:
                    return
                self._close_run()
            else:
                self._close_run()
        last_open = ends[-1] == n - 1
        k1 = lengths.size - (1 if last_open else 0)
        ln = lengths[k0:k1]
        self._count_runs(ln)
        for j in np.flatnonzero(ln >= MIN_RUN_SAMPLES - 1):
            s = int(starts[k0 + j]) - 1  # the first of the identical samples
            self._remember(int(ln[j]), i0 + s, float(t[s]) if s >= 0 else t_prev, float(x[s + 1]))
        if last_open and k1 < lengths.size:
            s = int(starts[-1]) - 1
            self.open_len = int(lengths[-1])
            self.open_start = i0 + s
            self.open_t = float(t[s]) if s >= 0 else t_prev
            self.open_v = float(x[-1])

    def _close_run(self) -> None:
        ln = self.open_len
        self._count_runs(np.array([ln]))
        if ln >= MIN_RUN_SAMPLES - 1:
            self._remember(ln, self.open_start, self.open_t, self.open_v)
        self.open_len = 0

    def _count_runs(self, repeats: NDArray[np.int64]) -> None:
        k = self.rep_runs.size
        hist = np.bincount(np.minimum(repeats, k), minlength=k + 1)[1:]
        self.rep_runs += np.cumsum(hist[::-1])[::-1]

    def _remember(self, repeats: int, start: int, time_s: float, value: float) -> None:
        self.long_runs.append((repeats, start, time_s, value))
        if len(self.long_runs) > 2 * _MAX_RUNS:
            self.long_runs = sorted(self.long_runs, reverse=True)[:_MAX_RUNS]

    # --- the whole channel -----------------------------------------------------------
    def result(self, n: int, fs: float) -> ChannelHealth:
        if self.open_len:
            self._close_run()
        unit = SI_UNIT[channel_kind(self.name)]
        k = outlier_threshold(n)
        idx = np.concatenate(self.cand_idx) if self.cand_idx else np.empty(0, dtype=np.int64)
        z = np.concatenate(self.cand_z) if self.cand_z else np.empty(0, dtype=np.float32)
        lev = np.concatenate(self.cand_lev) if self.cand_lev else np.empty(0, dtype=np.float32)
        sel = np.abs(z) > max(k, self.cand_floor) * lev
        order = np.argsort(-np.abs(z[sel]), kind="stable")[:N_LISTED]
        ts = np.concatenate(self.cand_t)[sel] if self.cand_t else np.empty(0)
        vs = np.concatenate(self.cand_v)[sel] if self.cand_v else np.empty(0)
        worst = tuple(Outlier(int(idx[sel][i]), float(ts[i]), float(vs[i]), float(z[sel][i])) for i in order)
        flagged = np.sort(idx[sel]).astype(np.int64)
        flagged.flags.writeable = False
        tab = self.blocks.table()
        steps: tuple[Step, ...] = ()
        windows: tuple[float, ...] = ()
        tests: tuple[StationarityTest, ...] = ()
        if tab.shape[0]:
            b = BLOCK_SAMPLES << self.blocks.level
            y = tab[:, 0] / b
            a1 = tab[:, 1] / (2.0 * np.maximum(tab[:, 2], 1.0))
            steps, windows = _detect_steps(y, a1, tab[:, 3], tab[:, 4].astype(np.int64), b / fs)
            for s in steps:  # take the steps out before comparing segments
                y[tab[:, 4] >= s.index] -= s.size
            tests = _stationarity(y, tab[:, 1], tab[:, 2], b / fs, 1.0 / fs)
        runs, run_min = self._classify_runs(n)
        return ChannelHealth(
            channel=self.name, unit=unit, n_samples=n, noise_sigma=self.scale_sum / n if n else math.nan,
            outlier_threshold_z=k, outlier_index=flagged, worst_outliers=worst,
            outliers_truncated=self.cand_floor > k, steps=steps, step_windows_s=windows, stationarity=tests,
            runs=runs, n_runs=len(runs), run_min_samples=run_min,
        )

    def _classify_runs(self, n: int) -> tuple[tuple[Run, ...], int | None]:
        """Runs of identical samples longer than chance allows.

        With c_k the number of runs of more than k - 1 repeats (k = 1 ... MIN_RUN_SAMPLES - 1)
        and p the largest ratio c_(k+1) / c_k (plus two binomial standard errors) up to the last
        k with at least _RUN_TAIL_COUNT runs (k0), the tail is extrapolated geometrically: a run of L or more repeats is expected
        c_k0 p^(L - k0) times; L is the smallest length for which that is at most ALPHA. A
        mixture of repeat probabilities (a bias drifting across quantization levels) has a
        heavier tail than one geometric law, hence the largest ratio.
        """
        c = [int(v) for v in self.rep_runs]
        if c[0] == 0:
            return (), None
        k0 = max([k for k in range(len(c)) if c[k] >= _RUN_TAIL_COUNT] or [0])
        # each ratio with two binomial standard errors added: an upper bound on the tail's ratio
        ratios = [c[k + 1] / c[k] + 2.0 * math.sqrt(c[k + 1] * (c[k] - c[k + 1]) / c[k] ** 3)
                  for k in range(min(k0 + 1, len(c) - 1)) if c[k] > 0]
        p = min(max(ratios), 1.0) if ratios else 0.0
        if p >= MAX_REPEAT_PROBABILITY:
            return (), None
        need = MIN_RUN_SAMPLES - 1
        if p > 0.0:
            need = max(need, (k0 + 1) + math.ceil(math.log(ALPHA / c[k0]) / math.log(p)))
        out = []
        for reps, start, time_s, value in sorted(self.long_runs, reverse=True):
            if reps < need:
                break
            kind: Literal["stuck", "clipped"] = "clipped" if value in (self.vmin, self.vmax) else "stuck"
            out.append(Run(kind, start, time_s, reps + 1, value))
        return tuple(out), need + 1


def _row_dots(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sum of squares of each row (numpy >= 2: one pass, no temporary)."""
    if hasattr(np, "vecdot"):
        return np.vecdot(a, a)
    return np.einsum("ij,ij->i", a, a)  # pragma: no cover - numpy 1.26


def _candidates(x: NDArray[np.float64], blocks: NDArray[np.float64], med: NDArray[np.float64], thr: float,
                scale: float, m: int) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Samples farther than ``thr`` from their block median: (index in the frame, block, z)."""
    sus = np.flatnonzero((blocks.max(axis=1) - med > thr) | (med - blocks.min(axis=1) > thr))
    dev = blocks[sus] - med[sus, None]
    r, c = np.nonzero(np.abs(dev) > thr)
    blk = sus[r]
    idx = blk * blocks.shape[1] + c
    z = dev[r, c] / scale
    tail = x[m:] if m else x[:0]
    if tail.size:  # the tail after the last whole block: that block's median
        dt = tail - med[-1]
        ct = np.flatnonzero(np.abs(dt) > thr)
        blk = np.concatenate((blk, np.full(ct.size, med.size - 1)))
        idx = np.concatenate((idx, m + ct))
        z = np.concatenate((z, dt[ct] / scale))
    return idx, blk, z


def _block_levels(dx: NDArray[np.float64], d2: NDArray[np.float64] | None, idx: NDArray[np.int64],
                  blk: NDArray[np.int64], nb: int, m: int) -> NDArray[np.float64]:
    """Noise level of each candidate's block relative to the frame, between 1 and MAX_BLOCK_LEVEL.

    From the block's squared first differences without those that touch a candidate (so a
    spike does not raise its own threshold), over the median block's.
    """
    lev = np.ones(idx.size)
    if d2 is None or nb < 2:
        return lev
    typical = float(np.partition(d2, nb // 2)[nb // 2]) / BLOCK_SAMPLES
    if typical <= 0:
        return lev
    touched = np.unique(np.concatenate((idx, idx + 1)))
    touched = touched[touched < m]
    tb = touched // BLOCK_SAMPLES
    minus = np.bincount(tb, weights=dx[touched] ** 2, minlength=nb)
    count = BLOCK_SAMPLES - np.bincount(tb, minlength=nb)
    inside = blk < nb
    b = np.minimum(blk, nb - 1)
    rel = (d2[b] - minus[b]) / np.maximum(count[b], 1) / typical
    lev[inside] = np.sqrt(np.clip(rel[inside], 1.0, MAX_BLOCK_LEVEL ** 2))
    return lev


def outlier_threshold(n_samples: int) -> float:
    """Family-wise robust-z threshold of a channel of ``n_samples``: Phi^-1(1 - ALPHA / (2 n)),
    at least CANDIDATE_Z (a Bonferroni bound over the samples; 5.8 for 10^6 samples)."""
    return max(normal_isf(ALPHA / (2.0 * max(n_samples, 1))), CANDIDATE_Z)


def _sigma_mad(adev: NDArray[np.float64], lsb: float) -> float:
    """Robust sigma (1.4826 MAD) from absolute deviations from a local median (``adev`` is
    reordered in place).

    For quantized data (``lsb`` > 0) the median is interpolated within its quantization level
    (the samples at a level stand for a uniform spread over it); otherwise the MAD of
    quantized data is biased by up to LSB / 2. A zero MAD (more than half the samples at their
    block median: coarse quantization) falls back to the mean absolute deviation.
    """
    half = adev.size // 2
    adev.partition(half)  # in place: the caller's temporary
    mad = float(adev[half])
    if lsb > 0 and mad > 0:
        tol = 1e-3 * lsb  # deviations of one level differ by rounding only
        at = int(np.count_nonzero(np.abs(adev - mad) <= tol))
        if at > 1:
            below = int(np.count_nonzero(adev < mad - tol))
            mad += lsb * ((half + 0.5 - below) / at - 0.5)
    if mad > 0:
        return _MAD_TO_SIGMA * mad
    return _MEAN_ABS_TO_SIGMA * float(adev.mean())


def _on_grid(y: NDArray[np.float64], lsb: float) -> bool:
    """True when the samples sit on a grid of step ``lsb`` (quantized data)."""
    r = (y - y[0]) / lsb
    return bool(np.all(np.abs(r - np.round(r)) < 1e-3))


def _lsb(y: NDArray[np.float64]) -> float:
    """The smallest non-zero difference between consecutive samples: the quantization step of
    quantized data (tiny for unquantized data)."""
    d = np.abs(np.diff(y))
    d = d[d > 0]
    return float(d.min()) if d.size else 0.0


class HealthScreen:
    """The streaming health screen of a recording.

    Parameters
    ----------
    channels : sequence of str
        Channel names (canonical).
    sample_rate_hz : float [Hz]
    declared_units : mapping channel -> UnitSpec, optional
        The input units, for the gyro unit hint (as the readers resolve them).
    source : str
        File name for the messages.

    Examples
    --------
    >>> import numpy as np
    >>> scr = HealthScreen(["gyro_z"], 100.0)
    >>> x = 1e-5 * np.random.default_rng(1).standard_normal(100_000)
    >>> x[5000] += 40e-5
    >>> t = np.arange(x.size) / 100.0
    >>> scr.update(t, {"gyro_z": x})
    >>> scr.finish().channels["gyro_z"].outliers
    1
    """

    def __init__(self, channels: Sequence[str], sample_rate_hz: float, *, declared_units: Mapping[str, Any] | None = None,
                 source: str = "recording") -> None:
        self.names = list(channels)
        self.fs = float(sample_rate_hz)
        self.units = dict(declared_units or {})
        self.source = source
        self._ch = {n: _Channel(n) for n in self.names}
        self._buf_t: list[NDArray[np.float64]] = []
        self._buf: dict[str, list[NDArray[np.float64]]] = {n: [] for n in self.names}
        self._nbuf = 0
        self.n = 0  # samples screened (framed)

    def update(self, time_s: NDArray[np.float64], channels: Mapping[str, NDArray[np.float64]]) -> None:
        """Take one chunk: ``time_s`` (k,) [s] and each channel (k,) [SI], after the previous ones."""
        k = int(np.asarray(time_s).size)
        if k == 0:
            return
        self._buf_t.append(np.asarray(time_s, dtype=np.float64))
        for n in self.names:
            self._buf[n].append(np.asarray(channels[n], dtype=np.float64))
        self._nbuf += k
        if self._nbuf >= FRAME_SAMPLES:
            self._drain(final=False)

    def _drain(self, *, final: bool) -> None:
        t = np.concatenate(self._buf_t) if len(self._buf_t) > 1 else self._buf_t[0]
        data = {n: (np.concatenate(v) if len(v) > 1 else v[0]) for n, v in self._buf.items()}
        n_frames = t.size // FRAME_SAMPLES
        used = n_frames * FRAME_SAMPLES
        for f in range(n_frames):
            sl = slice(f * FRAME_SAMPLES, (f + 1) * FRAME_SAMPLES)
            for n in self.names:
                self._ch[n].frame(data[n][sl], t[sl], self.n)
            self.n += FRAME_SAMPLES
        if final and used < t.size:
            for n in self.names:
                self._ch[n].frame(data[n][used:], t[used:], self.n)
            self.n += t.size - used
            used = t.size
        self._buf_t = [t[used:]] if used < t.size else []
        self._buf = {n: ([data[n][used:]] if used < t.size else []) for n in self.names}
        self._nbuf = t.size - used

    def finish(self) -> RecordingHealth:
        """Screen what is left and return the result (the screen cannot be updated after)."""
        if self._nbuf:
            self._drain(final=True)
        chans = {n: self._ch[n].result(self.n, self.fs) for n in self.names}
        findings = _channel_findings(chans, self.fs)
        unit = self._units_finding()
        if unit is not None:
            findings.insert(0, unit)
        findings.sort(key=lambda f: f.severity != "bad")
        return RecordingHealth(chans, tuple(findings))

    def _units_finding(self) -> Finding | None:
        from .io.validate import gyro_unit_problem

        names = [n for n in GYRO_CHANNELS if n in self._ch]
        if not names or self.n < 2:
            return None
        means, sigmas = {}, {}
        for n in names:
            c = self._ch[n]
            assert c.shift is not None
            means[n] = c.shift + c.sum_clean / self.n
            tab = c.blocks.table()
            a1 = tab[:, 1].sum() / (2.0 * tab[:, 2].sum()) if tab.shape[0] else (c.scale_sum / self.n) ** 2
            sigmas[n] = math.sqrt(a1)
        specs = {self.units[n] for n in names if n in self.units}
        spec = specs.pop() if len(specs) == 1 and all(n in self.units for n in names) else None
        problem = gyro_unit_problem(means, sigmas, self.fs, spec)
        if problem is None:
            return None
        return Finding("units", None, "bad", problem)


# =========================================================================================
# whole-record tests on the block series
# =========================================================================================


def _detect_steps(y: NDArray[np.float64], a1: NDArray[np.float64], t_blk: NDArray[np.float64],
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


def _stationarity(y: NDArray[np.float64], d2: NDArray[np.float64], nd2: NDArray[np.float64], tau_b: float,
                  tau0: float) -> tuple[StationarityTest, ...]:
    """Per-tau homogeneity of the Allan variance over N_SEGMENTS segments.

    Each segment is cut into two halves; u = ln AVAR(tau) of each half. Under stationarity the
    2J values are iid, nearly normal (each has a large EDF), so the segment means v_j and the
    within-segment differences w_j are independent and F = [sum (v_j - mean v)^2 / (J-1)] /
    [sum w_j^2 / (4J)] follows F(J-1, J), whatever the noise type and without an EDF model.
    Taus: one sample (from the per-block sums of squared differences) and 1, 4, 16, ... blocks,
    while each half holds STATIONARITY_MIN_CLUSTERS clusters of tau. A tau is flagged when
    p < ALPHA / (number of taus) and the spread of the segments beyond their noise, sqrt(S_B -
    S_W), is at least STATIONARITY_MIN_SPREAD.
    """
    J = N_SEGMENTS
    hb = y.size // (2 * J)
    if hb < STATIONARITY_MIN_CLUSTERS:
        return ()
    n_used = 2 * J * hb
    u_all: list[tuple[float, NDArray[np.float64]]] = []
    s2 = d2[:n_used].reshape(2 * J, hb).sum(axis=1)
    n2 = nd2[:n_used].reshape(2 * J, hb).sum(axis=1)
    if np.all(s2 > 0):
        u_all.append((tau0, np.log(s2 / (2.0 * n2))))
    yh = y[:n_used].reshape(2 * J, hb)
    L = 1
    while hb >= STATIONARITY_MIN_CLUSTERS * L:
        c = np.concatenate((np.zeros((2 * J, 1)), np.cumsum(yh, axis=1)), axis=1)
        s = (c[:, L:] - c[:, :-L]) / L
        d = s[:, L:] - s[:, :-L]
        a = 0.5 * np.mean(d * d, axis=1)
        if np.all(a > 0):
            u_all.append((L * tau_b, np.log(a)))
        L *= 4
    out = []
    for tau, u in u_all:
        v = 0.5 * (u[0::2] + u[1::2])
        w = u[0::2] - u[1::2]
        sb = float(np.sum((v - v.mean()) ** 2) / (J - 1))
        sw = float(np.sum(w * w) / (4 * J))
        f = sb / sw if sw > 0 else math.inf
        p = f_sf(f, J - 1, J) if math.isfinite(f) else 0.0
        spread = math.sqrt(max(sb - sw, 0.0))
        ratio = math.exp(0.5 * float(v.max() - v.min()))
        flagged = p < ALPHA / len(u_all) and spread >= STATIONARITY_MIN_SPREAD
        out.append(StationarityTest(tau, f, p, spread, ratio, flagged))
    return tuple(out)


# =========================================================================================
# findings
# =========================================================================================


def _fmt_t(t: float) -> str:
    return f"t = {t:.6g} s"


def _channel_findings(chans: Mapping[str, ChannelHealth], fs: float) -> list[Finding]:
    out: list[Finding] = []
    for name, h in chans.items():
        u = h.unit
        if h.outliers:
            worst = ", ".join(f"{o.z:+.3g} sigma at {_fmt_t(o.time_s)}" for o in h.worst_outliers[:3])
            sev: Severity = "bad" if h.outlier_rate > BAD_FRACTION else "warning"
            more = " (at least: too many to keep all)" if h.outliers_truncated else ""
            out.append(Finding("outliers", name, sev,
                               f"{name}: {h.outliers}{more} outlier(s) ({h.outlier_rate:.3g} of the samples) beyond "
                               f"{h.outlier_threshold_z:.3g} robust sigma of the local median (sigma = "
                               f"{h.noise_sigma:.3g} {u}); worst {worst}"))
        if h.steps:
            lst = ", ".join(f"{s.size:+.3g} {u} at {_fmt_t(s.time_s)} ({abs(s.z):.3g} x its sd over {s.window_s:.3g} s)"
                            for s in h.steps[:3])
            out.append(Finding("steps", name, "warning", f"{name}: {len(h.steps)} bias step(s): {lst}"))
        bad = [s for s in h.stationarity if s.flagged]
        if bad:
            w = max(bad, key=lambda s: s.spread)
            out.append(Finding("stationarity", name, "warning",
                               f"{name}: not stationary: the Allan deviation at tau = {w.tau_s:.3g} s differs between "
                               f"the {N_SEGMENTS} segments of the record by up to a factor {w.adev_ratio:.3g} "
                               f"(F = {w.f_stat:.3g}, p = {w.p_value:.2g})"))
        for kind in ("stuck", "clipped"):
            runs = [r for r in h.runs if r.kind == kind]
            if runs:
                ns = h.run_samples(kind)
                sev = "bad" if ns > BAD_FRACTION * h.n_samples else "warning"
                r = runs[0]
                what = "identical samples (stuck)" if kind == "stuck" else "samples at the channel's extreme value (clipped)"
                out.append(Finding(kind, name, sev,
                                   f"{name}: {len(runs)} run(s) of {h.run_min_samples} or more {what}, {ns} samples in "
                                   f"all; longest {r.n_samples} at {r.value:.6g} {u} from {_fmt_t(r.time_s)}"))
    return out


# =========================================================================================
# in-memory use
# =========================================================================================


def screen_recording(recording: Recording, *, declared_units: Mapping[str, Any] | None = None) -> RecordingHealth:
    """Run the health screen over an in-memory recording (frames of :data:`FRAME_SAMPLES`)."""
    scr = HealthScreen(recording.channel_names, recording.sample_rate_hz, declared_units=declared_units,
                       source=recording.meta.source or "recording")
    step = 8 * FRAME_SAMPLES
    for i in range(0, recording.n_samples, step):
        sl = slice(i, i + step)
        scr.update(recording.time_s[sl], {n: a[sl] for n, a in recording.channels.items()})
    return scr.finish()


def remove_outliers(recording: Recording, health: RecordingHealth) -> tuple[Recording, dict[str, int]]:
    """Replace every flagged sample by linear interpolation between its unflagged neighbours.

    Returns the new recording and the number of samples replaced per channel.
    """
    chans: dict[str, NDArray[np.float64]] = {}
    counts: dict[str, int] = {}
    for name, a in recording.channels.items():
        h = health.channels.get(name)
        idx = h.outlier_index if h is not None else np.empty(0, dtype=np.int64)
        counts[name] = int(idx.size)
        if not idx.size:
            chans[name] = a
            continue
        good = np.ones(a.size, dtype=bool)
        good[idx] = False
        x = np.array(a, dtype=np.float64)
        keep = np.flatnonzero(good)
        x[idx] = np.interp(idx.astype(np.float64), keep.astype(np.float64), a[keep])
        chans[name] = x
    rec = Recording(recording.time_s, chans, recording.sample_rate_hz, recording.meta, recording.gaps)
    return rec, counts


def health_dict(health: RecordingHealth) -> dict[str, Any]:
    """Everything as one JSON object: the verdict and findings plus ``channels.<ch>`` results."""
    d = health.to_dict()
    d["channels"] = {n: c.to_dict() for n, c in health.channels.items()}
    return d


__all__ += ["health_dict"]


# =========================================================================================
# what the commands do with the result: --outliers keep|remove, the warning, the records
# =========================================================================================

OutlierPolicy = Literal["keep", "remove"]
OUTLIER_POLICIES: tuple[str, ...] = ("keep", "remove")
__all__ += ["OUTLIER_POLICIES", "check_outlier_policy", "declared_units_of", "screen_for_fit"]


def check_outlier_policy(policy: str, *, option: str = "--outliers") -> OutlierPolicy:
    """``keep`` or ``remove``; anything else is a UsageError naming the option."""
    from .errors import UsageError

    if policy not in OUTLIER_POLICIES:
        raise UsageError(f"{option} {policy!r}: expected one of {', '.join(OUTLIER_POLICIES)}")
    return policy  # type: ignore[return-value]


def declared_units_of(recording: Recording) -> dict[str, Any]:
    """The input units of a recording's channels (``meta.input_units``) as resolved UnitSpecs,
    for the gyro unit hint; channels whose unit name does not resolve are left out."""
    from .errors import InertiaError
    from .io.columns import resolve_unit

    out: dict[str, Any] = {}
    for name in recording.channel_names:
        unit = recording.meta.input_units.get(name)
        if unit is None:
            continue
        try:
            out[name] = resolve_unit(name, str(unit), where="input_units")
        except InertiaError:
            continue
    return out


def screen_for_fit(recording: Recording, policy: str = "keep", *, source: str | None = None
                   ) -> tuple[Recording, RecordingHealth, dict[str, dict[str, Any]]]:
    """Screen a recording before a fit and apply the outlier policy.

    Warns (:class:`~inertia_cli.errors.InertiaWarning`) when the verdict is not ok, and says
    what happened to the outliers. Returns the recording to fit (outliers replaced by linear
    interpolation with ``policy="remove"``), the health result, and per channel the record
    ``{"policy", "found", "removed"}`` that goes into the model's ``fit["outliers"]``.
    """
    import warnings

    from .errors import InertiaWarning

    pol = check_outlier_policy(policy)
    health = screen_recording(recording, declared_units=declared_units_of(recording))
    found = {n: c.outliers for n, c in health.channels.items()}
    rec, removed = recording, {n: 0 for n in found}
    if pol == "remove" and sum(found.values()):
        rec, removed = remove_outliers(recording, health)
    if health.verdict != "ok":
        where = source or recording.meta.source or "recording"
        n_out = sum(found.values())
        what = ""
        if n_out:
            what = (f" ({n_out} outlier(s) replaced by linear interpolation before the fit)" if pol == "remove" else
                    f" ({n_out} outlier(s) kept in the fit; --outliers remove replaces them by interpolation)")
        warnings.warn(f"{where}: {health.summary()}{what}", InertiaWarning, stacklevel=2)
    records = {n: {"policy": pol, "found": found[n], "removed": removed[n]} for n in found}
    return rec, health, records
