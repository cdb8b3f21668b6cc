"""The deviation engine over a record seen in pieces: bounded memory, answers Ctrl-C.

:class:`AllanEngine` accumulates the sums of every estimator of :mod:`.allan` from a *buffer*
of the phase (a whole in-memory record, or the recent history of a streamed one) as the buffer
grows (:meth:`AllanEngine.update`). A term whose phase points all lie in the buffer is added
as soon as its last point arrives, so an averaging factor m needs a history of only d m points
(d = 2 Allan, 3 Hadamard and modified): the three (four) windows x[i], x[i+m], x[i+2m] of the
sum, not the whole array. Factors whose span exceeds the history (*far* taus) are finished
after the pass from random-access windows of the phase (:meth:`AllanEngine.far_pass`):

* overlapping Allan / Hadamard: taus that are multiples of a common g share one *strip* pass:
  the record is cut into rows of g points and, for columns r0 .. r0 + w of every row at once,
  x[p g + r] - 2 x[(p + a) g + r] + x[(p + 2a) g + r] is summed for every tau m = a g of the
  group (memory: rows x w points). The strips are taken one channel at a time: the whole
  budget goes to one channel's rows, so the groups are six times wider (fewer groups, each
  a read of the record) and each pass reads that channel's samples only;
* modified Allan: four sequential cursors (j, j + m, j + 2m, j + 3m) slide the window sum;
* non-overlapping Allan / Hadamard and the noise identification use the phase at multiples of
  m only, collected during the pass (:class:`Decimation`).

Work is issued to the numba kernels (:mod:`.allan_kernels`) in pieces of at most
:data:`WORK_PER_CALL` point-taus, so the interpreter gets control (and delivers Ctrl-C or
SIGTERM) several times a second. :class:`PhaseIntegrator` integrates streamed rates with the
same Kahan recurrence as :func:`~.allan.phase_from_rates` and keeps its state every
:data:`CHECKPOINT_POINTS` points, so any window of the phase can be rebuilt bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
import numpy as np
from numpy.typing import NDArray

from . import edf as _edf

__all__ = ["AllanEngine", "PhaseIntegrator", "WORK_PER_CALL", "CHECKPOINT_POINTS", "KIND"]

#: Point-taus per kernel call (~0.1 s): the interpreter checks for signals between calls.
WORK_PER_CALL = 1 << 25
#: Taus per kernel call (bounds the kernels' per-tile partial-sum arrays, e.g. for ``--taus all``).
TAUS_PER_CALL = 4096
#: The integrator's state is kept at every multiple of this phase index.
CHECKPOINT_POINTS = 1 << 14
#: Strip windows are cut to multiples of this (the HDF5 chunk of ``inertia ingest``) when wide enough.
STRIP_ALIGN = 1 << 16
#: Noise identification uses at most this many consecutive m-averages (see :mod:`.allan`).
ID_MAX_AVERAGES = 1 << 15

#: estimator -> (kind, d)
KIND: dict[str, tuple[str, int]] = {
    "oadev": ("overlap", 2),
    "ohdev": ("overlap", 3),
    "mdev": ("modified", 3),
    "adev": ("strided", 2),
    "hdev": ("strided", 3),
}

PhaseWindow = Callable[[int, int], NDArray[np.float64]]
#: ``window(s, e, c) -> (1, e - s)``: the phase of channel row ``c`` alone.
ChannelWindow = Callable[[int, int, int], NDArray[np.float64]]


def n_terms(n_phase: int, m: NDArray[np.int64], estimator: str) -> NDArray[np.int64]:
    """Terms in each sum (Stable32's ``#``), N = ``n_phase`` phase points."""
    if estimator == "oadev":
        return n_phase - 2 * m
    if estimator == "ohdev":
        return n_phase - 3 * m
    if estimator == "mdev":
        return n_phase - 3 * m + 1
    if estimator == "adev":
        return (n_phase - 1) // m - 1
    return (n_phase - 1) // m - 2  # hdev


class Decimation:
    """The phase at j m for j < count of some channels, collected from a growing buffer."""

    __slots__ = ("m", "count", "rows", "data", "filled", "_sel")

    def __init__(self, m: int, count: int, rows: list[int]) -> None:
        self.m = int(m)
        self.count = int(count)
        self.rows = rows
        self.data = np.empty((len(rows), self.count))
        self.filled = 0
        # the rows as a slice when consecutive (a strided view, no index arrays per chunk)
        consecutive = len(rows) > 0 and list(rows) == list(range(rows[0], rows[0] + len(rows)))
        self._sel: slice | NDArray[np.intp] = (slice(rows[0], rows[0] + len(rows)) if consecutive
                                               else np.asarray(rows, dtype=np.intp))

    def take(self, xb: NDArray[np.float64], p0: int, e1: int) -> bool:
        """Collect the points that arrived in the buffer (global indices < e1); True when complete."""
        j1 = min(self.count, (e1 - 1) // self.m + 1)
        if j1 > self.filled:
            a = self.filled * self.m - p0  # buffer position of the first new point; then every m-th
            self.data[:, self.filled : j1] = xb[self._sel, a : a + (j1 - self.filled - 1) * self.m + 1 : self.m]
            self.filled = j1
        return self.filled >= self.count


def _raw_alpha(ybar: NDArray[np.float64], dmax: int) -> tuple[int | None, str]:
    """The data's own alpha at one tau before the neighbour rules (None = take the neighbour's)."""
    n_avg = ybar.size
    if n_avg >= _edf.LAG1_MIN_AVERAGES:
        return _edf.lag1_alpha_from_averages(ybar, dmax=dmax)[0], "lag1"
    if n_avg >= _edf.B1_MIN_AVERAGES:
        return _edf.b1_alpha_from_averages(ybar), "b1"
    return None, "neighbour"


def resolve_alphas(raw: list[tuple[int | None, str]], estimator: str) -> tuple[NDArray[np.int64], tuple[str, ...]]:
    """Apply the neighbour rules of :func:`~.allan.compute_allan` to per-tau raw alphas (tau order):
    B1 never above the shorter tau's alpha, too few averages take it, then clip to the EDF range."""
    alphas = np.zeros(len(raw), dtype=np.int64)
    prev: int | None = None
    for k, (a, src) in enumerate(raw):
        if src == "b1" and prev is not None:
            a = min(int(a), prev)  # type: ignore[arg-type]
        elif src == "neighbour":
            a = prev if prev is not None else 0
        a = _edf.clamp_alpha(int(a), estimator)  # type: ignore[arg-type]
        alphas[k] = a
        prev = a
    return alphas, tuple(src for _, src in raw)


class PhaseIntegrator:
    """Streamed phase x[j] = tau0 * sum_{k<j} (y_k - mean0), Kahan-compensated, with checkpoints.

    ``mean0`` (per channel) is any fixed offset, normally the mean of the first chunk: the
    deviations do not depend on it (module :mod:`.allan`), it only keeps the phase small.
    """

    def __init__(self, c_count: int, tau0_s: float, mean0: NDArray[np.float64], n_phase: int,
                 read_rates: Callable[[int, int], NDArray[np.float64]] | None = None) -> None:
        self.c_count = c_count
        self.tau0 = float(tau0_s)
        self.mean0 = np.asarray(mean0, dtype=np.float64).copy()
        self.s = np.zeros(c_count)
        self.comp = np.zeros(c_count)
        self.n_rates = 0
        n_ck = n_phase // CHECKPOINT_POINTS + 2
        self.ck = np.zeros((c_count, n_ck, 2))
        self.read_rates = read_rates

    def push(self, y: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """Integrate rates ``y`` (C, k) into ``out`` (C, k): phase points n_rates + 1 .. n_rates + k."""
        from .allan_kernels import phase_continue

        k = y.shape[1]
        j0 = self.n_rates  # phase index of the current state
        pos = 0
        while pos < k:
            nxt = (j0 + pos) // CHECKPOINT_POINTS * CHECKPOINT_POINTS + CHECKPOINT_POINTS  # next checkpoint index
            step = min(k - pos, nxt - (j0 + pos))
            for c in range(self.c_count):
                self.s[c], self.comp[c] = phase_continue(y[c, pos : pos + step], self.mean0[c], self.tau0,
                                                         self.s[c], self.comp[c], out[c, pos : pos + step])
            pos += step
            j = j0 + pos
            if j % CHECKPOINT_POINTS == 0:
                q = j // CHECKPOINT_POINTS
                self.ck[:, q, 0] = self.s
                self.ck[:, q, 1] = self.comp
        self.n_rates += k

    def window(self, s: int, e: int, rows: list[int] | None = None) -> NDArray[np.float64]:
        """x[s:e] of every channel (or of the channel ``rows``), rebuilt from the nearest
        checkpoint (needs ``read_rates(s, e)``, and ``read_rates(s, e, rows)`` for ``rows``)."""
        from .allan_kernels import phase_continue

        assert self.read_rates is not None
        q = s // CHECKPOINT_POINTS
        jc = q * CHECKPOINT_POINTS
        sel = list(range(self.c_count)) if rows is None else list(rows)
        out = np.empty((len(sel), e - jc))
        if e - 1 <= jc:
            y = np.empty((len(sel), 0))
        else:
            y = self.read_rates(jc, e - 1) if rows is None else self.read_rates(jc, e - 1, sel)  # type: ignore[call-arg]
        for i, c in enumerate(sel):
            s0, c0 = self.ck[c, q]
            out[i, 0] = s0 * self.tau0
            phase_continue(np.ascontiguousarray(y[i]), self.mean0[c], self.tau0, s0, c0, out[i, 1:])
        return out[:, s - jc :]

    def channel_window(self, s: int, e: int, c: int) -> NDArray[np.float64]:
        """x[s:e] of channel row ``c`` alone, shape (1, e - s) (a :data:`ChannelWindow`)."""
        return self.window(s, e, [c])


class AllanEngine:
    """Sums of one estimator at averaging factors ``m`` over a record fed in pieces.

    Parameters
    ----------
    m : (K,) int64
        Averaging factors (valid for ``n_phase``).
    estimator : str
    n_phase : int
        Phase points N = n + 1 of the whole record.
    c_count : int
        Channels.
    history_points : int
        Phase points the caller keeps before the newest one (the buffer's history); taus whose
        span exceeds it are *far* and finished by :meth:`far_pass`.
    id_rows : list of int
        Channels whose noise exponent is identified from the data (decimated phase kept).
    tau0_s : float [s]
    """

    def __init__(self, m: NDArray[np.int64], estimator: str, n_phase: int, c_count: int, *,
                 history_points: int, id_rows: list[int], tau0_s: float) -> None:
        self.m = np.ascontiguousarray(m, dtype=np.int64)
        self.estimator = estimator
        self.kind, self.d = KIND[estimator]
        self.n_phase = int(n_phase)
        self.c_count = c_count
        self.tau0 = float(tau0_s)
        self.terms = n_terms(self.n_phase, self.m, estimator)
        span = self.d * self.m + (1 if self.kind == "modified" else 0)
        #: phase points a term spans, per tau
        self.span = span
        self.near = span <= history_points
        #: the caller's buffer holds the whole record (in-memory path)
        self.whole = history_points >= self.n_phase
        self.history = int(span[self.near].max()) if self.near.any() else 1
        self.sums = np.zeros((self.m.size, c_count))
        self.done = np.zeros(self.m.size, dtype=np.int64)  # next term / window start per tau
        #: ``done`` when a tau is complete (strided: the bound of the term's first index)
        self.target = self.n_phase - self.d * self.m if self.kind == "strided" else self.terms.copy()
        self.w_prev = np.zeros((self.m.size, c_count))
        self.b_prev = np.zeros((self.m.size, c_count))  # open modified-Allan block sums
        self._e1 = 0
        # decimations: noise identification, and the far non-overlapping sums
        self.id_rows = list(id_rows)
        self.dmax = 3 if estimator in ("ohdev", "hdev") else 2
        self.raw_id: dict[int, list[tuple[int | None, str]]] = {}
        self._dec: list[tuple[int, str, Decimation]] = []
        n = self.n_phase - 1
        for k, mk in enumerate(int(v) for v in self.m):
            if self.id_rows:
                self._dec.append((k, "id", Decimation(mk, min(n // mk, ID_MAX_AVERAGES) + 1, self.id_rows)))
            if self.kind == "strided" and not self.near[k]:
                self._dec.append((k, "strided", Decimation(mk, (self.n_phase - 1) // mk + 1, list(range(c_count)))))
        self._id_done: dict[int, list[tuple[int | None, str]]] = {}

    # --- the pass -------------------------------------------------------------------------
    def update(self, xb: NDArray[np.float64], p0: int, e1: int) -> None:
        """Add every term of the near taus whose phase points are all below global index ``e1``;
        ``xb`` (C, >= e1 - p0) holds the phase from global index ``p0``; between calls the caller
        keeps at least the last ``history + 1`` points."""
        e_prev = self._e1
        if e1 <= e_prev:
            return
        near = np.flatnonzero(self.near)
        k_near = max(1, near.size)
        step = max(1 << 14, WORK_PER_CALL // k_near)
        e = e_prev
        while e < e1:
            e = min(e1, e + step)
            for g0 in range(0, near.size, TAUS_PER_CALL):
                self._near_step(xb, p0, e, near[g0 : g0 + TAUS_PER_CALL])
        for item in list(self._dec):
            k, what, dec = item
            if dec.take(xb, p0, e1):
                self._dec.remove(item)
                if what == "id":
                    self._finish_id(k, dec)
                else:
                    self._finish_strided(k, dec)
        self._e1 = e1

    def _near_step(self, xb: NDArray[np.float64], p0: int, e: int, sel: NDArray[np.intp]) -> None:
        from . import allan_kernels as ak

        if sel.size == 0:
            return
        ms = self.m[sel]
        lo = self.done[sel]
        # Terms are added in the order of their first index. A record given whole covers the
        # same range for every tau: the stream x[i] is then read once for all taus, and the far
        # streams of neighbouring taus share cache lines.
        block = np.maximum(65536, 8 * ms) if self.kind == "modified" else np.full(ms.size, ak.TILE_POINTS)
        if e >= self.n_phase:
            hi_all = self.target[sel]
        elif self.whole:
            # each tau as far as its own span allows, stopping on a tile (block) boundary: the
            # tiles of a tau are added in order whatever the pieces, so these are exactly the
            # sums of one whole-record call, and most of the work is done while the record is
            # still arriving (a pass worker sums while the command reads)
            hi_all = np.minimum((e - self.span[sel]) // block * block, self.target[sel])
        else:  # a stream keeps only the history: add everything it allows
            hi_all = np.minimum(e - self.history, self.target[sel])
        hi_all = np.maximum(hi_all, lo)
        # at most ``step`` terms per tau and call (bounded work: Ctrl-C is seen between calls);
        # pieces end on multiples of the kernels' tile (and of each tau's modified-Allan block),
        # so a record summed in pieces gets exactly the sums of one call
        step = max(1, WORK_PER_CALL // max(1, sel.size) // ak.TILE_POINTS) * ak.TILE_POINTS
        if self.kind == "strided":
            step *= int(ms.min())  # one term per m points
        while np.any(hi_all > lo):
            hi = np.minimum(hi_all, lo + step)
            if self.kind == "overlap":
                self.sums[sel] = ak.range_sums(xb, p0, ms, self.d, lo, hi, ak.TILE_POINTS,
                                               np.ascontiguousarray(self.sums[sel]))
            elif self.kind == "strided":
                self.sums[sel] = ak.strided_range_sums(xb, p0, ms, self.d, lo, hi, np.ascontiguousarray(self.sums[sel]))
            else:
                hi = np.where(hi < hi_all, np.minimum(hi_all, -(-hi // block) * block), hi)
                w = np.ascontiguousarray(self.w_prev[sel])
                b = np.ascontiguousarray(self.b_prev[sel])
                self.sums[sel] = ak.modified_range(xb, p0, ms, lo, hi, w, b, np.ascontiguousarray(self.sums[sel]))
                self.w_prev[sel] = w
                self.b_prev[sel] = b
            lo = hi
        self.done[sel] = hi_all

    def _finish_id(self, k: int, dec: Decimation) -> None:
        mk = dec.m
        out = []
        for r in range(len(self.id_rows)):
            ybar = np.diff(dec.data[r]) / (mk * self.tau0)
            out.append(_raw_alpha(ybar, self.dmax))
        self._id_done[k] = out

    def _finish_strided(self, k: int, dec: Decimation) -> None:
        dd = np.diff(dec.data, n=self.d, axis=1)
        self.sums[k] += np.einsum("ij,ij->i", dd, dd)
        self.done[k] = self.target[k]

    # --- after the pass ---------------------------------------------------------------------
    @property
    def far(self) -> NDArray[np.intp]:
        """Indices of the taus still to be finished by :meth:`far_pass`."""
        return np.flatnonzero(~self.near & (self.kind != "strided"))

    def far_pass(self, window: PhaseWindow, budget_points: int, channel_window: ChannelWindow | None = None) -> None:
        """Finish the far taus from random-access phase windows ``window(s, e) -> (C, e - s)``,
        holding at most about ``budget_points`` phase values at a time. The strip passes read
        one channel at a time, through ``channel_window(s, e, c) -> (1, e - s)`` (default: a
        row of ``window``)."""
        far = self.far
        if far.size == 0:
            return
        if self.kind == "overlap":
            cw = channel_window if channel_window is not None else (lambda s, e, c: window(s, e)[c:c + 1])
            groups = _strip_groups(self.m[far], self.n_phase, 1, budget_points)
            for c in range(self.c_count):
                for g, group in groups:
                    self._strip_pass(lambda s, e, c=c: cw(s, e, c), far[group], g, budget_points, c)
        else:
            for k in far:
                self._modified_far(window, int(k), budget_points)

    def _strip_pass(self, window: PhaseWindow, sel: NDArray[np.intp], g: int, budget_points: int, c: int) -> None:
        """The sums of taus ``sel`` (multiples of ``g``) of channel row ``c``, from ``window(s, e)
        -> (1, e - s)``, that channel's phase."""
        from . import allan_kernels as ak

        n = self.n_phase
        a = np.ascontiguousarray(self.m[sel] // g, dtype=np.int64)
        t = np.ascontiguousarray(self.terms[sel], dtype=np.int64)
        rows_max = -(-n // g)
        w = max(1, min(g, budget_points // rows_max))
        # whole storage chunks per window where possible (each decoded once per strip)
        if w >= STRIP_ALIGN:
            w = w // STRIP_ALIGN * STRIP_ALIGN
        elif w > CHECKPOINT_POINTS:
            w = 1 << int(math.log2(w))
        for r0 in range(0, g, w):
            ww = min(w, g - r0)
            rows = -(-(n - r0) // g)
            xs = np.zeros((1, rows, ww))
            for p in range(rows):
                s = p * g + r0
                e = min(s + ww, n)
                xs[:, p, : e - s] = window(s, e)
            self.sums[sel, c] += ak.strip_sums(xs, a, self.d, g, r0, t)[:, 0]
        if c == self.c_count - 1:
            self.done[sel] = self.target[sel]

    def _modified_far(self, window: PhaseWindow, k: int, budget_points: int) -> None:
        from . import allan_kernels as ak

        m = int(self.m[k])
        count = int(self.terms[k])
        w = max(1 << 12, budget_points // (4 * self.c_count))
        w0 = np.zeros(self.c_count)  # W_0 = sum_{i<m} D_i
        for i0 in range(0, m, w):
            i1 = min(i0 + w, m)
            w0 += np.sum(window(i0 + 2 * m, i1 + 2 * m) - 2.0 * window(i0 + m, i1 + m) + window(i0, i1), axis=1)
        s = w0 * w0
        wc = w0.copy()
        comp = np.zeros(self.c_count)
        for j0 in range(1, count, w):
            j1 = min(j0 + w, count)
            pa, pb = window(j0 - 1, j1 - 1), window(j0 - 1 + m, j1 - 1 + m)
            pc, pd = window(j0 - 1 + 2 * m, j1 - 1 + 2 * m), window(j0 - 1 + 3 * m, j1 - 1 + 3 * m)
            for c in range(self.c_count):
                s[c], wc[c], comp[c] = ak.modified_cursor(pa[c], pb[c], pc[c], pd[c], wc[c], comp[c], s[c])
        self.sums[k] += s
        self.done[k] = self.target[k]

    def finish(self) -> tuple[NDArray[np.float64], dict[int, tuple[NDArray[np.int64], tuple[str, ...]]]]:
        """The (K, C) sums and, per identified channel row, ``(alphas, sources)``."""
        if self._dec:  # pragma: no cover - every decimation completes at the end of the record
            raise RuntimeError("AllanEngine.finish before the whole record was seen")
        if np.any(self.done < self.target):
            raise RuntimeError("AllanEngine.finish with unfinished taus (far_pass not run?)")
        if self.kind == "modified":  # the last, partial blocks of the near taus
            self.sums[self.near] += self.b_prev[self.near]
            self.b_prev[self.near] = 0.0
        ids: dict[int, tuple[NDArray[np.int64], tuple[str, ...]]] = {}
        for r, row in enumerate(self.id_rows):
            ids[row] = resolve_alphas([self._id_done[k][r] for k in range(self.m.size)], self.estimator)
        return self.sums, ids


def _strip_groups(m: NDArray[np.int64], n_phase: int, c_count: int, budget_points: int) -> list[tuple[int, NDArray[np.intp]]]:
    """Group far taus (sorted by m) into strip passes: a group shares g = gcd of its taus, kept
    large enough that a strip of all rows is at least min(g, 65536) columns wide."""
    order = np.argsort(m)
    groups: list[tuple[int, list[int]]] = []
    for i in order:
        mi = int(m[i])
        if groups:
            g, members = groups[-1]
            g2 = math.gcd(g, mi)
            rows = -(-n_phase // g2)
            if budget_points // (c_count * rows) >= min(g2, 1 << 16):
                groups[-1] = (g2, [*members, int(i)])
                continue
        groups.append((mi, [int(i)]))
    return [(g, np.asarray(members, dtype=np.intp)) for g, members in groups]


def phase_window_from_array(x: NDArray[np.float64]) -> PhaseWindow:
    """Random access to an in-memory (C, N) phase array (for tests of the far passes)."""
    return lambda s, e: x[:, s:e]
