"""The health screen: :class:`HealthScreen` runs the checks over a recording's chunks and turns
the per-channel results into findings and a verdict; :func:`screen_recording` runs it over an
in-memory recording.

The chunks are re-blocked into frames of :data:`~inertia_cli.health.blocks.FRAME_SAMPLES`, so
the result does not depend on the chunk size. The checks are in their own modules
(``outliers``, ``steps``, ``stationarity``, ``runs``), the per-channel state in ``channel``;
the gyro unit check is the reader's (:func:`~inertia_cli.io.validate.gyro_unit_problem`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..model import GYRO_CHANNELS, Recording
from .blocks import FRAME_SAMPLES
from .channel import ChannelState
from .result import ChannelHealth, Finding, RecordingHealth, Severity
from .stationarity import N_SEGMENTS

__all__ = ["BAD_FRACTION", "HealthScreen", "screen_recording"]

#: Verdict "bad" beyond this fraction of outliers, or of samples in stuck / clipped runs.
BAD_FRACTION: float = 1e-3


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
        self._ch = {n: ChannelState(n) for n in self.names}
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
        from ..io.validate import gyro_unit_problem

        names = [n for n in GYRO_CHANNELS if n in self._ch]
        if not names or self.n < 2:
            return None
        means, sigmas = {}, {}
        for n in names:
            means[n], sigmas[n] = self._ch[n].mean_and_white_sigma(self.n)
        specs = {self.units[n] for n in names if n in self.units}
        spec = specs.pop() if len(specs) == 1 and all(n in self.units for n in names) else None
        problem = gyro_unit_problem(means, sigmas, self.fs, spec)
        if problem is None:
            return None
        return Finding("units", None, "bad", problem)


def _fmt_t(t: float) -> str:
    return f"t = {t:.6g} s"


def _channel_findings(chans: Mapping[str, ChannelHealth], fs: float) -> list[Finding]:
    """The findings of each channel's checks, with their severity (``docs/health.md``, The verdict)."""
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


def screen_recording(recording: Recording, *, declared_units: Mapping[str, Any] | None = None) -> RecordingHealth:
    """Run the health screen over an in-memory recording (frames of :data:`FRAME_SAMPLES`)."""
    scr = HealthScreen(recording.channel_names, recording.sample_rate_hz, declared_units=declared_units,
                       source=recording.meta.source or "recording")
    step = 8 * FRAME_SAMPLES
    for i in range(0, recording.n_samples, step):
        sl = slice(i, i + step)
        scr.update(recording.time_s[sl], {n: a[sl] for n, a in recording.channels.items()})
    return scr.finish()

