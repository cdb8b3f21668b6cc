"""Text rendering of ``inertia synth`` results (render only, no computation)."""

from __future__ import annotations

from collections.abc import Mapping

from ..noise.synth import SynthResult
from ..units import RAD_TO_DEG

__all__ = ["render_synth"]


def render_synth(r: SynthResult) -> str:
    """A few lines: where the recording went, its size, the seed to repeat it, the signal."""
    where = str(r.path) if r.path is not None else "memory"
    lines = [
        f"inertia synth -> {where}",
        f"  samples   {r.n_samples} x {len(r.channels)} channels ({', '.join(r.channels)}) "
        f"at {r.sample_rate_hz:g} Hz = {r.duration_s:g} s",
        f"  seed      {r.seed}   (rerun with --seed {r.seed})",
    ]
    noise = []
    if r.model_source is not None:
        noise.append(f"noise model {r.model_source}")
    if r.color is not None:
        if isinstance(r.level, Mapping):
            lv = ", ".join(f"{k}={v:g}" for k, v in r.level.items())
        else:
            lv = f"{r.level:g}"
        noise.append(f"{r.color} noise, level {lv} (SI, per-sample driving std)")
    lines.append(f"  noise     {'; '.join(noise)}")
    if r.noise_only:
        lines.append("  signal    none (--noise-only)")
    else:
        lat = r.lat_rad * RAD_TO_DEG if r.lat_rad is not None else float("nan")
        lines.append(f"  signal    level, north-pointing IMU at rest, latitude {lat:g} deg (ENU axes)")
    return "\n".join(lines) + "\n"
