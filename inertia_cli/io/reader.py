"""Reading recordings: :func:`read_recording` and the streaming :class:`RecordingStream`.

A stream opens a CSV or HDF5 file (by suffix), works out the sample rate, converts each chunk
to SI (time in s, gyro rad/s, accel m/s^2; increments multiplied by the sample rate) and feeds
it to the checks of :mod:`inertia_cli.io.validate`. :func:`read_recording` collects the chunks
into a :class:`~inertia_cli.model.Recording`; ``inertia ingest`` streams them into a writer and
``inertia info`` only keeps the statistics, so neither holds a large file in memory twice.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputDataError, UsageError
from ..model import Recording, RecordingMeta
from ..report.progress import Progress
from .columns import RawSource, parse_mapping, resolve_unit
from .validate import MIN_SAMPLES, CheckResult, StreamChecker

__all__ = ["read_recording", "RecordingStream", "input_format", "DEFAULT_CHUNK_ROWS"]

#: Rows parsed per chunk (about 15 MB of float64 for seven columns).
DEFAULT_CHUNK_ROWS = 262_144
#: Relative tolerance between a declared sample rate and the time column.
_RATE_RTOL = 1e-3
_CSV_SUFFIXES = (".csv", ".txt", ".tsv", ".dat")
_HDF5_SUFFIXES = (".h5", ".hdf5")


def input_format(path: str | os.PathLike[str]) -> str:
    """``"csv"`` (also gzip-compressed) or ``"hdf5"`` from the file name; InputDataError otherwise."""
    name = Path(path).name.lower()
    if name.endswith(_HDF5_SUFFIXES):
        return "hdf5"
    base = name[:-3] if name.endswith(".gz") else name
    if base.endswith(_CSV_SUFFIXES):
        return "csv"
    raise InputDataError(
        f"{path}: unsupported file type; expected .csv, .txt, .tsv, .dat (optionally .gz) or .h5, .hdf5"
    )


class RecordingStream:
    """An opened recording, iterated chunk by chunk in SI units.

    Use as a context manager; iterate to get ``(time_s, {channel: values})`` chunks, then call
    :meth:`finish` for the whole-record checks and statistics. The parameters are those of
    :func:`read_recording`, plus ``chunk_rows`` (rows per chunk).

    Attributes
    ----------
    channels : list of str
        Present channels in canonical order.
    sample_rate_hz : float [Hz]
    meta : RecordingMeta
    format : str
        ``"csv"`` or ``"hdf5"``.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        columns: Mapping[str, str] | str | None = None,
        gyro_unit: str | None = None,
        accel_unit: str | None = None,
        rate_hz: float | None = None,
        datasets: Mapping[str, str] | str | None = None,
        allow_gaps: bool = False,
        quiet: bool = True,
        chunk_rows: int = DEFAULT_CHUNK_ROWS,
    ) -> None:
        p = Path(path)
        self.path = p
        if not p.exists():
            raise InputDataError(f"{p}: file not found")
        if p.is_dir():
            raise InputDataError(f"{p}: is a folder; expected a recording file")
        self.format = input_format(p)
        cols = parse_mapping(columns, option="--columns")
        dsets = parse_mapping(datasets, option="--dataset")
        if self.format == "csv" and dsets:
            raise UsageError(f"{p}: --dataset applies to HDF5 input; use --columns for CSV")
        if self.format == "hdf5" and cols:
            raise UsageError(f"{p}: --columns applies to CSV input; use --dataset for HDF5")
        if rate_hz is not None and not (math.isfinite(float(rate_hz)) and float(rate_hz) > 0):
            raise UsageError(f"--rate: {rate_hz!r}; expected a positive sample rate in Hz")
        if gyro_unit is not None:
            resolve_unit("gyro_x", gyro_unit, where="--gyro-unit")
        if accel_unit is not None:
            resolve_unit("accel_x", accel_unit, where="--accel-unit")
        chunk_rows = max(2, int(chunk_rows))
        if self.format == "csv":
            from .csv import open_csv_source

            src = open_csv_source(p, columns=cols, gyro_unit=gyro_unit, accel_unit=accel_unit, chunk_rows=chunk_rows)
        else:
            from .hdf5 import open_hdf5_source

            src = open_hdf5_source(p, datasets=dsets, gyro_unit=gyro_unit, accel_unit=accel_unit, chunk_rows=chunk_rows)
        self._src: RawSource = src
        try:
            self._setup(src, rate_hz, allow_gaps, quiet)
        except BaseException:
            src.close()
            raise

    def _setup(self, src: RawSource, rate_hz: float | None, allow_gaps: bool, quiet: bool) -> None:
        where = src.where
        # peek enough rows to measure the sample interval
        self._peeked: list[tuple[Any, dict[str, Any]]] = []
        n_peek = 0
        while n_peek < 2 * MIN_SAMPLES:
            nxt = next(src.chunks, None)
            if nxt is None:
                break
            self._peeked.append(nxt)
            n_peek += len(next(iter(nxt[1].values())))
        declared = float(rate_hz) if rate_hz is not None else src.rate_hz
        label = "--rate" if rate_hz is not None else "the file's sample_rate_hz"
        self._placeholder_rate = False
        if src.time_factor is None:
            if declared is None:
                raise UsageError(f"{where}: no time column (time_s); give the sample rate with --rate HZ")
            fs = declared
        else:
            t = np.concatenate([c[0] for c in self._peeked]) * src.time_factor if self._peeked else np.empty(0)
            dt = np.diff(t)
            dt = dt[np.isfinite(dt)]
            med = float(np.median(dt)) if dt.size else math.nan
            if med > 0:
                fs_time = float(f"{1.0 / med:.12g}")
                if declared is not None and abs(fs_time - declared) > _RATE_RTOL * declared:
                    raise InputDataError(
                        f"{where}: {label} = {declared:g} Hz does not match the time column "
                        f"(1 / median interval = {fs_time:.9g} Hz); expected agreement within {100 * _RATE_RTOL:g} %"
                    )
                fs = declared if declared is not None else fs_time
            else:  # too few or bad timestamps: the checks below name the problem
                fs = declared if declared is not None else 1.0
                self._placeholder_rate = True
        self.sample_rate_hz = float(fs)
        self.channels = list(src.channels)
        self.units = dict(src.units)
        mk = dict(src.meta_kw)
        input_units = mk.pop("input_units", None) or {c: self.units[c].name for c in self.channels}
        mk.setdefault("source", where)
        self.meta = RecordingMeta(input_units=input_units, **mk)
        self.checker = StreamChecker(
            where,
            self.units,
            self.sample_rate_hz,
            row_name=src.row_name,
            allow_gaps=allow_gaps or src.gap_count > 0,
            time_measured=src.time_factor is not None,
            at_rest=not _is_noise_only(self.meta),
        )
        #: Estimated number of rows (exact for HDF5; None when unknown, e.g. gzip).
        self.total_rows = src.total_rows
        self._progress = Progress(src.total_rows, f"reading {self.path.name}", quiet=quiet)
        self._factors = {
            c: self.units[c].factor * (self.sample_rate_hz if self.units[c].is_increment else 1.0)
            for c in self.channels
        }

    # --- iteration --------------------------------------------------------------------
    def __iter__(self) -> Iterator[tuple[NDArray[np.float64], dict[str, NDArray[np.float64]]]]:
        src = self._src
        row0 = 0

        def raw() -> Iterator[tuple[Any, dict[str, Any]]]:
            yield from self._peeked
            self._peeked = []
            yield from src.chunks

        with self._progress as prog:
            for t_raw, vals in raw():
                k = len(next(iter(vals.values())))
                if t_raw is None:
                    t = (row0 + np.arange(k, dtype=np.float64)) / self.sample_rate_hz
                elif src.time_factor == 1.0:
                    t = t_raw
                else:
                    t = t_raw * src.time_factor
                si = {c: (vals[c] if self._factors[c] == 1.0 else vals[c] * self._factors[c]) for c in self.channels}
                self.checker.update(t, si)
                row0 += k
                prog.advance(k)
                yield t, si

    @property
    def can_read_rows(self) -> bool:
        """Whether :meth:`read_rows` works (HDF5 files)."""
        return self._src.read_rows is not None

    def read_rows(self, start: int, stop: int, channels: list[str] | None = None) -> dict[str, NDArray[np.float64]]:
        """``channels`` (default all) of samples [start, stop) in SI, exactly as the iteration
        converts them."""
        if self._src.read_rows is None:
            raise UsageError(f"{self._src.where}: no random access to this format")
        names = self.channels if channels is None else [c for c in self.channels if c in channels]
        _, vals = self._src.read_rows(start, stop, names)
        return {c: (vals[c] if self._factors[c] == 1.0 else vals[c] * self._factors[c]) for c in names}

    def finish(self) -> CheckResult:
        """Whole-record checks (after iterating): raise our errors or return the statistics."""
        res = self.checker.finish()
        if self._placeholder_rate:
            raise InputDataError(f"{self._src.where}: cannot determine the sample rate from time_s")
        return res

    def close(self) -> None:
        """Stop the reader (its worker threads) and close the file."""
        close_chunks = getattr(self._src.chunks, "close", None)
        if close_chunks is not None:
            close_chunks()
        self._src.close()

    def __enter__(self) -> RecordingStream:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def read_recording(
    path: str | os.PathLike[str],
    *,
    columns: Mapping[str, str] | None = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    rate_hz: float | None = None,
    datasets: Mapping[str, str] | None = None,
    allow_gaps: bool = False,
    quiet: bool = True,
    chunk_rows: int = DEFAULT_CHUNK_ROWS,
) -> Recording:
    """Read a CSV, gzip-compressed CSV or HDF5 recording, validate it and return it in SI.

    Parameters
    ----------
    path : path-like
        ``.csv``, ``.txt``, ``.tsv``, ``.dat`` (each optionally ``.gz``) or ``.h5``/``.hdf5``.
    columns : mapping channel -> column name, optional
        CSV column names for channels (and ``time_s``) that do not use the default names.
    gyro_unit, accel_unit : str, optional
        Units of all gyro / accelerometer channels, when the file does not state them
        (names in ``docs/data-format.md``: ``rad/s deg/s deg/h`` rates, ``rad deg arcsec``
        increments per sample; ``m/s^2 g mg ug`` and the increment ``m/s``).
    rate_hz : float, optional [Hz]
        Sample rate; required when there is no time column.
    datasets : mapping channel -> HDF5 dataset path, optional
        For HDF5 files that do not use the canonical ``/imu`` layout.
    allow_gaps : bool
        Keep sampling gaps (in :attr:`Recording.gaps`) instead of refusing the file.
    quiet : bool
        Hide the progress bar (it is only drawn on a terminal anyway).
    chunk_rows : int
        Rows parsed at a time.

    Returns
    -------
    Recording

    Raises
    ------
    InputDataError, UnitError
        Unreadable or malformed file, bad cells, bad timestamps, gaps, stuck or clipped
        channels, implausible units (exit code 3).
    InsufficientDataError
        Fewer than :data:`~inertia_cli.io.validate.MIN_SAMPLES` samples (exit code 4).
    UsageError
        Contradictory options, or no time column and no ``rate_hz`` (exit code 2).

    Examples
    --------
    >>> rec = read_recording("fixtures/recordings/static_imu_bench.csv")  # doctest: +SKIP
    >>> rec.channel_names
    ('gyro_x', 'gyro_y', 'gyro_z', 'accel_x', 'accel_y', 'accel_z')
    """
    with RecordingStream(
        path,
        columns=columns,
        gyro_unit=gyro_unit,
        accel_unit=accel_unit,
        rate_hz=rate_hz,
        datasets=datasets,
        allow_gaps=allow_gaps,
        quiet=quiet,
        chunk_rows=chunk_rows,
    ) as stream:
        # Copy each chunk into preallocated arrays (sized from the row estimate, grown by
        # half when short) so that peak memory is the recording plus one chunk.
        names = ["time_s", *stream.channels]
        bufs: dict[str, NDArray[np.float64]] = {}
        n = 0
        for t, vals in stream:
            k = int(t.size)
            if not bufs:
                cap = max(k, int(1.05 * (stream.total_rows or 0)) + 1)
                bufs = {c: np.empty(cap, dtype=np.float64) for c in names}
            if n + k > bufs["time_s"].size:
                cap = max(n + k, int(1.5 * bufs["time_s"].size))
                for c in names:
                    grown = np.empty(cap, dtype=np.float64)
                    grown[:n] = bufs[c][:n]
                    bufs[c] = grown
            bufs["time_s"][n : n + k] = t
            for c in stream.channels:
                bufs[c][n : n + k] = vals[c]
            n += k
        res = stream.finish()
        meta = stream.meta
    channels = {c: bufs[c][:n] for c in stream.channels}
    return Recording(bufs["time_s"][:n], channels, res.sample_rate_hz, meta, res.gaps)


def _is_noise_only(meta: RecordingMeta) -> bool:
    """True for files marked noise-only (no gravity, no Earth rate) by ``inertia synth``."""
    flag = meta.attributes.get("noise_only", 0)
    return str(flag).strip().lower() in ("1", "true", "yes")
