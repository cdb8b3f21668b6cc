"""`inertia fit TABLE`: an Allan table gives the same fit as the recording it came from, every
accepted form reads to the same SI curve, and bad tables exit 3 naming file, row and column.

Independent truths: the recording's own fit (a table of the same points must give the same
coefficients: research note s. 10.7, "table mode equals raw mode"), hand-computed unit factors
and the avar package's normalisation (N - 2m terms over 2(N - 2m + 1)).
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from inertia_cli.errors import ExitCode
from inertia_cli.units import DPH_TO_RAD_S


@pytest.fixture(scope="module")
def rec_and_fit(tmp_path_factory):  # type: ignore[no-untyped-def]
    from inertia_cli.io import write_hdf5
    from inertia_cli.noise.fit import fit_noise_model
    from inertia_cli.noise.model import NoiseModel
    from inertia_cli.noise.synth import synthesize_recording

    model = NoiseModel.from_coefficients("gyro", N=2e-3, B=5e-4, K=3e-5)
    rec = synthesize_recording(model, 3600.0, 50.0, rng=np.random.default_rng(9), noise_only=True)
    path = tmp_path_factory.mktemp("tab") / "rec.h5"
    write_hdf5(rec, path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return path, rec, fit_noise_model(rec)


def _same(a, b, rel=1e-9):  # type: ignore[no-untyped-def]
    for name, ch in a.channels.items():
        for t in "QNBKR":
            assert ch.terms[t].status == b.channels[name].terms[t].status, (name, t)
            assert ch.terms[t].value == pytest.approx(b.channels[name].terms[t].value, rel=rel), (name, t)


def test_allan_outputs_fit_like_the_recording(cli, tmp_path, rec_and_fit) -> None:  # type: ignore[no-untyped-def]
    """`inertia allan -o a.csv` and `--json` written from the recording, then `inertia fit` of
    each: the same octave points and record length, so the same model (the CSV stores floats
    with 17 digits)."""
    from inertia_cli.noise.model import load_noise_model

    path, _, direct = rec_and_fit
    csv_p, json_p = tmp_path / "a.csv", tmp_path / "a.json"
    assert cli("allan", path, "-o", csv_p, "-q").exit_code == 0
    r = cli("allan", path, "--json", "-q")
    assert r.exit_code == 0
    json_p.write_text(r.stdout)
    for table in (csv_p, json_p):
        out = tmp_path / f"{table.suffix[1:]}.model.json"
        r = cli("fit", table, "-o", out, "-q")
        assert r.exit_code == 0, r.stderr
        m = load_noise_model(out)
        _same(m, direct)
        assert m.sample_rate_hz == pytest.approx(50.0) and m.duration_s == pytest.approx(3600.0, rel=1e-6)
        notes = " ".join(m.channels["gyro_x"].fit["notes"])
        assert "conditional on the record length n = 180000" in notes


def _long_rows(direct, rec, *, value: str, names: dict[str, str], n_col: bool):  # type: ignore[no-untyped-def]
    from inertia_cli.noise.allan import allan_deviation
    from inertia_cli.noise.taus import tau_grid

    fs, n = rec.sample_rate_hz, rec.n_samples
    m = tau_grid("octave", n, fs, "oadev")
    rows = ["channel,tau_s," + value + (",n" if n_col else "") + ",comment"]
    for ch in direct.channels:
        dev, _ = allan_deviation(np.asarray(rec.channels[ch]), fs, m)
        for mi, d in zip(m, dev):
            v = d**2 if value == "avar" else d
            rows.append(f"{names.get(ch, ch)},{float(mi / fs)!r},{float(v)!r}" + (f",{n}" if n_col else "") + ",ignored")
    return rows


def test_long_table_with_mapped_names_avar_and_n_column(cli, tmp_path, rec_and_fit) -> None:  # type: ignore[no-untyped-def]
    """The long form (channel, tau_s, avar, n, any other column), channel names mapped with
    --columns as for recordings, the record length from the n column: the recording's fit."""
    from inertia_cli.noise.model import load_noise_model

    _, rec, direct = rec_and_fit
    names = {"gyro_x": "Gyro X", "gyro_y": "Gyro Y", "gyro_z": "Gyro Z"}
    p = tmp_path / "long.csv"
    p.write_text("\n".join(_long_rows(direct, rec, value="avar", names=names, n_col=True)) + "\n")
    out = tmp_path / "m.json"
    cols = ",".join(f"{k}={v}" for k, v in names.items())
    r = cli("fit", p, "--rate", "50", "--columns", cols, "-o", out, "-q")
    assert r.exit_code == 0, r.stderr
    _same(load_noise_model(out), direct, rel=1e-6)
    # without n, --samples gives the record length
    q = tmp_path / "long_adev.csv"
    q.write_text("\n".join(_long_rows(direct, rec, value="adev", names={}, n_col=False)) + "\n")
    r = cli("fit", q, "--rate", "50", "--samples", str(rec.n_samples), "-o", tmp_path / "m2.json", "-q")
    assert r.exit_code == 0, r.stderr
    _same(load_noise_model(tmp_path / "m2.json"), direct, rel=1e-6)


def test_wide_table_units_and_the_avar_package_normalisation(tmp_path) -> None:
    """Wide form (tau_s + one column per channel, named by --columns) in deg/h: SI = value x
    pi/180/3600. avar-package long tables (scale_index, type columns): their AVAR divides
    N - 2m terms by 2(N - 2m + 1), so the reader multiplies by (N - 2m + 1)/(N - 2m)."""
    from inertia_cli.io.allan_table import read_allan_table

    tau = [0.01, 0.02, 0.04, 0.08]
    p = tmp_path / "wide.csv"
    p.write_text("tau_s,gx_dph,other\n" + "".join(f"{t},{10 / math.sqrt(t / 0.01)},x\n" for t in tau))
    tab = read_allan_table(p, columns="gyro_x=gx_dph", gyro_unit="deg/h", rate_hz=100, samples=1000)
    ch = tab.channels["gyro_x"]
    np.testing.assert_allclose(ch.adev, [10 / math.sqrt(t / 0.01) * DPH_TO_RAD_S for t in tau], rtol=1e-15)
    np.testing.assert_array_equal(ch.m, [1, 2, 4, 8])
    assert tab.form == "wide" and ch.n_samples == 1000
    n = 40
    q = tmp_path / "avar_pkg.csv"
    q.write_text("channel,scale_index,tau_s,avar,adev,type,n\n" + "".join(
        f"gyro_x,{j},{2**j / 10},{4.0},{2.0},mo,{n}\n" for j in range(1, 5)))
    tab = read_allan_table(q, rate_hz=10)
    m = np.array([2, 4, 8, 16])
    np.testing.assert_allclose(tab.channels["gyro_x"].adev, 2.0 * np.sqrt((n - 2 * m + 1) / (n - 2 * m)), rtol=1e-14)
    assert "avar-package" in tab.notes[0]


BAD = [
    ("channel,tau_s,foo\ngyro_x,0.01,1\ngyro_x,0.02,1\ngyro_x,0.04,1\n", ("no 'adev'",)),
    ("channel,tau_s,adev\ngyro_x,0.01,1e-3\ngyro_x,0.02,nan\ngyro_x,0.04,1e-3\n", ("row 3", "'adev'", "nan")),
    ("channel,tau_s,adev\ngyro_x,0.01,1e-3\ngyro_x,0.02,0\ngyro_x,0.04,1e-3\n", ("row 3", "'adev'", "> 0")),
    ("channel,tau_s,adev\ngyro_x,0.01,1e-3\ngyro_x,0.02,-1e-3\ngyro_x,0.04,1e-3\n", ("row 3", "'adev'", "> 0")),
    ("channel,tau_s,adev\ngyro_x,0.01,1e-3\ngyro_x,0.02,1e-3\ngyro_x,0.02,1e-3\n", ("row 4", "'tau_s'", "repeats")),
    ("channel,tau_s,adev\ngyro_x,0.01,1e-3\ngyro_x,0.04,1e-3\ngyro_x,0.02,1e-3\n", ("row 4", "'tau_s'", "increase")),
    ("channel,tau_s,adev\ngyro_x,0.01,1e-3\ngyro_x,0.02,1e-3\n", ("gyro_x", "at least 3")),
    ("channel,tau_s,adev\ngyro_x,0.01,1e-3\ngyro_x,0.02,abc\ngyro_x,0.04,1e-3\n", ("row 3", "'adev'", "not a number")),
    ("channel,tau_s,adev\ngyro_x,0.01,1e-3\ngyro_x,0.02,1e-3\ngyro_x,0.04,1e-3\ngyro_x,0.64,1e-3\n",
     ("row 5", "'tau_s'", "needs at least 2 x 64 = 128 samples", "--samples gives 100")),
    ("channel,tau_s,adev\ngyro_x,0.01,1e-3\ngyro_x,0.015,1e-3\ngyro_x,0.04,1e-3\n", ("row 3", "'tau_s'", "whole number")),
    ("channel,tau_s,adev\nGyro Q,0.01,1e-3\nGyro Q,0.02,1e-3\nGyro Q,0.04,1e-3\n", ("row 2", "'channel'", "--columns")),
]


@pytest.mark.parametrize("text,words", BAD)
def test_bad_tables_exit_3_naming_file_row_and_column(cli, tmp_path, text, words) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "bad.csv"
    p.write_text(text)
    out = tmp_path / "model.json"
    r = cli("fit", p, "--rate", "100", "--samples", "100", "-o", out, "-q")
    assert r.exit_code == ExitCode.INPUT_DATA, (r.exit_code, r.stderr)
    assert str(p) in r.stderr and "Traceback" not in r.stderr
    for w in words:
        assert w in r.stderr, (w, r.stderr)
    assert not out.exists()


def test_table_needs_rate_and_length_and_refuses_recording_options(cli, tmp_path, fixtures_dir) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "t.csv"
    p.write_text("channel,tau_s,adev\ngyro_x,0.01,1e-3\ngyro_x,0.02,7e-4\ngyro_x,0.04,5e-4\ngyro_x,0.08,3.5e-4\n")
    r = cli("fit", p, "--samples", "1000", "-q")
    assert r.exit_code == ExitCode.INPUT_DATA and "--rate" in r.stderr
    r = cli("fit", p, "--rate", "100", "-q")
    assert r.exit_code == ExitCode.INPUT_DATA and "--samples" in r.stderr
    r = cli("fit", p, "--rate", "100", "--samples", "1000", "--plot", tmp_path / "f.png", "-q")
    assert r.exit_code == ExitCode.USAGE and "--plot" in r.stderr and not (tmp_path / "f.png").exists()
    src = fixtures_dir / "recordings" / "static_imu_bench.csv"
    r = cli("fit", src, "--samples", "1000", "-q")
    assert r.exit_code == ExitCode.USAGE and "--samples" in r.stderr
    j = tmp_path / "bad.json"
    j.write_text(json.dumps({"schema": "inertia.allan/1", "estimator": "mdev", "sample_rate_hz": 100, "channels": {}}))
    r = cli("fit", j, "-q")
    assert r.exit_code == ExitCode.INPUT_DATA and "oadev" in r.stderr
