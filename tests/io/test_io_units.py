"""Unit conversions against hand-computed factors, and CSV dialects that must read identically."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest
from io_helpers import BENCH_HEADER, csv_text, static_table

from inertia_cli.io import read_recording

# Hand-computed factors (independent of inertia_cli.units): pi/180, pi/180/3600, g0 = 9.80665.
PI = 3.141592653589793
GYRO_CASES = [  # unit, value written, fs, expected rad/s for that value
    ("rad/s", 7.0e-5, 100.0, 7.0e-5),
    ("deg/s", 0.004, 100.0, 0.004 * PI / 180),
    ("deg/h", 15.0, 100.0, 7.27220521664304e-05),  # 15 deg/h = Earth rate scale
    ("rad", 7.0e-7, 100.0, 7.0e-5),  # increment per sample * 100 Hz
    ("deg", 4.0e-5, 100.0, 4.0e-5 * PI / 180 * 100),
    ("arcsec", 0.15, 100.0, 0.15 * PI / 180 / 3600 * 100),  # 0.15 arcsec at 100 Hz = 15 deg/h
    ("arcsec", 0.075, 200.0, 7.27220521664304e-05),
]
ACCEL_CASES = [  # unit, value written (about 1 g), fs, expected m/s^2
    ("m/s^2", 9.8, 100.0, 9.8),
    ("m/s2", 9.8, 100.0, 9.8),
    ("g", 1.0002, 100.0, 1.0002 * 9.80665),
    ("mg", 1000.2, 100.0, 1000.2 * 9.80665e-3),
    ("ug", 1000200.0, 100.0, 1000200.0 * 9.80665e-6),
    ("m/s", 0.098, 100.0, 9.8),  # delta-v per sample * 100 Hz
]


def _column(value: float, n: int = 200) -> np.ndarray:
    """``value`` with a +-1e-3 relative wiggle (so the channel is not stuck)."""
    return value * (1.0 + 1e-3 * np.sin(np.arange(n)))


@pytest.mark.parametrize(("unit", "value", "fs", "expected"), GYRO_CASES)
def test_gyro_units_by_hand(write_csv, unit, value, fs, expected) -> None:  # type: ignore[no-untyped-def]
    raw = _column(value)
    p = write_csv(csv_text({"t": np.arange(200) / fs, "g": raw}, ["time_s", f"gyro_z[{unit}]"]))
    rec = read_recording(p)
    assert rec.sample_rate_hz == fs
    np.testing.assert_allclose(rec.channels["gyro_z"], raw / value * expected, rtol=1e-14)
    assert rec.meta.input_units == {"gyro_z": unit}
    # the same through the option instead of the header, without a time column
    p2 = write_csv(csv_text({"g": raw}, ["gyro_z"]), "b.csv")
    rec2 = read_recording(p2, gyro_unit=unit, rate_hz=fs)
    np.testing.assert_array_equal(rec2.channels["gyro_z"], rec.channels["gyro_z"])
    np.testing.assert_array_equal(rec2.time_s, np.arange(200) / fs)


@pytest.mark.parametrize(("unit", "value", "fs", "expected"), ACCEL_CASES)
def test_accel_units_by_hand(write_csv, unit, value, fs, expected) -> None:  # type: ignore[no-untyped-def]
    raw = _column(value)
    p = write_csv(csv_text({"t": np.arange(200) / fs, "a": raw}, ["time_s", f"accel_z[{unit}]"]))
    rec = read_recording(p)
    np.testing.assert_allclose(rec.channels["accel_z"], raw / value * expected, rtol=1e-14)


def test_time_units(write_csv) -> None:  # type: ignore[no-untyped-def]
    raw = _column(15.0)
    p = write_csv(csv_text({"t": np.arange(200) * 10.0, "g": raw}, ["time[ms]", "gyro_z[deg/h]"]))
    rec = read_recording(p)
    assert rec.sample_rate_hz == 100.0
    np.testing.assert_allclose(rec.time_s, np.arange(200) * 0.01, rtol=1e-15, atol=0)


def _dialects(cols: dict[str, np.ndarray]) -> dict[str, str]:
    names = BENCH_HEADER
    arrays = list(cols.values())
    rows = [[repr(float(a[i])) for a in arrays] for i in range(len(arrays[0]))]
    comma = [",".join(names)] + [",".join(r) for r in rows]
    semi_dc = [";".join(names)] + [";".join(v.replace(".", ",") for v in r) for r in rows]
    tab = ["\t".join(names)] + ["\t".join(r) for r in rows]
    ws = ["   ".join(names)] + [" ".join(f"{v:>24}" for v in r) for r in rows]
    tab_dc = ["\t".join(names)] + ["\t".join(v.replace(".", ",") for v in r) for r in rows]
    crlf_bom = "\ufeff" + "\r\n".join(["# sensor_id: X1", "", *comma]) + "\r\n"
    excel_header = ["time_s"] + [f"gyro_{a} [° / h]" for a in "xyz"] + [f"accel_{a} [g]" for a in "xyz"]
    excel = ["sep=;", ";".join(excel_header)] + [";".join(v.replace(".", ",") for v in r) for r in rows]
    return {
        "comma": "\n".join(comma) + "\n",
        "semicolon+decimal-comma": "\n".join(semi_dc) + "\n",
        "tab": "\n".join(tab) + "\n",
        "whitespace": "\n".join(ws) + "\n",
        "tab+decimal-comma": "\n".join(tab_dc) + "\n",
        "crlf+bom+comments": crlf_bom,
        "excel sep= line, degree sign": "\n".join(excel) + "\n",
    }


def test_dialects_read_identically(write_csv, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    cols = static_table()
    recs = {}
    for name, text in _dialects(cols).items():
        recs[name] = read_recording(write_csv(text, f"{name}.csv"), chunk_rows=77)
    gz = tmp_path / "rec.csv.gz"
    gz.write_bytes(gzip.compress(_dialects(cols)["comma"].encode()))
    recs["gzip"] = read_recording(gz)
    ref = recs["comma"]
    np.testing.assert_allclose(ref.channels["gyro_y"], cols["gyro_y"] * PI / 180 / 3600, rtol=1e-15)
    np.testing.assert_allclose(ref.channels["accel_z"], cols["accel_z"] * 9.80665, rtol=1e-15)
    for name, rec in recs.items():
        assert rec.channel_names == ref.channel_names, name
        np.testing.assert_array_equal(rec.time_s, ref.time_s, err_msg=name)
        for c in rec.channel_names:
            np.testing.assert_array_equal(rec.channels[c], ref.channels[c], err_msg=f"{name} {c}")
    assert recs["crlf+bom+comments"].meta.sensor_id == "X1"


def test_columns_mapping_and_case(write_csv) -> None:  # type: ignore[no-untyped-def]
    cols = static_table()
    header = ["Time"] + [f"Gyro{a.upper()} [deg/h]" for a in "xyz"] + [f"Acc{a.upper()} [g]" for a in "xyz"]
    p = write_csv(csv_text(cols, header))
    mapping = {"time_s": "Time", **{f"gyro_{a}": f"Gyro{a.upper()}" for a in "xyz"}, **{f"accel_{a}": f"Acc{a.upper()}" for a in "xyz"}}
    rec = read_recording(p, columns=mapping)
    ref = read_recording(write_csv(csv_text(cols, BENCH_HEADER), "ref.csv"))
    for c in ref.channel_names:
        np.testing.assert_array_equal(rec.channels[c], ref.channels[c])
    # string form of the mapping, as the CLI passes it
    rec2 = read_recording(p, columns=",".join(f"{k}={v}" for k, v in mapping.items()))  # type: ignore[arg-type]
    np.testing.assert_array_equal(rec2.channels["gyro_x"], ref.channels["gyro_x"])


def test_csv_to_hdf5_to_recording_is_exact(cli, tmp_path: Path, fixtures_dir: Path) -> None:  # type: ignore[no-untyped-def]
    src = fixtures_dir / "recordings" / "static_imu_bench.csv"
    direct = read_recording(src)
    out = tmp_path / "bench.h5"
    assert cli("ingest", src, "-o", out, "--quiet").exit_code == 0
    back = read_recording(out)
    np.testing.assert_array_equal(back.time_s, direct.time_s)
    for c in direct.channel_names:
        np.testing.assert_array_equal(back.channels[c], direct.channels[c])
    assert back.sample_rate_hz == direct.sample_rate_hz
    assert back.meta == direct.meta  # source and input units carried through
    assert back.meta.input_units["gyro_x"] == "deg/h" and back.meta.source == str(src)


def test_hdf5_increment_units_from_attributes(tmp_path: Path) -> None:
    """A logger file with delta-theta [arcsec] and delta-v [m/s] per sample at 400 Hz."""
    import h5py

    n, fs = 1000, 400.0
    rng = np.random.default_rng(11)
    dtheta = (15.0 / 3600 / fs) * 3600 + 1e-3 * rng.standard_normal(n)  # 15 deg/h as arcsec per sample
    dv = 9.80665 / fs + 1e-6 * rng.standard_normal(n)
    p = tmp_path / "logger.h5"
    with h5py.File(p, "w") as f:
        g = f.create_group("raw")
        g.attrs["sample_rate_hz"] = fs
        g["dtheta_z"] = dtheta
        g["dtheta_z"].attrs["unit"] = "arcsec"
        g["dv_z"] = dv
        g["dv_z"].attrs["units"] = "m/s"
    rec = read_recording(p, datasets={"gyro_z": "/raw/dtheta_z", "accel_z": "/raw/dv_z"})
    assert rec.sample_rate_hz == fs
    np.testing.assert_allclose(rec.channels["gyro_z"], dtheta * PI / 180 / 3600 * 400, rtol=1e-14)
    np.testing.assert_allclose(rec.channels["accel_z"], dv * 400, rtol=1e-14)
    assert rec.meta.input_units == {"gyro_z": "arcsec", "accel_z": "m/s"}
    np.testing.assert_allclose(np.mean(rec.channels["gyro_z"]), 7.27220521664304e-05, rtol=1e-3)


def test_gzip_csv_through_the_cli(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    cols = static_table()
    gz = tmp_path / "bench.csv.gz"
    gz.write_bytes(gzip.compress(csv_text(cols, BENCH_HEADER).encode()))
    r = cli("ingest", gz, "-o", tmp_path / "b.h5", "--quiet")
    assert r.exit_code == 0, r.stderr
    rec = read_recording(tmp_path / "b.h5")
    np.testing.assert_allclose(rec.channels["gyro_z"], cols["gyro_z"] * PI / 180 / 3600, rtol=1e-15)
