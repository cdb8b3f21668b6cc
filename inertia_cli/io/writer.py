"""Writing recordings: :func:`open_recording_writer` (streaming) and :func:`write_hdf5`.

Every file goes through :func:`inertia_cli.io.output.atomic_output`: nothing is overwritten
without ``force``, and a failed or interrupted write leaves no partial file.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputDataError, UsageError
from ..model import ALL_CHANNELS, Recording, RecordingMeta
from .output import atomic_output, check_writable
from .validate import GAP_FACTOR

__all__ = ["RecordingWriter", "open_recording_writer", "write_hdf5", "output_format"]

#: Samples per chunk when :func:`write_hdf5` streams a whole recording.
_WRITE_CHUNK = 1 << 20


def output_format(path: str | os.PathLike[str]) -> str:
    """``"hdf5"`` for .h5/.hdf5, ``"csv"`` for .csv/.txt, ``"csv.gz"`` for .csv.gz/.txt.gz."""
    name = Path(path).name.lower()
    if name.endswith((".h5", ".hdf5")):
        return "hdf5"
    if name.endswith((".csv", ".txt")):
        return "csv"
    if name.endswith((".csv.gz", ".txt.gz")):
        return "csv.gz"
    raise UsageError(f"{path}: unsupported output file type; expected .h5, .hdf5, .csv or .csv.gz")


class RecordingWriter:
    """Streaming recording writer; use as ``with open_recording_writer(...) as w: w.append(t, chunks)``.

    Attributes
    ----------
    n_samples : int
        Samples appended so far.
    n_gaps : int
        Intervals longer than 1.5 nominal sample intervals seen so far (stored as the HDF5
        attribute ``gap_count`` so that the file reads back with its gaps allowed).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        channel_names: Sequence[str],
        sample_rate_hz: float,
        *,
        meta: RecordingMeta | None = None,
        force: bool = False,
    ) -> None:
        self.path = Path(path)
        self.format = output_format(self.path)
        names = list(channel_names)
        bad = [n for n in names if n not in ALL_CHANNELS]
        if bad or not names or len(set(names)) != len(names):
            raise UsageError(
                f"{self.path}: channel names {names!r}; expected distinct names among {', '.join(ALL_CHANNELS)}"
            )
        self.channel_names = [n for n in ALL_CHANNELS if n in names]
        fs = float(sample_rate_hz)
        if not (math.isfinite(fs) and fs > 0):
            raise UsageError(f"{self.path}: sample_rate_hz={sample_rate_hz!r}; expected a positive number")
        self.sample_rate_hz = fs
        self.meta = meta or RecordingMeta()
        self.force = force
        self.n_samples = 0
        self.n_gaps = 0
        self._t_last = -math.inf
        self._backend: Any = None
        self._stack: ExitStack | None = None
        check_writable(self.path, force=force)

    def __enter__(self) -> RecordingWriter:
        stack = ExitStack()
        tmp = stack.enter_context(atomic_output(self.path, force=self.force))
        try:
            if self.format == "hdf5":
                from .hdf5 import Hdf5RecordingWriter

                self._backend = Hdf5RecordingWriter(tmp, self.channel_names, self.sample_rate_hz, self.meta)
            else:
                from .csv import CsvRecordingWriter

                self._backend = CsvRecordingWriter(
                    tmp, self.channel_names, self.sample_rate_hz, self.meta, compress=self.format == "csv.gz"
                )
        except BaseException as exc:
            stack.__exit__(type(exc), exc, exc.__traceback__)
            raise
        self._stack = stack
        return self

    def append(
        self, time_s: NDArray[np.float64] | None, channels: Mapping[str, NDArray[np.float64]]
    ) -> None:
        """Append a chunk: ``time_s`` (k,) [s] (``None``: uniform from the sample rate) and
        ``{name: (k,) SI values}`` for every channel of the writer."""
        if self._backend is None:
            raise RuntimeError("RecordingWriter.append() outside its with-block")
        missing = [n for n in self.channel_names if n not in channels]
        extra = [n for n in channels if n not in self.channel_names]
        if missing or extra:
            raise InputDataError(f"{self.path}: append() got channels {sorted(channels)}; expected {self.channel_names}")
        cols = {n: np.ascontiguousarray(channels[n], dtype=np.float64) for n in self.channel_names}
        k = next(iter(cols.values())).shape[0]
        if time_s is None:
            t = (self.n_samples + np.arange(k, dtype=np.float64)) / self.sample_rate_hz
        else:
            t = np.ascontiguousarray(time_s, dtype=np.float64)
        for n, a in [("time_s", t), *cols.items()]:
            if a.shape != (k,):
                raise InputDataError(f"{self.path}: append(): {n} has shape {a.shape}, expected ({k},)")
        if k == 0:
            return
        dt = np.diff(np.concatenate(([self._t_last], t)))
        if not np.all(dt > 0):
            i = int(np.argmax(~(dt > 0)))
            raise InputDataError(f"{self.path}: append(): time_s is not strictly increasing at sample {self.n_samples + i}")
        self.n_gaps += int(np.count_nonzero(dt[1 if self.n_samples == 0 else 0 :] > GAP_FACTOR / self.sample_rate_hz))
        self._backend.write(t, cols)
        self.n_samples += k
        self._t_last = float(t[-1])

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> bool | None:
        backend, stack = self._backend, self._stack
        self._backend = self._stack = None
        try:
            if backend is not None:
                if exc_type is not None:
                    backend.abort()  # the temporary file is removed below: skip flushing it
                else:
                    if self.n_gaps and hasattr(backend, "set_attr"):
                        backend.set_attr("gap_count", self.n_gaps)
                    backend.close()
        except BaseException as close_exc:
            if stack is not None:
                stack.__exit__(type(close_exc), close_exc, close_exc.__traceback__)
            raise
        if stack is not None:
            return stack.__exit__(exc_type, exc, tb)
        return None


def open_recording_writer(
    path: str | os.PathLike[str],
    channel_names: Sequence[str],
    sample_rate_hz: float,
    *,
    meta: RecordingMeta | None = None,
    force: bool = False,
) -> RecordingWriter:
    """Open a streaming writer; the format follows the suffix (.h5/.hdf5, .csv, .csv.gz).

    HDF5 gets the canonical ``/imu`` layout; CSV gets ``# key: value`` metadata lines, a header
    ``time_s[s],gyro_x[rad/s],...`` and SI values with round-trip precision. The file appears
    (atomically) when the with-block ends without an exception.

    Raises
    ------
    OutputError
        If ``path`` exists and ``force`` is false, or its folder does not exist (checked now).
    UsageError
        For an unknown suffix, bad channel names or a non-positive sample rate.

    Examples
    --------
    >>> with open_recording_writer("out.h5", ["gyro_z"], 100.0) as w:  # doctest: +SKIP
    ...     w.append(time_s, {"gyro_z": rate_rad_s})
    """
    return RecordingWriter(path, channel_names, sample_rate_hz, meta=meta, force=force)


def write_hdf5(recording: Recording, path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Write ``recording`` in the canonical HDF5 layout (atomically); return the path."""
    if output_format(path) != "hdf5":
        raise UsageError(f"{path}: write_hdf5 needs a .h5 or .hdf5 path")
    with open_recording_writer(
        path, recording.channel_names, recording.sample_rate_hz, meta=recording.meta, force=force
    ) as w:
        for s in range(0, recording.n_samples, _WRITE_CHUNK):
            e = s + _WRITE_CHUNK
            w.append(recording.time_s[s:e], {n: a[s:e] for n, a in recording.channels.items()})
    return Path(path)
