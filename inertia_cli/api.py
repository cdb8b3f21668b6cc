"""The library API: one function per CLI verb, taking paths or dataclasses and returning
dataclasses. It never prints, exits or reads ``sys.argv``; randomness comes only through an
explicit ``numpy.random.Generator`` (keyword ``rng``) or an integer ``seed``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .io.summary import IngestResult, RecordingSummary

if TYPE_CHECKING:  # pragma: no cover - typing only; the API imports numpy, scipy etc. lazily
    from .ins.reproduce import PaperReproduction
    from .ins.scenario import Scenario
    from .ins.simulate import AlignmentResult
    from .model import Recording
    from .noise.allan import AllanResult
    from .noise.synth import SynthResult

__all__: list[str] = []

# =========================================================================================
# ingest / info (issue 2)
# =========================================================================================

__all__ += ["ingest", "info", "IngestResult", "RecordingSummary"]


def _stream(path: str | os.PathLike[str], **read_options: object):  # type: ignore[no-untyped-def]
    from .io.reader import RecordingStream

    return RecordingStream(path, **read_options)  # type: ignore[arg-type]


def info(
    path: str | os.PathLike[str],
    *,
    columns: Mapping[str, str] | str | None = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    rate_hz: float | None = None,
    datasets: Mapping[str, str] | str | None = None,
    allow_gaps: bool = False,
    quiet: bool = True,
    health: bool = True,
) -> RecordingSummary:
    """Read and validate a recording without keeping it; return its summary (``inertia info``).

    The reading options are those of :func:`inertia_cli.io.read_recording`; memory use is one
    chunk, whatever the file size. With ``health`` the recording health screen
    (:mod:`inertia_cli.health`, ``docs/health.md``) runs on the same chunks and its result is
    the summary's ``health``.
    """
    from .io.summary import summarize

    with _stream(path, columns=columns, gyro_unit=gyro_unit, accel_unit=accel_unit, rate_hz=rate_hz,
                 datasets=datasets, allow_gaps=allow_gaps, quiet=quiet) as st:
        screen = _health_screen(st) if health else None
        for t, vals in st:
            if screen is not None:
                screen.update(t, vals)
        res = st.finish()
    return summarize(path, st.format, res, st.meta, screen.finish() if screen is not None else None)


def _health_screen(stream: Any) -> Any:
    from .health import HealthScreen

    return HealthScreen(stream.channels, stream.sample_rate_hz, declared_units=stream.units,
                        source=str(stream.meta.source or stream.path))


def ingest(
    path: str | os.PathLike[str],
    output: str | os.PathLike[str],
    *,
    columns: Mapping[str, str] | str | None = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    rate_hz: float | None = None,
    datasets: Mapping[str, str] | str | None = None,
    allow_gaps: bool = False,
    force: bool = False,
    quiet: bool = True,
    health: bool = True,
) -> IngestResult:
    """Convert a recording to the canonical HDF5 layout (or CSV, by suffix), streaming.

    The input is parsed, converted to SI and validated chunk by chunk while it is written to a
    temporary file beside ``output``; the file appears only if every check passed (``inertia
    ingest``). ``output`` must not exist unless ``force``. ``health`` runs the health screen
    on the way (as :func:`info`); its findings do not stop the ingest.
    """
    from .io.output import check_writable
    from .io.summary import summarize
    from .io.writer import open_recording_writer, output_format

    output_format(output)
    check_writable(output, force=force)
    with _stream(path, columns=columns, gyro_unit=gyro_unit, accel_unit=accel_unit, rate_hz=rate_hz,
                 datasets=datasets, allow_gaps=allow_gaps, quiet=quiet) as st:
        screen = _health_screen(st) if health else None
        with open_recording_writer(output, st.channels, st.sample_rate_hz, meta=st.meta, force=force) as w:
            for t, vals in st:
                w.append(t, vals)
                if screen is not None:
                    screen.update(t, vals)
            res = st.finish()
    return IngestResult(Path(output), summarize(path, st.format, res, st.meta,
                                                screen.finish() if screen is not None else None))


# =========================================================================================
# allan (issue 3)
# =========================================================================================


def _read_for_allan(recording, reading):  # type: ignore[no-untyped-def]
    from .model import Recording as _Rec

    if isinstance(recording, _Rec):
        return recording
    from .io import read_recording

    return read_recording(recording, **reading)


def _streams(recording: Any) -> bool:
    """Whether ``recording`` is a file read in one bounded-memory pass (HDF5: its length is known
    and it has random access); CSV is read into memory (``inertia ingest`` it first if it is big)."""
    if not isinstance(recording, (str, os.PathLike)):
        return False
    from .io.reader import input_format

    return input_format(recording) == "hdf5"


def _noise_model_arg(noise_model: Any) -> Any:
    """A path to an ``inertia.noise-model/1`` JSON is loaded; anything else passes through."""
    if isinstance(noise_model, (str, os.PathLike)):
        from .noise.model import load_noise_model

        return load_noise_model(noise_model)
    return noise_model


def allan(
    recording: Recording | str | os.PathLike[str],
    *,
    taus: str | Sequence[float] = "octave",
    estimator: str = "oadev",
    ci_level: float = 0.683,
    channels: Sequence[str] | None = None,
    noise_model: Any = None,
    columns: Any = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    rate_hz: float | None = None,
    datasets: Any = None,
    allow_gaps: bool = False,
    quiet: bool = True,
) -> AllanResult:
    """Allan-family deviation with confidence intervals of a recording (``inertia allan``).

    ``recording`` is a :class:`~inertia_cli.model.Recording` or a path read with
    :func:`inertia_cli.io.read_recording` and the reading options (``columns`` ...
    ``quiet``). ``noise_model`` may also be the path of a noise-model JSON. See
    :func:`inertia_cli.noise.allan.compute_allan` for the other parameters. Returns an
    :class:`~inertia_cli.noise.allan.AllanResult` (SI units).
    """
    reading = dict(columns=columns, gyro_unit=gyro_unit, accel_unit=accel_unit, rate_hz=rate_hz, datasets=datasets,
                   allow_gaps=allow_gaps, quiet=quiet)
    opts = dict(taus=taus, estimator=estimator, ci_level=ci_level, channels=channels,
                noise_model=_noise_model_arg(noise_model))
    if _streams(recording):
        from .io.stream import ChunkStream
        from . import pass_worker
        from .noise.allan import compute_allan_streamed

        worker = pass_worker.claim()  # forked by the command line for ``inertia allan`` (else None)
        try:
            with ChunkStream(recording, **reading) as st:  # type: ignore[arg-type]
                if worker is not None and not worker.takes(st):  # a long record: bounded memory here
                    worker.close()
                    worker = None
                if worker is None:
                    return compute_allan_streamed(st, **opts)
                try:
                    return worker.allan(st, opts, reading)  # type: ignore[no-any-return]
                except pass_worker.WorkerUnavailable:
                    pass  # the worker died or met a bug: the pass runs here (with its own result or error)
        finally:
            if worker is not None:
                worker.close()
        with ChunkStream(recording, **reading) as st:  # type: ignore[arg-type]
            return compute_allan_streamed(st, **opts)
    from .noise.allan import compute_allan

    return compute_allan(_read_for_allan(recording, reading), **opts)


def psd(
    recording: Recording | str | os.PathLike[str],
    *,
    channels: Sequence[str] | None = None,
    segment_samples: int | None = None,
    columns: Any = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    rate_hz: float | None = None,
    datasets: Any = None,
    allow_gaps: bool = False,
    quiet: bool = True,
) -> Any:
    """Two-sided Welch PSD with per-decade log-log slopes (:func:`inertia_cli.noise.psd.compute_psd`);
    an HDF5 path is read in one bounded-memory pass."""
    reading = dict(columns=columns, gyro_unit=gyro_unit, accel_unit=accel_unit, rate_hz=rate_hz, datasets=datasets,
                   allow_gaps=allow_gaps, quiet=quiet)
    if _streams(recording):
        from .io.stream import ChunkStream
        from .noise.psd import compute_psd_streamed

        with ChunkStream(recording, **reading) as st:  # type: ignore[arg-type]
            return compute_psd_streamed(st, channels=channels, segment_samples=segment_samples)
    from .noise.psd import compute_psd

    return compute_psd(_read_for_allan(recording, reading), channels=channels, segment_samples=segment_samples)


__all__ += ["allan", "psd"]


# =========================================================================================
# fit / synth (issue 4)
# =========================================================================================


# ---- synth (issue 4, part A) --------------------------------------------------------------

__all__ += ["synth"]


def synth(
    model: object = None,
    *,
    duration_s: float,
    sample_rate_hz: float | None = None,
    output: str | os.PathLike[str] | None = None,
    seed: int | None = None,
    lat_rad: float | None = None,
    noise_only: bool = False,
    color: str | None = None,
    level: float | Mapping[str, float] | None = None,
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
    from .noise.synth import (
        DEFAULT_LAT_RAD,
        SynthResult,
        check_synth_output,
        n_samples_from_duration,
        synthesize_recording,
        write_synthesized,
    )
    from .report.progress import Progress

    if output is not None:  # pre-flight, before the model is read
        check_synth_output(output, force=force)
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
    n = n_samples_from_duration(duration_s, sample_rate_hz)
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


# ---- fit (issue 4, part B) ----------------------------------------------------------------

__all__ += ["fit", "export"]


def fit(
    recording: Recording | str | os.PathLike[str],
    *,
    method: str = "weighted",
    gauss_markov: int = 0,
    terms: Sequence[str] = ("Q", "N", "B", "K", "R"),
    channels: Sequence[str] | None = None,
    diagnostics: bool = False,
    ci: str = "covariance",
    n_boot: int = 100,
    seed: int | None = None,
    columns: Mapping[str, str] | str | None = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    rate_hz: float | None = None,
    datasets: Mapping[str, str] | str | None = None,
    allow_gaps: bool = False,
    quiet: bool = True,
    outliers: str = "keep",
    samples: int | None = None,
) -> Any:
    """IEEE Std 952 noise-model fit of a recording or an Allan table (``inertia fit``).

    The recording health screen runs first (:func:`inertia_cli.health.screen_for_fit`, a
    warning when its verdict is not ok); ``outliers="remove"`` replaces the flagged samples by
    linear interpolation before the fit. Each channel's ``fit["outliers"]`` records
    ``{"policy", "found", "removed"}``.

    ``ci="bootstrap"`` takes the 68 % intervals from a parametric bootstrap of ``n_boot``
    synthesized records (random stream from ``seed``; a fresh seed is drawn and recorded in
    each channel's ``fit["seed"]`` when it is None).

    ``recording`` is a :class:`~inertia_cli.model.Recording`, an
    :class:`~inertia_cli.io.allan_table.AllanTable`, or a path: an Allan table (a ``.json``
    Allan result, or a CSV with a ``tau_s`` column; read with
    :func:`inertia_cli.io.allan_table.read_allan_table`, ``samples`` the record length where the
    table has none) or a recording read with :func:`inertia_cli.io.read_recording` and the
    reading options. Returns a :class:`~inertia_cli.noise.fit.FitRun` (``.model`` the
    NoiseModel; with ``diagnostics`` also the ADEV with CIs and the PSD the plot shows). See
    :func:`inertia_cli.noise.fit.fit_noise_model` for the method.
    """
    from .errors import UsageError
    from .health import check_outlier_policy, screen_for_fit
    from .io.allan_table import AllanTable, is_allan_table, read_allan_table
    from .model import Recording as _Recording
    from .noise.fit import check_fit_options, fit_recording

    check_fit_options(method=method, gauss_markov=gauss_markov, terms=terms, ci=ci, n_boot=n_boot)  # before reading
    check_outlier_policy(outliers)
    data: Any = recording
    if not isinstance(recording, (_Recording, AllanTable)) and is_allan_table(recording):
        data = read_allan_table(recording, columns=columns, gyro_unit=gyro_unit, accel_unit=accel_unit,
                                samples=samples, rate_hz=rate_hz)
    outlier_records: dict[str, Any] | None = None  # the health screen runs on recordings only
    if isinstance(data, AllanTable):
        if diagnostics:
            raise UsageError("--plot needs the recording (a fit from an Allan table has no PSD); drop --plot")
    elif samples is not None:
        raise UsageError("--samples gives the record length of an Allan table; a recording has its own")
    rng = None
    if ci == "bootstrap":
        import numpy as np

        seed = int(np.random.SeedSequence().entropy) if seed is None else int(seed)  # type: ignore[arg-type]
        rng = np.random.default_rng(seed)
    opts = dict(method=method, gauss_markov=gauss_markov, terms=terms, channels=channels, diagnostics=diagnostics,
                ci=ci, n_boot=n_boot, rng=rng)
    reading = dict(columns=columns, gyro_unit=gyro_unit, accel_unit=accel_unit, rate_hz=rate_hz, datasets=datasets,
                   allow_gaps=allow_gaps, quiet=quiet)
    if isinstance(data, AllanTable):
        run = fit_recording(data, source=data.path, **opts)  # type: ignore[arg-type]
    elif _streams(recording) and outliers == "keep":
        # HDF5: one bounded-memory pass computes the Allan deviation, the means, the PSD and the
        # health screen (noise/fit_stream.py); removing outliers needs the samples in memory
        from .health import HealthScreen
        from .health.policy import declared_units_of, report_for_fit
        from .io.stream import ChunkStream
        from .noise.fit_stream import ScreenAccumulator, fit_streamed

        with ChunkStream(recording, **reading) as st:  # type: ignore[arg-type]
            units = declared_units_of(st.as_recording_header())
            screen = ScreenAccumulator(HealthScreen(st.channels, st.sample_rate_hz, declared_units=units,
                                                    source=str(recording)))
            run = fit_streamed(st, source=str(recording), extra=[screen], **opts)  # type: ignore[arg-type]
        outlier_records = report_for_fit(screen.result, "keep", where=str(recording))
    else:
        if isinstance(recording, _Recording):
            source = recording.meta.source if recording.meta is not None else None
        else:
            from .io import read_recording

            data = read_recording(recording, **reading)  # type: ignore[arg-type]
            source = str(recording)
        data, _, outlier_records = screen_for_fit(data, outliers, source=source)
        run = fit_recording(data, source=source, **opts)  # type: ignore[arg-type]
    for name, ch in run.model.channels.items():
        if ch.fit is not None:
            if outlier_records is not None:
                ch.fit["outliers"] = outlier_records.get(name)
            if rng is not None:
                ch.fit["seed"] = seed
    return run


def export(model: Any, fmt: str, path: str | os.PathLike[str], *, force: bool = False, axis: str = "worst",
           update_rate_hz: float | None = None) -> Path:
    """Write a NoiseModel (or a noise-model JSON path) for Kalibr, OpenVINS, MATLAB or as CSV.

    See :mod:`inertia_cli.noise.export` for the conventions of each format.
    """
    from .noise.export import export_model
    from .noise.model import NoiseModel, load_noise_model

    m = model if isinstance(model, NoiseModel) else load_noise_model(model)
    return export_model(m, fmt, path, force=force, axis=axis, update_rate_hz=update_rate_hz)


# =========================================================================================
# align / reproduce (issue 5)
# =========================================================================================

def align(
    scenario: "Scenario | str | os.PathLike[str] | None" = None,
    *,
    noise_model_path: "str | os.PathLike[str] | None" = None,
    progress: "Any" = None,
    attribute: bool = False,
    **overrides: "Any",
) -> "AlignmentResult":
    """Simulate platform-INS alignment (``inertia align``); returns an :class:`AlignmentResult`.

    With a noise model that has terms the record could not see (``upper-bound``), the result
    also carries the optimistic end of the range (:func:`inertia_cli.ins.unseen.simulate_with_range`:
    the bound with them at zero, and a short Monte Carlo with them at zero in the same walk).
    ``attribute`` adds the Monte Carlo attribution of the heading error
    (:func:`inertia_cli.lot.predict.heading_contributions`, as ``inertia predict``).

    Parameters
    ----------
    scenario : Scenario, path to a TOML scenario, or None (the paper's set-up, noise off)
    noise_model_path : path, optional
        A NoiseModel JSON file (``inertia.noise-model/1``) driving the sensor noise.
    progress : object with ``advance(k)``, optional
    attribute : bool
        Re-run the Monte Carlo with the model reduced to each noise term (noise model only).
    **overrides
        Keyword arguments of :func:`inertia_cli.ins.scenario.apply_overrides` (SI units:
        ``lat_rad``, ``initial_rad`` = (pitch, roll, heading), ``tolerance_rad``, ``t_max_s``,
        ``runs``, ``seed``, ``aligner``, ``optimizer``, ``priority``, ``gyro_bias_rad_s``,
        ``accel_bias_m_s2``, ``noise_color``, ``noise_level``, ...).
    """
    from .ins.scenario import Scenario, apply_overrides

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
    if attribute and (sc.noise.kind != "model" or sc.noise.model is None):
        from .errors import UsageError

        raise UsageError("--attribute: the attribution re-runs the Monte Carlo per term of a noise model; give one "
                         f"(--noise-model or noise.model in the scenario), not noise kind {sc.noise.kind!r}")
    from .ins.unseen import simulate_with_range

    res = simulate_with_range(sc, progress=progress)  # with the optimistic end when terms are unseen
    contributions = None
    if attribute and sc.noise.kind == "model" and sc.noise.model is not None:
        from .lot.predict import ATTRIBUTION_RUNS, heading_contributions

        contributions = heading_contributions(sc.noise.model, sc, runs=min(sc.runs, ATTRIBUTION_RUNS), seed=res.seed)
    return res.annotated(contributions=contributions) if contributions else res


def reproduce_paper(*, runs: int = 30, seed: int | None = None, progress: "Any" = None) -> "PaperReproduction":
    """Run the paper's set-up (no noise and the five colours) through both aligners."""
    from .ins.reproduce import reproduce_paper as _run

    return _run(runs=runs, seed=seed, progress=progress)


__all__ += ["align", "reproduce_paper"]


# =========================================================================================
# predict / qualify / report (issue 6)
# =========================================================================================


def qualify(
    inputs: Sequence[str | os.PathLike[str]],
    spec: str | os.PathLike[str] | Any,
    *,
    seed: int | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    keep_curves: bool = True,
    command: str | None = None,
    progress: Any = None,
    read_options: dict[str, Any] | None = None,
    outliers: str = "keep",
) -> dict[str, Any]:
    """Qualify a lot of recordings against a spec; return the ``inertia.qualify/1`` summary.

    ``spec`` is a TOML path or a parsed :class:`~inertia_cli.lot.spec.QualificationSpec`;
    ``seed`` defaults to fresh entropy (recorded in the summary). See
    :func:`inertia_cli.lot.qualify.qualify_lot` for the other parameters and ``docs/lot.md``.
    """
    import numpy as np

    from .health import check_outlier_policy
    from .lot.qualify import qualify_lot
    from .lot.spec import QualificationSpec, load_spec

    check_outlier_policy(outliers)
    spec_obj = spec if isinstance(spec, QualificationSpec) else load_spec(spec)
    if spec_obj.alignment_limits:  # every sensor would run this Monte Carlo: refuse it once, now
        from .lot.predict import check_prediction_size

        check_prediction_size(spec_obj.alignment_scenario, spec_obj.alignment_runs, spec_obj.alignment_draws)
    lot_seed = int(np.random.SeedSequence().entropy) if seed is None else int(seed)
    return qualify_lot(inputs, spec_obj, seed=lot_seed, workers=workers, scheduler=scheduler,
                       keep_curves=keep_curves, command=command, progress=progress, read_options=read_options,
                       outliers=outliers)


def load_results(paths: Sequence[str | os.PathLike[str]]) -> list[dict[str, Any]]:
    """Read the RESULTS of ``inertia report``: ``inertia.qualify/1`` or ``inertia.predict/1`` JSON
    files, or ``inertia predict`` output folders (their ``predict.json``)."""
    from .errors import InputDataError
    from .io.textfile import load_json

    docs = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            p = p / "predict.json"
        doc = load_json(p, "results")
        schema = doc.get("schema") if isinstance(doc, dict) else None
        if schema not in ("inertia.qualify/1", "inertia.predict/1"):
            raise InputDataError(
                f"{p}: schema {schema!r} is not a result inertia report renders "
                "(expected inertia.qualify/1 or inertia.predict/1)"
            )
        docs.append(doc)
    return docs


def render_report(documents: Sequence[dict[str, Any]], *, command: str | None = None) -> str:
    """One self-contained HTML page for the given result documents."""
    from .report.html import render_html

    return render_html(documents, command=command)


def predict(
    recording: str | os.PathLike[str],
    *,
    outdir: str | os.PathLike[str],
    scenario: str | os.PathLike[str] | None = None,
    runs: int = 100,
    seed: int | None = None,
    force: bool = False,
    attribute: bool = True,
    unseen: str = "bound",
    draws: int | None = None,
    read_options: dict[str, Any] | None = None,
    command: str | None = None,
    progress: Any = None,
    outliers: str = "keep",
    helper: bool = True,
) -> dict[str, Any]:
    """Predict the alignment budget of the sensor recorded in ``recording``; write ``outdir``.

    Reads and checks the recording, fits its noise model, runs both aligners in a Monte Carlo
    whose runs each draw their coefficients from the fit's confidence intervals, attributes
    the heading error to the noise terms, and writes ``model.json``, ``alignment.json``,
    ``predict.json`` (schema ``inertia.predict/1``), the plots and ``report.html`` into
    ``outdir`` atomically (``docs/lot.md``). ``unseen`` and ``draws`` are those of
    :func:`~inertia_cli.lot.predict.predict_alignment`; ``read_options`` are passed to
    :func:`~inertia_cli.io.read_recording`; ``progress`` (``advance(k)``) counts simulated runs.
    The recording health screen runs before the fit, as in :func:`fit` (``outliers``); its
    result is the sensor's ``health``. The two figures and the bounds are computed in a helper
    process while the Monte Carlo runs (:class:`~inertia_cli.helper.Helper`; the same values;
    ``helper=False`` computes them in-process). Returns the ``inertia.predict/1`` document.
    """
    import numpy as np

    from .health import check_outlier_policy, health_dict, screen_for_fit
    from .io import read_recording
    from .io.output import atomic_output_dir, check_output_dir
    from .io.textfile import utf8_safe
    from .lot.predict import analyse_recording, check_prediction_size, job_streams, predict_alignment
    from .lot.qualify import file_sha256, recording_summary
    from .helper import Helper
    from .ins.bound import clear_prefetch
    from .report.html import allan_png, remember_png, render_html, transients_figure
    from .report.json import dumps_json

    inputs = [x for x in (recording, scenario) if isinstance(x, (str, os.PathLike))]
    check_outlier_policy(outliers)
    check_output_dir(outdir, force=force, inputs=inputs)
    check_prediction_size(scenario, runs, draws)  # a Monte Carlo too large for memory: refused now
    seed = int(np.random.SeedSequence().entropy) if seed is None else int(seed)
    # the figures and the bounds are computed in a helper process beside the Monte Carlo (same values)
    with Helper(enabled=helper) as side:
        rec = read_recording(recording, quiet=True, **(read_options or {}))
        rec_fit, health, outlier_records = screen_for_fit(rec, outliers, source=os.fspath(recording))
        fit_rng, align_seed = job_streams(seed)
        allan, model = analyse_recording(rec_fit, rng=fit_rng)
        for name, ch in model.channels.items():
            if ch.fit is not None:
                ch.fit["outliers"] = outlier_records.get(name)
        allan_dict, model_dict = allan.to_dict(), model.to_dict()
        allan_fig = side.submit(allan_png, allan_dict, model_dict)
        try:
            pred = predict_alignment(model, scenario=scenario, runs=runs, seed=align_seed, attribute=attribute,
                                     unseen=unseen, progress=progress, helper=side,
                                     **({} if draws is None else {"draws": draws}))
        finally:
            clear_prefetch()
        transients_fig = side.submit(transients_figure, pred.transients)

        sensor = {"id": rec.meta.sensor_id or Path(recording).name, "file": os.fspath(recording),
                  "sha256": file_sha256(recording), "seed": seed, "status": None, "checks": [],
                  "recording": recording_summary(rec), "health": health_dict(health), "model": model_dict,
                  "allan": allan_dict, "alignment": pred.alignment, "transients": pred.transients,
                  "notes": pred.notes}
        doc = {"schema": "inertia.predict/1", "tool": {"name": "inertia", "version": _version()},
               "command": command, "seed": seed, "runs": runs, "unseen": unseen,
               "scenario": os.fspath(scenario) if scenario is not None else None,
               "sensor": sensor, "contributions": pred.contributions}
        with atomic_output_dir(outdir, force=force, inputs=inputs) as tmp:
            (tmp / "model.json").write_text(dumps_json(sensor["model"]), encoding="utf-8")
            (tmp / "alignment.json").write_text(dumps_json(pred.alignment), encoding="utf-8")
            (tmp / "predict.json").write_text(dumps_json(doc), encoding="utf-8")
            png = side.result(allan_fig)
            remember_png(allan_png, (allan_dict, model_dict), png)  # report.html embeds the same bytes
            if png is not None:
                (tmp / "allan.png").write_bytes(png)
            png = side.result(transients_fig)
            remember_png(transients_figure, (pred.transients,), png)
            if png is not None:
                (tmp / "transients.png").write_bytes(png)
            (tmp / "report.html").write_text(utf8_safe(render_html([doc], title=f"inertia predict: {sensor['id']}",
                                                                   command=command)), encoding="utf-8")
    return doc


def _version() -> str:
    from . import __version__

    return __version__


__all__ += ["qualify", "load_results", "render_report", "predict"]
