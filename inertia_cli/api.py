"""The library API: one function per CLI verb, taking paths or dataclasses and returning
dataclasses. It never prints, exits or reads ``sys.argv``; randomness comes only through an
explicit ``numpy.random.Generator`` (keyword ``rng``) or an integer ``seed``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover - typing only; the API imports numpy lazily
    from .model import Recording
    from .noise.allan import AllanResult

__all__: list[str] = []

# =========================================================================================
# ingest / info (issue 2)
# =========================================================================================

from collections.abc import Mapping as _Mapping  # noqa: E402
from os import PathLike as _PathLike  # noqa: E402
from pathlib import Path as _Path  # noqa: E402

from .io.summary import IngestResult, RecordingSummary  # noqa: E402

__all__ += ["ingest", "info", "IngestResult", "RecordingSummary"]


def _stream(path: str | _PathLike[str], **read_options: object):  # type: ignore[no-untyped-def]
    from .io.reader import RecordingStream

    return RecordingStream(path, **read_options)  # type: ignore[arg-type]


def info(
    path: str | _PathLike[str],
    *,
    columns: _Mapping[str, str] | str | None = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    rate_hz: float | None = None,
    datasets: _Mapping[str, str] | str | None = None,
    allow_gaps: bool = False,
    quiet: bool = True,
) -> RecordingSummary:
    """Read and validate a recording without keeping it; return its summary (``inertia info``).

    The reading options are those of :func:`inertia_cli.io.read_recording`; memory use is one
    chunk, whatever the file size.
    """
    from .io.summary import summarize

    with _stream(path, columns=columns, gyro_unit=gyro_unit, accel_unit=accel_unit, rate_hz=rate_hz,
                 datasets=datasets, allow_gaps=allow_gaps, quiet=quiet) as st:
        for _ in st:
            pass
        res = st.finish()
    return summarize(path, st.format, res, st.meta)


def ingest(
    path: str | _PathLike[str],
    output: str | _PathLike[str],
    *,
    columns: _Mapping[str, str] | str | None = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    rate_hz: float | None = None,
    datasets: _Mapping[str, str] | str | None = None,
    allow_gaps: bool = False,
    force: bool = False,
    quiet: bool = True,
) -> IngestResult:
    """Convert a recording to the canonical HDF5 layout (or CSV, by suffix), streaming.

    The input is parsed, converted to SI and validated chunk by chunk while it is written to a
    temporary file beside ``output``; the file appears only if every check passed (``inertia
    ingest``). ``output`` must not exist unless ``force``.
    """
    from .io.output import check_writable
    from .io.summary import summarize
    from .io.writer import open_recording_writer, output_format

    output_format(output)
    check_writable(output, force=force)
    with _stream(path, columns=columns, gyro_unit=gyro_unit, accel_unit=accel_unit, rate_hz=rate_hz,
                 datasets=datasets, allow_gaps=allow_gaps, quiet=quiet) as st:
        with open_recording_writer(output, st.channels, st.sample_rate_hz, meta=st.meta, force=force) as w:
            for t, vals in st:
                w.append(t, vals)
            res = st.finish()
    return IngestResult(_Path(output), summarize(path, st.format, res, st.meta))


# =========================================================================================
# allan (issue 3)
# =========================================================================================


def allan(
    recording: Recording,
    *,
    taus: str | Sequence[float] = "octave",
    estimator: str = "oadev",
    ci_level: float = 0.683,
    channels: Sequence[str] | None = None,
    noise_model: Any = None,
) -> AllanResult:
    """Allan-family deviation with confidence intervals of a recording (``inertia allan``).

    A thin wrapper of :func:`inertia_cli.noise.allan.compute_allan`; see it for the
    parameters. Returns an :class:`~inertia_cli.noise.allan.AllanResult` (SI units).
    """
    from .noise.allan import compute_allan

    return compute_allan(
        recording, taus=taus, estimator=estimator, ci_level=ci_level, channels=channels,
        noise_model=noise_model,
    )


__all__ += ["allan"]


# =========================================================================================
# fit / synth (issue 4)
# =========================================================================================


# ---- synth (issue 4, part A) --------------------------------------------------------------

from .noise.synth import SynthResult  # noqa: E402

__all__ += ["synth", "SynthResult"]


def synth(
    model: object = None,
    *,
    duration_s: float,
    sample_rate_hz: float | None = None,
    output: str | _PathLike[str] | None = None,
    seed: int | None = None,
    lat_rad: float | None = None,
    noise_only: bool = False,
    color: str | None = None,
    level: float | _Mapping[str, float] | None = None,
    channels: list[str] | tuple[str, ...] | None = None,
    force: bool = False,
    quiet: bool = True,
) -> SynthResult:
    """Synthesize a static recording with a noise model's exact Allan variance (``inertia synth``).

    Parameters
    ----------
    model : NoiseModel, path of a noise-model JSON file, or None
        ``None`` for colour-only noise (``color`` and ``level`` required).
    duration_s : float [s]
    sample_rate_hz : float [Hz], optional
        Default: the model's ``sample_rate_hz``.
    output : path, optional
        Write the recording there (.h5/.hdf5 canonical layout, .csv, .csv.gz), streamed in
        chunks and atomically; without it the recording is returned in memory.
    seed : int, optional
        Seed of ``numpy.random.default_rng``; a fresh one is drawn (and returned) if omitted.
    lat_rad : float [rad], optional
        Latitude of the static signal of a level, north-pointing IMU (default 45 deg).
    noise_only : bool
        Omit gravity and Earth rate.
    color, level, channels
        Paper colour noise (see :func:`inertia_cli.noise.synth.color_noise`), its level [SI]
        (a number, or a mapping by kind/channel) and the channels to generate.
    force : bool
        Overwrite ``output`` if it exists.
    quiet : bool
        No progress bar.
    """
    import numpy as np

    from .errors import UsageError
    from .model import ALL_CHANNELS
    from .noise.model import NoiseModel, load_noise_model
    from .noise.synth import DEFAULT_LAT_RAD, _n_from_duration, synthesize_recording, write_synthesized
    from .report.progress import Progress

    model_source = None
    if model is not None and not isinstance(model, NoiseModel):
        model_source = str(model)
        model = load_noise_model(model)  # type: ignore[arg-type]
    elif model is not None:
        model_source = model.source or "noise model"
    if sample_rate_hz is None:
        if model is None or model.sample_rate_hz is None:
            raise UsageError("sample_rate_hz is required (the noise model does not give one)")
        sample_rate_hz = model.sample_rate_hz
    if seed is None:
        seed = int(np.random.SeedSequence().entropy)  # type: ignore[arg-type]
    rng = np.random.default_rng(seed)
    opts = dict(lat_rad=lat_rad, noise_only=noise_only, color=color, level=level, channels=channels)
    n = _n_from_duration(duration_s, sample_rate_hz)
    if output is None:
        rec = synthesize_recording(model, duration_s, sample_rate_hz, rng=rng, **opts)  # type: ignore[arg-type]
        path, names = None, rec.channel_names
    else:
        rec = None
        n_ch = len(channels) if channels is not None else (len(model.channels) if model is not None else 6)
        with Progress(2 * n * n_ch, "synthesizing", quiet=quiet) as prog:
            path = write_synthesized(output, model, duration_s, sample_rate_hz, rng=rng, force=force,
                                     progress=prog, **opts)  # type: ignore[arg-type]
        names = tuple(channels) if channels is not None else (
            model.channel_names if model is not None else ALL_CHANNELS)
    return SynthResult(
        path, int(seed), n, float(sample_rate_hz), n / float(sample_rate_hz),
        tuple(c for c in ALL_CHANNELS if c in names),
        None if noise_only else (DEFAULT_LAT_RAD if lat_rad is None else float(lat_rad)),
        noise_only, model_source, color, level, rec,
    )


# =========================================================================================
# align / reproduce (issue 5)
# =========================================================================================


# =========================================================================================
# predict / qualify / report (issue 6)
# =========================================================================================
