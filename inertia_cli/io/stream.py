"""One validated pass over a recording, shared by every statistic that reads whole channels.

:class:`ChunkStream` opens a recording file (or wraps an in-memory
:class:`~inertia_cli.model.Recording`) and yields :class:`Chunk` objects: SI values of every
channel for consecutive sample ranges, checked by :mod:`inertia_cli.io.validate` as they pass,
optionally *overlapping* the previous chunk by ``overlap`` samples (for windowed statistics
such as Welch segments). Accumulators - objects with ``update(chunk)`` and ``finish(stream)`` -
plug into one pass with :func:`run_pass`, so memory stays one chunk (plus what each
accumulator keeps) whatever the length of the record.

After the pass, :meth:`ChunkStream.read_rates` gives random access to any range of samples
(HDF5 files and in-memory recordings; not CSV), for the statistics that need a second look at
distant parts of the record (the long taus of the Allan deviation).

Example::

    with ChunkStream("rec.h5", chunk_rows=1 << 18) as st:
        acc = MyAccumulator(st.channels, st.sample_rate_hz)
        checks = run_pass(st, [acc])        # raises the reader's errors (exit 3 / 4)
        result = acc.finish(st)
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import InputDataError, UsageError
from ..model import Recording, RecordingMeta
from .reader import RecordingStream
from .validate import CheckResult

__all__ = ["Chunk", "ChunkStream", "Accumulator", "run_pass", "open_chunks", "STREAM_CHUNK_ROWS"]

#: New samples per chunk of a pass (1 MiB per channel: small next to the accumulators' budgets).
STREAM_CHUNK_ROWS = 1 << 17


@dataclass(frozen=True)
class Chunk:
    """Consecutive samples of every channel, in SI units.

    Attributes
    ----------
    start : int
        Record index of the first sample in the arrays.
    new : int
        Position in the arrays of the first sample no earlier chunk held (``0`` without
        overlap; the samples before it repeat the end of the previous chunk).
    time_s : (k,) float64 [s]
    channels : dict of str -> (k,) float64 [SI]
    """

    start: int
    new: int
    time_s: NDArray[np.float64]
    channels: dict[str, NDArray[np.float64]]

    @property
    def stop(self) -> int:
        """Record index one past the last sample."""
        return self.start + int(self.time_s.shape[0])

    def rates(self, names: Sequence[str]) -> NDArray[np.float64]:
        """The new samples of ``names`` as one (C, k_new) array."""
        return np.stack([self.channels[c][self.new :] for c in names])


class Accumulator(Protocol):
    """A statistic computed over a pass: ``update`` per chunk, then ``finish``."""

    def update(self, chunk: Chunk) -> None: ...

    def finish(self, stream: ChunkStream) -> Any: ...


class ChunkStream:
    """A recording iterated in validated chunks (see the module docstring).

    Parameters
    ----------
    source : path or Recording
        A file read with the options of :func:`~inertia_cli.io.read_recording`, or a recording
        already in memory (chunks are views of its arrays; the checks already ran).
    chunk_rows : int
        New samples per chunk.
    overlap : int
        Samples of the previous chunk repeated at the start of each chunk.
    **read_options
        ``columns``, ``gyro_unit``, ``accel_unit``, ``rate_hz``, ``datasets``, ``allow_gaps``,
        ``quiet`` (files only).

    Attributes
    ----------
    channels : list of str
        Present channels, canonical order.
    sample_rate_hz : float [Hz]
    n_samples : int or None
        Exact for HDF5 files and recordings; None when the file does not say (CSV).
    meta : RecordingMeta
    path : Path or None
    random_access : bool
        Whether :meth:`read_rates` works (HDF5, Recording).
    """

    def __init__(self, source: str | os.PathLike[str] | Recording, *, chunk_rows: int = STREAM_CHUNK_ROWS,
                 overlap: int = 0, **read_options: Any) -> None:
        if int(chunk_rows) < 2:
            raise UsageError(f"chunk_rows={chunk_rows}: expected at least 2")
        if int(overlap) < 0:
            raise UsageError(f"overlap={overlap}: expected >= 0")
        self.chunk_rows = int(chunk_rows)
        self.overlap = int(overlap)
        self._rec: Recording | None = None
        self._st: RecordingStream | None = None
        if isinstance(source, Recording):
            self._rec = source
            self.channels = list(source.channel_names)
            self.sample_rate_hz = float(source.sample_rate_hz)
            self.n_samples: int | None = source.n_samples
            self.meta: RecordingMeta = source.meta
            self.path = None
            self.format = "memory"
            self.random_access = True
        else:
            self._st = RecordingStream(source, chunk_rows=self.chunk_rows, **read_options)
            self.channels = list(self._st.channels)
            self.sample_rate_hz = float(self._st.sample_rate_hz)
            exact = self._st.format == "hdf5"
            self.n_samples = int(self._st.total_rows) if exact and self._st.total_rows is not None else None
            self.meta = self._st.meta
            self.path = self._st.path
            self.format = self._st.format
            self.random_access = exact and self._st.can_read_rows
        self._result: CheckResult | None = None

    # --- the pass -----------------------------------------------------------------------
    def _raw(self) -> Iterator[tuple[int, NDArray[np.float64], dict[str, NDArray[np.float64]]]]:
        if self._rec is not None:
            rec = self._rec
            for s in range(0, rec.n_samples, self.chunk_rows):
                e = min(rec.n_samples, s + self.chunk_rows)
                yield s, rec.time_s[s:e], {c: rec.channels[c][s:e] for c in self.channels}
            return
        assert self._st is not None
        pos = 0
        for t, vals in self._st:
            yield pos, t, vals
            pos += int(t.shape[0])

    def __iter__(self) -> Iterator[Chunk]:
        tail: tuple[NDArray[np.float64], dict[str, NDArray[np.float64]]] | None = None
        for start, t, vals in self._raw():
            if self.overlap and tail is not None and tail[0].size:
                k = tail[0].size
                t2 = np.concatenate([tail[0], t])
                v2 = {c: np.concatenate([tail[1][c], vals[c]]) for c in self.channels}
                yield Chunk(start - k, k, t2, v2)
                t, vals = t2, v2
            else:
                yield Chunk(start, 0, t, vals)
            if self.overlap:
                k = min(self.overlap, t.shape[0])
                tail = (t[t.shape[0] - k :].copy(), {c: vals[c][vals[c].shape[0] - k :].copy() for c in self.channels})

    def finish(self) -> CheckResult:
        """The whole-record checks after the pass (raise the reader's errors) and their statistics."""
        if self._result is None:
            if self._st is not None:
                self._result = self._st.finish()
                if self.n_samples is not None and self._result.n_samples != self.n_samples:  # pragma: no cover
                    raise InputDataError(f"{self.path}: read {self._result.n_samples} samples, the file declares {self.n_samples}")
                self.n_samples = self._result.n_samples
            else:
                assert self._rec is not None
                self._result = _recording_checks(self._rec)
        return self._result

    def as_recording_header(self) -> Any:
        """An object with ``channel_names`` and ``meta`` (what functions that only read a
        recording's header take, e.g. ``health.declared_units_of``)."""
        from types import SimpleNamespace

        return SimpleNamespace(channel_names=tuple(self.channels), meta=self.meta, sample_rate_hz=self.sample_rate_hz)

    @property
    def gaps(self) -> tuple[Any, ...]:
        return tuple(self.finish().gaps)

    # --- random access ----------------------------------------------------------------------
    def read_rates(self, start: int, stop: int, names: Sequence[str]) -> NDArray[np.float64]:
        """Samples [start, stop) of ``names`` as a (C, stop - start) SI array (after the pass).

        The values are bit for bit those the pass yielded.
        """
        if self._rec is not None:
            return np.stack([self._rec.channels[c][start:stop] for c in names])
        if not self.random_access:
            raise UsageError(f"{self.path}: {self.format} input has no random access; ingest it to HDF5 first")
        assert self._st is not None
        vals = self._st.read_rows(start, stop, list(names))
        return np.stack([vals[c] for c in names])

    def close(self) -> None:
        if self._st is not None:
            self._st.close()

    def __enter__(self) -> ChunkStream:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def _recording_checks(rec: Recording) -> CheckResult:
    from .validate import ChannelStats

    chans = {}
    for c in rec.channel_names:
        st = ChannelStats()
        st.update(np.asarray(rec.channels[c]), 0)
        chans[c] = st
    return CheckResult(n_samples=rec.n_samples, sample_rate_hz=rec.sample_rate_hz, t0_s=float(rec.time_s[0]),
                       t_last_s=float(rec.time_s[-1]), gaps=tuple(rec.gaps), jitter_rms_s=float("nan"),
                       jitter_max_s=float("nan"), channels=chans)


def run_pass(stream: ChunkStream, accumulators: Sequence[Accumulator]) -> CheckResult:
    """Feed every chunk of ``stream`` to every accumulator (one read of the file), then run the
    whole-record checks; returns their statistics. Call each accumulator's ``finish`` after."""
    for chunk in stream:
        for acc in accumulators:
            acc.update(chunk)
    return stream.finish()


def open_chunks(source: str | os.PathLike[str] | Recording, **kw: Any) -> ChunkStream:
    """:class:`ChunkStream` (a function for symmetry with :func:`~inertia_cli.io.read_recording`)."""
    return ChunkStream(source, **kw)
