"""Multiscale two-sided PSD from ~1/T to Nyquist in log-spaced bins, each with its dof.

Estimator (``docs/psd-fit.md`` section 2). An octave pyramid of Welch estimates with one
segment length L at every level:

* level 0 is the recording at fs; level j+1 is level j averaged over pairs of samples
  (fs_{j+1} = fs_j / 2), so level j is the average of the rate over intervals of 2^j / fs;
* every level is cut into half-overlapping Hann segments of L samples (:class:`WelchStream`);
* level 0 contributes the ordinates in [fs/8, fs/2), level j >= 1 those in [fs_j/8, fs_j/4)
  (one octave; the octave above is the previous level's), and the deepest level that holds a
  whole segment also everything below, down to ordinate 2 (f = 2 fs_J / L, between 2/T and
  4/T). Each frequency is covered once, and every ordinate's segment spans about 8 to 16
  periods of it.
* :meth:`LogPsd.binned` averages the ordinates of each level in log-spaced bins
  (``bins_per_octave``), leaving out given frequency ranges (spectral lines) and their
  aliases, and returns each bin's mean, its equivalent chi-square dof and the correlation of
  neighbouring bins (:mod:`~inertia_cli.noise.welch_stream`).

Because level j is an exact interval average, the expected ordinate of every IEEE term is
known in closed form at every level (:func:`term_ordinates`): E[P_k] = -sum_l A_w(l) D(l)
cos(2 pi k l / L) / (fs_j sum w^2), A_w the window autocorrelation and D the structure function
of the sample-averaged process (valid at k >= 2, where the Hann window's DFT vanishes, so the
mean removal does not matter and the random walk's infinite variance does not enter). This is
the same process model as the synthesizer (``docs/noise-model.md`` section 4.1).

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
            Frequency ranges to leave out (spectral lines and humps found at the base rate),
            each with its power [unit^2] at positive frequencies (Omega0^2 / 4 for a
            sinusoid). At level j the range is widened by 2.5 ordinates (the Hann main lobe).
            Its aliases |f - m fs_j| (the pair-averaging cascade folds everything above
            fs_j / 2) are left out too wherever the power that reaches them, attenuated by the
            cascade's |H_M|^2 <= 1 / (M sin(pi f / fs))^2, exceeds 1 % of the level's PSD
            there (an image wider than the band folds over it: its power is then averaged
            over its width).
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
            M = 2**lv.level
            psd_all = lv.psd[channel]
            for f_lo, f_hi, power in exclude:
                for fa_lo, fa_hi, gain in _images(f_lo, f_hi, fsj, fs0, M):
                    kc = min(max(int(round(0.5 * (fa_lo + fa_hi) / df)), 2), L // 2 - 1)
                    bg = float(np.median(psd_all[max(2, kc - 8):kc + 9]))
                    density = power * gain / max(fa_hi - fa_lo, 1.5 * df)
                    if fa_lo == f_lo and fa_hi == f_hi or density > 0.01 * bg:
                        keep &= ~((f >= fa_lo - 2.5 * df) & (f <= fa_hi + 2.5 * df))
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


def _images(f_lo: float, f_hi: float, fsj: float, fs0: float, M: int) -> list[tuple[float, float, float]]:
    """Where a base-rate band [f_lo, f_hi] appears at a level of rate fsj = fs0 / M:
    (lo, hi, gain) per alias folded into [0, fsj/2], gain the bound on the pair-averaging
    cascade's |H_M(f/fs0)|^2 = sin^2(pi M u) / (M^2 sin^2(pi u)) over the band."""
    if M == 1:
        return [(f_lo, f_hi, 1.0)]
    u_lo = max(f_lo / fs0, 1e-12)
    gain = 1.0 if u_lo * M < 0.5 else min(1.0, 1.0 / (M**2 * math.sin(math.pi * min(u_lo, 0.5)) ** 2))
    out = []
    m_lo = int(math.floor(f_lo / fsj)) - 1
    m_hi = int(math.ceil(f_hi / fsj)) + 1
    for m in range(m_lo, m_hi + 1):
        a, b = f_lo - m * fsj, f_hi - m * fsj
        lo, hi = min(abs(a), abs(b)), max(abs(a), abs(b))
        if a < 0 < b:
            lo = 0.0
        if lo <= fsj / 2:
            out.append((lo, min(hi, fsj / 2), 1.0 if m == 0 else gain))
    return out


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
        self._carry: list[NDArray[np.float64] | None] = []
        self.n_samples = 0

    def _sink(self, j: int):  # type: ignore[no-untyped-def]
        def add(X: NDArray[np.complex128], first: int) -> None:
            s = power_sum(X)
            cur = self._sums[j]
            self._sums[j] = s if cur is None else cur + s

        return add

    def _push(self, j: int, x: NDArray[np.float64]) -> None:
        """Feed rows (C, n) to level j and its pair averages to the levels below."""
        while x.shape[1]:
            if j == len(self._streams):
                self._streams.append(WelchStream(self.L, self.fs / 2**j, self._sink(j)))
                self._sums.append(None)
                self._carry.append(None)
            self._streams[j].update_rows(x)
            c = self._carry[j]
            if c is not None and c.shape[1]:
                x = np.concatenate([c, x], axis=1)
            n2 = x.shape[1] // 2
            self._carry[j] = x[:, 2 * n2:].copy()
            x = 0.5 * (x[:, 0:2 * n2:2] + x[:, 1:2 * n2:2])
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


@lru_cache(maxsize=8)
def _flicker_structure(L: int) -> NDArray[np.float64]:
    """D(l) / B^2 for l = 0..L-1 of sample-averaged flicker (per-sample units; scale-free).

    D(l) = 2 int_{-1/2}^{1/2} (1 - cos 2 pi u l) S_d(u) du with S_d/B^2 the aliased averaged
    flicker spectrum (:func:`~inertia_cli.noise.spectra.averaged_flicker_discrete_psd`):
    midpoint rule on G = 2^22 points, the cosine sum as one DCT-II; relative error < 1e-6.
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
def _unit_ordinates(L: int) -> dict[str, NDArray[np.float64]]:
    """-sum_l A_w(l) D_term(l) cos(2 pi k l / L) / sum w^2, k = 0..L/2, per unit structure.

    Structure functions per unit coefficient, at a unit sample interval (the level scaling is
    applied by :func:`term_ordinates`): N white (D = 2), Q (D(1) = 6, D(l >= 2) = 4), K the
    sample-averaged random walk (D = l - 1/3), B from :func:`_flicker_structure`.
    """
    w = hann(L)
    s2 = float(np.dot(w, w))
    A = np.correlate(w, w, mode="full")[L - 1:]  # A_w(l), l = 0..L-1
    lag = np.arange(L, dtype=np.float64)
    D = {
        "N": np.where(lag >= 1, 2.0, 0.0),
        "Q": np.where(lag == 1, 6.0, np.where(lag >= 2, 4.0, 0.0)),
        "K": np.where(lag >= 1, lag - 1.0 / 3.0, 0.0),
        "B": _flicker_structure(L),
    }
    out = {}
    for name, d in D.items():
        e = -np.fft.rfft(A * d).real / s2
        e.setflags(write=False)
        out[name] = e
    return out


def term_ordinates(name: str, L: int, sample_rate_hz: float) -> NDArray[np.float64]:
    """Expected two-sided Welch ordinate [unit^2/Hz per unit coefficient^2], k = 0..L/2.

    For the sample-averaged process at rate fs_j (module docstring); valid at k >= 2.
    N: 1 (white, N^2); Q: fs_j x; B: 1/fs_j x; K: 1/fs_j^2 x the unit-interval ordinates.
    """
    e = _unit_ordinates(L)[name]
    fs = float(sample_rate_hz)
    # D scales with the sample interval: white per-sample variance N^2 fs, quantization Q^2 fs^2,
    # random walk K^2 / fs, flicker B^2; the ordinate carries a further 1 / fs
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
