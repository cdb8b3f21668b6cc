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


# =========================================================================================
# align / reproduce (issue 5)
# =========================================================================================


# =========================================================================================
# predict / qualify / report (issue 6)
# =========================================================================================
