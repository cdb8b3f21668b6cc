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
from concurrent.futures import Future, ThreadPoolExecutor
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
_EXCEL_SEP = re.compile(r"^\s*sep=(.)\s*$")
_LONE_CR = re.compile(r"\r(?!\n)")
_PARSER_LINE = re.compile(r"line (\d+)")
#: Smallest block of bytes handed to the parser at once.
_MIN_BLOCK_BYTES = 16
_META_LINE = re.compile(r"^#\s*(?P<key>[A-Za-z_][A-Za-z0-9_.-]*)\s*:\s*(?P<value>.*?)\s*$")


def is_gzip_path(path: Path) -> bool:
    return path.suffix.lower() == ".gz"


def _open_text(path: Path) -> TextIO:
    if is_gzip_path(path):
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8-sig", errors="replace", newline="")
    return open(path, encoding="utf-8-sig", errors="replace", newline="")


def _read_head(path: Path) -> tuple[list[str], bool, bool]:
    """First lines of the file (decoded), whether the whole file was read, and whether it
    uses lone CR line ends (old Mac style)."""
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
    return lines, complete, _LONE_CR.search(head) is not None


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
    mapped = set(used.values()) | ({time_idx} if time_idx is not None else set())
    for ch in ALL_CHANNELS:  # channels not mapped keep their default names
        if ch not in used and ch in lower:
            if lower.index(ch) in mapped:  # e.g. --columns gyro_x=gyro_y: gyro_y would silently vanish
                other = next(k for k, i in [*used.items(), ("time_s", time_idx)] if i == lower.index(ch))
                raise InputDataError(
                    f"{where}: --columns maps {other}={names[lower.index(ch)]}, the column of channel {ch}, which "
                    f"would then be dropped; a column is used once: map {ch} to another column as well, or "
                    "choose another column")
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
    lines, complete, lone_cr = _read_head(path)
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
    forced = _EXCEL_SEP.match(lines[header_idx])
    if forced:  # Excel's "sep=;" line names the delimiter; the header follows it
        header_idx = next((i for i in range(header_idx + 1, len(lines)) if lines[i].strip()), None)
        if header_idx is None:
            raise InputDataError(f"{where}: no header row after the sep= line")
    header = lines[header_idx]
    data = [ln for ln in lines[header_idx + 1 :] if ln.strip()][:_SNIFF_LINES]
    if forced:
        sep = forced.group(1)
        delim, n_fields = (None if sep == " " else sep), len(_split(header, None if sep == " " else sep))
    else:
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

    per_line_bytes = (sum(len(d.encode("utf-8")) + 1 for d in data) / len(data)) if data else 64.0
    total_rows = None
    if not is_gzip_path(path) and data:
        total_rows = max(1, int(os.path.getsize(path) / per_line_bytes))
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

    def row_name(r: int) -> str:  # only for messages: reading the line again costs nothing then
        line_no = skip + r + 1
        seen = _fields_on_line(path, line_no, delim)
        if seen is not None and seen < n_fields:  # pandas fills a short row with NaN
            return f"line {line_no}: expected {n_fields} fields, saw {seen}"
        return f"line {line_no}"

    dtypes = {i: np.float64 for i in usecols}
    block_bytes = max(_MIN_BLOCK_BYTES, int(chunk_rows * per_line_bytes))

    def columns_of(df: pd.DataFrame) -> tuple[NDArray[np.float64] | None, dict[str, NDArray[np.float64]]]:
        t = df[time_idx].to_numpy(np.float64) if time_idx is not None else None
        return t, {ch: df[idx].to_numpy(np.float64) for ch, idx in col_of.items()}

    def bad_data(exc: Exception, line0: int) -> InputDataError:
        if isinstance(exc, pd.errors.ParserError):
            msg = _PARSER_LINE.sub(lambda m: f"line {int(m.group(1)) + line0}", str(exc).strip())
            return InputDataError(f"{where}: malformed CSV: {msg}")
        if isinstance(exc, (ValueError, OverflowError)):
            try:
                _raise_bad_cell(path, where, read_kw, usecols, cells, row_name, exc)
            except InputDataError as err:
                return err
        return InputDataError(f"{where}: cannot read the file: {exc}")

    def pandas_chunks() -> Iterator[tuple[NDArray[np.float64] | None, dict[str, NDArray[np.float64]]]]:
        """General path (any line ends): pandas reads the file itself, chunk_rows at a time."""
        try:
            reader = pd.read_csv(path, dtype=dtypes, chunksize=chunk_rows, **read_kw)
        except pd.errors.EmptyDataError:
            return
        except (ValueError, OSError, EOFError) as exc:
            raise InputDataError(f"{where}: cannot parse the CSV: {exc}") from None
        with reader:
            while True:
                try:
                    df = next(reader)
                except StopIteration:
                    return
                except pd.errors.EmptyDataError:
                    return
                except (ValueError, OverflowError, OSError, EOFError, UnicodeError) as exc:
                    raise bad_data(exc, 0) from None
                yield columns_of(df)

    block_kw = {k: v for k, v in read_kw.items() if k not in ("skiprows", "encoding", "compression")}

    def parse_block(block: bytes) -> pd.DataFrame | None:
        # pandas drops (with a mere warning) extra fields on a block's first row: check it here
        k, line = _first_nonblank_line(block)
        if line is not None:
            nf = len(_split(line, delim))
            if nf > n_fields:
                raise pd.errors.ParserError(f"Expected {n_fields} fields in line {k}, saw {nf}")
        try:
            return pd.read_csv(io.BytesIO(block), dtype=dtypes, **block_kw)
        except pd.errors.EmptyDataError:
            return None

    def block_chunks() -> Iterator[tuple[NDArray[np.float64] | None, dict[str, NDArray[np.float64]]]]:
        """Fast path (LF or CRLF line ends): we cut the bytes into blocks at line ends and parse
        each from memory (no text decoding in Python), the next block in a worker thread while
        the caller checks and writes the current one."""
        try:
            fh = gzip.open(path, "rb") if is_gzip_path(path) else open(path, "rb")
        except OSError as exc:
            raise InputDataError(f"{where}: cannot read the file: {exc}") from None
        pool = ThreadPoolExecutor(max_workers=1)
        try:
            with fh:
                try:
                    for _ in range(skip):
                        fh.readline()
                    data_start = fh.tell()
                    blocks = _line_blocks(fh, block_bytes, seekable=not is_gzip_path(path))
                    pending: list[tuple[int, Future[pd.DataFrame | None]]] = []
                    for offset, block in blocks:
                        pending.append((offset, pool.submit(parse_block, block)))
                        if len(pending) > 1:
                            yield from _emit(pending.pop(0), data_start)
                    while pending:
                        yield from _emit(pending.pop(0), data_start)
                except (OSError, EOFError, gzip.BadGzipFile) as exc:
                    raise InputDataError(f"{where}: cannot read the file: {exc}") from None
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

    def _emit(item: tuple[int, Future[pd.DataFrame | None]], data_start: int):  # type: ignore[no-untyped-def]
        offset, fut = item
        try:
            df = fut.result()
        except (ValueError, OverflowError, UnicodeError) as exc:
            # error path only: count the lines before this block to name the file line
            raise bad_data(exc, skip + _count_lines(path, data_start, offset)) from None
        if df is not None and len(df):
            yield columns_of(df)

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
        chunks=pandas_chunks() if lone_cr else block_chunks(),
    )


def _fields_on_line(path: Path, line_no: int, delim: str | None) -> int | None:
    """The number of fields on line ``line_no`` (1-based) of the file, None if it cannot be read."""
    try:
        with (gzip.open(path, "rt", encoding="utf-8-sig", errors="replace") if is_gzip_path(path)
              else open(path, encoding="utf-8-sig", errors="replace")) as fh:
            for k, line in enumerate(fh, 1):
                if k == line_no:
                    return len(_split(line.rstrip("\r\n"), delim))
    except (OSError, EOFError):
        return None
    return None


def _first_nonblank_line(block: bytes) -> tuple[int, str | None]:
    """(1-based line number within ``block``, text) of its first non-blank line."""
    pos, k = 0, 1
    while pos < len(block):
        end = block.find(b"\n", pos)
        end = len(block) if end < 0 else end
        text = block[pos:end].decode("utf-8", errors="replace").rstrip("\r")
        if text.strip():
            return k, text
        pos, k = end + 1, k + 1
    return k, None


def _line_blocks(fh: Any, block_bytes: int, *, seekable: bool) -> Iterator[tuple[int, bytes]]:
    """Cut a binary stream into (offset, block) of about ``block_bytes`` ending at a line end.

    ``offset`` is the position of the block in the (decompressed) stream. A seekable file is
    rewound to just after the cut instead of carrying the rest over (one copy less).
    """
    leftover = b""
    offset = fh.tell()
    while True:
        data = fh.read(block_bytes)
        if not data:
            if leftover:
                yield offset, leftover
            return
        buf = leftover + data if leftover else data
        cut = buf.rfind(b"\n")
        if cut < 0:
            leftover = buf
            continue
        block = buf[: cut + 1] if cut + 1 < len(buf) else buf
        rest = len(buf) - cut - 1
        if seekable and rest and not leftover:
            fh.seek(-rest, os.SEEK_CUR)
            leftover = b""
        else:
            leftover = buf[cut + 1 :]
        yield offset, block
        offset += len(block)


def _count_lines(path: Path, start: int, stop: int) -> int:
    """Line ends in the bytes [start, stop) of the (decompressed) file."""
    n = 0
    with (gzip.open(path, "rb") if is_gzip_path(path) else open(path, "rb")) as fh:
        fh.seek(start)
        todo = stop - start
        while todo > 0:
            data = fh.read(min(todo, 1 << 24))
            if not data:
                break
            n += data.count(b"\n")
            todo -= len(data)
    return n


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

    abort = close
