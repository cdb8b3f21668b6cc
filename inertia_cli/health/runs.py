"""Stuck and clipped runs: runs of identical consecutive samples longer than chance allows.

:class:`RunCounter` follows one channel across frames: it counts the runs by length (c_k, the
runs of more than k - 1 repeats, up to :data:`MIN_RUN_SAMPLES`) and remembers the longest.
:meth:`RunCounter.classify` extrapolates the tail of the counts geometrically and reports the
runs whose expected number by chance is below ALPHA, ``clipped`` at the channel's extreme
value, else ``stuck``. ``docs/health.md`` (Stuck and clipped runs) has the why.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .result import ALPHA, Run

__all__ = ["MAX_REPEAT_PROBABILITY", "MIN_RUN_SAMPLES", "RunCounter"]

#: Stuck runs: the shortest run of identical samples that can be reported.
MIN_RUN_SAMPLES: int = 10
#: Stuck runs are not tested when consecutive repeats are this likely (signal below one LSB).
MAX_REPEAT_PROBABILITY: float = 0.9
#: Runs of identical samples remembered per channel (the longest).
_MAX_RUNS = 1000
#: Run-length counts below this are too few to extrapolate the tail from.
_RUN_TAIL_COUNT = 30


class RunCounter:
    """Runs of identical consecutive samples of one channel (repeats = samples - 1), carried
    across frames."""

    def __init__(self) -> None:
        self.prev_raw: float | None = None
        self.prev_t = math.nan
        # rep_runs[k] = runs with more than k repeats
        self.rep_runs = np.zeros(MIN_RUN_SAMPLES - 1, dtype=np.int64)
        self.open_len = 0  # repeats in the run still open at the end of the last frame
        self.open_start = 0
        self.open_t = 0.0
        self.open_v = 0.0
        self.long_runs: list[tuple[int, int, float, float]] = []  # (repeats, start index, time, value)

    def update(self, x: NDArray[np.float64], t: NDArray[np.float64], i0: int) -> None:
        """Take the samples ``x`` (times ``t``, first sample index ``i0``) after the previous ones."""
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

    def classify(self, vmin: float, vmax: float) -> tuple[tuple[Run, ...], int | None]:
        """Runs of identical samples longer than chance allows, and the shortest reportable run.

        Closes the run still open. ``vmin`` / ``vmax`` are the channel's extremes [SI]: a run at
        one of them is ``clipped``. With c_k the number of runs of more than k - 1 repeats
        (k = 1 ... MIN_RUN_SAMPLES - 1) and p the largest ratio c_(k+1) / c_k (plus two binomial
        standard errors) up to the last k with at least _RUN_TAIL_COUNT runs (k0), the tail is
        extrapolated geometrically: a run of L or more repeats is expected c_k0 p^(L - k0) times;
        L is the smallest length for which that is at most ALPHA. A mixture of repeat
        probabilities (a bias drifting across quantization levels) has a heavier tail than one
        geometric law, hence the largest ratio.
        """
        if self.open_len:
            self._close_run()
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
            kind: Literal["stuck", "clipped"] = "clipped" if value in (vmin, vmax) else "stuck"
            out.append(Run(kind, start, time_s, reps + 1, value))
        return tuple(out), need + 1
