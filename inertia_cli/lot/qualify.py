"""Sensor-lot qualification: discover recordings, analyse each one, judge it against a spec.

Each sensor is one independent job (:func:`qualify_sensor`): read -> data-quality checks ->
Allan deviation -> noise-model fit -> coefficient checks -> optional predicted alignment ->
alignment checks. A job never raises: any failure becomes an ``error`` check of that sensor, so
one unreadable file does not stop the lot. Jobs run inline, in a local process pool, or on a
Dask distributed cluster; every job's randomness comes from a seed derived from the lot seed and
the SHA-256 of the file's bytes (:func:`sensor_seed`), and results are sorted by sensor, so the
summary is identical however the jobs ran. The summary schema ``inertia.qualify/1`` and the
exit-code rule are documented in ``docs/lot.md``.
"""

from __future__ import annotations

import glob
import hashlib
import os
import warnings
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import ExitCode, InertiaError, InputDataError, UsageError
from .predict import analyse_recording, job_streams
from .spec import CheckResult, QualificationSpec, judge_alignment, judge_coefficient
from .stats import lot_statistics

__all__ = [
    "RECORDING_SUFFIXES",
    "SCHEMA",
    "SensorJob",
    "discover_inputs",
    "file_sha256",
    "lot_exit_code",
    "qualify_lot",
    "qualify_sensor",
    "sensor_seed",
]

SCHEMA = "inertia.qualify/1"
#: File name endings searched for in folders: what :func:`inertia_cli.io.reader.input_format`
#: accepts (``docs/data-format.md``); used for messages and sensor ids.
RECORDING_SUFFIXES: tuple[str, ...] = (".csv", ".txt", ".tsv", ".dat", ".csv.gz", ".txt.gz", ".tsv.gz",
                                       ".dat.gz", ".h5", ".hdf5")


# =========================================================================================
# inputs
# =========================================================================================


def _is_recording_name(p: Path) -> bool:
    from ..io.reader import input_format

    if p.name.startswith("."):
        return False
    try:
        input_format(p)
    except InputDataError:
        return False
    return True


def discover_inputs(inputs: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """Expand files, folders and glob patterns into a sorted list of unique recording paths.

    A file named explicitly is always taken (if it cannot be read it becomes an ``error``
    sensor). A folder is searched recursively for names ending in :data:`RECORDING_SUFFIXES`.
    A pattern with ``*``, ``?`` or ``[`` is expanded with :func:`glob.glob` (``**`` recursive);
    folders it matches are searched as above.

    Raises
    ------
    InputDataError
        If an input does not exist, or nothing at all is found.
    """
    found: dict[Path, None] = {}

    def add_dir(d: Path) -> None:
        for p in sorted(d.rglob("*")):
            if p.is_file() and _is_recording_name(p):
                found.setdefault(p, None)

    for raw in inputs:
        s = os.fspath(raw)
        p = Path(s)
        if p.is_dir():
            add_dir(p)
        elif p.is_file():
            found.setdefault(p, None)
        elif any(c in s for c in "*?["):
            matches = sorted(glob.glob(s, recursive=True))
            if not matches:
                raise InputDataError(f"{s}: the pattern matches no file")
            for m in matches:
                mp = Path(m)
                if mp.is_dir():
                    add_dir(mp)
                elif mp.is_file() and _is_recording_name(mp):
                    found.setdefault(mp, None)
        else:
            raise InputDataError(f"{s}: no such file or folder")
    if not found:
        raise InputDataError(
            f"no recordings found in {', '.join(map(os.fspath, inputs))} "
            f"(folders are searched for {', '.join(RECORDING_SUFFIXES)})"
        )
    unique: dict[Path, Path] = {}
    for p in found:
        unique.setdefault(p.resolve(), p)
    return sorted(unique.values(), key=lambda q: os.fspath(q))


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a file's bytes, as hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def sensor_seed(lot_seed: int, sha256_hex: str) -> int:
    """The seed of one sensor's job: derived from the lot seed and the file content hash.

    ``SeedSequence([lot_seed, first 64 bits of the hash]).generate_state(2)`` packed into a
    64-bit integer; the same file gives the same seed whatever its name, order or worker.
    ``inertia predict FILE --seed <this seed>`` repeats the sensor's alignment prediction.
    """
    import numpy as np

    words = np.random.SeedSequence([int(lot_seed), int(sha256_hex[:16], 16)]).generate_state(2, dtype=np.uint32)
    return int(words[0]) << 32 | int(words[1])


# =========================================================================================
# one sensor
# =========================================================================================


@dataclass(frozen=True)
class SensorJob:
    """Everything one worker needs for one sensor (picklable)."""

    path: str
    sha256: str
    seed: int
    spec: QualificationSpec
    keep_curves: bool = True
    read_options: tuple[tuple[str, Any], ...] = ()
    outliers: str = "keep"  # the outlier policy before the fit (inertia_cli.health)


def _sensor_id_from_path(path: str) -> str:
    name = Path(path).name
    for suffix in sorted(RECORDING_SUFFIXES, key=len, reverse=True):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return Path(path).stem


def _error_text(exc: BaseException) -> str:
    if isinstance(exc, InertiaError):
        return str(exc)
    return f"internal error ({type(exc).__name__}: {exc})"


def recording_summary(rec: Any) -> dict[str, Any]:
    """What the summary keeps about a recording: identification, channels, rate, gaps."""
    return {
        "sensor_id": rec.meta.sensor_id, "serial": rec.meta.serial, "lot": rec.meta.lot,
        "channels": list(rec.channel_names), "sample_rate_hz": rec.sample_rate_hz,
        "n_samples": rec.n_samples, "duration_s": rec.duration_s,
        "gaps": [{"index": g.index, "start_s": g.start_s, "duration_s": g.duration_s} for g in rec.gaps],
        "input_units": dict(rec.meta.input_units),
    }


def _quality_checks(rec: Any, spec: QualificationSpec) -> list[CheckResult]:
    q = spec.quality
    out: list[CheckResult] = []
    if q.min_duration_s is not None:
        d = rec.duration_s
        ok = d >= q.min_duration_s
        out.append(CheckResult("quality.duration", "pass" if ok else "fail",
                               f"duration {d:.6g} s {'>=' if ok else '<'} {q.min_duration_s:.6g} s",
                               d, q.min_duration_s, "s"))
    if q.min_sample_rate_hz is not None:
        fs = rec.sample_rate_hz
        ok = fs >= q.min_sample_rate_hz
        out.append(CheckResult("quality.sample_rate", "pass" if ok else "fail",
                               f"sample rate {fs:.6g} Hz {'>=' if ok else '<'} {q.min_sample_rate_hz:.6g} Hz",
                               fs, q.min_sample_rate_hz, "Hz"))
    if not q.allow_gaps:
        n = len(rec.gaps)
        total = float(sum(g.duration_s for g in rec.gaps))
        out.append(CheckResult("quality.gaps", "pass" if n == 0 else "fail",
                               "no gaps" if n == 0 else f"{n} gap(s), {total:.6g} s in total; the spec allows none",
                               float(n), 0.0, "gaps"))
    if q.required_channels:
        missing = [c for c in q.required_channels if c not in rec.channels]
        out.append(CheckResult("quality.channels", "fail" if missing else "pass",
                               f"missing channel(s): {', '.join(missing)}" if missing
                               else f"all required channels present ({', '.join(q.required_channels)})"))
    return out


def _health_checks(health: Any, spec: QualificationSpec) -> list[CheckResult]:
    """The spec's [health] limits, per channel (ids ``health.<channel>.<limit>``)."""
    h = spec.health
    out: list[CheckResult] = []
    for ch, c in health.channels.items():
        if h.max_outlier_rate is not None:
            ok = c.outlier_rate <= h.max_outlier_rate
            out.append(CheckResult(f"health.{ch}.outlier_rate", "pass" if ok else "fail",
                                   f"{ch}: {c.outliers} outlier(s), rate {c.outlier_rate:.3g} "
                                   f"{'<=' if ok else '>'} {h.max_outlier_rate:.3g}",
                                   c.outlier_rate, h.max_outlier_rate, "fraction"))
        if h.max_steps is not None and not c.steps_tested:
            from ..health.result import untested_min_samples

            out.append(CheckResult(f"health.{ch}.steps", "marginal",
                                   f"{ch}: steps untested: the record ({c.n_samples} samples) is shorter than the "
                                   f"{untested_min_samples('steps')} samples the step test needs"))
        elif h.max_steps is not None:
            n = len(c.steps)
            ok = n <= h.max_steps
            out.append(CheckResult(f"health.{ch}.steps", "pass" if ok else "fail",
                                   f"{ch}: {n} bias step(s) {'<=' if ok else '>'} {h.max_steps}"
                                   + (f" (largest {max(abs(s.z) for s in c.steps):.3g} sd)" if n else ""),
                                   float(n), float(h.max_steps), "steps"))
        if h.require_stationary:
            if not c.stationarity_tested:
                from ..health.result import untested_min_samples

                out.append(CheckResult(f"health.{ch}.stationary", "marginal",
                                       f"{ch}: stationarity untested: the record ({c.n_samples} samples) is shorter "
                                       f"than the {untested_min_samples('stationarity')} samples the test needs"))
            else:
                worst = max(c.stationarity, key=lambda s: s.spread)
                out.append(CheckResult(f"health.{ch}.stationary", "pass" if c.stationary else "fail",
                                       f"{ch}: {'stationary' if c.stationary else 'not stationary'} (largest segment "
                                       f"ADEV ratio {worst.adev_ratio:.3g} at tau = {worst.tau_s:.3g} s, "
                                       f"p = {worst.p_value:.2g})"))
    return out


def _fit_quality_checks(model_dict: dict[str, Any], spec: QualificationSpec) -> list[CheckResult]:
    out = []
    if spec.quality.require_adequate_fit:
        for ch, cn in model_dict.get("channels", {}).items():
            a = cn.get("adequacy") or {}
            cid = f"quality.{ch}.adequacy"
            if a.get("verdict") == "adequate":
                out.append(CheckResult(cid, "pass", f"{ch}: the noise model is adequate"))
            elif a.get("verdict") == "poor":
                out.append(CheckResult(cid, "fail", f"{ch}: the noise model is a poor fit: {a.get('reason')}"))
            else:
                out.append(CheckResult(cid, "error", f"{ch}: the fit reports no adequacy verdict"))
    lim = spec.quality.max_reduced_chi2
    if lim is None:
        return out
    for ch, cn in model_dict.get("channels", {}).items():
        chi2 = (cn.get("fit") or {}).get("reduced_chi2")
        cid = f"quality.{ch}.reduced_chi2"
        if chi2 is None:
            out.append(CheckResult(cid, "error", f"{ch}: the fit reports no reduced chi-square", None, lim))
        else:
            ok = chi2 <= lim
            out.append(CheckResult(cid, "pass" if ok else "fail",
                                   f"{ch}: reduced chi-square {chi2:.4g} {'<=' if ok else '>'} {lim:.4g}", chi2, lim))
    return out


def _coefficient_checks(model_dict: dict[str, Any] | None, spec: QualificationSpec, fit_error: str | None,
                        present: Sequence[str], notes: list[str]) -> list[CheckResult]:
    """Judge every limit of a channel the recording has; limits of absent channels are not applied
    (a note says so; ``quality.required_channels`` is the way to require a channel)."""
    out = []
    channels = (model_dict or {}).get("channels", {})
    absent = [ch for ch in spec.limited_channels if ch not in present]
    if absent:
        notes.append(f"{', '.join(absent)} not in the recording: their limits were not applied "
                     "(quality.required_channels requires channels)")
    for ch in spec.limited_channels:
        if ch in absent:
            continue
        for lim in spec.limits_for(ch):
            if fit_error is not None:
                out.append(CheckResult(lim.check_id, "error", f"no fit: {fit_error}", None, lim.display_value,
                                       lim.display_unit))
            elif ch not in channels:
                out.append(CheckResult(lim.check_id, "error", f"the fit has no {ch} channel", None,
                                       lim.display_value, lim.display_unit))
            else:
                out.append(judge_coefficient(channels[ch].get("terms", {}).get(lim.term), lim, spec.judge))
    return out


def sensor_status(checks: Iterable[CheckResult | dict[str, Any]], marginal_is_failure: bool = False) -> str:
    """Overall status of a sensor: error > fail > marginal > pass (marginal may count as fail)."""
    statuses = {c.status if isinstance(c, CheckResult) else c["status"] for c in checks}
    if "error" in statuses:
        return "error"
    if "fail" in statuses or (marginal_is_failure and "marginal" in statuses):
        return "fail"
    if "marginal" in statuses:
        return "marginal"
    return "pass"


def qualify_sensor(job: SensorJob) -> dict[str, Any]:
    """Analyse and judge one recording; never raises (failures become ``error`` checks).

    Returns the sensor's entry of ``inertia.qualify/1`` (plain JSON types).
    """
    spec = job.spec
    entry: dict[str, Any] = {"id": _sensor_id_from_path(job.path), "file": job.path, "sha256": job.sha256,
                             "seed": job.seed, "status": "error", "checks": [], "recording": None, "health": None,
                             "model": None, "allan": None, "alignment": None, "transients": None, "notes": []}
    checks: list[CheckResult] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            from ..io import read_recording

            rec = read_recording(job.path, allow_gaps=True, quiet=True, **dict(job.read_options))
        except Exception as exc:  # noqa: BLE001 - one bad file is one error sensor
            checks.append(CheckResult("read", "error", _error_text(exc)))
            rec = None
        if rec is not None:
            if rec.meta.sensor_id:
                entry["id"] = str(rec.meta.sensor_id)
            entry["recording"] = recording_summary(rec)
            checks.append(CheckResult("read", "pass", f"{rec.n_samples} samples at {rec.sample_rate_hz:.6g} Hz, "
                                      f"{rec.duration_s:.6g} s, channels {', '.join(rec.channel_names)}"))
            checks += _quality_checks(rec, spec)
            from ..health import health_dict, screen_for_fit

            rec_fit, outlier_records = rec, {}
            try:
                rec_fit, health, outlier_records = screen_for_fit(rec, job.outliers, source=job.path)
                entry["health"] = health_dict(health)
                checks += _health_checks(health, spec)
            except Exception as exc:  # noqa: BLE001 - a failed screen is an error check, not a lost lot
                checks.append(CheckResult("health", "error", _error_text(exc)))
            fit_rng, align_seed = job_streams(job.seed)
            model = None
            fit_error = None
            try:
                allan, model = analyse_recording(rec_fit, method=spec.fit_method, rng=fit_rng)
                for name, chn in model.channels.items():
                    if chn.fit is not None:
                        chn.fit["outliers"] = outlier_records.get(name)
                entry["model"] = model.to_dict()
                if job.keep_curves:
                    entry["allan"] = allan.to_dict()
            except Exception as exc:  # noqa: BLE001
                fit_error = _error_text(exc)
                checks.append(CheckResult("fit", "error", fit_error))
            if entry["model"] is not None:
                checks += _fit_quality_checks(entry["model"], spec)
            checks += _coefficient_checks(entry["model"], spec, fit_error, rec.channel_names, entry["notes"])
            if spec.needs_alignment:
                checks += _alignment_checks(model, spec, align_seed, entry, fit_error)
    entry["notes"] = sorted({str(w.message) for w in caught}) + entry["notes"]
    entry["checks"] = [c.to_dict() for c in checks]
    entry["status"] = sensor_status(checks, spec.marginal_is_failure)
    return entry


def _alignment_checks(model: Any, spec: QualificationSpec, seed: int, entry: dict[str, Any],
                      fit_error: str | None) -> list[CheckResult]:
    if model is None:
        return [CheckResult(lim.check_id, "error", f"no noise model: {fit_error}", None, lim.maximum, lim.unit)
                for lim in spec.alignment_limits]
    try:
        from .predict import predict_alignment

        kalman = any(lim.aligner == "kalman" for lim in spec.alignment_limits)  # the spec judges the Kalman aligner
        prediction = predict_alignment(model, scenario=spec.alignment_scenario, runs=spec.alignment_runs, seed=seed,
                                       unseen=spec.alignment_unseen, draws=spec.alignment_draws,
                                       aligner="all" if kalman else None)
    except Exception as exc:  # noqa: BLE001
        msg = _error_text(exc)
        return [CheckResult(lim.check_id, "error", f"alignment prediction failed: {msg}", None, lim.maximum,
                            lim.unit) for lim in spec.alignment_limits]
    entry["alignment"] = prediction.alignment
    entry["transients"] = prediction.transients
    entry["notes"] = entry.get("notes", []) + prediction.notes
    return [judge_alignment(prediction.alignment, lim) for lim in spec.alignment_limits]


# =========================================================================================
# the lot
# =========================================================================================


def _run_jobs(jobs: list[SensorJob], *, workers: int | None, scheduler: Any, on_done: Callable[[], None]) -> list[dict[str, Any]]:
    if scheduler is not None:
        return _run_dask(jobs, scheduler, on_done)
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise UsageError(f"--workers must be at least 1, got {workers}")
    if n == 1 or len(jobs) == 1:
        out = []
        for job in jobs:
            out.append(qualify_sensor(job))
            on_done()
        return out
    import multiprocessing as mp

    ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    results: list[dict[str, Any]] = []
    pool = ProcessPoolExecutor(max_workers=min(n, len(jobs)), mp_context=ctx)
    try:
        futures = [pool.submit(qualify_sensor, job) for job in jobs]
        for fut in as_completed(futures):
            results.append(fut.result())
            on_done()
    except BaseException:  # Ctrl-C, SIGTERM, an error: stop now, not after the sensors under way
        workers = list((getattr(pool, "_processes", None) or {}).values())  # private, the only handle; shutdown clears it
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in workers:
            proc.terminate()
        raise
    pool.shutdown()
    return results


def _run_dask(jobs: list[SensorJob], scheduler: Any, on_done: Callable[[], None]) -> list[dict[str, Any]]:
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError as exc:
        raise UsageError(
            "--scheduler needs Dask distributed: pip install 'inertia-cli[dask]'"
        ) from exc
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout="10s") if own else scheduler
    except OSError as exc:
        raise UsageError(f"--scheduler {scheduler}: cannot connect to the Dask scheduler: {exc}") from exc
    try:
        futures = client.map(qualify_sensor, jobs, pure=False)
        results = []
        for fut in dask_completed(futures):
            results.append(fut.result())
            on_done()
        return results
    finally:
        if own:
            client.close()


def lot_exit_code(sensors: Sequence[dict[str, Any]]) -> ExitCode:
    """0 when every sensor passes (marginal included unless the spec makes it a failure), 3 when
    every sensor is an error (nothing could be qualified), 1 otherwise."""
    statuses = [s["status"] for s in sensors]
    if statuses and all(st == "error" for st in statuses):
        return ExitCode.INPUT_DATA
    if any(st in ("fail", "error") for st in statuses):
        return ExitCode.CHECK_FAILED
    return ExitCode.OK


def _unique_ids(sensors: list[dict[str, Any]]) -> None:
    """Make sensor ids unique: a shared id gets the file name (without suffix), then the path."""
    def dupes() -> set[str]:
        seen: dict[str, int] = {}
        for s in sensors:
            seen[s["id"]] = seen.get(s["id"], 0) + 1
        return {k for k, n in seen.items() if n > 1}

    shared = dupes()
    for s in sensors:
        if s["id"] in shared and s["id"] != _sensor_id_from_path(s["file"]):
            s["id"] = f"{s['id']} [{_sensor_id_from_path(s['file'])}]"
    shared = dupes()
    for s in sensors:
        if s["id"] in shared:
            s["id"] = f"{s['id']} ({s['file']})"


def qualify_lot(
    inputs: Sequence[str | os.PathLike[str]],
    spec: QualificationSpec,
    *,
    seed: int,
    workers: int | None = None,
    scheduler: Any = None,
    keep_curves: bool = True,
    command: str | None = None,
    progress: Any = None,
    read_options: dict[str, Any] | None = None,
    outliers: str = "keep",
) -> dict[str, Any]:
    """Qualify every recording found in ``inputs`` against ``spec``; return ``inertia.qualify/1``.

    Parameters
    ----------
    inputs
        Files, folders and glob patterns (:func:`discover_inputs`).
    spec
        The parsed spec (:func:`~inertia_cli.lot.spec.load_spec`).
    seed
        The lot seed; each sensor's seed is :func:`sensor_seed` of it.
    workers
        Local worker processes (default: all cores; 1 runs in this process).
    scheduler
        A Dask scheduler address (``"tcp://host:8786"``) or a ``distributed.Client``; when
        given, jobs run on that cluster instead (the files must be readable there by path).
    keep_curves
        Keep each sensor's Allan deviation curves (needed for the HTML report's plots).
    command
        The command line, recorded for the report.
    progress
        An object with ``advance(k)`` (e.g. :class:`~inertia_cli.report.progress.Progress`).
    read_options
        Keyword arguments of :func:`inertia_cli.io.read_recording` for every file (``columns``,
        ``gyro_unit``, ``accel_unit``, ``rate_hz``, ``datasets``); gaps are always kept.
    outliers
        ``keep`` or ``remove``: what the fit does with the samples the health screen flags
        (:func:`inertia_cli.health.screen_for_fit`).
    """
    paths = discover_inputs(inputs)
    jobs = []
    for p in paths:
        try:
            digest = file_sha256(p)
        except OSError:
            digest = "0" * 64  # unreadable: the job reports the read error
        jobs.append(SensorJob(os.fspath(p), digest, sensor_seed(seed, digest), spec, keep_curves,
                              tuple(sorted((read_options or {}).items())), outliers))

    if progress is not None and getattr(progress, "total", 0) is None:
        progress.total = len(jobs)

    def done() -> None:
        if progress is not None:
            progress.advance(1)

    sensors = _run_jobs(jobs, workers=workers, scheduler=scheduler, on_done=done)
    sensors.sort(key=lambda s: (s["id"], s["file"]))
    _unique_ids(sensors)
    sensors.sort(key=lambda s: (s["id"], s["file"]))
    counts = {k: sum(s["status"] == k for s in sensors) for k in ("pass", "marginal", "fail", "error")}
    code = lot_exit_code(sensors)
    return {
        "schema": SCHEMA,
        "tool": {"name": "inertia", "version": __version__},
        "command": command,
        "seed": int(seed),
        "spec": spec.to_dict(),
        "status": {0: "pass", 1: "fail", 3: "error"}[int(code)],
        "exit_code": int(code),
        "counts": {"sensors": len(sensors), **counts},
        "sensors": sensors,
        "lot": {"outlier_threshold": spec.outlier_threshold,
                "coefficients": lot_statistics(sensors, spec.outlier_threshold)},
    }
