"""Spectral line detector with a stated false-alarm rate (``docs/psd-fit.md`` section 3).

A narrow-band line (a sinusoid, or a hump: narrow-band noise) is a peak of the PSD above the
smooth background of the power-law noise. The detector is a robust periodogram maximum test:

1. **Spectrum.** Welch average of half-overlapping Hann segments of L samples (L near 100 s
   of data, :func:`line_segment_samples`), accumulated chunk by chunk; the segments are also
   summed in up to 32 consecutive *blocks* (to follow a line that wanders).
2. **Background.** Running median of the ordinates over a window of +-max(16, 0.2 k)
   ordinates around ordinate k (symmetric in k, so a power-law slope does not bias it),
   divided by the median of chi^2_nu / nu (the median of a mean-nu background), nu the dof
   of one ordinate (:func:`~inertia_cli.noise.welch_stream.average_dof`, about 1.9 x the
   number of segments).
3. **Test.** z_k = P_k / background_k is chi^2_nu / nu under "no line". Its p-value uses
   nu_eff = nu / (1 + pi / (2 m)), m = (window ordinates) / 1.94, the extra variance of the
   estimated median. A line is declared where p_k < alpha / M, M the number of ordinates
   tested (Bonferroni): the probability of any false line in a channel is at most about
   ``alpha`` (default 1 %; neighbouring ordinates are correlated, which makes this
   conservative). Ordinates from k = 32 (f = 32 fs / L) to L/2 - 2 are tested.
4. **Extent, amplitude, frequency.** From every detected ordinate the region grows while z
   exceeds 1 + 2 sd, plus two ordinates either side (the Hann main lobe). Its excess power
   E = sum (P_k - background_k) df is a quarter of Omega0^2 (two-sided PSD: a sinusoid
   Omega0 sin(2 pi f0 t) puts Omega0^2/4 at +f0 and at -f0), so Omega0 = 2 sqrt(E); rms is
   Omega0 / sqrt(2). The frequency is the excess-weighted centroid.
5. **Line or hump.** ``kind = "line"`` if at least 80 % of the excess lies in five adjacent
   ordinates (a sinusoid stable over the whole record puts > 95 % there), or if it does so in
   the median block (a coherent line that wanders between blocks; ``frequency_spread_hz``
   is then the spread of the block centroids). Otherwise ``"hump"``: narrow-band noise whose
   amplitude is the equivalent sinusoid's.

The measured false-alarm rates are in ``docs/psd-fit.md`` (white, flicker, random walk and
MEMS-quantized noise) and checked by ``tests/noise/test_lines.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import InputDataError, InsufficientDataError
from .welch_stream import WelchStream, average_dof, power_sum

__all__ = ["SpectralLine", "LineDetector", "detect_lines", "line_segment_samples", "LINE_ALPHA"]

#: Default family-wise false-alarm probability per channel.
LINE_ALPHA = 0.01
#: Lowest ordinate tested (the background window needs 16 ordinates either side).
_K_MIN = 32
#: Blocks kept for the wander check (pairs are merged beyond this).
_MAX_BLOCKS = 32

LineKind = Literal["line", "hump"]


@dataclass(frozen=True)
class SpectralLine:
    """A narrow-band line in a rate channel.

    Attributes
    ----------
    frequency_hz : float [Hz]
        Excess-weighted centre frequency.
    amplitude : float [rad/s or m/s^2]
        Peak amplitude Omega0 of the equivalent sinusoid Omega0 sin(2 pi f t) (rms = Omega0/sqrt 2).
    kind : {"line", "hump"}
        Coherent line, or narrow-band noise (module docstring, step 5).
    p_value : float
        Family-wise p-value: the probability that noise alone gives a peak this high anywhere
        in the band tested (Bonferroni).
    snr : float
        Peak PSD over the background.
    f_lo_hz, f_hi_hz : float [Hz]
        Extent of the excess (main lobe included).
    amplitude_ci68 : (lo, hi) [same unit as amplitude]
        68 % interval from the background noise in the region.
    frequency_spread_hz : float [Hz]
        Standard deviation of the block centroids (0 when not measured).
    """

    frequency_hz: float
    amplitude: float
    kind: LineKind = "line"
    p_value: float = 0.0
    snr: float = math.inf
    f_lo_hz: float = math.nan
    f_hi_hz: float = math.nan
    amplitude_ci68: tuple[float, float] | None = None
    frequency_spread_hz: float = 0.0

    def __post_init__(self) -> None:
        for name in ("frequency_hz", "amplitude"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v) or v < 0:
                raise InputDataError(f"spectral line {name}: expected a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.kind not in ("line", "hump"):
            raise InputDataError(f"spectral line kind: {self.kind!r} is not 'line' or 'hump'")
        lo = self.frequency_hz if not math.isfinite(self.f_lo_hz) else float(self.f_lo_hz)
        hi = self.frequency_hz if not math.isfinite(self.f_hi_hz) else float(self.f_hi_hz)
        object.__setattr__(self, "f_lo_hz", lo)
        object.__setattr__(self, "f_hi_hz", hi)
        object.__setattr__(self, "p_value", float(self.p_value))
        object.__setattr__(self, "snr", float(self.snr))
        object.__setattr__(self, "frequency_spread_hz", float(self.frequency_spread_hz))
        if self.amplitude_ci68 is not None:
            a, b = self.amplitude_ci68
            object.__setattr__(self, "amplitude_ci68", (float(a), float(b)))

    @property
    def rms(self) -> float:
        """Root-mean-square of the line [unit]: amplitude / sqrt(2)."""
        return self.amplitude / math.sqrt(2.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON object (SI): the fields above plus ``rms``."""
        return {
            "frequency_hz": self.frequency_hz,
            "amplitude": self.amplitude,
            "rms": self.rms,
            "kind": self.kind,
            "p_value": self.p_value,
            "snr": self.snr if math.isfinite(self.snr) else None,
            "f_lo_hz": self.f_lo_hz,
            "f_hi_hz": self.f_hi_hz,
            "amplitude_ci68": list(self.amplitude_ci68) if self.amplitude_ci68 is not None else None,
            "frequency_spread_hz": self.frequency_spread_hz,
        }

    @classmethod
    def from_dict(cls, d: Any, *, where: str = "line") -> SpectralLine:
        """Parse :meth:`to_dict` output (``frequency_hz`` and ``amplitude`` required)."""
        allowed = ("frequency_hz", "amplitude", "rms", "kind", "p_value", "snr", "f_lo_hz", "f_hi_hz",
                   "amplitude_ci68", "frequency_spread_hz")
        if not isinstance(d, dict):
            raise InputDataError(f"{where}: expected an object, got {type(d).__name__}")
        bad = sorted(set(d) - set(allowed))
        if bad:
            raise InputDataError(f"{where}: unknown key {bad[0]!r}; allowed keys are {', '.join(allowed)}")
        for key in ("frequency_hz", "amplitude"):
            if key not in d:
                raise InputDataError(f"{where}: missing key {key!r}")
        ci = d.get("amplitude_ci68")
        if ci is not None and (not isinstance(ci, list) or len(ci) != 2):
            raise InputDataError(f"{where}.amplitude_ci68: expected [lo, hi] or null, got {ci!r}")
        snr = d.get("snr")
        try:
            return cls(
                d["frequency_hz"], d["amplitude"], d.get("kind", "line"), float(d.get("p_value", 0.0)),
                math.inf if snr is None else float(snr), float(d.get("f_lo_hz", math.nan)),
                float(d.get("f_hi_hz", math.nan)), tuple(ci) if ci is not None else None,  # type: ignore[arg-type]
                float(d.get("frequency_spread_hz", 0.0)),
            )
        except (TypeError, ValueError) as exc:
            raise InputDataError(f"{where}: {exc}") from None


def line_segment_samples(n_samples: int, sample_rate_hz: float) -> int:
    """Segment length of the detector: the power of two nearest 100 s of data, in [256, 2^16],
    and at most n/16 (at least 31 segments); 64 at the least."""
    target = 2 ** round(math.log2(max(100.0 * sample_rate_hz, 1.0)))
    L = int(min(max(target, 256), 1 << 16))
    while L > 64 and L > n_samples / 16:
        L //= 2
    if L > n_samples / 4:
        raise InsufficientDataError(
            f"the record has {n_samples} samples; the line detector needs at least {4 * L}"
        )
    return L


class LineDetector:
    """Accumulate the detector's spectrum over a stream (``update``), then :meth:`finish`.

    Parameters
    ----------
    sample_rate_hz : float [Hz]
    segment_samples : int
        L (see :func:`line_segment_samples`).
    alpha : float
        Family-wise false-alarm probability per channel.
    """

    def __init__(self, sample_rate_hz: float, segment_samples: int, *, alpha: float = LINE_ALPHA) -> None:
        if not 0.0 < alpha < 1.0:
            raise ValueError(f"alpha={alpha!r}: expected 0 < alpha < 1")
        self.fs = float(sample_rate_hz)
        self.L = int(segment_samples)
        self.alpha = float(alpha)
        self._blocks: list[NDArray[np.float64]] = []
        self._counts: list[int] = []
        self._per_block = 4
        self._stream = WelchStream(self.L, self.fs, self._add)

    def _add(self, X: NDArray[np.complex128], first: int) -> None:
        s = 0
        while s < X.shape[1]:
            if not self._counts or self._counts[-1] >= self._per_block:
                if len(self._counts) == _MAX_BLOCKS:
                    self._blocks = [self._blocks[i] + self._blocks[i + 1] for i in range(0, _MAX_BLOCKS, 2)]
                    self._counts = [self._counts[i] + self._counts[i + 1] for i in range(0, _MAX_BLOCKS, 2)]
                    self._per_block *= 2
                if not self._counts or self._counts[-1] >= self._per_block:
                    self._blocks.append(np.zeros((X.shape[0], X.shape[2])))
                    self._counts.append(0)
            take = min(X.shape[1] - s, self._per_block - self._counts[-1])
            self._blocks[-1] += power_sum(X[:, s:s + take]) * self._stream.scale
            self._counts[-1] += take
            s += take

    def update(self, chunk: NDArray[np.float64]) -> None:
        """Add the next samples, shape (n,) or (n, C) [unit]."""
        self._stream.update(chunk)

    def update_rows(self, rows: NDArray[np.float64]) -> None:
        """Add the next samples given channel by channel, shape (C, n) [unit]."""
        self._stream.update_rows(np.ascontiguousarray(rows))

    def finish(self) -> list[list[SpectralLine]]:
        """The lines of every channel (a list per column of the chunks), strongest first."""
        if not self._counts:
            raise InsufficientDataError(f"the line detector needs at least one segment of {self.L} samples")
        total = np.sum(self._blocks, axis=0) / sum(self._counts)  # (C, L/2+1)
        return [self._channel(c, total[c]) for c in range(total.shape[0])]

    # --------------------------------------------------------------------------------------
    def _channel(self, c: int, P: NDArray[np.float64]) -> list[SpectralLine]:
        from .chi2 import chi2_logsf, chi2_median  # scipy.stats' values, without importing it

        L, fs = self.L, self.fs
        S = sum(self._counts)
        nu = average_dof(L, S, np.array([L // 4]))
        k_hi = L // 2 - 2
        ks = np.arange(_K_MIN, k_hi + 1)
        if ks.size < 8:
            return []
        M = ks.size
        sd = 0.0
        mask = np.zeros(P.size, dtype=bool)  # ordinates of found lines, left out of the background
        regions: list[list[int]] = []
        for _ in range(4):
            # background from the ordinates outside the lines found so far: a hump's skirts
            # otherwise lift the running median and hide part of the hump
            bg, m_window = _running_median(P, ks, mask)
            bg = bg / (chi2_median(nu) / nu)
            z = P[ks] / bg
            nu_eff = nu / (1.0 + math.pi / (2.0 * m_window / 1.94))
            logp = chi2_logsf(nu_eff * z, nu_eff)
            hits = np.flatnonzero(logp < math.log(self.alpha / M))
            if hits.size == 0:
                break
            sd = math.sqrt(2.0 / nu_eff)
            regions = _grow(hits, z, 1.0 + 2.0 * sd)
            new_mask = np.zeros(P.size, dtype=bool)
            for a, b in regions:
                new_mask[ks[a]:ks[b] + 1] = True
            if np.array_equal(new_mask, mask):
                break
            mask = new_mask
        if not regions:
            return []
        df = fs / L
        out = []
        for a, b in regions:
            idx = np.arange(a, b + 1)
            ex = P[ks[idx]] - bg[idx]
            pos = np.maximum(ex, 0.0)
            power = float(ex.sum() * df)
            if power <= 0:
                continue
            f = ks[idx] * df
            f0 = float(np.sum(f * pos) / np.sum(pos))
            conc = _concentration(pos)
            kind: LineKind = "line" if conc >= 0.8 else "hump"
            spread = 0.0
            if kind == "hump" and len(self._counts) >= 3:
                cs, cents = [], []
                for blk, cnt in zip(self._blocks, self._counts):
                    exb = np.maximum(blk[c][ks[idx]] / cnt - bg[idx], 0.0)
                    if exb.sum() > 0:
                        cs.append(_concentration(exb))
                        cents.append(float(np.sum(f * exb) / exb.sum()))
                if cs and np.median(cs) >= 0.6:
                    kind = "line"
                    spread = float(np.std(cents))
            # noise of the excess sum: ordinate variance bg^2 (2/nu) x the Hann correlation (1.94)
            sd_power = df * math.sqrt(1.94 * float(np.sum(P[ks[idx]] ** 2)) * 2.0 / nu)
            amp = 2.0 * math.sqrt(power)
            lo = 2.0 * math.sqrt(max(power - sd_power, 0.0))
            hi = 2.0 * math.sqrt(power + sd_power)
            pmin = float(np.min(logp[idx]))
            out.append(SpectralLine(
                frequency_hz=f0, amplitude=amp, kind=kind, p_value=min(1.0, M * math.exp(pmin)),
                snr=float(np.max(z[idx])), f_lo_hz=float(f[0]), f_hi_hz=float(f[-1]),
                amplitude_ci68=(lo, hi), frequency_spread_hz=spread,
            ))
        out.sort(key=lambda ln: -ln.amplitude)
        return out


def _grow(hits: NDArray[np.int64], z: NDArray[np.float64], level: float) -> list[list[int]]:
    """Index ranges around ``hits`` where z > level, widened by 2 (the Hann main lobe), merged."""
    regions: list[list[int]] = []
    for h in hits:
        a = h
        while a > 0 and z[a - 1] > level:
            a -= 1
        b = h
        while b < z.size - 1 and z[b + 1] > level:
            b += 1
        a, b = max(a - 2, 0), min(b + 2, z.size - 1)
        if regions and a <= regions[-1][1] + 1:
            regions[-1][1] = max(regions[-1][1], b)
        else:
            regions.append([a, b])
    return regions


def _concentration(excess: NDArray[np.float64]) -> float:
    """Largest share of ``excess`` in five adjacent ordinates."""
    tot = float(excess.sum())
    if tot <= 0:
        return 0.0
    if excess.size <= 5:
        return 1.0
    win = np.convolve(excess, np.ones(5), mode="valid")
    return float(win.max() / tot)


def _running_median(P: NDArray[np.float64], ks: NDArray[np.int64],
                    mask: NDArray[np.bool_] | None = None) -> tuple[NDArray[np.float64], float]:
    """Median of P over k +- max(16, 0.2 k) at the ordinates ``ks`` (clipped to the band),
    leaving out the ordinates where ``mask`` is True (all of them if fewer than 8 remain).

    Evaluated exactly up to k = 200 and at centres 1 % apart above, log-interpolated.
    Returns the medians and the smallest window size.
    """
    lo_b, hi_b = 1, P.size - 2
    n_geo = max(2, int(math.log(max(ks[-1], 201) / 200) / math.log(1.01)) + 2)
    centres = np.unique(np.concatenate([ks[ks <= 200],
                                        np.rint(np.geomspace(max(200, ks[0]), ks[-1], num=n_geo)).astype(np.int64)]))
    centres = centres[(centres >= ks[0]) & (centres <= ks[-1])]
    med = np.empty(centres.size)
    m_min = math.inf
    for i, k in enumerate(centres):
        h = max(16, int(0.2 * k))
        a, b = max(lo_b, k - h), min(hi_b, k + h)
        win = P[a:b + 1]
        if mask is not None:
            keep = win[~mask[a:b + 1]]
            if keep.size >= 8:
                win = keep
        med[i] = np.median(win)
        m_min = min(m_min, win.size)
    bg = np.exp(np.interp(ks, centres, np.log(med)))
    return bg, float(m_min)


def detect_lines(
    rate: NDArray[np.float64],
    sample_rate_hz: float,
    *,
    alpha: float = LINE_ALPHA,
    segment_samples: int | None = None,
) -> list[SpectralLine]:
    """Spectral lines of one rate series (module docstring); strongest first.

    Parameters
    ----------
    rate : (n,) float64 [unit]
    sample_rate_hz : float [Hz]
    alpha : float
        Family-wise false-alarm probability.
    segment_samples : int, optional
        Default :func:`line_segment_samples`.
    """
    y = np.asarray(rate, dtype=np.float64)
    if y.ndim != 1:
        raise InputDataError(f"rate: expected a 1-D array, got shape {y.shape}")
    L = line_segment_samples(y.size, sample_rate_hz) if segment_samples is None else int(segment_samples)
    det = LineDetector(sample_rate_hz, L, alpha=alpha)
    det.update(y)
    return det.finish()[0]
