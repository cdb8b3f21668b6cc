"""Streaming validation of recordings: every check runs chunk by chunk in O(chunk) memory.

The readers feed each parsed chunk (time in s, channels in SI) to a :class:`StreamChecker`;
:meth:`StreamChecker.finish` runs the whole-record checks and returns the statistics used by
the summary. The rules and their thresholds are documented in ``docs/data-format.md``
("Validation"); the constants below are the single source of those numbers.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..constants import G0_M_S2, OMEGA_IE_RAD_S
from ..errors import InertiaWarning, InputDataError, InsufficientDataError, UnitError
from ..model import ACCEL_CHANNELS, GYRO_CHANNELS, Gap, channel_kind
from ..units import ACCEL_INPUT_UNITS, DEG_RTH_TO_RAD_RTS, DEG_TO_RAD, GYRO_INPUT_UNITS
from .columns import UnitSpec

__all__ = [
    "MIN_SAMPLES",
    "GAP_FACTOR",
    "ChannelStats",
    "CheckResult",
    "StreamChecker",
    "gyro_unit_problem",
]

#: Fewest samples a recording may have: below this no analysis of the tool is meaningful
#: (an Allan deviation needs several clusters at its shortest tau, a fit several taus).
MIN_SAMPLES: int = 100
#: An interval longer than GAP_FACTOR nominal sample intervals is a gap.
GAP_FACTOR: float = 1.5
#: Clipping: at least this many samples at the extreme value...
CLIP_MIN_COUNT: int = 10
#: ...and at least this fraction of all samples...
CLIP_MIN_FRACTION: float = 1e-4
#: ...and more than CLIP_RATIO times as many samples at the extreme as at the next value
#: inside it (a quantized but unclipped signal has its rarest levels at the extremes).
CLIP_RATIO: float = 2.0
#: Full accelerometer triad at rest: the mean vector's magnitude must be within this relative
#: tolerance of 1 g (local gravity 9.78-9.83 m/s^2 plus bias and scale-factor errors).
ACCEL_G_RTOL: float = 0.10
#: One or two accelerometer axes see only a projection of gravity: the magnitude of their mean
#: vector may be anything from 0 to 1 g, so only this upper bound [g] is checked.
PARTIAL_ACCEL_MAX_G: float = 1.0 + ACCEL_G_RTOL
#: Plausible RMS level of the gyro rate vector at rest [rad/s] (Earth rate 7.3e-5 rad/s,
#: navigation-grade noise from ~1e-7 rad/s, MEMS biases up to ~1 rad/s).
GYRO_LEVEL_RANGE_RAD_S: tuple[float, float] = (1e-8, 1.0)
#: No gyro axis at rest reads more than this mean [rad/s] (5 deg/s): Earth rate is 0.004 deg/s,
#: uncalibrated MEMS biases reach about 1 deg/s. deg/s data read as rad/s read 57 times higher.
GYRO_MEAN_MAX_RAD_S: float = 5.0 * DEG_TO_RAD
#: White rate noise std / sqrt(fs) above this [rad/s/sqrt(Hz)] (60 deg/sqrt(h), 1 deg/s/sqrt(Hz);
#: the noisiest MEMS gyros are near 3 deg/sqrt(h)) is not a real gyro grade.
GYRO_DENSITY_MAX_RAD_S_RTHZ: float = 60.0 * DEG_RTH_TO_RAD_RTS
# Sums of squares use einsum, not np.dot: BLAS dot spawns threads, which on a loaded machine
# costs ten times the arithmetic.
#: The number of offending rows quoted in an error message.
_N_QUOTED = 5


@dataclass
class ChannelStats:
    """Running statistics of one channel (SI), mergeable chunk by chunk."""

    n: int = 0
    shift: float = 0.0
    s1: float = 0.0
    s2: float = 0.0
    top: list[tuple[float, int]] = field(default_factory=list)  # two largest distinct values, counts
    bottom: list[tuple[float, int]] = field(default_factory=list)  # two smallest
    nonfinite: int = 0
    bad_rows: list[int] = field(default_factory=list)

    def update(self, a: NDArray[np.float64], row0: int, *, extremes: bool = True) -> None:
        if a.size == 0:
            return
        shift = float(a[0]) if self.n == 0 else self.shift
        d = a - shift
        s1 = float(d.sum())
        s2 = float(np.einsum("i,i->", d, d))
        if not (math.isfinite(s1) and math.isfinite(s2)):  # NaN/Inf somewhere (or overflow)
            finite = np.isfinite(a)
            bad = np.flatnonzero(~finite)
            self.nonfinite += int(bad.size)
            room = _N_QUOTED - len(self.bad_rows)
            if room > 0:
                self.bad_rows.extend(int(row0 + i) for i in bad[:room])
            a = a[finite]
            if a.size == 0:
                return
            shift = float(a[0]) if self.n == 0 else self.shift
            d = a - shift
            s1, s2 = float(d.sum()), float(np.einsum("i,i->", d, d))
        self.shift = shift
        self.n += int(a.size)
        self.s1 += s1
        self.s2 += s2
        if extremes:
            self.top = _update_extremes(self.top, a, largest=True)
            self.bottom = _update_extremes(self.bottom, a, largest=False)

    @property
    def mean(self) -> float:
        return self.shift + self.s1 / self.n if self.n else math.nan

    @property
    def std(self) -> float:
        """Sample standard deviation (ddof=1)."""
        if self.n < 2:
            return math.nan
        var = (self.s2 - self.s1 * self.s1 / self.n) / (self.n - 1)
        return math.sqrt(max(var, 0.0))

    @property
    def min(self) -> float:
        return self.bottom[0][0] if self.bottom else math.nan

    @property
    def max(self) -> float:
        return self.top[0][0] if self.top else math.nan


def _update_extremes(cur: list[tuple[float, int]], a: NDArray[np.float64], *,
                     largest: bool) -> list[tuple[float, int]]:
    """``cur`` (the two largest (smallest) distinct values so far, with their counts) merged
    with the finite values ``a`` of a chunk. A chunk whose extreme does not reach ``cur``'s
    second value changes nothing: after the first chunks that is most of them, which then cost
    one pass instead of seven."""
    v1 = a.max() if largest else a.min()
    if len(cur) == 2 and (v1 < cur[1][0] if largest else v1 > cur[1][0]):
        return cur
    return _merge_extremes(cur, _extremes(a, largest=largest, v1=v1), largest=largest)


def _extremes(a: NDArray[np.float64], *, largest: bool, v1: Any = None) -> list[tuple[float, int]]:
    """The two largest (smallest) distinct values of ``a`` and how often each occurs (``v1``:
    its largest (smallest) value, when known)."""
    if v1 is None:
        v1 = a.max() if largest else a.min()
    at1 = a == v1
    c1 = int(np.count_nonzero(at1))
    out = [(float(v1), c1)]
    if c1 < a.size:
        np.logical_not(at1, out=at1)
        if largest:
            v2 = np.max(a, where=at1, initial=-np.inf)
        else:
            v2 = np.min(a, where=at1, initial=np.inf)
        out.append((float(v2), int(np.count_nonzero(a == v2))))
    return out


def _merge_extremes(
    a: list[tuple[float, int]], b: list[tuple[float, int]], *, largest: bool
) -> list[tuple[float, int]]:
    counts: dict[float, int] = {}
    for v, c in a + b:
        counts[v] = counts.get(v, 0) + c
    keys = sorted(counts, reverse=largest)[:2]
    return [(k, counts[k]) for k in keys]


@dataclass(frozen=True)
class CheckResult:
    """What the checks measured, for the summary."""

    n_samples: int
    sample_rate_hz: float
    t0_s: float
    t_last_s: float
    gaps: tuple[Gap, ...]
    jitter_rms_s: float
    jitter_max_s: float
    channels: Mapping[str, ChannelStats]


class StreamChecker:
    """Check a recording chunk by chunk; raise our errors with file, row, value, expectation.

    Parameters
    ----------
    source : str
        File name used in messages.
    units : mapping channel -> UnitSpec
        The declared input unit of each channel (for the unit-plausibility hints).
    sample_rate_hz : float [Hz]
        Nominal sample rate.
    row_name : callable
        Turns a 0-based sample index into a location for messages (``"line 12"``).
    allow_gaps : bool
        Keep gaps (returned in :attr:`CheckResult.gaps`) instead of refusing the file.
    time_measured : bool
        False when the time axis was generated from the sample rate (no jitter statistics).
    at_rest : bool
        False for noise-only data (``inertia synth --noise-only`` marks its files with the
        attribute ``noise_only = 1``): the accelerometer magnitude is then not expected near 1 g.
    """

    def __init__(
        self,
        source: str,
        units: Mapping[str, UnitSpec],
        sample_rate_hz: float,
        *,
        row_name: Callable[[int], str],
        allow_gaps: bool = False,
        time_measured: bool = True,
        at_rest: bool = True,
    ) -> None:
        self.source = source
        self.at_rest = at_rest
        self.units = dict(units)
        self.fs = float(sample_rate_hz)
        self.dt_nominal = 1.0 / self.fs
        self.row_name = row_name
        self.allow_gaps = allow_gaps
        self.time_measured = time_measured
        self.stats = {name: ChannelStats() for name in units}
        self.time_stats = ChannelStats()
        self.n = 0
        self.t0 = math.nan
        self.t_last = math.nan
        self.gaps: list[Gap] = []
        self._jit_n = 0
        self._jit_s2 = 0.0
        self._jit_max = 0.0

    def update(self, time_s: NDArray[np.float64], channels: Mapping[str, NDArray[np.float64]]) -> None:
        """Check one chunk (``time_s`` (k,) [s], channels (k,) SI) following the previous ones."""
        row0 = self.n
        k = int(time_s.size)
        if k == 0:
            return
        self.time_stats.update(time_s, row0, extremes=False)
        for name, a in channels.items():
            self.stats[name].update(a, row0)
        # dt[i] = prev[i + 1] - prev[i], where prev is the chunk after the previous chunk's last
        # time (built only for messages: the common path makes no concatenated copy)
        if self.n == 0:
            self.t0 = float(time_s[0])
            dt = np.diff(time_s)
            first = 1
        else:
            dt = np.empty(k)
            dt[0] = time_s[0] - self.t_last
            np.subtract(time_s[1:], time_s[:-1], out=dt[1:])
            first = 0
        t_before = self.t_last

        def prev() -> NDArray[np.float64]:
            return time_s if first else np.concatenate(([t_before], time_s))

        self.n += k
        self.t_last = float(time_s[-1])
        if dt.size == 0:
            return
        # fmin / fmax skip NaN as the comparisons below do: any(dt <= 0) <=> fmin(dt) <= 0
        if float(np.fmin.reduce(dt)) <= 0:
            bad = dt <= 0
            i = int(np.argmax(bad))
            j = row0 + i + first  # index of the offending sample
            pv = prev()
            t_prev, t_here = float(pv[i]), float(pv[i + 1])
            what = "a duplicate timestamp" if t_here == t_prev else "a timestamp earlier than the previous one"
            raise InputDataError(
                f"{self.source}: {self.row_name(j)}: time_s={t_here!r} is {what} "
                f"(previous sample at {t_prev!r}); expected strictly increasing time"
            )
        gap_dt = GAP_FACTOR * self.dt_nominal
        if float(np.fmax.reduce(dt)) > gap_dt:
            gap = dt > gap_dt
            pv = prev()
            for i in np.flatnonzero(gap):
                self.gaps.append(Gap(int(row0 + i + first), float(pv[i]), float(dt[i])))
            dt = dt[~gap]
        if not self.time_measured:
            return
        dev = dt - self.dt_nominal
        s2 = float(np.einsum("i,i->", dev, dev))
        if not math.isfinite(s2):  # NaN or Inf among the intervals (or an overflow): drop them
            dev = dt[np.isfinite(dt)] - self.dt_nominal
            s2 = float(np.einsum("i,i->", dev, dev))
        if dev.size:
            self._jit_n += int(dev.size)
            self._jit_s2 += s2
            self._jit_max = max(self._jit_max, float(dev.max()), -float(dev.min()))  # = max |dev|

    # --- whole-record checks ------------------------------------------------------------
    def finish(self) -> CheckResult:
        """Run the whole-record checks in order and return the statistics."""
        self._check_finite()
        if self.n < MIN_SAMPLES:
            raise InsufficientDataError(
                f"{self.source}: {self.n} samples; at least {MIN_SAMPLES} are needed for any analysis"
            )
        self._check_gaps()
        for name, st in self.stats.items():
            self._check_stuck(name, st)
            self._check_clipped(name, st)
        if self.at_rest:
            self._check_accel_units()
        self._check_gyro_units()
        jit_rms = math.sqrt(self._jit_s2 / self._jit_n) if self._jit_n else 0.0
        return CheckResult(
            n_samples=self.n,
            sample_rate_hz=self.fs,
            t0_s=self.t0,
            t_last_s=self.t_last,
            gaps=tuple(self.gaps),
            jitter_rms_s=jit_rms,
            jitter_max_s=self._jit_max,
            channels=dict(self.stats),
        )

    def _check_finite(self) -> None:
        for name, st in [("time_s", self.time_stats), *self.stats.items()]:
            if st.nonfinite:
                rows = ", ".join(self.row_name(r) for r in st.bad_rows)
                raise InputDataError(
                    f"{self.source}: {name} has {st.nonfinite} NaN, Inf or empty value(s) "
                    f"(first at {rows}); expected finite numbers"
                )

    def _check_gaps(self) -> None:
        if not self.gaps or self.allow_gaps:
            return
        g = self.gaps[0]
        total = sum(x.duration_s for x in self.gaps)
        raise InputDataError(
            f"{self.source}: {len(self.gaps)} gap(s) in the time axis longer than {GAP_FACTOR} sample "
            f"intervals ({GAP_FACTOR * self.dt_nominal:.6g} s at {self.fs:.6g} Hz); first at "
            f"{self.row_name(g.index)}: {g.duration_s:.6g} s after t={g.start_s!r} s (total {total:.6g} s); "
            "use --allow-gaps to keep them marked"
        )

    def _check_stuck(self, name: str, st: ChannelStats) -> None:
        if st.min == st.max:
            raise InputDataError(
                f"{self.source}: channel {name} is constant at {st.min!r} {_si(name)} for all {st.n} "
                "samples (stuck sensor or empty column); expected a live sensor signal"
            )

    def _check_clipped(self, name: str, st: ChannelStats) -> None:
        if len(st.top) > 1 and st.top[1][0] == st.bottom[0][0]:
            return  # two levels only: a signal below one quantization step, not a clipped one
        need = max(CLIP_MIN_COUNT, CLIP_MIN_FRACTION * st.n)
        for side, ext in (("maximum", st.top), ("minimum", st.bottom)):
            count = ext[0][1]
            inner = ext[1][1] if len(ext) > 1 else 0
            if count >= need and count > CLIP_RATIO * inner:
                raise InputDataError(
                    f"{self.source}: channel {name} looks clipped: {count} samples "
                    f"({100 * count / st.n:.3g} %) sit at its {side} {ext[0][0]!r} {_si(name)} (only {inner} at "
                    f"the next value {ext[1][0] if len(ext) > 1 else float('nan')!r}); expected an "
                    "unsaturated sensor signal"
                )

    def _declared(self, names: Sequence[str]) -> UnitSpec | None:
        specs = {self.units[n] for n in names}
        return specs.pop() if len(specs) == 1 else None

    def _check_accel_units(self) -> None:
        names = [n for n in ACCEL_CHANNELS if n in self.stats]
        if not names:
            return
        mag = math.sqrt(sum(self.stats[n].mean ** 2 for n in names))  # [m/s^2]
        ratio = mag / G0_M_S2
        full = len(names) == 3
        ok = abs(ratio - 1.0) <= ACCEL_G_RTOL if full else ratio <= PARTIAL_ACCEL_MAX_G
        if ok:
            return
        spec = self._declared(names)
        hint = ""
        if spec is not None:
            raw = mag / spec.factor / (self.fs if spec.is_increment else 1.0)
            for cand, (f, inc) in ACCEL_INPUT_UNITS.items():
                if cand == spec.name:
                    continue
                g_cand = raw * f * (self.fs if inc else 1.0) / G0_M_S2
                if abs(g_cand - 1.0) <= ACCEL_G_RTOL:
                    hint = f"; it looks like {_unit_words(cand, inc)} (--accel-unit {cand})"
                    break
        declared = spec.name if spec else "the declared units"
        expect = (
            f"expected about 1 g = {G0_M_S2} m/s^2 for a triad at rest"
            if full
            else f"expected at most {PARTIAL_ACCEL_MAX_G} g for {len(names)} axis/axes at rest"
        )
        raise UnitError(
            f"{self.source}: mean accelerometer magnitude ({', '.join(names)}) is {mag:.6g} m/s^2 "
            f"= {ratio:.4g} g when read as {declared}; {expect}{hint}"
        )

    def _check_gyro_units(self) -> None:
        names = [n for n in GYRO_CHANNELS if n in self.stats]
        if not names:
            return
        problem = gyro_unit_problem(
            {n: self.stats[n].mean for n in names}, {n: self.stats[n].std for n in names},
            self.fs, self._declared(names),
        )
        if problem is not None:
            warnings.warn(f"{self.source}: {problem}", InertiaWarning, stacklevel=3)


def _gyro_rule_broken(means: Sequence[float], stds: Sequence[float], fs: float) -> str | None:
    """Which plausibility rule of a gyro at rest the values [rad/s] break: level, mean, noise or None."""
    level = math.sqrt(sum(m * m + s * s for m, s in zip(means, stds)))
    lo, hi = GYRO_LEVEL_RANGE_RAD_S
    if not lo <= level <= hi:
        return "level"
    if max(abs(m) for m in means) > GYRO_MEAN_MAX_RAD_S:
        return "mean"
    if max(stds) / math.sqrt(fs) > GYRO_DENSITY_MAX_RAD_S_RTHZ:
        return "noise"
    return None


def _gyro_unit_hint(means: Sequence[float], stds: Sequence[float], fs: float, spec: UnitSpec) -> str:
    """Name the unit that makes the gyro values plausible (empty if none does).

    Rate units are preferred to increments (or increments, when increments were declared);
    among the plausible ones, the unit whose mean vector matches Earth rate (within a factor of
    2), else the one closest in scale to the declared unit (deg/s vs rad/s is the usual slip).
    """
    declared = spec.factor * (fs if spec.is_increment else 1.0)
    cands: list[tuple[float, str, bool, float]] = []
    for cand, (f, inc) in GYRO_INPUT_UNITS.items():
        c = f * (fs if inc else 1.0) / declared
        if cand == spec.name or _gyro_rule_broken([c * m for m in means], [c * s for s in stds], fs):
            continue
        earth = abs(math.log(max(c * math.sqrt(sum(m * m for m in means)), 1e-300) / OMEGA_IE_RAD_S))
        key = (0.0 if inc == spec.is_increment else 1.0) * 100 + (0.0 if earth <= math.log(2.0) else 10.0)
        cands.append((key + abs(math.log10(c)), cand, inc, c))
    if not cands:
        return ""
    _, cand, inc, _ = min(cands)
    return f"; the values look like {_unit_words(cand, inc)}, not {_unit_words(spec.name, spec.is_increment)} (--gyro-unit {cand})"


def gyro_unit_problem(
    means_rad_s: Mapping[str, float], stds_rad_s: Mapping[str, float], sample_rate_hz: float,
    spec: UnitSpec | None,
) -> str | None:
    """What is implausible about gyro channels read at rest, with the likely unit; None if nothing.

    Three rules (thresholds in ``docs/data-format.md``, "Validation"): the RMS level
    sqrt(sum(mean^2 + std^2)) within :data:`GYRO_LEVEL_RANGE_RAD_S`; no axis mean beyond
    :data:`GYRO_MEAN_MAX_RAD_S` (bias plus Earth rate); white noise ``std / sqrt(fs)`` at most
    :data:`GYRO_DENSITY_MAX_RAD_S_RTHZ` (an absurd grade beyond it). ``spec`` is the declared
    unit of all channels (None when they differ: no hint then). Used by the reader's checks and
    by the recording health screen (:mod:`inertia_cli.health`).
    """
    names = list(means_rad_s)
    means = [float(means_rad_s[n]) for n in names]
    stds = [float(stds_rad_s[n]) for n in names]
    rule = _gyro_rule_broken(means, stds, float(sample_rate_hz))
    if rule is None:
        return None
    hint = _gyro_unit_hint(means, stds, float(sample_rate_hz), spec) if spec is not None else ""
    declared = spec.name if spec else "the declared units"
    if rule == "level":
        level = math.sqrt(sum(m * m + s * s for m, s in zip(means, stds)))
        lo, hi = GYRO_LEVEL_RANGE_RAD_S
        return (f"gyro rate level (RMS of {', '.join(names)}) is {level:.3g} rad/s when read as {declared}, "
                f"implausible for a sensor at rest (expected {lo:g} to {hi:g} rad/s){hint}")
    if rule == "mean":
        i = max(range(len(names)), key=lambda k: abs(means[k]))
        return (f"{names[i]} mean is {means[i]:.3g} rad/s = {means[i] / DEG_TO_RAD:.3g} deg/s when read as {declared}, "
                f"far beyond any plausible bias plus Earth rate at rest (expected at most "
                f"{GYRO_MEAN_MAX_RAD_S / DEG_TO_RAD:g} deg/s){hint}")
    i = max(range(len(names)), key=lambda k: stds[k])
    dens = stds[i] / math.sqrt(sample_rate_hz)
    return (f"{names[i]} white noise is {dens:.3g} rad/s/sqrt(Hz) = {dens / DEG_RTH_TO_RAD_RTS:.3g} deg/sqrt(h) "
            f"when read as {declared}, an absurd grade for a gyro (expected at most "
            f"{GYRO_DENSITY_MAX_RAD_S_RTHZ / DEG_RTH_TO_RAD_RTS:g} deg/sqrt(h)){hint}")


def _si(name: str) -> str:
    return "rad/s" if channel_kind(name) == "gyro" else "m/s^2"


def _unit_words(unit: str, is_increment: bool) -> str:
    return f"increments in {unit} per sample" if is_increment else unit
