"""Summary of a recording (what ``inertia ingest`` and ``inertia info`` report), in SI units."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..model import SI_UNIT, Gap, RecordingMeta, channel_kind
from .validate import CheckResult

__all__ = ["ChannelSummary", "RecordingSummary", "IngestResult", "summarize"]

#: Gaps listed one by one in a summary (all are counted).
MAX_LISTED_GAPS = 20


@dataclass(frozen=True)
class ChannelSummary:
    """Statistics of one channel in SI units (``unit``); ``input_unit`` is the file's unit."""

    unit: str
    input_unit: str
    mean: float
    std: float
    min: float
    max: float


@dataclass(frozen=True)
class RecordingSummary:
    """What a recording holds: size, timing, gaps, jitter and per-channel statistics (SI).

    ``jitter_rms_s`` / ``jitter_max_s`` are the RMS and largest deviation of the sample
    intervals from ``1 / sample_rate_hz``, gaps excluded (0 without a time column).
    """

    path: str
    format: str
    n_samples: int
    sample_rate_hz: float
    duration_s: float
    t0_s: float
    n_gaps: int
    gap_total_s: float
    gaps: tuple[Gap, ...]
    jitter_rms_s: float
    jitter_max_s: float
    channels: dict[str, ChannelSummary]
    meta: RecordingMeta = field(default_factory=RecordingMeta)
    health: Any = None  # inertia_cli.health.RecordingHealth, or None when the screen did not run

    def to_dict(self) -> dict[str, Any]:
        """JSON form, schema ``inertia.recording-summary/1`` (``health`` keys: ``docs/health.md``)."""
        chans: dict[str, Any] = {n: dict(vars(c)) for n, c in self.channels.items()}
        if self.health is not None:
            for n, c in chans.items():
                c["health"] = self.health.channels[n].to_dict()
        out = {
            "schema": "inertia.recording-summary/1",
            "path": self.path,
            "format": self.format,
            "n_samples": self.n_samples,
            "sample_rate_hz": self.sample_rate_hz,
            "duration_s": self.duration_s,
            "t0_s": self.t0_s,
            "n_gaps": self.n_gaps,
            "gap_total_s": self.gap_total_s,
            "gaps": [
                {"index": g.index, "start_s": g.start_s, "duration_s": g.duration_s}
                for g in self.gaps[:MAX_LISTED_GAPS]
            ],
            "jitter_rms_s": self.jitter_rms_s,
            "jitter_max_s": self.jitter_max_s,
            "channels": chans,
            "meta": {
                "sensor_id": self.meta.sensor_id,
                "lot": self.meta.lot,
                "serial": self.meta.serial,
                "source": self.meta.source,
                "input_units": dict(self.meta.input_units),
                "attributes": dict(self.meta.attributes),
            },
        }
        if self.health is not None:
            out["health"] = self.health.to_dict()
        return out


@dataclass(frozen=True)
class IngestResult:
    """Result of ``inertia ingest``: the written file and the summary of what went in."""

    output: Path
    summary: RecordingSummary

    def to_dict(self) -> dict[str, Any]:
        """JSON form, schema ``inertia.ingest/1``."""
        return {"schema": "inertia.ingest/1", "output": str(self.output), "summary": self.summary.to_dict()}


def summarize(path: str | Path, fmt: str, res: CheckResult, meta: RecordingMeta, health: Any = None) -> RecordingSummary:
    """Build the summary from the streaming checks' statistics (and the health screen's result)."""
    chans = {}
    for name, st in res.channels.items():
        chans[name] = ChannelSummary(
            unit=SI_UNIT[channel_kind(name)],
            input_unit=str(meta.input_units.get(name, SI_UNIT[channel_kind(name)])),
            mean=st.mean,
            std=st.std,
            min=st.min,
            max=st.max,
        )
    return RecordingSummary(
        path=str(path),
        format=fmt,
        n_samples=res.n_samples,
        sample_rate_hz=res.sample_rate_hz,
        duration_s=res.n_samples / res.sample_rate_hz,
        t0_s=res.t0_s,
        n_gaps=len(res.gaps),
        gap_total_s=float(sum(g.duration_s for g in res.gaps)),
        gaps=res.gaps,
        jitter_rms_s=res.jitter_rms_s,
        jitter_max_s=res.jitter_max_s,
        channels=chans,
        meta=meta,
        health=health,
    )
