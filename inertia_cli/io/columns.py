"""Column names, bracket units and unit lookup shared by the CSV and HDF5 readers.

A header cell is a column name with an optional unit in brackets (``gyro_x[deg/h]``,
``GyroX [deg/h]``). Unit names come from the one table in :mod:`inertia_cli.units`
(``GYRO_INPUT_UNITS``, ``ACCEL_INPUT_UNITS``, ``TIME_INPUT_UNITS``); see
``docs/data-format.md`` for the accepted names.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import InputDataError, UnitError, UsageError
from ..model import ALL_CHANNELS, channel_kind
from ..units import ACCEL_INPUT_UNITS, GYRO_INPUT_UNITS, INPUT_UNIT_ALIASES, TIME_INPUT_UNITS

__all__ = [
    "TIME_NAMES",
    "RawSource",
    "choose_unit",
    "UnitSpec",
    "parse_header_cell",
    "parse_mapping",
    "resolve_unit",
    "time_unit_factor",
]

#: Column names recognised as the time column when no ``columns`` mapping names it.
TIME_NAMES: tuple[str, ...] = ("time_s", "time")

_BRACKET = re.compile(r"^\s*(?P<name>.*?)\s*\[(?P<unit>[^\[\]]*)\]\s*$")


@dataclass(frozen=True, slots=True)
class UnitSpec:
    """A resolved input unit: canonical name, factor to SI and whether it is an increment."""

    name: str
    factor: float
    is_increment: bool


def parse_header_cell(cell: str) -> tuple[str, str | None]:
    """Split ``"gyro_x[deg/h]"`` into ``("gyro_x", "deg/h")``; no bracket gives ``(name, None)``."""
    m = _BRACKET.match(cell)
    if m:
        return m.group("name").strip(), m.group("unit").strip()
    return cell.strip(), None


def _canonical_unit_name(unit: str) -> str:
    u = "".join(unit.split())  # "deg / h" -> "deg/h"
    return INPUT_UNIT_ALIASES.get(u, u)


def resolve_unit(channel: str, unit: str, *, where: str) -> UnitSpec:
    """Look ``unit`` up for ``channel`` (gyro or accel table).

    Raises
    ------
    UnitError
        If the name is not in the table of the channel's sensor kind; the message lists them.
    """
    kind = channel_kind(channel)
    table = GYRO_INPUT_UNITS if kind == "gyro" else ACCEL_INPUT_UNITS
    name = _canonical_unit_name(unit)
    if name not in table:
        raise UnitError(
            f"{where}: unknown {kind} unit {unit!r} for {channel}; expected one of "
            f"{', '.join(table)} (see docs/data-format.md)"
        )
    factor, inc = table[name]
    return UnitSpec(name, factor, inc)


def time_unit_factor(unit: str | None, *, where: str) -> float:
    """Factor from the time column's unit to seconds (``None`` means seconds)."""
    if unit is None:
        return 1.0
    name = _canonical_unit_name(unit)
    if name not in TIME_INPUT_UNITS:
        raise UnitError(
            f"{where}: unknown time unit {unit!r}; expected one of {', '.join(TIME_INPUT_UNITS)}"
        )
    return TIME_INPUT_UNITS[name]


def parse_mapping(text: str | Mapping[str, str] | None, *, option: str) -> dict[str, str] | None:
    """Parse ``"gyro_x=GyroX,gyro_y=GyroY"`` (or a mapping) into ``{channel: source name}``.

    Keys must be channel names or ``time_s``. Several ``--option`` values may be joined with
    commas. Raises :class:`UsageError` naming ``option`` for a malformed entry.
    """
    if text is None:
        return None
    if isinstance(text, Mapping):
        items = list(text.items())
    else:
        items = []
        for part in str(text).split(","):
            if not part.strip():
                continue
            if "=" not in part:
                raise UsageError(f"{option}: expected channel=name pairs such as gyro_x=GyroX, got {part.strip()!r}")
            k, v = part.split("=", 1)
            items.append((k, v))
    out: dict[str, str] = {}
    valid = ("time_s",) + ALL_CHANNELS
    for k, v in items:
        key, val = str(k).strip(), str(v).strip()
        if key not in valid:
            raise UsageError(f"{option}: unknown channel {key!r}; expected one of {', '.join(valid)}")
        if not val:
            raise UsageError(f"{option}: empty source name for {key}")
        if key in out:
            raise UsageError(f"{option}: {key} is given twice")
        out[key] = val
    return out


def choose_unit(
    channel: str, bracket: str | None, argument: str | None, *, where: str
) -> UnitSpec:
    """The unit of one channel: header/attribute unit or the option, which must agree.

    Without either, the SI unit (rad/s or m/s^2) is assumed.
    """
    if bracket is not None and argument is not None:
        b = resolve_unit(channel, bracket, where=where)
        a = resolve_unit(channel, argument, where=where)
        if a.name != b.name:
            raise UnitError(
                f"{where}: {channel} is declared in {b.name} by the file but in {a.name} by the "
                f"{channel_kind(channel)}-unit option; remove one of them"
            )
        return b
    if bracket is not None:
        return resolve_unit(channel, bracket, where=where)
    if argument is not None:
        return resolve_unit(channel, argument, where=where)
    return resolve_unit(channel, "rad/s" if channel_kind(channel) == "gyro" else "m/s^2", where=where)


def check_known_channel(name: str, *, where: str) -> None:
    """Raise :class:`InputDataError` if ``name`` is not a canonical channel name."""
    if name not in ALL_CHANNELS:
        raise InputDataError(f"{where}: unknown channel {name!r}; expected one of {', '.join(ALL_CHANNELS)}")


@dataclass
class RawSource:
    """An opened input file, as the readers hand it to :mod:`inertia_cli.io.reader`.

    ``chunks`` yields ``(time or None, {channel: values})`` in the file's own units (time in
    the time column's unit, to be multiplied by ``time_factor``).
    """

    where: str
    kind: str
    channels: list[str]
    units: dict[str, UnitSpec]
    time_factor: float | None
    rate_hz: float | None
    meta_kw: dict[str, Any]
    gap_count: int
    total_rows: int | None
    row_name: Callable[[int], str]
    chunks: Iterator[tuple[Any, dict[str, Any]]]
    close: Callable[[], None] = lambda: None
    #: Random access to rows [s, e) of some channels (``(None, {channel: values})``); None when
    #: the format has none (CSV).
    read_rows: Callable[..., tuple[Any, dict[str, Any]]] | None = None
