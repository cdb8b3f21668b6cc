"""HDF5 recordings: the canonical ``/imu`` layout (read and written) and mapped layouts (read).

Canonical layout (a public format, documented in ``docs/data-format.md``): group ``/imu`` with
``time_s`` and one float64 dataset per present channel (``gyro_x`` ... ``accel_z``, SI values,
attribute ``unit``), group attributes ``format``, ``sample_rate_hz`` and the metadata. Datasets
are chunked and compressed (gzip with byte shuffle, readable by any HDF5 tool).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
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


def _dataset(f: h5py.File, where: str, path: str, label: str) -> h5py.Dataset:
    obj = f.get(path)
    if not isinstance(obj, h5py.Dataset):
        listing = ", ".join(_list_datasets(f)) or "none"
        raise InputDataError(
            f"{where}: no dataset {path!r} for {label}; datasets in the file: {listing}"
        )
    if obj.ndim == 2 and obj.shape[1] == 1:
        pass
    elif obj.ndim != 1:
        raise InputDataError(f"{where}: dataset {path!r} ({label}) has shape {obj.shape}; expected a 1-D dataset")
    if obj.dtype.kind not in "fiu":
        raise InputDataError(f"{where}: dataset {path!r} ({label}) has dtype {obj.dtype}; expected numbers")
    return obj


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
    dsets: dict[str, h5py.Dataset] = {}
    time_ds: h5py.Dataset | None = None
    attrs: dict[str, Any] = {}
    if datasets:
        for key, p in datasets.items():
            ds = _dataset(f, where, p, key)
            if key == "time_s":
                time_ds = ds
            else:
                dsets[key] = ds
        parent = next(iter(dsets.values())).parent if dsets else f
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
    n = dsets[next(iter(dsets))].shape[0]
    for name, ds in [*dsets.items(), *([("time_s", time_ds)] if time_ds is not None else [])]:
        if ds.shape[0] != n:
            raise InputDataError(
                f"{where}: dataset {ds.name} ({name}) has {ds.shape[0]} samples but {next(iter(dsets))} has {n}; "
                "expected equal lengths"
            )
    units: dict[str, UnitSpec] = {}
    for name, ds in dsets.items():
        arg = gyro_unit if channel_kind(name) == "gyro" else accel_unit
        units[name] = choose_unit(name, _unit_attr(ds), arg, where=f"{where}: dataset {ds.name}")
    time_factor = None
    if time_ds is not None:
        time_factor = time_unit_factor(_unit_attr(time_ds), where=f"{where}: dataset {time_ds.name}")
    meta_kw, rate, gap_count = meta_from_attrs(attrs, where=where)
    ordered = [c for c in ALL_CHANNELS if c in dsets]

    def read(ds: h5py.Dataset, s: int, e: int) -> NDArray[np.float64]:
        a = ds[s:e]
        return np.asarray(a.reshape(-1), dtype=np.float64)

    def chunks() -> Iterator[tuple[NDArray[np.float64] | None, dict[str, NDArray[np.float64]]]]:
        try:
            for s in range(0, n, chunk_rows):
                e = min(n, s + chunk_rows)
                t = read(time_ds, s, e) if time_ds is not None else None
                yield t, {c: read(dsets[c], s, e) for c in ordered}
        except OSError as exc:
            raise InputDataError(f"{where}: cannot read the data ({exc})") from None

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
        close=f.close,
    )


# =========================================================================================
# writing
# =========================================================================================


class Hdf5RecordingWriter:
    """Streaming writer of the canonical layout into an (already temporary) file path."""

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
        self._n = 0
        opts: dict[str, Any] = dict(
            shape=(0,),
            maxshape=(None,),
            dtype="<f8",
            chunks=(CHUNK_SAMPLES,),
            compression="gzip",
            compression_opts=GZIP_LEVEL,
            shuffle=True,
        )
        self._ds = {"time_s": g.create_dataset("time_s", **opts)}
        self._ds["time_s"].attrs["unit"] = "s"
        for name in channel_names:
            ds = g.create_dataset(name, **opts)
            ds.attrs["unit"] = SI_UNIT[channel_kind(name)]
            self._ds[name] = ds

    def write(self, time_s: NDArray[np.float64], channels: Mapping[str, NDArray[np.float64]]) -> None:
        k = int(time_s.size)
        end = self._n + k
        for name, ds in self._ds.items():
            ds.resize((end,))
            ds[self._n : end] = time_s if name == "time_s" else channels[name]
        self._n = end

    def set_attr(self, key: str, value: Any) -> None:
        self._g.attrs[key] = value

    def close(self) -> None:
        self._f.close()
