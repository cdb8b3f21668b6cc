"""Multiscale two-sided PSD from ~1/T to Nyquist in log-spaced bins, each with its dof.

Estimator (``docs/psd-fit.md`` section 2). An octave pyramid of Welch estimates with one
segment length L at every level:

* level 0 is the recording at fs; level j+1 is level j low-pass filtered and decimated by 2
  (fs_{j+1} = fs_j / 2) with a 23-tap Kaiser half-band filter (:data:`DECIMATION_TAPS`: flat to
  2.4e-4 in power up to fs_j/8, >= 81 dB down above 3 fs_j/8), so nothing from the upper half
  of a level's band (a sensor's anti-alias roll-off, a hump near Nyquist) aliases into the
  band the next level uses;
* every level is cut into half-overlapping Hann segments of L samples (:class:`WelchStream`);
* level 0 contributes the ordinates in [fs/8, fs/2), level j >= 1 those in [fs_j/8, fs_j/4)
  (one octave; the octave above is the previous level's), and the deepest level that holds a
  whole segment also everything below, down to ordinate 2 (f = 2 fs_J / L, between 2/T and
  4/T). Each frequency is covered once, and every ordinate's segment spans about 8 to 16
  periods of it.
* :meth:`LogPsd.binned` averages the ordinates of each level in log-spaced bins
  (``bins_per_octave``), leaving out given frequency ranges (spectral lines), and returns
  each bin's mean, its equivalent chi-square dof and the correlation of neighbouring bins
  (:mod:`~inertia_cli.noise.welch_stream`).

Expected ordinates (:func:`term_ordinates`): E[P_k] = -sum_l A_w(l) D(l) cos(2 pi k l / L) /
(fs_j sum w^2), A_w the window autocorrelation and D the structure function of the level's
process (valid at k >= 2, where the periodic Hann window's DFT vanishes, so the mean does not
matter and the random walk's infinite variance does not enter). At level 0 the process is the
recording, modelled as the interval average of the continuous terms over each sample (the
synthesizer's process, ``docs/noise-model.md`` section 4.1; exact discrete spectra); at level
j its spectrum is that base spectrum times the decimation cascade's |H_j|^2 (no aliasing),
and D follows from it numerically (:func:`_level_structure`, cached per level).

The accumulator :class:`MultiscalePsd` takes the recording in chunks (``update(chunk)``,
``finish()``): memory is a few segments per level, whatever the record length.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from ..errors import InsufficientDataError
from .welch_stream import WelchStream, average_dof, cross_level_covariance, hann, pair_covariance, power_sum

__all__ = [
    "MultiscalePsd",
    "LogPsd",
    "PsdLevel",
    "BinnedPsd",
    "term_ordinates",
    "ramp_ordinates",
    "default_segment_samples",
]

#: Terms whose expected ordinates :func:`term_ordinates` knows (R is deterministic: ramp_ordinates).
PSD_TERMS = ("Q", "N", "B", "K")


def default_segment_samples(n_samples: int) -> int:
    """256, or the largest power of two <= n/2 for shorter records (at least 16)."""
    if n_samples < 32:
        raise InsufficientDataError(
            f"the record has {n_samples} samples; the PSD needs at least 32 (two segments of 16)"
        )
    return int(min(256, 2 ** int(math.floor(math.log2(n_samples / 2)))))


@dataclass(frozen=True)
class PsdLevel:
    """Welch average of one pyramid level.

    Attributes
    ----------
    level : int
        j: the samples are averages over 2^j base samples.
    sample_rate_hz : float [Hz]
        fs_j = fs / 2^j.
    n_segments : int
    psd : (C, L//2 + 1) float64 [unit^2/Hz]
        Two-sided Welch average per channel.
    k_lo, k_hi : int
        The ordinates [k_lo, k_hi) this level contributes.
    """

    level: int
    sample_rate_hz: float
    n_segments: int
    psd: NDArray[np.float64]
    k_lo: int
    k_hi: int


@dataclass(frozen=True)
class BinnedPsd:
    """Log-binned PSD of one channel with the dof of every bin.

    Attributes
    ----------
    f_hz : (b,) float64 [Hz]
        Geometric mean frequency of the ordinates of each bin.
    f_lo_hz, f_hi_hz : (b,) float64 [Hz]
        Frequency of the first and last ordinate.
    psd : (b,) float64 [unit^2/Hz]
        Mean two-sided PSD of the bin.
    dof : (b,) float64
        Equivalent chi-square degrees of freedom of ``psd`` (local whiteness).
    level : (b,) int
        Pyramid level of the bin.
    ordinates : tuple of (m,) int arrays
        The ordinate indices averaged (lines left out).
    corr : (b, b) float64
        Correlation of the bin means (neighbours of one level; 0 across levels).
    """

    f_hz: NDArray[np.float64]
    f_lo_hz: NDArray[np.float64]
    f_hi_hz: NDArray[np.float64]
    psd: NDArray[np.float64]
    dof: NDArray[np.float64]
    level: NDArray[np.int64]
    ordinates: tuple[NDArray[np.int64], ...]
    corr: NDArray[np.float64]
    segment_samples: int
    sample_rate_hz: float

    @property
    def n_bins(self) -> int:
        return int(self.f_hz.size)

    def level_rate_hz(self) -> NDArray[np.float64]:
        """fs_j of every bin [Hz]."""
        return self.sample_rate_hz / 2.0 ** self.level.astype(np.float64)

    def select(self, keep: NDArray[np.bool_]) -> BinnedPsd:
        """The bins where ``keep`` is True."""
        idx = np.flatnonzero(keep)
        return BinnedPsd(self.f_hz[idx], self.f_lo_hz[idx], self.f_hi_hz[idx], self.psd[idx], self.dof[idx],
                         self.level[idx], tuple(self.ordinates[i] for i in idx), self.corr[np.ix_(idx, idx)],
                         self.segment_samples, self.sample_rate_hz)


@dataclass(frozen=True)
class LogPsd:
    """Result of :class:`MultiscalePsd`: the Welch average of every level."""

    sample_rate_hz: float
    n_samples: int
    segment_samples: int
    levels: tuple[PsdLevel, ...]

    @property
    def f_min_hz(self) -> float:
        """Lowest frequency reached [Hz]."""
        lv = self.levels[-1]
        return lv.k_lo * lv.sample_rate_hz / self.segment_samples

    def binned(
        self,
        channel: int = 0,
        *,
        bins_per_octave: int = 8,
        exclude: Sequence[tuple[float, float, float]] = (),
        f_max_hz: float | None = None,
        min_dof: float = 10.0,
    ) -> BinnedPsd:
        """Log-binned PSD of one channel.

        Parameters
        ----------
        channel : int
            Column of the accumulated chunks.
        bins_per_octave : int
            Bin edges at ratio 2^(1/bins_per_octave) (a bin holds at least one ordinate).
        exclude : sequence of (f_lo_hz, f_hi_hz, power)
            Frequency ranges to leave out (spectral lines and humps), with their power
            [unit^2] (informational). At level j the range is widened by 2.5 ordinates (the
            Hann main lobe); there are no aliases to leave out (the decimation filter is
            81 dB down where they would come from).
        f_max_hz : float, optional
            Use ordinates below this frequency only.
        min_dof : float
            Neighbouring bins of a level are merged until each has at least this many
            equivalent dof (the lowest octaves hold a few ordinates of ~2 dof each).
        """
        L = self.segment_samples
        fs0 = self.sample_rate_hz
        out_f, out_lo, out_hi, out_p, out_lv, out_k = [], [], [], [], [], []
        for lv in self.levels:
            fsj = lv.sample_rate_hz
            k = np.arange(lv.k_lo, lv.k_hi)
            f = k * fsj / L
            keep = np.ones(k.size, dtype=bool)
            if f_max_hz is not None:
                keep &= f < f_max_hz
            df = fsj / L
            for f_lo, f_hi, _power in exclude:
                # the decimation filter removes what lies above a level's band: a line is
                # left out where it is, widened by the Hann main lobe
                keep &= ~((f >= f_lo - 2.5 * df) & (f <= f_hi + 2.5 * df))
            if not keep.any():
                continue
            # log bins: edges at f_ref * 2^(i / bins_per_octave)
            idx = np.floor(np.log2(f / f[0]) * bins_per_octave + 1e-9).astype(np.int64)
            psd = lv.psd[channel]
            groups: list[NDArray[np.int64]] = []
            pending = np.zeros(0, dtype=np.int64)
            for b in np.unique(idx[keep]):
                pending = np.concatenate([pending, np.flatnonzero(keep & (idx == b))])
                # merge sparse low-frequency bins until the bin mean has min_dof: the log
                # regression loses efficiency at small dof (Var ln chi^2_2/2 = 1.64 vs 1)
                if average_dof(L, lv.n_segments, k[pending]) >= min_dof:
                    groups.append(pending)
                    pending = np.zeros(0, dtype=np.int64)
            if pending.size:
                if groups:
                    groups[-1] = np.concatenate([groups[-1], pending])
                else:
                    groups.append(pending)
            for sel in groups:
                kk = k[sel]
                out_k.append(kk)
                out_f.append(float(np.exp(np.mean(np.log(f[sel])))))
                out_lo.append(float(f[sel][0]))
                out_hi.append(float(f[sel][-1]))
                out_p.append(float(np.mean(psd[kk])))
                out_lv.append(lv.level)
        if not out_f:
            raise InsufficientDataError("no PSD ordinate left in the frequency range (all excluded)")
        order = np.argsort(out_f)
        nb = len(order)
        ords = tuple(out_k[i] for i in order)
        lvl = np.array([out_lv[i] for i in order], dtype=np.int64)
        nseg = {lv.level: lv.n_segments for lv in self.levels}
        cov = np.zeros((nb, nb))
        for i in range(nb):
            cov[i, i] = pair_covariance(L, nseg[int(lvl[i])], ords[i], ords[i])
            # only neighbours correlate (Hann leakage spans <= 2 ordinates, the half-segment
            # overlap a few more); two bins apart is negligible
            if i + 1 < nb and lvl[i + 1] == lvl[i]:
                cov[i, i + 1] = cov[i + 1, i] = pair_covariance(L, nseg[int(lvl[i])], ords[i], ords[i + 1])
            elif i + 1 < nb and lvl[i] == lvl[i + 1] + 1:  # bin i on the deeper level, i+1 above it
                cov[i, i + 1] = cov[i + 1, i] = cross_level_covariance(
                    L, nseg[int(lvl[i + 1])], nseg[int(lvl[i])], ords[i + 1], ords[i])
        sd = np.sqrt(np.diag(cov))
        corr = cov / np.outer(sd, sd)
        return BinnedPsd(
            np.array([out_f[i] for i in order]), np.array([out_lo[i] for i in order]),
            np.array([out_hi[i] for i in order]), np.array([out_p[i] for i in order]),
            2.0 / np.diag(cov), lvl, ords, corr, L, fs0,
        )


#: Decimation filter of the pyramid: 23-tap Kaiser (beta 8) half-band low-pass, unit DC gain.
DECIMATION_TAPS = 23


#: The taps of :func:`design_decimation_filter` as ``float.hex`` (bit for bit; designing them
#: imports scipy.signal, and with it scipy.stats: ~25 MB in every fit).
#: ``tests/noise/test_flicker_table.py`` designs them afresh and compares the bits.
DECIMATION_TAPS_HEX: tuple[str, ...] = (
    "-0x1.1bdabc4eb5decp-14", "0x1.593a70ecee144p-62", "0x1.9ddf9277b0789p-10", "-0x1.1cd30957a7c8fp-59",
    "-0x1.11f2ecc2a4346p-7", "0x1.afd6b763156efp-58", "0x1.ce150bd74d249p-6", "-0x1.af6905385cd2ap-57",
    "-0x1.476371a929629p-4", "0x1.3d65ce8046930p-56", "0x1.3bfe15b4a213ap-2", "0x1.fff9d6ef2b9edp-2",
    "0x1.3bfe15b4a213ap-2", "0x1.3d65ce8046930p-56", "-0x1.476371a929629p-4", "-0x1.af6905385cd2ap-57",
    "0x1.ce150bd74d249p-6", "0x1.afd6b763156efp-58", "-0x1.11f2ecc2a4346p-7", "-0x1.1cd30957a7c8fp-59",
    "0x1.9ddf9277b0789p-10", "0x1.593a70ecee144p-62", "-0x1.1bdabc4eb5decp-14",
)


def design_decimation_filter() -> NDArray[np.float64]:
    """The half-band filter designed: ``firwin(23, 0.5, window=("kaiser", 8.0))``, unit DC gain."""
    from scipy.signal import firwin

    h = firwin(DECIMATION_TAPS, 0.5, window=("kaiser", 8.0))
    return np.asarray(h / h.sum())


@lru_cache(maxsize=1)
def decimation_filter() -> NDArray[np.float64]:
    """Taps of the half-band decimation filter (:data:`DECIMATION_TAPS`, Kaiser beta = 8), read
    from :data:`DECIMATION_TAPS_HEX` (= :func:`design_decimation_filter`)."""
    h = np.array([float.fromhex(v) for v in DECIMATION_TAPS_HEX])
    h.setflags(write=False)
    return h


def _decimation_gain(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """|H(v)|^2 of :func:`decimation_filter` at v cycles per input sample (the filter is
    symmetric: |H| = |h_c + 2 sum_k h_{c+k} cos(2 pi k v)|)."""
    h = decimation_filter()
    c = h.size // 2
    amp = np.full(np.shape(v), h[c])
    for k in range(1, c + 1):
        if h[c + k] != 0.0:
            amp = amp + 2.0 * h[c + k] * np.cos(2.0 * np.pi * k * v)
    return amp * amp


_G_LEVEL = 1 << 13  # grid of the level structure functions (1e-6 from a 4x finer one)


@lru_cache(maxsize=64)
def _cascade_gain(level: int) -> NDArray[np.float64]:
    """prod_{m=1..level} |H(v / 2^m)|^2 on the midpoint grid of :func:`_level_structure`."""
    v = (np.arange(_G_LEVEL) + 0.5) / (2.0 * _G_LEVEL)
    g = np.ones(_G_LEVEL) if level == 0 else _cascade_gain(level - 1) * _decimation_gain(v / 2.0**level)
    g.setflags(write=False)
    return g


class _Decimator:
    """Stream filter-and-decimate by 2 of rows (C, n): y_m = sum_k h_k x_{T-1+2m-k}.

    Outputs start once T samples have arrived (no zero-padded history), so output m is the
    filtered stream centred on input sample (T-1)/2 + 2m. Half-band polyphase form: the
    nonzero taps are the even ones and the centre (T = 23: h_11), so
    y_m = sum_i h_{2i} x_{22+2m-2i} + h_11 x_{11+2m}: one 12-tap convolution of the even
    samples and one scaled copy of the odd ones.
    """

    def __init__(self) -> None:
        h = decimation_filter()
        T = h.size
        self._he = np.array(h[0::2])
        self._he_rev = np.ascontiguousarray(self._he[::-1])
        self._hc = float(h[T // 2])
        self._T = T
        self._buf: NDArray[np.float64] | None = None
        self._start = 0  # absolute index of self._buf[:, 0] (kept even)
        self._next = T - 1  # absolute index of the newest sample of the next output (even)

    def __call__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        buf = x if self._buf is None or self._buf.shape[1] == 0 else np.concatenate([self._buf, x], axis=1)
        E, O = buf[:, 0::2], buf[:, 1::2]
        j0 = (self._next - self._start) // 2  # even-sample index of the next output's newest sample
        ne = self._he.size
        n_out = max(0, E.shape[1] - j0)
        y = np.empty((buf.shape[0], 0))
        if n_out:
            half = (self._T // 2 + 1) // 2  # the centre tap's odd sample lies half samples back
            # the 12-tap convolution as a matrix-vector product over sliding windows (BLAS;
            # twice as fast as np.convolve row by row)
            win = np.lib.stride_tricks.sliding_window_view(E[:, j0 - ne + 1:j0 + n_out], ne, axis=1)
            y = win @ self._he_rev
            y += self._hc * O[:, j0 - half:j0 - half + n_out]
            self._next += 2 * n_out
        drop = max(0, self._next - (self._T - 1) - self._start)
        self._buf = buf[:, drop:].copy()
        self._start += drop
        return y


class MultiscalePsd:
    """Accumulate the octave-pyramid Welch PSD of a stream (``update`` / ``finish``).

    Parameters
    ----------
    sample_rate_hz : float [Hz]
    segment_samples : int
        L, a power of two (default 256; :func:`default_segment_samples` for short records).
    """

    def __init__(self, sample_rate_hz: float, *, segment_samples: int = 256) -> None:
        L = int(segment_samples)
        if L < 16 or L & (L - 1):
            raise ValueError(f"segment_samples={segment_samples}: expected a power of two >= 16")
        self.fs = float(sample_rate_hz)
        self.L = L
        self._streams: list[WelchStream] = []
        self._sums: list[NDArray[np.float64] | None] = []
        self._carry: list[_Decimator] = []
        self.n_samples = 0

    def _sink(self, j: int):  # type: ignore[no-untyped-def]
        def add(X: NDArray[np.complex128], first: int) -> None:
            s = power_sum(X)
            cur = self._sums[j]
            self._sums[j] = s if cur is None else cur + s

        return add

    def _push(self, j: int, x: NDArray[np.float64]) -> None:
        """Feed rows (C, n) to level j and its filtered, decimated stream to the levels below."""
        while x.shape[1]:
            if j == len(self._streams):
                self._streams.append(WelchStream(self.L, self.fs / 2**j, self._sink(j)))
                self._sums.append(None)
                self._carry.append(_Decimator())  # type: ignore[arg-type]
            self._streams[j].update_rows(x)
            x = self._carry[j](x)  # type: ignore[misc]
            j += 1

    def update(self, chunk: NDArray[np.float64]) -> None:
        """Add the next samples, shape (n,) or (n, C) [unit]."""
        x = np.asarray(chunk, dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        self.n_samples += x.shape[0]
        self._push(0, np.ascontiguousarray(x.T))

    def update_rows(self, rows: NDArray[np.float64]) -> None:
        """Add the next samples given channel by channel, shape (C, n) [unit]."""
        self.n_samples += rows.shape[1]
        self._push(0, np.ascontiguousarray(rows))

    def finish(self) -> LogPsd:
        """The per-level Welch averages (levels holding at least one whole segment)."""
        L = self.L
        done = [j for j, st in enumerate(self._streams) if st.n_segments > 0]
        if not done:
            raise InsufficientDataError(
                f"the record has {self.n_samples} samples; the PSD needs at least one segment of {L}"
            )
        deepest = done[-1]
        levels = []
        for j in done:
            st = self._streams[j]
            k_hi = L // 2 if j == 0 else L // 4
            k_lo = 2 if j == deepest else L // 8
            levels.append(PsdLevel(j, self.fs / 2**j, st.n_segments, self._sums[j] * (st.scale / st.n_segments),  # type: ignore[operator]
                                   k_lo, k_hi))
        return LogPsd(self.fs, self.n_samples, L, tuple(levels))


# -----------------------------------------------------------------------------------------
# expected ordinates of the model terms
# -----------------------------------------------------------------------------------------


def integrate_flicker_structure(L: int) -> NDArray[np.float64]:
    """D(l) / B^2 for l = 0..L-1 of sample-averaged flicker (per-sample units; scale-free).

    D(l) = 2 int_{-1/2}^{1/2} (1 - cos 2 pi u l) S_d(u) du with S_d/B^2 the aliased averaged
    flicker spectrum (:func:`~inertia_cli.noise.spectra.averaged_flicker_discrete_psd`):
    midpoint rule on G = 2^22 points, the cosine sum as one DCT-II; relative error < 1e-6.
    The values do not depend on L (it only cuts the lags); ~200 MB of temporaries, 0.8 s:
    :func:`flicker_structure` reads them from :mod:`.flicker_table` where it can.
    """
    from scipy.fft import dct

    from .spectra import averaged_flicker_discrete_psd

    G = 1 << 22
    u = (np.arange(G) + 0.5) / (2.0 * G)
    g = averaged_flicker_discrete_psd(u)
    du = 0.5 / G
    c = dct(g, type=2)[:L] / 2.0  # sum_i g_i cos(pi l (2i + 1) / (2G)) = sum_i g_i cos(2 pi u_i l)
    D = 4.0 * du * (g.sum() - c)
    D[0] = 0.0
    return D


@lru_cache(maxsize=8)
def flicker_structure(L: int) -> NDArray[np.float64]:
    """:func:`integrate_flicker_structure`, from the table of :mod:`.flicker_table` for
    L <= 256 (the same bits; no 200 MB of temporaries in a bounded-memory fit)."""
    from .flicker_table import FLICKER_STRUCTURE_HEX

    if L <= len(FLICKER_STRUCTURE_HEX):
        D = np.array([float.fromhex(v) for v in FLICKER_STRUCTURE_HEX[:L]])
    else:
        D = integrate_flicker_structure(L)
    D.setflags(write=False)
    return D


@lru_cache(maxsize=8)
def _unit_ordinates(L: int) -> dict[str, NDArray[np.float64]]:
    """-sum_l A_w(l) D_term(l) cos(2 pi k l / L) / sum w^2, k = 0..L/2, per unit structure.

    Structure functions per unit coefficient, at a unit sample interval (the level scaling is
    applied by :func:`term_ordinates`): N white (D = 2), Q (D(1) = 6, D(l >= 2) = 4), K the
    sample-averaged random walk (D = l - 1/3), B from :func:`flicker_structure`.
    """
    w = hann(L)
    s2 = float(np.dot(w, w))
    A = np.correlate(w, w, mode="full")[L - 1:]  # A_w(l), l = 0..L-1
    lag = np.arange(L, dtype=np.float64)
    D = {
        "N": np.where(lag >= 1, 2.0, 0.0),
        "Q": np.where(lag == 1, 6.0, np.where(lag >= 2, 4.0, 0.0)),
        "K": np.where(lag >= 1, lag - 1.0 / 3.0, 0.0),
        "B": flicker_structure(L),
    }
    out = {}
    for name, d in D.items():
        e = -np.fft.rfft(A * d).real / s2
        e.setflags(write=False)
        out[name] = e
    return out


@lru_cache(maxsize=256)
def _level_structure(L: int, level: int, name: str) -> NDArray[np.float64]:
    """D(l) / (coefficient^2 x fs scale), l = 0..L-1, of pyramid level j >= 1.

    The level's spectrum per cycle/sample is fs_j S_0(u0 = v / 2^j) |H_j(v)|^2, S_0 the base
    two-sided PSD [unit^2/Hz] of the interval-averaged term (N: 1; Q: 4 fs sin^2(pi u0); K:
    (1 + 2 cos^2(pi u0)) / (12 fs^2 sin^2(pi u0)); B: the aliased averaged flicker / fs) and
    |H_j|^2 the product of the decimation filter's gain over the j stages. With fs = 1 here
    (:func:`term_ordinates` applies the scale): D(l) = 2 int (1 - cos 2 pi v l) S dv, midpoint
    rule on 2^13 points (32 per period of the fastest cosine; 1e-6 from 2^15), the cosine sum
    as one DCT-II.
    """
    from scipy.fft import dct

    from .spectra import averaged_flicker_discrete_psd

    G = _G_LEVEL
    v = (np.arange(G) + 0.5) / (2.0 * G)
    M = 2.0**level
    u0 = v / M
    if name == "N":
        S = np.ones(G)
    elif name == "Q":
        S = 4.0 * np.sin(np.pi * u0) ** 2
    elif name == "K":
        S = (1.0 + 2.0 * np.cos(np.pi * u0) ** 2) / (12.0 * np.sin(np.pi * u0) ** 2)
    else:
        S = averaged_flicker_discrete_psd(u0)
    # stage i filters level i-1, where v is at v / 2^(level-i+1): the product over m = 1..level
    g = S * _cascade_gain(level)
    c = dct(g, type=2)[:L] / 2.0
    D = 4.0 * (0.5 / G) * (g.sum() - c)
    D[0] = 0.0
    return D


@lru_cache(maxsize=256)
def _level_ordinates(L: int, level: int, name: str) -> NDArray[np.float64]:
    if level == 0:
        return _unit_ordinates(L)[name]
    w = hann(L)
    A = np.correlate(w, w, mode="full")[L - 1:]
    e = -np.fft.rfft(A * _level_structure(L, level, name)).real / float(np.dot(w, w))
    e.setflags(write=False)
    return e


def term_ordinates(name: str, L: int, sample_rate_hz: float, level: int = 0) -> NDArray[np.float64]:
    """Expected two-sided Welch ordinate [unit^2/Hz per unit coefficient^2], k = 0..L/2.

    ``sample_rate_hz`` is the rate of the level (fs_j = fs / 2^level). Level 0: the
    interval-averaged process at fs (module docstring); level j: its filtered, decimated
    version. N: 1 (white, N^2); Q: fs x; B: 1/fs x; K: 1/fs^2 x the unit-rate ordinates, fs
    the base rate. Valid at k >= 2.
    """
    fs = float(sample_rate_hz) * 2.0**level  # the base rate
    e = _level_ordinates(L, int(level), name)
    scale = {"N": 1.0, "Q": fs, "B": 1.0 / fs, "K": 1.0 / fs**2}[name]
    return np.asarray(e * scale)


@lru_cache(maxsize=8)
def _unit_ramp(L: int) -> NDArray[np.float64]:
    w = hann(L)
    t = np.arange(L, dtype=np.float64)
    X = np.fft.rfft(w * (t - t.mean()))
    return np.asarray((X.real**2 + X.imag**2) / float(np.dot(w, w)))


def ramp_ordinates(L: int, sample_rate_hz: float) -> NDArray[np.float64]:
    """Welch ordinate of a rate ramp of slope 1 unit/s at rate fs_j [unit^2/Hz], k = 0..L/2.

    Deterministic and the same in every segment (its offset is removed with the mean):
    |sum_t w_t t dt e^{-i w t}|^2 / (fs sum w^2) = (1/fs^3) x the unit-interval value.
    """
    return np.asarray(_unit_ramp(L) / float(sample_rate_hz) ** 3)
