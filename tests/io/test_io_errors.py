"""Every bad-input case: exit code AND message through the CLI (in-process ``cli`` fixture)."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from io_helpers import BENCH_HEADER, csv_text, static_table

from inertia_cli.errors import InputDataError
from inertia_cli.io import read_recording
from inertia_cli.model import Gap


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _edit(write_csv, cols=None, header=BENCH_HEADER, edit=None, name="rec.csv", n=300):  # type: ignore[no-untyped-def]
    lines = csv_text(cols or static_table(n), header).splitlines()
    if edit:
        edit(lines)
    return write_csv("\n".join(lines) + "\n", name)


def test_valid_file_passes(cli, bench_csv) -> None:  # type: ignore[no-untyped-def]
    r = cli("info", bench_csv)
    assert r.exit_code == 0, r.stderr
    assert "samples      300" in r.stdout and "100 Hz" in r.stdout and "deg/h" in r.stdout and "mg" in r.stdout


def test_missing_mapped_column(cli, bench_csv) -> None:  # type: ignore[no-untyped-def]
    r = cli("info", bench_csv, "--columns", "gyro_x=GyroX")
    assert r.exit_code == 3
    assert "column 'GyroX' not found" in r.stderr and "'gyro_y'" in r.stderr


def test_no_known_columns(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    p = write_csv("foo,bar\n" + "1,2\n" * 200)
    r = cli("info", p)
    assert r.exit_code == 3 and "no channel columns found" in r.stderr and "--columns" in r.stderr


def test_unknown_extra_column_is_ignored_with_a_warning(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    cols = static_table()
    cols["temp_c"] = np.full(300, 21.5)
    p = write_csv(csv_text(cols, BENCH_HEADER + ["temp_c"]))
    r = cli("info", p)
    assert r.exit_code == 0 and "warning" in r.stderr and "ignoring column(s) 'temp_c'" in r.stderr


def test_bad_columns_option_is_a_usage_error(cli, bench_csv) -> None:  # type: ignore[no-untyped-def]
    r = cli("info", bench_csv, "--columns", "gyro_q=GyroX")
    assert r.exit_code == 2 and "unknown channel 'gyro_q'" in r.stderr
    r = cli("info", bench_csv, "--columns", "gyro_x")
    assert r.exit_code == 2 and "channel=name" in r.stderr


def test_non_numeric_cell_names_line_column_and_value(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    def edit(lines):  # type: ignore[no-untyped-def]
        f = lines[50].split(",")
        f[3] = "12.5x"
        lines[50] = ",".join(f)

    r = cli("info", _edit(write_csv, edit=edit))
    assert r.exit_code == 3
    assert "line 51" in r.stderr and "'gyro_z[deg/h]'" in r.stderr and "'12.5x'" in r.stderr


def test_non_numeric_cell_in_a_later_chunk(write_csv) -> None:  # type: ignore[no-untyped-def]
    def edit(lines):  # type: ignore[no-untyped-def]
        lines[250] = lines[250].replace(",", ",abc,", 1).rsplit(",", 1)[0]

    with pytest.raises(InputDataError, match=r"line 251: column 'gyro_x\[deg/h\]' has the non-numeric value 'abc'"):
        read_recording(_edit(write_csv, edit=edit), chunk_rows=64)


def test_nan_inf_and_empty_cells_are_counted(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    def edit(lines):  # type: ignore[no-untyped-def]
        for i, v in ((10, "nan"), (20, "inf"), (30, "")):
            f = lines[i].split(",")
            f[5] = v
            lines[i] = ",".join(f)

    r = cli("info", _edit(write_csv, edit=edit))
    assert r.exit_code == 3
    assert "accel_y has 3 NaN, Inf or empty value(s) (first at line 11, line 21, line 31)" in r.stderr


def test_duplicate_and_backward_timestamps(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    cols = static_table()
    cols["time_s"][100] = cols["time_s"][99]
    r = cli("info", _edit(write_csv, cols))
    assert r.exit_code == 3 and "line 102: time_s=0.99 is a duplicate timestamp" in r.stderr
    cols = static_table()
    cols["time_s"][100] = 0.5
    r = cli("info", _edit(write_csv, cols, name="b.csv"))
    assert r.exit_code == 3 and "line 102: time_s=0.5 is a timestamp earlier than the previous one" in r.stderr


def test_gaps_refused_then_kept_with_allow_gaps(cli, write_csv, tmp_path) -> None:  # type: ignore[no-untyped-def]
    cols = static_table()
    cols["time_s"][150:] += 0.5  # 0.51 s interval before sample 150
    p = _edit(write_csv, cols)
    r = cli("info", p)
    assert r.exit_code == 3
    assert "1 gap(s)" in r.stderr and "line 152" in r.stderr and "--allow-gaps" in r.stderr
    r = cli("info", p, "--allow-gaps", "--json")
    assert r.exit_code == 0
    d = json.loads(r.stdout)
    assert d["n_gaps"] == 1 and d["gaps"][0]["index"] == 150 and d["gaps"][0]["duration_s"] == pytest.approx(0.51)
    rec = read_recording(p, allow_gaps=True, chunk_rows=64)
    assert rec.gaps == (Gap(150, 1.49, pytest.approx(0.51)),)
    # the canonical file remembers that its gaps were allowed
    out = tmp_path / "gappy.h5"
    assert cli("ingest", p, "-o", out, "--allow-gaps").exit_code == 0
    assert read_recording(out).gaps[0].index == 150


def test_jitter_is_reported(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    cols = static_table()
    cols["time_s"] = cols["time_s"] + 1e-4 * np.sin(np.arange(300))
    r = cli("info", _edit(write_csv, cols), "--json")
    d = json.loads(r.stdout)
    assert r.exit_code == 0 and 5e-5 < d["jitter_rms_s"] < 2e-4 and d["jitter_max_s"] <= 2e-4 + 1e-12


def test_too_few_samples_is_not_computable(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    r = cli("info", _edit(write_csv, static_table(60)))
    assert r.exit_code == 4 and "60 samples; at least 100" in r.stderr
    r = cli("info", write_csv(",".join(BENCH_HEADER) + "\n", "empty.csv"))
    assert r.exit_code == 4 and "0 samples" in r.stderr


def test_stuck_channel(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    cols = static_table()
    cols["gyro_y"][:] = 10.0
    r = cli("info", _edit(write_csv, cols))
    assert r.exit_code == 3 and "channel gyro_y is constant" in r.stderr and "300 samples" in r.stderr


def test_clipped_channel(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    cols = static_table(2000)
    cols["gyro_x"] = np.minimum(cols["gyro_x"], 1.5)  # ~10 % of samples at the rail
    r = cli("info", _edit(write_csv, cols))
    assert r.exit_code == 3 and "channel gyro_x looks clipped" in r.stderr and "maximum" in r.stderr


def test_quantized_but_unclipped_channel_passes(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    cols = static_table(2000)
    cols["gyro_x"] = np.round(cols["gyro_x"])  # a handful of levels, rarest at the extremes
    assert cli("info", _edit(write_csv, cols)).exit_code == 0
    cols["gyro_x"] = (np.arange(2000) % 10 == 0) * 1.0 + 10.0  # two levels (noise below 1 LSB)
    assert cli("info", _edit(write_csv, cols, name="two.csv")).exit_code == 0


@pytest.mark.parametrize(
    ("scale", "declared", "hint"),
    [
        (1.0, "m/s^2", "looks like g"),  # data in g, declared m/s^2
        (9.80665, "g", "looks like m/s^2"),  # data in m/s^2, declared g
        (1.0, "mg", "looks like g"),  # data in g, declared mg
        (1000.0, "g", "looks like mg"),  # data in mg, declared g
    ],
)
def test_accel_magnitude_unit_hints(cli, write_csv, scale, declared, hint) -> None:  # type: ignore[no-untyped-def]
    cols = static_table()
    for ax in "xyz":
        cols[f"accel_{ax}"] = cols[f"accel_{ax}"] * scale
    header = ["time_s"] + [f"gyro_{a}[deg/h]" for a in "xyz"] + [f"accel_{a}" for a in "xyz"]
    r = cli("info", _edit(write_csv, cols, header), "--accel-unit", declared)
    assert r.exit_code == 3
    assert "mean accelerometer magnitude" in r.stderr and hint in r.stderr and "expected about 1 g" in r.stderr


def test_partial_accel_triad_rule(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    t = np.arange(300) / 100.0
    noise = 2e-4 * np.random.default_rng(3).standard_normal(300)
    # a single horizontal axis reads ~0 g at rest: accepted
    p = write_csv(csv_text({"t": t, "a": noise}, ["time_s", "accel_x[g]"]))
    assert cli("info", p).exit_code == 0
    # a single vertical axis in m/s^2 declared as g reads 9.8 g: refused with a hint
    p = write_csv(csv_text({"t": t, "a": 9.80665 + noise}, ["time_s", "accel_z[g]"]), "v.csv")
    r = cli("info", p)
    assert r.exit_code == 3 and "expected at most 1.1 g for 1 axis" in r.stderr and "looks like m/s^2" in r.stderr


def test_gyro_unit_plausibility_warnings(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    cols = static_table()
    header = ["time_s"] + [f"gyro_{a}" for a in "xyz"] + [f"accel_{a}[g]" for a in "xyz"]
    r = cli("info", _edit(write_csv, cols, header), "--gyro-unit", "rad/s")  # really deg/h
    assert r.exit_code == 0 and "implausible for a sensor at rest" in r.stderr and "look like deg/h" in r.stderr
    for ax in "xyz":
        cols[f"gyro_{ax}"] = cols[f"gyro_{ax}"] * 4.84813681109536e-06  # really rad/s
    r = cli("info", _edit(write_csv, cols, header, name="b.csv"), "--gyro-unit", "deg/h")
    assert r.exit_code == 0 and "look like rad/s" in r.stderr


def test_rate_required_without_time_column(cli, fixtures_dir) -> None:  # type: ignore[no-untyped-def]
    r = cli("info", fixtures_dir / "recordings" / "single_axis_gyro.csv")
    assert r.exit_code == 2 and "no time column" in r.stderr and "--rate" in r.stderr


def test_rate_contradicting_the_time_column(cli, bench_csv) -> None:  # type: ignore[no-untyped-def]
    r = cli("info", bench_csv, "--rate", "50")
    assert r.exit_code == 3 and "--rate = 50 Hz does not match the time column" in r.stderr


def test_unknown_and_conflicting_units(cli, bench_csv, write_csv) -> None:  # type: ignore[no-untyped-def]
    r = cli("info", bench_csv, "--gyro-unit", "furlong/fortnight")
    assert r.exit_code == 3 and "unknown gyro unit 'furlong/fortnight'" in r.stderr and "deg/h" in r.stderr
    r = cli("info", bench_csv, "--gyro-unit", "rad/s")
    assert r.exit_code == 3 and "declared in deg/h by the file but in rad/s" in r.stderr
    header = ["time_s"] + [f"gyro_{a}[deg/hour]" for a in "xyz"] + [f"accel_{a}[g]" for a in "xyz"]
    r = cli("info", _edit(write_csv, header=header))
    assert r.exit_code == 3 and "unknown gyro unit 'deg/hour'" in r.stderr


def test_file_problems(cli, tmp_path, write_csv) -> None:  # type: ignore[no-untyped-def]
    r = cli("info", tmp_path / "nope.csv")
    assert r.exit_code == 3 and "file not found" in r.stderr
    r = cli("info", write_csv("x", "rec.xlsx"))
    assert r.exit_code == 3 and "unsupported file type" in r.stderr
    r = cli("info", write_csv("not hdf5", "fake.h5"))
    assert r.exit_code == 3 and "not a readable HDF5 file" in r.stderr
    r = cli("info", write_csv("", "blank.csv"))
    assert r.exit_code == 3 and "no header row" in r.stderr
    r = cli("info", write_csv("0.0,1.0\n0.01,2.0\n", "nohead.csv"))
    assert r.exit_code == 3 and "expected a header row" in r.stderr


def test_ragged_row(cli, write_csv) -> None:  # type: ignore[no-untyped-def]
    def edit(lines):  # type: ignore[no-untyped-def]
        lines[120] += ",1.0,2.0"

    p = _edit(write_csv, edit=edit)
    r = cli("info", p)
    assert r.exit_code == 3 and "malformed CSV" in r.stderr and "Expected 7 fields in line 121, saw 9" in r.stderr
    gz = p.with_name("rec.csv.gz")
    gz.write_bytes(gzip.compress(p.read_bytes()))
    for path in (p, gz):
        for chunk_rows in (1, 7, 119, 120, 121):  # the bad row first, last or inside a parser block
            with pytest.raises(InputDataError, match="Expected 7 fields in line 121, saw 9"):
                read_recording(path, chunk_rows=chunk_rows)


def test_hdf5_other_layouts(cli, tmp_path) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "logger.h5"
    rng = np.random.default_rng(5)
    with h5py.File(p, "w") as f:
        f["sensors/fog/rate"] = 11.2 + 1.2 * rng.standard_normal(500)  # deg/h
        f["sensors/fog/t"] = np.arange(500) / 50.0
    r = cli("info", p)
    assert r.exit_code == 3 and "no /imu group" in r.stderr and "/sensors/fog/rate" in r.stderr
    r = cli("info", p, "--dataset", "gyro_z=/sensors/fog/rate", "--dataset", "time_s=/sensors/fog/t", "--gyro-unit", "deg/h", "--json")
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["sample_rate_hz"] == 50.0 and d["channels"]["gyro_z"]["input_unit"] == "deg/h"
    assert d["channels"]["gyro_z"]["mean"] == pytest.approx(11.2 * 4.84813681109536e-06, rel=0.02)
    # a triad stored as one (n, 3) dataset: pick columns with [k]
    with h5py.File(p, "a") as f:
        f["sensors/acc"] = np.column_stack([1e-4 * rng.standard_normal(500), 1e-4 * rng.standard_normal(500), 1.0 + 1e-4 * rng.standard_normal(500)])
    args = [f"--dataset=accel_{a}=/sensors/acc[{i}]" for i, a in enumerate("xyz")]
    r = cli("info", p, *args, "--dataset", "time_s=/sensors/fog/t", "--accel-unit", "g", "--json")
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["channels"]["accel_z"]["mean"] == pytest.approx(9.80665, rel=1e-4)
    r = cli("info", p, "--dataset", "accel_x=/sensors/acc", "--rate", "50")
    assert r.exit_code == 3 and "has shape (500, 3); expected a 1-D dataset (or pick a column: /sensors/acc[0])" in r.stderr
    r = cli("info", p, "--dataset", "accel_x=/sensors/acc[3]", "--rate", "50")
    assert r.exit_code == 3 and "expected (n, m) with m > 3" in r.stderr
    r = cli("info", p, "--dataset", "gyro_z=/nope")
    assert r.exit_code == 3 and "no dataset '/nope' for gyro_z" in r.stderr
    r = cli("info", p, "--columns", "gyro_z=x")
    assert r.exit_code == 2 and "--columns applies to CSV" in r.stderr


def test_output_exists_force_and_atomicity(cli, bench_csv, tmp_path, write_csv) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "out.h5"
    r = cli("ingest", bench_csv, "-o", out)
    assert r.exit_code == 0 and "-> " in r.stdout and out.exists()
    before = out.read_bytes()
    r = cli("ingest", bench_csv, "-o", out)
    assert r.exit_code == 5 and "output file exists; use --force" in r.stderr
    assert out.read_bytes() == before
    assert cli("ingest", bench_csv, "-o", out, "--force", "--quiet").exit_code == 0
    # a failing validation (stuck channel found at the end) leaves no output and no temp file
    cols = static_table()
    cols["accel_x"][:] = 0.0
    bad = _edit(write_csv, cols, name="stuck.csv")
    out2 = tmp_path / "never.h5"
    r = cli("ingest", bad, "-o", out2)
    assert r.exit_code == 3 and "constant" in r.stderr
    assert not out2.exists() and not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    r = cli("ingest", bench_csv, "-o", tmp_path / "no_such_dir" / "x.h5")
    assert r.exit_code == 5 and "does not exist" in r.stderr
    r = cli("ingest", bench_csv, "-o", tmp_path / "x.parquet")
    assert r.exit_code == 2 and "unsupported output file type" in r.stderr


@pytest.mark.parametrize("suffix", [".h5", ".csv"])
def test_noise_only_synthesized_files_read_back(tmp_path, cli, suffix):  # type: ignore[no-untyped-def]
    """Files marked noise_only = 1 (inertia synth --noise-only) skip the 1 g accelerometer check;
    an unmarked file with the same content is still refused with the units hint."""
    from inertia_cli.noise.model import NoiseModel, save_noise_model

    model = NoiseModel.merge(
        NoiseModel.from_coefficients("gyro", N=1e-6), NoiseModel.from_coefficients("accel", N=1e-4)
    )
    save_noise_model(model, tmp_path / "m.json")
    out = tmp_path / f"noise{suffix}"
    r = cli("synth", tmp_path / "m.json", "--duration", "20", "--rate", "100", "--seed", "3",
            "-o", out, "--noise-only", "-q")
    assert r.exit_code == 0, r.stderr
    r = cli("info", out)
    assert r.exit_code == 0, r.stderr
    if suffix == ".csv":  # drop the metadata lines: now it claims to be at rest and is refused
        text = "\n".join(ln for ln in out.read_text().splitlines() if not ln.startswith("#"))
        bare = tmp_path / "bare.csv"
        bare.write_text(text + "\n")
        r = cli("info", bare)
        assert r.exit_code == 3 and "accel" in r.stderr
