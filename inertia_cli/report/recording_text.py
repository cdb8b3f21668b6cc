"""Text rendering of recording summaries (``inertia ingest`` / ``inertia info``) in display units.

Gyro statistics are shown in deg/h, accelerometer means in mg and standard deviations in ug
(the JSON output stays SI). Renders only, never computes.
"""

from __future__ import annotations

from ..health.result import clean_text, untested_text
from ..io.summary import IngestResult, RecordingSummary
from ..model import channel_kind
from ..units import MG_TO_M_S2, RAD_S_TO_DPH, UG_TO_M_S2

__all__ = ["render_summary", "render_ingest"]


def _display(name: str, mean: float, std: float) -> tuple[str, str]:
    if channel_kind(name) == "gyro":
        return f"{mean * RAD_S_TO_DPH:.6g} deg/h", f"{std * RAD_S_TO_DPH:.4g} deg/h"
    return f"{mean / MG_TO_M_S2:.6g} mg", f"{std / UG_TO_M_S2:.4g} ug"


def render_summary(s: RecordingSummary, *, title: str | None = None) -> str:
    """Multi-line text summary of ``s``."""
    lines = [title or f"inertia info: {s.path} ({s.format})"]
    h = s.health
    if h is not None:
        n = len(h.findings)
        untested = h.to_dict()["untested"]
        more = untested_text(untested, len(h.channels))
        lines.append(f"  health       {h.verdict}" + (f" ({n} finding{'s' if n != 1 else ''}, below" + (f"; {more})" if more else ")")
                                                      if n else f" ({clean_text(untested, len(h.channels))})"))
    lines.append(f"  samples      {s.n_samples}")
    lines.append(f"  sample rate  {s.sample_rate_hz:.9g} Hz")
    lines.append(f"  duration     {s.duration_s:.6g} s ({s.duration_s / 3600:.4g} h), starting at t = {s.t0_s:.6g} s")
    if s.n_gaps:
        g = s.gaps[0]
        lines.append(
            f"  gaps         {s.n_gaps} (total {s.gap_total_s:.6g} s); first before sample {g.index} "
            f"at t = {g.start_s:.6g} s, {g.duration_s:.6g} s long"
        )
    else:
        lines.append("  gaps         none")
    lines.append(f"  jitter       rms {s.jitter_rms_s:.3g} s, max {s.jitter_max_s:.3g} s")
    ids = [f"{k} {v}" for k, v in (("id", s.meta.sensor_id), ("lot", s.meta.lot), ("serial", s.meta.serial)) if v]
    if ids:
        lines.append(f"  sensor       {', '.join(ids)}")
    rows = [("channel", "input unit", "mean", "std") + (("outliers", "steps", "stationary") if h is not None else ())]
    for name, c in s.channels.items():
        row: tuple[str, ...] = (name, c.input_unit, *_display(name, c.mean, c.std))
        if h is not None:
            ch = h.channels[name]
            stat = ("yes" if ch.stationary else "no") if ch.stationarity_tested else "untested"
            row += (str(ch.outliers), str(len(ch.steps)) if ch.steps_tested else "untested", stat)
        rows.append(row)
    ncol = len(rows[0])
    widths = [max(len(r[i]) for r in rows) for i in range(ncol)]
    for r in rows:
        lines.append("  " + "  ".join(cell.ljust(w) if i < 2 else cell.rjust(w) for i, (cell, w) in enumerate(zip(r, widths))).rstrip())
    if h is not None and h.findings:
        lines.append(f"  health findings ({h.verdict}):")
        lines.extend(f"    [{f.severity}] {f.message}" for f in h.findings)
    return "\n".join(lines) + "\n"


def render_ingest(r: IngestResult) -> str:
    """Summary of an ingest run: the input summary plus where it went."""
    return render_summary(r.summary, title=f"inertia ingest: {r.summary.path} ({r.summary.format}) -> {r.output}")
