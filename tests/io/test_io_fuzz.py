"""Property: any CSV text ends in a Recording or one of our errors, never another exception."""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from inertia_cli.errors import InertiaError
from inertia_cli.io import read_recording
from inertia_cli.model import Recording

_NAMES = ["time_s", "time", "gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z", "temp", "GyroX", ""]
_UNITS = [None, "deg/h", "rad/s", "g", "mg", "m/s^2", "arcsec", "s", "ms", "bogus", ""]
_SEPS = [",", ";", "\t", " ", "  "]
_JUNK = ["", "nan", "inf", "-inf", "abc", "1,5", "1.5.5", "1e400", "--1", '"3"', "#", "[", "0x10"]


def _read(text: str, chunk_rows: int = 64, **kw: object) -> None:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "fuzz.csv"
        p.write_text(text, encoding="utf-8", errors="surrogatepass")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                rec = read_recording(p, chunk_rows=chunk_rows, **kw)  # type: ignore[arg-type]
            except InertiaError:
                return
        assert isinstance(rec, Recording)


_TOKENS = st.sampled_from(
    list("0123456789.,;-+eE \t\n\r#[]/_abcgxyzrstimd\"'\x00\u00b5") + ["gyro_x", "time_s", "accel_z[g]", "\n"]
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    text=st.lists(_TOKENS, max_size=300).map("".join),
    rate=st.sampled_from([None, 100.0]),
    chunk_rows=st.sampled_from([1, 3, 64]),
)
def test_arbitrary_text(text: str, rate: float | None, chunk_rows: int) -> None:
    _read(text, chunk_rows, rate_hz=rate)


@st.composite
def _csvish(draw: st.DrawFn) -> str:
    ncol = draw(st.integers(1, 7))
    names = [draw(st.sampled_from(_NAMES)) for _ in range(ncol)]
    units = [draw(st.sampled_from(_UNITS)) for _ in range(ncol)]
    header = [n if u is None else f"{n}[{u}]" for n, u in zip(names, units)]
    sep = draw(st.sampled_from(_SEPS))
    nrows = draw(st.sampled_from([0, 1, 5, 99, 100, 150, 300]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    scale = draw(st.sampled_from([1e-5, 1.0, 9.8, 1000.0]))
    data = scale * (1 + 1e-3 * rng.standard_normal((nrows, ncol)))
    if names and names[0].startswith("time") and nrows:
        data[:, 0] = np.arange(nrows) / 100.0 + draw(st.sampled_from([0.0, 1e-4])) * rng.standard_normal(nrows)
    cells = [[repr(float(v)) for v in row] for row in data]
    for _ in range(draw(st.integers(0, 3))):  # corrupt a few cells, rows or lengths
        if not nrows:
            break
        i, j = draw(st.integers(0, nrows - 1)), draw(st.integers(0, ncol - 1))
        action = draw(st.sampled_from(["junk", "drop", "extra", "dup", "blank"]))
        if action == "junk" and j < len(cells[i]):
            cells[i][j] = draw(st.sampled_from(_JUNK))
        elif action == "drop":
            cells[i] = cells[i][:-1]
        elif action == "extra":
            cells[i] = cells[i] + ["1.0"]
        elif action == "dup" and i > 0:
            cells[i] = list(cells[i - 1])
        elif action == "blank":
            cells[i] = []
    lines = [sep.join(header)] + [sep.join(r) for r in cells]
    if draw(st.booleans()):
        lines.insert(0, "# " + draw(st.sampled_from(["sensor_id: A", "sample_rate_hz: 100", "sample_rate_hz: x", "attributes: {", "input_units: []"])))
    if draw(st.booleans()):
        lines.insert(0, draw(st.sampled_from(["sep=;", "sep=,", "sep=", "sep=\t", "sep= "])))
    return "\n".join(lines) + draw(st.sampled_from(["\n", "", "\n\n"]))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    text=_csvish(),
    rate=st.sampled_from([None, 100.0, 50.0]),
    gyro=st.sampled_from([None, "deg/h", "arcsec"]),
    chunk_rows=st.sampled_from([2, 7, 64, 500_000]),
)
def test_csv_like_text(text: str, rate: float | None, gyro: str | None, chunk_rows: int) -> None:
    _read(text, chunk_rows, rate_hz=rate, gyro_unit=gyro)
