"""Reading a published Allan-deviation table, to fit a noise model without the raw data.

Accepted forms (``docs/fit.md``, "Fitting from an Allan table"):

- ``inertia allan --json`` output (``inertia.allan/1``, overlapping estimator): SI values,
  ``sample_rate_hz`` from the file, the record length from ``n_terms`` (N - 2m terms of the
  overlapping sum, N = n + 1 phase points: n = n_terms + 2m - 1).
- ``inertia allan -o`` CSV: ``channel, unit, tau_s, dev, ...``, one row per channel and tau;
  the record length and the sample rate from ``n_terms`` (two rows of a channel fix both).
- A long table, one row per channel and tau, with columns ``channel``, ``tau_s`` and ``adev``
  (or ``avar``), optionally ``n`` (rate samples of the record); other columns are ignored.
  The R package avar's export (``scale_index`` and ``type`` columns, e.g. NavChip) divides
  its sum of N - 2m terms by 2 (N - 2m + 1) (N the record's samples): the AVAR is multiplied
  by (N - 2m + 1) / (N - 2m) and a note says so.
- A wide table: a ``tau_s`` column and one deviation column per channel, named by
  ``--columns gyro_x="gyr_x_adev_deg_h",...`` or by the channel names themselves
  (imu_utils curves).

Channel names in a long table map through ``columns`` as well (``gyro_x="Gyro. X"``). The
deviation is in the channel's rate unit: the header bracket (``gyro_x[deg/h]``) or the
``gyro_unit`` / ``accel_unit`` options, SI by default (:func:`~.columns.choose_unit`).
``samples`` gives the record length where the table has none, ``rate_hz`` the sample rate.

Every problem is an :class:`~inertia_cli.errors.InputDataError` (exit 3) naming the file, the
row and the column: missing columns, a value that is not a number, NaN or a non-positive
deviation, duplicate or decreasing taus within a channel, fewer than 3 taus in a channel, a
tau that is not a whole number of sample intervals, and a record (``n`` or ``samples``) shorter
than 2 x the longest tau x the rate.
"""

from __future__ import annotations

import csv
import gzip
import io
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputDataError, UsageError
from ..model import ALL_CHANNELS, channel_kind
from .columns import choose_unit, parse_header_cell, parse_mapping
from .textfile import load_json, read_text

__all__ = ["TableChannel", "AllanTable", "is_allan_table", "read_allan_table"]

#: largest relative distance of tau * rate from a whole number of samples
_M_TOL = 0.01


@dataclass(frozen=True)
class TableChannel:
    """One channel of an Allan table (SI units).

    ``tau_s`` and ``adev`` [unit] increasing in tau, ``m`` the averaging factors, ``n_samples``
    the record length in rate samples, ``rows`` the file row of each point (for messages).
    """

    tau_s: NDArray[np.float64]
    adev: NDArray[np.float64]
    m: NDArray[np.int64]
    n_samples: int
    rows: tuple[int, ...] = ()


@dataclass(frozen=True)
class AllanTable:
    """An Allan-deviation table read by :func:`read_allan_table`.

    ``form`` is ``inertia-json``, ``inertia-csv``, ``long`` or ``wide``; ``notes`` say what was
    corrected or assumed (e.g. the avar normalisation).
    """

    path: str
    form: str
    sample_rate_hz: float
    channels: dict[str, TableChannel] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def n_samples(self) -> int:
        """The longest record length over the channels."""
        return max(ch.n_samples for ch in self.channels.values())


def _open_text(path: Path) -> str:
    if path.suffix.lower() == ".gz":
        try:
            with gzip.open(path, "rb") as fh:
                data = fh.read()
        except (OSError, EOFError) as exc:
            raise InputDataError(f"cannot read the Allan table {path}: {exc}") from exc
        try:
            return data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise InputDataError(f"cannot read the Allan table {path}: not UTF-8 text") from exc
    return read_text(path, "Allan table").lstrip("\ufeff")


def _header(path: Path) -> list[str] | None:
    try:
        text = _open_text(path)
    except InputDataError:
        return None
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            return [parse_header_cell(c)[0] for c in next(csv.reader([line]))]
    return None


def is_allan_table(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is an Allan table rather than a recording: a JSON file (an
    ``inertia.allan/1`` result) or a CSV whose header has a ``tau_s`` column."""
    p = Path(path)
    name = p.name.lower()
    if name.endswith(".json"):
        return True
    if not p.is_file() or not any(name.endswith(s) for s in (".csv", ".csv.gz", ".txt", ".tsv")):
        return False
    head = _header(p)
    return head is not None and "tau_s" in head


def _number(cell: str, where: str) -> float:
    try:
        return float(cell)
    except ValueError:
        raise InputDataError(f"{where}: {cell!r} is not a number") from None


def _check_channel(path: Path, name: str, tau: list[float], dev: list[float], rows: list[int], col: str,
                   what: str) -> None:
    if len(tau) < 3:
        raise InputDataError(f"{path}: channel {name} has {len(tau)} tau(s); at least 3 are needed for a fit")
    for i in range(len(tau)):
        where = f"{path}, row {rows[i]}, column {col!r} ({name})"
        if not (math.isfinite(dev[i]) and dev[i] > 0):
            raise InputDataError(f"{where}: {what} = {dev[i]!r}; expected a finite value > 0")
        if not (math.isfinite(tau[i]) and tau[i] > 0):
            raise InputDataError(f"{path}, row {rows[i]}, column 'tau_s' ({name}): tau = {tau[i]!r}; expected a finite value > 0")
        if i and tau[i] == tau[i - 1]:
            raise InputDataError(f"{path}, row {rows[i]}, column 'tau_s' ({name}): tau = {tau[i]:g} s repeats row {rows[i - 1]}")
        if i and tau[i] < tau[i - 1]:
            raise InputDataError(f"{path}, row {rows[i]}, column 'tau_s' ({name}): tau = {tau[i]:g} s is below the "
                                 f"previous row's {tau[i - 1]:g} s; taus must increase within a channel")


def _finish_channel(path: Path, name: str, tau: list[float], dev_si: list[float], rows: list[int], fs: float,
                    n: int | None, n_where: str) -> TableChannel:
    t = np.asarray(tau, dtype=np.float64)
    mf = t * fs
    m = np.rint(mf).astype(np.int64)
    for i in range(t.size):
        if m[i] < 1 or abs(mf[i] - m[i]) > _M_TOL * max(m[i], 1):
            raise InputDataError(
                f"{path}, row {rows[i]}, column 'tau_s' ({name}): tau = {t[i]:g} s is {mf[i]:.4g} sample intervals "
                f"at {fs:g} Hz, not a whole number; check --rate"
            )
    if n is None:
        raise InputDataError(f"{path}: the table gives no record length for {name}; give --samples N "
                             "(rate samples of the record the table came from)")
    if n < 2 * int(m[-1]):
        raise InputDataError(
            f"{path}, row {rows[-1]}, column 'tau_s' ({name}): the longest tau {t[-1]:g} s needs at least "
            f"2 x {int(m[-1])} = {2 * int(m[-1])} samples, but {n_where} gives {n}"
        )
    return TableChannel(t, np.asarray(dev_si, dtype=np.float64), m, int(n), tuple(rows))


def read_allan_table(
    path: str | os.PathLike[str],
    *,
    columns: Mapping[str, str] | str | None = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    samples: int | None = None,
    rate_hz: float | None = None,
) -> AllanTable:
    """Read an Allan-deviation table (module docstring) into SI units."""
    p = Path(path)
    if samples is not None and (isinstance(samples, bool) or int(samples) != samples or samples < 4):
        raise UsageError(f"--samples / samples: {samples!r}; expected a whole number of rate samples >= 4")
    if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0):
        raise UsageError(f"--rate / rate_hz: {rate_hz!r}; expected a sample rate > 0 in Hz")
    if p.name.lower().endswith(".json"):
        return _read_json(p, samples, rate_hz)
    mapping = parse_mapping(columns, option="--columns") or {}
    text = _open_text(p)
    lines = [ln for ln in text.splitlines()]
    reader = csv.reader(io.StringIO("\n".join(lines)))
    rows_all = list(reader)
    start = next((i for i, r in enumerate(rows_all) if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")), None)
    if start is None:
        raise InputDataError(f"{p}: the Allan table is empty")
    header_raw = rows_all[start]
    header = [parse_header_cell(c) for c in header_raw]
    names = [h[0] for h in header]
    body = [(i + 1, r) for i, r in enumerate(rows_all) if i > start and r and any(c.strip() for c in r)]
    if "tau_s" not in names:
        raise InputDataError(f"{p}, row {start + 1}: no 'tau_s' column; an Allan table needs tau_s and the deviation")
    if "channel" in names:
        return _read_long(p, names, header, body, mapping, gyro_unit, accel_unit, samples, rate_hz)
    return _read_wide(p, names, header, body, mapping, gyro_unit, accel_unit, samples, rate_hz)


def _unit_factor(channel: str, bracket: str | None, gyro_unit: str | None, accel_unit: str | None, where: str) -> float:
    arg = gyro_unit if channel_kind(channel) == "gyro" else accel_unit
    spec = choose_unit(channel, bracket, arg, where=where)
    if spec.is_increment:
        raise InputDataError(f"{where}: {spec.name} is an increment unit; an Allan deviation is in rate units "
                             "(e.g. deg/h, rad/s, m/s^2, ug)")
    return spec.factor


def _read_long(p: Path, names: list[str], header: list[tuple[str, str | None]], body: list[tuple[int, list[str]]],
               mapping: dict[str, str], gyro_unit: str | None, accel_unit: str | None, samples: int | None,
               rate_hz: float | None) -> AllanTable:
    col = {nm: i for i, nm in enumerate(names)}
    inertia_csv = "dev" in col and "n_terms" in col and "unit" in col
    value_col = next((c for c in ("adev", "dev", "avar") if c in col), None)
    if value_col is None:
        raise InputDataError(f"{p}: no 'adev' (or 'avar') column; the long form needs channel, tau_s and adev or avar")
    is_avar = value_col == "avar"
    avar_pkg = "scale_index" in col and "type" in col
    reverse = {v: k for k, v in mapping.items()}
    ignored: set[str] = set()
    data: dict[str, dict[str, list[Any]]] = {}
    for row_no, r in body:
        if len(r) < len(names):
            raise InputDataError(f"{p}, row {row_no}: {len(r)} cells for {len(names)} columns")
        raw = r[col["channel"]].strip()
        ch = reverse.get(raw, raw)
        if ch not in ALL_CHANNELS:
            if mapping:  # as for recordings: what --columns does not name is ignored
                ignored.add(raw)
                continue
            raise InputDataError(
                f"{p}, row {row_no}, column 'channel': {raw!r} is not a channel name; map it with --columns, "
                f"e.g. --columns gyro_x={raw!r}"
            )
        d = data.setdefault(ch, {"tau": [], "v": [], "rows": [], "n": [], "nt": [], "unit": None})
        d["tau"].append(_number(r[col["tau_s"]], f"{p}, row {row_no}, column 'tau_s'"))
        d["v"].append(_number(r[col[value_col]], f"{p}, row {row_no}, column {value_col!r}"))
        d["rows"].append(row_no)
        if "n" in col:
            d["n"].append(_number(r[col["n"]], f"{p}, row {row_no}, column 'n'"))
        if inertia_csv:
            d["nt"].append(_number(r[col["n_terms"]], f"{p}, row {row_no}, column 'n_terms'"))
            d["unit"] = r[col["unit"]].strip()
    if not data:
        raise InputDataError(f"{p}: no rows of the channels --columns names ({', '.join(mapping.values())})"
                             if mapping else f"{p}: the Allan table has no data rows")
    notes: list[str] = []
    if ignored:
        notes.append(f"table channels not named by --columns, ignored: {', '.join(sorted(ignored))}")
    fs = rate_hz
    if fs is None and inertia_csv:
        d0 = next(iter(data.values()))
        if len(d0["tau"]) >= 2 and d0["tau"][1] != d0["tau"][0]:
            fs = (d0["nt"][0] - d0["nt"][1]) / (2.0 * (d0["tau"][1] - d0["tau"][0]))
            notes.append(f"sample rate {fs:.6g} Hz from the n_terms column (n_terms = n + 1 - 2m)")
    if fs is None or not fs > 0:
        raise InputDataError(f"{p}: the table does not give the sample rate; give --rate HZ")
    out: dict[str, TableChannel] = {}
    for ch, d in data.items():
        vcol = value_col
        _check_channel(p, ch, d["tau"], d["v"], d["rows"], vcol, "avar" if is_avar else "adev")
        bracket = header[names.index(vcol)][1] or d["unit"]
        factor = _unit_factor(ch, bracket, gyro_unit, accel_unit, f"{p}, column {vcol!r} ({ch})")
        adev = np.sqrt(np.asarray(d["v"])) if is_avar else np.asarray(d["v"], dtype=np.float64)
        n, n_where = samples, "--samples"
        if d["n"]:
            vals = set(d["n"])
            if len(vals) > 1:
                raise InputDataError(f"{p}, column 'n' ({ch}): the record length changes within the channel: "
                                     f"{sorted(vals)[:3]}")
            n_tab = int(d["n"][0])
            if samples is not None and samples != n_tab:
                raise InputDataError(f"{p}, column 'n' ({ch}): n = {n_tab} but --samples {samples}")
            n, n_where = n_tab, "its n column"
        elif d["nt"]:
            m0 = round(d["tau"][0] * fs)
            n, n_where = int(round(d["nt"][0] + 2 * m0 - 1)), "its n_terms column"
        tc = _finish_channel(p, ch, d["tau"], list(adev * factor), d["rows"], fs, n, n_where)
        if avar_pkg:
            fix = np.sqrt((tc.n_samples + 1 - 2 * tc.m) / (tc.n_samples - 2 * tc.m))
            tc = TableChannel(tc.tau_s, tc.adev * fix, tc.m, tc.n_samples, tc.rows)
        out[ch] = tc
    if avar_pkg:
        notes.append("avar-package table: its sums of N - 2m terms are divided by 2(N - 2m + 1); AVAR multiplied "
                     "by (N - 2m + 1)/(N - 2m), N the record's samples (relative 1e-6 or less but at the last taus)")
    return AllanTable(str(p), "inertia-csv" if inertia_csv else "long", float(fs), _ordered(out), tuple(notes))


def _read_wide(p: Path, names: list[str], header: list[tuple[str, str | None]], body: list[tuple[int, list[str]]],
               mapping: dict[str, str], gyro_unit: str | None, accel_unit: str | None, samples: int | None,
               rate_hz: float | None) -> AllanTable:
    col = {nm: i for i, nm in enumerate(names)}
    chans: dict[str, str] = {}
    for ch, src in mapping.items():
        if ch == "time_s":
            continue
        if src not in col:
            raise InputDataError(f"{p}, row 1: --columns names {src!r} for {ch}, but the table has no such column "
                                 f"(columns: {', '.join(names)})")
        chans[ch] = src
    if not mapping:
        chans = {nm: nm for nm in names if nm in ALL_CHANNELS}
    if not chans:
        raise InputDataError(f"{p}: no deviation column; name them with --columns, e.g. gyro_x=<column>")
    if rate_hz is None:
        raise InputDataError(f"{p}: the table does not give the sample rate; give --rate HZ")
    out: dict[str, TableChannel] = {}
    for ch, src in chans.items():
        tau, v, rows = [], [], []
        for row_no, r in body:
            if len(r) < len(names):
                raise InputDataError(f"{p}, row {row_no}: {len(r)} cells for {len(names)} columns")
            tau.append(_number(r[col["tau_s"]], f"{p}, row {row_no}, column 'tau_s'"))
            v.append(_number(r[col[src]], f"{p}, row {row_no}, column {src!r}"))
            rows.append(row_no)
        _check_channel(p, ch, tau, v, rows, src, "adev")
        factor = _unit_factor(ch, header[col[src]][1], gyro_unit, accel_unit, f"{p}, column {src!r} ({ch})")
        out[ch] = _finish_channel(p, ch, tau, [x * factor for x in v], rows, float(rate_hz), samples, "--samples")
    return AllanTable(str(p), "wide", float(rate_hz), _ordered(out), ())


def _read_json(p: Path, samples: int | None, rate_hz: float | None) -> AllanTable:
    doc = load_json(p, "Allan table")
    if not isinstance(doc, Mapping) or doc.get("schema") != "inertia.allan/1":
        raise InputDataError(f"{p}: not an inertia.allan/1 result (the output of inertia allan --json)")
    if doc.get("estimator") != "oadev":
        raise InputDataError(f"{p}.estimator: {doc.get('estimator')!r}; the fit needs the overlapping Allan "
                             "deviation (oadev)")
    fs = doc.get("sample_rate_hz") if rate_hz is None else rate_hz
    if not isinstance(fs, (int, float)) or not fs > 0:
        raise InputDataError(f"{p}.sample_rate_hz: {fs!r}; expected a rate > 0 (or give --rate)")
    chans = doc.get("channels")
    if not isinstance(chans, Mapping) or not chans:
        raise InputDataError(f"{p}.channels: expected an object with at least one channel")
    out: dict[str, TableChannel] = {}
    for ch, c in chans.items():
        where = f"{p}.channels.{ch}"
        if ch not in ALL_CHANNELS:
            raise InputDataError(f"{where}: unknown channel; expected one of {', '.join(ALL_CHANNELS)}")
        if not isinstance(c, Mapping):
            raise InputDataError(f"{where}: expected an object")
        for key in ("tau_s", "dev"):
            if not isinstance(c.get(key), list):
                raise InputDataError(f"{where}.{key}: missing or not a list")
        tau, dev = c["tau_s"], c["dev"]
        if len(tau) != len(dev):
            raise InputDataError(f"{where}: {len(tau)} taus but {len(dev)} deviations")
        rows = list(range(len(tau)))
        tau = [_json_number(v, f"{where}.tau_s[{i}]") for i, v in enumerate(tau)]
        dev = [_json_number(v, f"{where}.dev[{i}]") for i, v in enumerate(dev)]
        _check_json_channel(p, ch, tau, dev)
        factor = _unit_factor(ch, c.get("unit"), None, None, f"{where}.unit")
        n, n_where = samples, "--samples"
        nt = c.get("n_terms")
        if isinstance(nt, list) and nt:
            n = int(round(float(nt[0]) + 2 * round(tau[0] * float(fs)) - 1))
            n_where = "its n_terms"
        out[ch] = _finish_channel(p, ch, tau, [x * factor for x in dev], [r + 1 for r in rows], float(fs), n, n_where)
    return AllanTable(str(p), "inertia-json", float(fs), _ordered(out), ())


def _json_number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputDataError(f"{where}: {v!r} is not a number")
    return float(v)


def _check_json_channel(p: Path, ch: str, tau: list[float], dev: list[float]) -> None:
    if len(tau) < 3:
        raise InputDataError(f"{p}.channels.{ch}: {len(tau)} tau(s); at least 3 are needed for a fit")
    for i in range(len(tau)):
        if not (math.isfinite(dev[i]) and dev[i] > 0):
            raise InputDataError(f"{p}.channels.{ch}.dev[{i}]: {dev[i]!r}; expected a finite value > 0")
        if i and tau[i] <= tau[i - 1]:
            raise InputDataError(f"{p}.channels.{ch}.tau_s[{i}]: {tau[i]:g} s does not increase "
                                 f"(previous {tau[i - 1]:g} s)")


def _ordered(chans: dict[str, TableChannel]) -> dict[str, TableChannel]:
    return {c: chans[c] for c in ALL_CHANNELS if c in chans}
