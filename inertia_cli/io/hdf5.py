"""HDF5 recordings: the canonical ``/imu`` layout (read and written) and mapped layouts (read).

Canonical layout (a public format, documented in ``docs/data-format.md``): group ``/imu`` with
``time_s`` and one float64 dataset per present channel (``gyro_x`` ... ``accel_z``, SI values,
attribute ``unit``), group attributes ``format``, ``sample_rate_hz`` and the metadata. Datasets
are chunked and compressed (byte shuffle + deflate, the standard filters every HDF5 tool reads).
"""

from __future__ import annotations

import os
import re
import struct
import zlib

try:  # ISA-L: the same deflate streams as zlib, several times faster (see _deflate)
    from isal import isal_zlib as _isal_zlib
except ImportError:  # pragma: no cover - isal is a dependency; zlib is the fallback
    _isal_zlib = None  # type: ignore[assignment]
from collections import deque
from collections.abc import Iterator, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from numpy.typing import NDArray

from ..errors import InertiaWarning, InputDataError
from ..model import ALL_CHANNELS, SI_UNIT, RecordingMeta, channel_kind
from .columns import RawSource, UnitSpec, choose_unit, time_unit_factor
from .meta import FORMAT_NAME, attr_text, meta_from_attrs, meta_to_attrs

__all__ = ["open_hdf5_source", "Hdf5RecordingWriter", "GROUP", "CHUNK_SAMPLES"]

#: The canonical group.
GROUP = "imu"
#: Samples per HDF5 chunk of every dataset (512 KiB of float64).
CHUNK_SAMPLES = 65536
#: gzip level used by the writer (1: fastest; float64 noise compresses little more at 9).
GZIP_LEVEL = 1


def _list_datasets(f: h5py.File) -> list[str]:
    found: list[str] = []

    def visit(name: str, obj: Any) -> None:
        if isinstance(obj, h5py.Dataset) and len(found) < 30:
            found.append("/" + name)

    f.visititems(visit)
    return found


_COLUMN = re.compile(r"^(?P<path>.*?)\[(?P<col>\d+)\]$")


def _dataset(f: h5py.File, where: str, path: str, label: str) -> tuple[h5py.Dataset, int | None]:
    """The dataset at ``path`` and, for ``/path[k]``, the column k of a 2-D (n, m) dataset."""
    col: int | None = None
    m = _COLUMN.match(path)
    if m and not isinstance(f.get(path), h5py.Dataset):
        path, col = m.group("path"), int(m.group("col"))
    obj = f.get(path)
    if not isinstance(obj, h5py.Dataset):
        listing = ", ".join(_list_datasets(f)) or "none"
        raise InputDataError(
            f"{where}: no dataset {path!r} for {label}; datasets in the file: {listing}"
        )
    if col is not None:
        if obj.ndim != 2 or col >= obj.shape[1]:
            raise InputDataError(
                f"{where}: {path}[{col}] ({label}): dataset has shape {obj.shape}; expected (n, m) with m > {col}"
            )
    elif obj.ndim == 2 and obj.shape[1] == 1:
        col = 0
    elif obj.ndim != 1:
        raise InputDataError(
            f"{where}: dataset {path!r} ({label}) has shape {obj.shape}; expected a 1-D dataset "
            f"(or pick a column: {path}[0])"
        )
    if obj.dtype.kind not in "fiu":
        raise InputDataError(f"{where}: dataset {path!r} ({label}) has dtype {obj.dtype}; expected numbers")
    return obj, col


def _unit_attr(ds: h5py.Dataset) -> str | None:
    for key in ("unit", "units"):
        if key in ds.attrs:
            return attr_text(ds.attrs[key])
    return None


def open_hdf5_source(
    path: Path,
    *,
    datasets: Mapping[str, str] | None,
    gyro_unit: str | None,
    accel_unit: str | None,
    chunk_rows: int,
) -> RawSource:
    """Open ``path`` (canonical layout, or the ``datasets`` mapping) as a :class:`RawSource`."""
    where = str(path)
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise InputDataError(f"{where}: not a readable HDF5 file ({exc})") from None
    try:
        return _open(f, where, datasets, gyro_unit, accel_unit, chunk_rows)
    except RuntimeError as exc:  # h5py: "Special link traversal failed (too many links)"
        f.close()
        raise InputDataError(f"{where}: cannot follow the links of the HDF5 file ({exc}); "
                             "expected datasets, not a soft-link loop or a broken link") from None
    except BaseException:
        f.close()
        raise


def _open(
    f: h5py.File,
    where: str,
    datasets: Mapping[str, str] | None,
    gyro_unit: str | None,
    accel_unit: str | None,
    chunk_rows: int,
) -> RawSource:
    dsets: dict[str, tuple[h5py.Dataset, int | None]] = {}
    time_ds: tuple[h5py.Dataset, int | None] | None = None
    attrs: dict[str, Any] = {}
    if datasets:
        for key, p in datasets.items():
            ds = _dataset(f, where, p, key)
            if key == "time_s":
                time_ds = ds
            else:
                dsets[key] = ds
        parent = next(iter(dsets.values()))[0].parent if dsets else f
        attrs = dict(parent.attrs)
        if not dsets:
            raise InputDataError(f"{where}: the --dataset mapping names no channel; expected e.g. gyro_x=/path")
    else:
        g = f.get(GROUP)
        if not isinstance(g, h5py.Group):
            listing = ", ".join(_list_datasets(f)) or "none"
            raise InputDataError(
                f"{where}: no /{GROUP} group (the canonical layout); datasets in the file: {listing}; "
                "map them with --dataset gyro_x=/path/to/data"
            )
        attrs = dict(g.attrs)
        for name in ALL_CHANNELS:
            if name in g:
                dsets[name] = _dataset(f, where, f"/{GROUP}/{name}", name)
        if "time_s" in g:
            time_ds = _dataset(f, where, f"/{GROUP}/time_s", "time_s")
        other = sorted(set(g.keys()) - set(ALL_CHANNELS) - {"time_s"})
        if other:
            import warnings

            warnings.warn(f"{where}: ignoring /{GROUP} member(s) {', '.join(other)}", InertiaWarning, stacklevel=4)
        if not dsets:
            raise InputDataError(
                f"{where}: /{GROUP} holds no channel dataset; expected some of {', '.join(ALL_CHANNELS)}"
            )
    n = dsets[next(iter(dsets))][0].shape[0]
    for name, (ds, _) in [*dsets.items(), *([("time_s", time_ds)] if time_ds is not None else [])]:
        if ds.shape[0] != n:
            raise InputDataError(
                f"{where}: dataset {ds.name} ({name}) has {ds.shape[0]} samples but {next(iter(dsets))} has {n}; "
                "expected equal lengths"
            )
    units: dict[str, UnitSpec] = {}
    for name, (ds, _) in dsets.items():
        arg = gyro_unit if channel_kind(name) == "gyro" else accel_unit
        units[name] = choose_unit(name, _unit_attr(ds), arg, where=f"{where}: dataset {ds.name}")
    time_factor = None
    if time_ds is not None:
        time_factor = time_unit_factor(_unit_attr(time_ds[0]), where=f"{where}: dataset {time_ds[0].name}")
    meta_kw, rate, gap_count = meta_from_attrs(attrs, where=where)
    ordered = [c for c in ALL_CHANNELS if c in dsets]

    from .hdf5_chunks import FastDataset

    try:
        fd: int | None = os.open(f.filename, os.O_RDONLY)
    except OSError:  # pragma: no cover - h5py opened it, so can we
        fd = None
    fast: dict[str, FastDataset | None] = {}
    for name, src in [*dsets.items(), *([("time_s", time_ds)] if time_ds is not None else [])]:
        ds, col = src  # type: ignore[misc]
        fast[name] = FastDataset.open(ds, fd) if fd is not None and col is None else None
    names = ([("time_s", time_ds)] if time_ds is not None else []) + [(c, dsets[c]) for c in ordered]

    def read(name: str, src: tuple[h5py.Dataset, int | None], s: int, e: int) -> NDArray[np.float64]:
        ds, col = src
        a = ds[s:e] if col is None else ds[s:e, col]
        return np.asarray(a, dtype=np.float64)

    def submit(s: int, e: int) -> list[Any]:
        out: list[Any] = []
        for name, src in names:
            fr = fast[name]
            out.append(fr.submit(s, e) if fr is not None else None)
        return out

    def gather(s: int, e: int, futs: list[Any]) -> tuple[NDArray[np.float64] | None, dict[str, NDArray[np.float64]]]:
        vals: dict[str, NDArray[np.float64]] = {}
        for (name, src), fu in zip(names, futs):
            fr = fast[name]
            vals[name] = fr.gather(s, e, fu) if fr is not None else read(name, src, s, e)  # type: ignore[arg-type]
        t = vals.pop("time_s", None)
        return t, vals

    def read_rows(s: int, e: int, only: list[str] | None = None) -> tuple[None, dict[str, NDArray[np.float64]]]:
        """Channels ``only`` (default all) of rows [s, e) in the file's units (random access, for
        passes after the first; the last decoded chunks are kept)."""
        try:
            want = [(name, src) for name, src in names if name != "time_s" and (only is None or name in only)]
            futs = [fast[nm].submit(s, e, cache=True) if fast[nm] is not None else None for nm, _ in want]  # type: ignore[union-attr]
            out = {nm: (fast[nm].gather(s, e, fu, cache=True) if fast[nm] is not None else read(nm, src, s, e))  # type: ignore[union-attr]
                   for (nm, src), fu in zip(want, futs)}
            return None, out
        except OSError as exc:
            raise InputDataError(f"{where}: cannot read the data ({exc})") from None

    def chunks() -> Iterator[tuple[NDArray[np.float64] | None, dict[str, NDArray[np.float64]]]]:
        try:
            pending = submit(0, min(n, chunk_rows)) if n > 0 else None
            for s in range(0, n, chunk_rows):
                e = min(n, s + chunk_rows)
                futs = pending
                nxt = e
                # start decoding the next block while this one is being used
                pending = submit(nxt, min(n, nxt + chunk_rows)) if nxt < n else None
                yield gather(s, e, futs)  # type: ignore[arg-type]
        except OSError as exc:
            raise InputDataError(f"{where}: cannot read the data ({exc})") from None

    def close() -> None:
        f.close()
        if fd is not None:
            os.close(fd)

    return RawSource(
        where=where,
        kind="hdf5",
        channels=ordered,
        units=units,
        time_factor=time_factor,
        rate_hz=rate,
        meta_kw=meta_kw,
        gap_count=gap_count,
        total_rows=int(n),
        row_name=lambda r: f"sample {r}",
        chunks=chunks(),
        close=close,
        read_rows=read_rows,
    )


# =========================================================================================
# writing
# =========================================================================================


class Hdf5RecordingWriter:
    """Streaming writer of the canonical layout into an (already temporary) file path.

    Datasets declare the standard filter pipeline (byte shuffle, then deflate), so every HDF5
    reader decodes them. The writer fills whole chunks itself and compresses them in a thread
    pool (``zlib`` releases the GIL, so compression overlaps parsing), then stores them with
    ``write_direct_chunk`` (see :func:`_compress_chunk`).
    """

    def __init__(
        self, tmp_path: Path, channel_names: list[str], sample_rate_hz: float, meta: RecordingMeta
    ) -> None:
        self.channel_names = channel_names
        self._f = h5py.File(tmp_path, "w")
        g = self._f.create_group(GROUP)
        g.attrs["format"] = FORMAT_NAME
        g.attrs["sample_rate_hz"] = float(sample_rate_hz)
        for k, v in meta_to_attrs(meta).items():
            g.attrs[k] = v
        self._g = g
        self._n = 0  # samples received
        self._n_chunks = 0  # whole chunks handed to the pool
        opts: dict[str, Any] = dict(
            shape=(0,),
            maxshape=(None,),
            dtype="<f8",
            chunks=(CHUNK_SAMPLES,),
            compression="gzip",
            compression_opts=GZIP_LEVEL,
            shuffle=True,
        )
        self._names = ["time_s", *channel_names]
        self._ds = {name: g.create_dataset(name, **opts) for name in self._names}
        self._ds["time_s"].attrs["unit"] = "s"
        for name in channel_names:
            self._ds[name].attrs["unit"] = SI_UNIT[channel_kind(name)]
        self._buf = {name: np.empty(CHUNK_SAMPLES, dtype="<f8") for name in self._names}
        self._fill = 0
        self._pool = ThreadPoolExecutor(max_workers=max(1, min(4, os.cpu_count() or 1)))
        self._pending: deque[tuple[str, int, Future[bytes]]] = deque()

    def write(self, time_s: NDArray[np.float64], channels: Mapping[str, NDArray[np.float64]]) -> None:
        k = int(time_s.size)
        src = {"time_s": time_s, **channels}
        pos = 0
        while pos < k:
            take = min(CHUNK_SAMPLES - self._fill, k - pos)
            for name in self._names:
                self._buf[name][self._fill : self._fill + take] = src[name][pos : pos + take]
            self._fill += take
            pos += take
            if self._fill == CHUNK_SAMPLES:
                self._submit_chunk()
        self._n += k

    def _submit_chunk(self) -> None:
        idx = self._n_chunks
        for name in self._names:
            data = self._buf[name]  # handed to the pool whole; a fresh buffer takes its place
            self._buf[name] = np.empty(CHUNK_SAMPLES, dtype="<f8")
            fut = self._pool.submit(_compress_chunk, data, name == "time_s")
            self._pending.append((name, idx, fut))
        self._n_chunks += 1
        self._fill = 0
        while len(self._pending) > 4 * len(self._names):  # bound the memory in flight
            self._store_one()

    def _store_one(self) -> None:
        name, idx, fut = self._pending.popleft()
        ds = self._ds[name]
        end = (idx + 1) * CHUNK_SAMPLES
        if ds.shape[0] < end:  # grow by half (close() cuts the extent to the samples written)
            ds.resize((max(end, ds.shape[0] + ds.shape[0] // 2 // CHUNK_SAMPLES * CHUNK_SAMPLES),))
        ds.id.write_direct_chunk((idx * CHUNK_SAMPLES,), fut.result())

    def set_attr(self, key: str, value: Any) -> None:
        self._g.attrs[key] = value

    def abort(self) -> None:
        """Drop pending work and close the file (its content is being discarded)."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pending.clear()
        self._f.close()

    def close(self) -> None:
        try:
            while self._pending:
                self._store_one()
            for ds in self._ds.values():
                ds.resize((self._n,))
            if self._fill:  # the last, partial chunk (padded with zeros, cut by the extent)
                idx = self._n_chunks
                for name in self._names:
                    buf = self._buf[name]
                    buf[self._fill :] = 0.0
                    self._ds[name].id.write_direct_chunk(
                        (idx * CHUNK_SAMPLES,), _compress_chunk(buf, name == "time_s", self._fill)
                    )
        finally:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._f.close()


#: Byte planes whose order-0 entropy estimate exceeds this [bit/byte] are stored, not coded:
#: Huffman coding would save less than (8 - 7.5) / 8 = 6 % of them.
_STORE_ENTROPY_BITS = 7.5
_LOG2 = np.log2(np.arange(1, 4097, dtype=np.float64))


def _plane_entropy_bits(plane: NDArray[np.uint8]) -> float:
    """Order-0 entropy [bit/byte] of a byte plane, estimated on at most 4096 bytes."""
    sample = plane[:: max(1, plane.size // 4096)][:4096]
    counts = np.bincount(sample, minlength=256)
    counts = counts[counts > 0]
    n = int(sample.size)
    return float(np.log2(n) - float((counts * _LOG2[counts - 1]).sum()) / n)


def _compress_chunk(data: NDArray[np.float64], smooth: bool, valid: int | None = None) -> bytes:
    """One chunk through the HDF5 shuffle filter, then as a zlib stream (the deflate filter).

    The time axis (``smooth``) is deflated at level 1. For channels, each of the 8 byte planes
    of the shuffled chunk is deflated (nearly constant planes), Huffman-coded (sign, exponent,
    high-mantissa planes) or, when it is noise-like, written as stored deflate blocks: the stream stays standard zlib, decoded
    by every HDF5 reader, at a fraction of the CPU time of compressing random bytes.
    """
    planes = np.ascontiguousarray(data.view(np.uint8).reshape(-1, 8).T)
    if smooth:
        return _deflate(planes.tobytes())
    valid = data.size if valid is None else valid  # samples after ``valid`` are padding
    out = [b"\x78\x01"]  # zlib header: deflate, 32 KiB window, fastest
    adler = 1
    for plane in planes:
        adler = zlib.adler32(plane.tobytes(), adler)
        for seg in (plane[:valid], plane[valid:]):
            if seg.size:
                out.append(_deflate_segment(seg))
    out.append(b"\x01\x00\x00\xff\xff")  # final, empty stored block
    out.append(struct.pack(">I", adler & 0xFFFFFFFF))
    return b"".join(out)


def _deflate_segment(seg: NDArray[np.uint8]) -> bytes:
    """Non-final deflate blocks, ending byte aligned, coding ``seg`` by its entropy."""
    raw = seg.tobytes()
    bits = _plane_entropy_bits(seg)
    if bits > _STORE_ENTROPY_BITS:  # stored blocks (BFINAL=0, BTYPE=00)
        parts = []
        for i in range(0, len(raw), 65535):
            blk = raw[i : i + 65535]
            parts.append(struct.pack("<BHH", 0, len(blk), len(blk) ^ 0xFFFF))
            parts.append(blk)
        return b"".join(parts)
    if _isal_zlib is not None:  # ISA-L level 1: 3-20x faster than zlib, the same standard stream
        co = _isal_zlib.compressobj(1, _isal_zlib.DEFLATED, -15)
        return co.compress(raw) + co.flush(_isal_zlib.Z_SYNC_FLUSH)
    # nearly constant planes have runs worth matching; the others only need coding
    strategy = zlib.Z_DEFAULT_STRATEGY if bits < 2.0 else zlib.Z_HUFFMAN_ONLY
    co = zlib.compressobj(GZIP_LEVEL, zlib.DEFLATED, -15, 8, strategy)
    return co.compress(raw) + co.flush(zlib.Z_SYNC_FLUSH)


def _deflate(raw: bytes) -> bytes:
    """A zlib stream of ``raw`` (ISA-L's fastest level when available, else zlib level 1)."""
    if _isal_zlib is not None:
        return _isal_zlib.compress(raw, 1)
    return zlib.compress(raw, GZIP_LEVEL)
