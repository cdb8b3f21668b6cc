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
import os as _os_align  # noqa: E402 - kept inside this section to avoid merge conflicts
from typing import TYPE_CHECKING as _TC_ALIGN, Any as _AnyA  # noqa: E402

if _TC_ALIGN:  # pragma: no cover
    from .ins.reproduce import PaperReproduction
    from .ins.scenario import Scenario
    from .ins.simulate import AlignmentResult


def align(
    scenario: "Scenario | str | _os_align.PathLike[str] | None" = None,
    *,
    noise_model_path: "str | _os_align.PathLike[str] | None" = None,
    progress: "_AnyA" = None,
    **overrides: "_AnyA",
) -> "AlignmentResult":
    """Simulate platform-INS alignment (``inertia align``); returns an :class:`AlignmentResult`.

    Parameters
    ----------
    scenario : Scenario, path to a TOML scenario, or None (the paper's set-up, noise off)
    noise_model_path : path, optional
        A NoiseModel JSON file (``inertia.noise-model/1``) driving the sensor noise.
    progress : object with ``advance(k)``, optional
    **overrides
        Keyword arguments of :func:`inertia_cli.ins.scenario.apply_overrides` (SI units:
        ``lat_rad``, ``initial_rad`` = (pitch, roll, heading), ``tolerance_rad``, ``t_max_s``,
        ``runs``, ``seed``, ``aligner``, ``optimizer``, ``priority``, ``gyro_bias_rad_s``,
        ``accel_bias_m_s2``, ``noise_color``, ``noise_level``, ...).
    """
    from .ins.scenario import Scenario, apply_overrides
    from .ins.simulate import simulate_alignment

    if scenario is None:
        sc = Scenario()
    elif isinstance(scenario, Scenario):
        sc = scenario
    else:
        sc = Scenario.from_toml(scenario)
    if noise_model_path is not None:
        from .noise.model import load_noise_model

        overrides["noise_model"] = load_noise_model(noise_model_path)
        overrides["noise_model_path"] = str(noise_model_path)
    sc = apply_overrides(sc, **overrides)
    return simulate_alignment(sc, progress=progress)


def reproduce_paper(*, runs: int = 30, seed: int | None = None, progress: "_AnyA" = None) -> "PaperReproduction":
    """Run the paper's set-up (no noise and the five colours) through both aligners."""
    from .ins.reproduce import reproduce_paper as _run

    return _run(runs=runs, seed=seed, progress=progress)


__all__ += ["align", "reproduce_paper"]


# =========================================================================================
# predict / qualify / report (issue 6)
# =========================================================================================
