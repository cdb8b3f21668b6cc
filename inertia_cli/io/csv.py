"""CSV recordings: sniffing (delimiter, decimal comma, header, units), chunked reading, writing.

Reading uses pandas' C parser with explicit float64 dtypes, only the used columns and
``chunk_rows`` rows at a time, so memory stays O(chunk). The rules are in
``docs/data-format.md`` ("CSV").
"""

from __future__ import annotations

import csv as _csv
import gzip
import io
import os
import re
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..errors import InertiaWarning, InputDataError, UnitError
from ..model import ALL_CHANNELS, RecordingMeta, channel_kind
from .columns import TIME_NAMES, RawSource, UnitSpec, choose_unit, parse_header_cell, time_unit_factor
from .meta import FORMAT_NAME, meta_from_attrs, meta_to_attrs

__all__ = ["open_csv_source", "CsvRecordingWriter", "is_gzip_path"]

#: Characters of the file head read to sniff the format.
_HEAD_CHARS = 256 * 1024
#: Data lines used to sniff the delimiter and the decimal mark.
_SNIFF_LINES = 50
_DEC_COMMA = re.compile(r"^\s*[+-]?\d*,\d+([eE][+-]?\d+)?\s*$")
_DEC_POINT = re.compile(r"^\s*[+-]?\d*\.\d+([eE][+-]?\d+)?\s*$")
_DELIM_NAMES = {";": "semicolons", "\t": "tabs", ",": "commas", None: "whitespace"}
_NEWLINE = re.compile(r"\r\n|\r|\n")
_META_LINE = re.compile(r"^#\s*(?P<key>[A-Za-z_][A-Za-z0-9_.-]*)\s*:\s*(?P<value>.*?)\s*$")


def is_gzip_path(path: Path) -> bool:
    return path.suffix.lower() == ".gz"


def _open_text(path: Path) -> TextIO:
    if is_gzip_path(path):
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8-sig", errors="replace", newline="")
    return open(path, encoding="utf-8-sig", errors="replace", newline="")


def _read_head(path: Path) -> tuple[list[str], bool]:
    """First lines of the file (decoded) and whether the whole file was read."""
    try:
        with _open_text(path) as fh:
            head = fh.read(_HEAD_CHARS)
            complete = len(head) < _HEAD_CHARS or fh.read(1) == ""
    except (OSError, EOFError, gzip.BadGzipFile) as exc:
        raise InputDataError(f"{path}: cannot read the file ({exc}); expected a CSV text file") from None
    if "\x00" in head:
        raise InputDataError(f"{path}: contains NUL bytes; expected a CSV text file")
    lines = _NEWLINE.split(head)  # the line ends pandas' C parser accepts
    if not complete:
        lines = lines[:-1]  # the last one may be cut
    return lines, complete


def _split(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return line.split()
    if not line:
        return [""]
    try:
        return next(_csv.reader([line], delimiter=delim))
    except _csv.Error:
        return line.split(delim)


def _sniff_delimiter(where: str, header: str, data: list[str]) -> tuple[str | None, int]:
    """Choose the delimiter: the first of ; TAB , whitespace giving equal field counts."""
    tried = []
    for delim in (";", "\t", ",", None):
        nh = len(_split(header, delim))
        counts = [len(_split(d, delim)) for d in data]
        tried.append((delim, nh, counts))
        if nh >= 2 and all(c == nh for c in counts):
            return delim, nh
    # a single column: no delimiter at all in the header
    if all(nh == 1 for _, nh, _ in tried):
        return ";", 1
    delim, nh, counts = max(tried, key=lambda x: x[1])
    bad = next((i for i, c in enumerate(counts) if c != nh), 0)
    raise InputDataError(
        f"{where}: cannot determine the column delimiter: the header has {nh} fields separated by "
        f"{_DELIM_NAMES[delim]} "
        f"but data line {bad + 1} has {counts[bad] if counts else 0}; expected a consistent delimiter "
        "(comma, semicolon, tab or whitespace)"
    )


def _sniff_decimal(delim: str | None, data: list[str]) -> str:
    if delim == ",":
        return "."
    comma = point = 0
    for line in data:
        for field in _split(line, delim):
            if _DEC_COMMA.match(field):
                comma += 1
            elif _DEC_POINT.match(field):
                point += 1
    return "," if comma > 0 and point == 0 else "."


def _is_number(cell: str, decimal: str) -> bool:
    try:
        float(cell.replace(decimal, ".") if decimal == "," else cell)
    except ValueError:
        return False
    return True


def _pick_columns(
    where: str, names: list[str], columns: Mapping[str, str] | None
) -> tuple[int | None, dict[str, int]]:
    """Return (time column index or None, {channel: column index})."""
    lower = [n.lower() for n in names]
    used: dict[str, int] = {}
    time_idx: int | None = None

    def find(label: str) -> int:
        hits = [i for i, n in enumerate(names) if n == label]
        if not hits:
            hits = [i for i, n in enumerate(lower) if n == label.lower()]
        if not hits:
            raise InputDataError(
                f"{where}: column {label!r} not found; the header has {', '.join(map(repr, names))}"
            )
        if len(hits) > 1:
            raise InputDataError(f"{where}: column {label!r} appears {len(hits)} times in the header")
        return hits[0]

    if columns:
        for key, label in columns.items():
            idx = find(parse_header_cell(label)[0])
            if key == "time_s":
                time_idx = idx
            else:
                used[key] = idx
    if not columns or not used:
        for ch in ALL_CHANNELS:
            if ch not in used and ch in lower:
                used[ch] = find(ch)
    if time_idx is None and not (columns and "time_s" in columns):
        for tn in TIME_NAMES:
            if tn in lower:
                time_idx = find(tn)
                break
    if not used:
        raise InputDataError(
            f"{where}: no channel columns found; the header has {', '.join(map(repr, names))}; expected "
            f"columns named {', '.join(ALL_CHANNELS)} or a --columns mapping such as gyro_x=GyroX"
        )
    taken = {time_idx, *used.values()}
    if len(taken - {None}) != len(used) + (time_idx is not None):
        raise InputDataError(f"{where}: the --columns mapping uses one column for two channels")
    unused = [names[i] for i in range(len(names)) if i not in taken and names[i]]
    if unused:
        warnings.warn(
            f"{where}: ignoring column(s) {', '.join(map(repr, unused))} (not a channel name; map them "
            "with --columns to use them)",
            InertiaWarning,
            stacklevel=4,
        )
    return time_idx, used


def open_csv_source(
    path: Path,
    *,
    columns: Mapping[str, str] | None,
    gyro_unit: str | None,
    accel_unit: str | None,
    chunk_rows: int,
) -> RawSource:
    """Sniff ``path`` and return a :class:`RawSource` that parses it chunk by chunk."""
    where = str(path)
    lines, complete = _read_head(path)
    meta_attrs: dict[str, str] = {}
    header_idx = None
    for i, line in enumerate(lines):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _META_LINE.match(s)
            if m:
                meta_attrs[m.group("key")] = m.group("value")
            continue
        header_idx = i
        break
    if header_idx is None:
        raise InputDataError(f"{where}: no header row; expected a first line naming the columns (time_s, gyro_x, ...)")
    header = lines[header_idx]
    data = [ln for ln in lines[header_idx + 1 :] if ln.strip()][:_SNIFF_LINES]
    delim, n_fields = _sniff_delimiter(where, header, data)
    decimal = _sniff_decimal(delim, data)
    cells = [c.strip() for c in _split(header, delim)]
    if all(_is_number(c, decimal) for c in cells if c):
        raise InputDataError(
            f"{where}: line {header_idx + 1} is numeric ({header.strip()[:60]!r}); expected a header row "
            "naming the columns (time_s, gyro_x, ...)"
        )
    parsed = [parse_header_cell(c) for c in cells]
    names = [p[0] for p in parsed]
    time_idx, used = _pick_columns(where, names, columns)

    units: dict[str, UnitSpec] = {}
    for ch, idx in used.items():
        arg = gyro_unit if channel_kind(ch) == "gyro" else accel_unit
        units[ch] = choose_unit(ch, parsed[idx][1], arg, where=f"{where}: column {cells[idx]!r}")
    time_factor = None
    if time_idx is not None:
        tname, tunit = parsed[time_idx]
        if tname.lower() == "time_s" and tunit not in (None, "s"):
            raise UnitError(f"{where}: column {cells[time_idx]!r} says seconds in its name but {tunit!r} in brackets")
        time_factor = time_unit_factor(tunit, where=f"{where}: column {cells[time_idx]!r}")

    meta_kw, rate, gap_count = meta_from_attrs(meta_attrs, where=where) if meta_attrs else ({}, None, 0)

    total_rows = None
    if not is_gzip_path(path) and data:
        per_line = sum(len(d) + 1 for d in data) / len(data)
        total_rows = max(1, int(os.path.getsize(path) / per_line))
    if complete:
        total_rows = len([ln for ln in lines[header_idx + 1 :] if ln.strip()])

    order = sorted(used.items(), key=lambda kv: kv[1])
    col_of = {ch: idx for ch, idx in order}
    usecols = sorted({*used.values(), *([time_idx] if time_idx is not None else [])})
    skip = header_idx + 1
    read_kw: dict[str, Any] = dict(
        sep=r"\s+" if delim is None else delim,
        decimal=decimal,
        header=None,
        names=list(range(n_fields)),
        index_col=False,  # (no usecols: pandas would then silently accept rows with extra fields)
        skiprows=skip,
        engine="c",
        encoding="utf-8-sig",
        encoding_errors="replace",
        skip_blank_lines=True,
        compression="gzip" if is_gzip_path(path) else None,
        on_bad_lines="error",
    )

    def row_name(r: int) -> str:
        return f"line {skip + r + 1}"

    def chunks() -> Iterator[tuple[NDArray[np.float64] | None, dict[str, NDArray[np.float64]]]]:
        try:
            reader = pd.read_csv(path, dtype={i: np.float64 for i in usecols}, chunksize=chunk_rows, **read_kw)
        except pd.errors.EmptyDataError:
            return
        except (ValueError, OSError, EOFError) as exc:
            raise InputDataError(f"{where}: cannot parse the CSV: {exc}") from None
        done = 0
        with reader:
            while True:
                try:
                    df = next(reader)
                except StopIteration:
                    return
                except pd.errors.EmptyDataError:
                    return
                except pd.errors.ParserError as exc:
                    raise InputDataError(f"{where}: malformed CSV: {str(exc).strip()}") from None
                except (ValueError, OverflowError) as exc:
                    _raise_bad_cell(path, where, read_kw, usecols, cells, row_name, exc)
                except (OSError, EOFError, UnicodeError) as exc:
                    raise InputDataError(f"{where}: cannot read the file: {exc}") from None
                t = df[time_idx].to_numpy(np.float64) if time_idx is not None else None
                vals = {ch: df[idx].to_numpy(np.float64) for ch, idx in col_of.items()}
                done += len(df)
                yield t, vals

    return RawSource(
        where=where,
        kind="csv",
        channels=[ch for ch in ALL_CHANNELS if ch in used],
        units=units,
        time_factor=time_factor,
        rate_hz=rate,
        meta_kw=meta_kw,
        gap_count=gap_count,
        total_rows=total_rows,
        row_name=row_name,
        chunks=chunks(),
    )


def _raise_bad_cell(path, where, read_kw, usecols, cells, row_name, exc) -> None:  # type: ignore[no-untyped-def]
    """Slow path after a conversion error: find the first non-numeric cell and name it."""
    kw = dict(read_kw)
    try:
        reader = pd.read_csv(path, dtype=str, chunksize=200_000, keep_default_na=False, **kw)
        row0 = 0
        with reader:
            for df in reader:
                for idx in usecols:
                    s = df[idx].fillna("")
                    txt = s.str.strip()
                    if kw["decimal"] == ",":
                        txt = txt.str.replace(",", ".", regex=False)
                    num = pd.to_numeric(txt.where(txt != "", "nan"), errors="coerce")
                    bad = num.isna().to_numpy() & (txt != "").to_numpy() & ~txt.str.lower().isin(
                        ["nan", "-nan", "+nan", "na", "n/a", "null"]
                    ).to_numpy()
                    if bad.any():
                        i = int(np.argmax(bad))
                        raise InputDataError(
                            f"{where}: {row_name(row0 + i)}: column {cells[idx]!r} has the non-numeric value "
                            f"{str(s.iloc[i])[:40]!r}; expected a decimal number"
                            + (" with a decimal comma" if kw["decimal"] == "," else "")
                        )
                row0 += len(df)
    except InputDataError:
        raise
    except (ValueError, OSError, EOFError):
        pass
    raise InputDataError(f"{where}: non-numeric data: {exc}; expected decimal numbers") from None


# =========================================================================================
# writing
# =========================================================================================


class CsvRecordingWriter:
    """Streaming CSV writer: ``# key: value`` metadata lines, a bracket-unit header, SI data.

    Values are written with Python's shortest round-trip ``repr``, so reading the file back
    gives the same float64 numbers. Use through
    :func:`inertia_cli.io.writer.open_recording_writer`.
    """

    def __init__(
        self, tmp_path: Path, channel_names: list[str], sample_rate_hz: float, meta: RecordingMeta, *, compress: bool
    ) -> None:
        self.channel_names = channel_names
        if compress:
            raw: Any = gzip.open(tmp_path, "wt", compresslevel=6, encoding="utf-8", newline="")
        else:
            raw = open(tmp_path, "w", encoding="utf-8", newline="")
        self._fh: TextIO = raw
        self._fh.write(f"# format: {FORMAT_NAME}\n")
        self._fh.write(f"# sample_rate_hz: {float(sample_rate_hz)!r}\n")
        for k, v in meta_to_attrs(meta).items():
            self._fh.write(f"# {k}: {v}\n")
        units = ["time_s[s]"] + [f"{n}[{'rad/s' if channel_kind(n) == 'gyro' else 'm/s^2'}]" for n in channel_names]
        self._fh.write(",".join(units) + "\n")

    def write(self, time_s: NDArray[np.float64], channels: Mapping[str, NDArray[np.float64]]) -> None:
        cols = {"t": time_s, **{n: channels[n] for n in self.channel_names}}
        pd.DataFrame(cols).to_csv(self._fh, header=False, index=False, lineterminator="\n")

    def close(self) -> None:
        self._fh.close()
