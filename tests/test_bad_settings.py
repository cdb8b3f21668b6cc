"""Settings that ended in exit 70 or were accepted although wrong (issue 14, defects 8 and 12).

Each case is reproduced as it was reported; the expected exit code is the documented one
(docs/exit-codes.md: 2 bad option value, 3 bad input file) and the message names the value.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import pytest

from inertia_cli.noise.model import NoiseModel, save_noise_model

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "recordings"
REC = FIXTURES / "static_imu.h5"
BENCH = FIXTURES / "static_imu_bench.csv"


def _no_traceback(r) -> None:  # type: ignore[no-untyped-def]
    assert "internal error" not in r.stderr and "Traceback" not in r.stderr and "Warning" not in r.stderr, r.stderr


@pytest.fixture()
def huge_model(tmp_path) -> Path:
    """A six-channel noise model whose gyro N is 1e300 (written as JSON, as a user could)."""
    p = tmp_path / "huge.json"
    m = NoiseModel.merge(NoiseModel.from_coefficients("gyro", N=1e-5, sample_rate_hz=10.0),
                         NoiseModel.from_coefficients("accel", N=1e-4))
    save_noise_model(m, p)
    doc = json.loads(p.read_text())
    for ch in ("gyro_x", "gyro_y", "gyro_z"):
        doc["channels"][ch]["terms"]["N"]["value"] = 1e300
    p.write_text(json.dumps(doc))
    return p


# ---- defect 8: exit 70 instead of 2, 3 or 4 ----------------------------------------------


def test_model_with_n_1e300_is_exit_3(huge_model, cli, tmp_path) -> None:
    # synth, align and allan --noise-model raised OverflowError
    for args in (("synth", huge_model, "--duration", "10", "-o", tmp_path / "s.h5"),
                 ("align", "--noise-model", huge_model),
                 ("allan", REC, "--noise-model", huge_model)):
        r = cli(*args, "-q")
        assert r.exit_code == 3, r.stderr
        assert "gyro_x.terms.N.value: 1e+300 is out of range; expected a value from 0 to 1e+10" in r.stderr
        _no_traceback(r)
    assert not (tmp_path / "s.h5").exists()


def test_synth_lat_nan_91_and_negative_level_are_usage_errors(cli, tmp_path) -> None:
    base = ("synth", "--color", "white", "--level", "1e-5", "--rate", "10", "--duration", "10", "-q")
    for lat, shown in (("nan", "latitude nan deg"), ("91", "latitude 91 deg")):
        r = cli(*base, "-o", tmp_path / "s.h5", "--lat-deg", lat)
        assert r.exit_code == 2 and f"{shown}: expected a value within -90..90 deg" in r.stderr, r.stderr
    for level in ("-1", "gyro=-1", "nan"):
        r = cli("synth", "--color", "white", "--level", level, "--rate", "10", "--duration", "10", "-q",
                "-o", tmp_path / "s.h5")
        assert r.exit_code == 2 and "expected a finite value >= 0" in r.stderr, (level, r.stderr)
    assert not (tmp_path / "s.h5").exists()


@pytest.mark.parametrize("g", ["0", "-9.8", "1e6"])
def test_scenario_gravity_out_of_range_is_exit_3(cli, tmp_path, g) -> None:
    sc = tmp_path / "pad.toml"
    sc.write_text(f"[site]\ng_m_s2 = {g}\n")
    r = cli("align", "--scenario", sc, "-q")
    assert r.exit_code == 3 and "site.g_m_s2: expected a value within 9..10.5 m/s^2" in r.stderr, r.stderr
    _no_traceback(r)


def test_scenario_actuator_rate_zero_is_exit_3(cli, tmp_path) -> None:
    for key, unit in (("rate_max_deg_s", "deg/s"), ("accel_max_deg_s2", "deg/s^2")):
        sc = tmp_path / "pad.toml"
        sc.write_text(f"[actuator]\n{key} = 0\n")
        r = cli("align", "--scenario", sc, "-q")
        assert r.exit_code == 3 and f"actuator.{key}: expected a finite value > 0 {unit}, got 0 {unit}" in r.stderr
        _no_traceback(r)


def test_hdf5_soft_link_loop_is_exit_3(cli, tmp_path) -> None:
    p = tmp_path / "loop.h5"
    with h5py.File(p, "w") as f:
        f["imu"] = h5py.SoftLink("/imu")  # the canonical group is a link to itself
        f["data/a"] = h5py.SoftLink("/data/b")
        f["data/b"] = h5py.SoftLink("/data/a")
    for extra in ((), ("--dataset", "gyro_x=/data/a")):
        r = cli("info", p, *extra)
        assert r.exit_code == 3 and "soft-link loop" in r.stderr and str(p) in r.stderr, r.stderr
        _no_traceback(r)


# ---- defect 12: accepted although wrong, or a poor message ----------------------------------


def test_columns_mapping_that_drops_a_channel_is_refused(cli) -> None:
    # --columns gyro_x=gyro_y silently dropped gyro_y; docs/data-format.md: a column used twice is refused
    r = cli("info", BENCH, "--columns", "gyro_x=gyro_y")
    assert r.exit_code == 3 and "maps gyro_x=gyro_y, the column of channel gyro_y" in r.stderr, r.stderr
    swap = cli("info", BENCH, "--columns", "gyro_x=gyro_y,gyro_y=gyro_x")  # a swap uses each column once
    assert swap.exit_code == 0, swap.stderr


def test_fit_with_no_terms_is_a_usage_error(cli, monkeypatch) -> None:
    monkeypatch.setattr("inertia_cli.io.read_recording", lambda *a, **k: pytest.fail("read before the check"))
    r = cli("fit", REC, "--terms", "", "-q")
    assert r.exit_code == 2 and "no term to fit" in r.stderr


def test_report_suffix_must_be_html(cli, tmp_path) -> None:
    # --report q.pdf wrote HTML into a .pdf
    spec = tmp_path / "spec.toml"
    spec.write_text("[gyro]\nN_max_deg_rt_h = 1\n")
    r = cli("qualify", REC, "--spec", spec, "--report", tmp_path / "q.pdf", "-q")
    assert r.exit_code == 2 and "must be one of .html, .htm, got '.pdf'" in r.stderr, r.stderr
    res = tmp_path / "q.json"
    assert cli("qualify", REC, "--spec", spec, "--json", res, "--workers", "1", "-q").exit_code == 0
    r = cli("report", res, "-o", tmp_path / "r.pdf", "-q")
    assert r.exit_code == 2 and "got '.pdf'" in r.stderr
    assert not (tmp_path / "q.pdf").exists() and not (tmp_path / "r.pdf").exists()


def test_align_bias_nan_names_the_option(cli) -> None:
    # printed an internal name (gyro_bias_rad_s) and a numpy repr (array([nan, 0., 0.]))
    r = cli("align", "--gyro-bias-deg-h", "nan,0,0", "-q")
    assert r.exit_code == 2, r.stderr
    assert r.stderr.strip() == "inertia: error: --gyro-bias-deg-h: expected three finite numbers, got 'nan,0,0'"


def test_synth_unknown_colour_names_the_colours(cli, tmp_path) -> None:
    # said "needs a model or a colour" although a colour was given
    r = cli("synth", "--color", "mauve", "--rate", "10", "--duration", "10", "-o", tmp_path / "s.h5", "-q")
    assert r.exit_code == 2
    assert "color 'mauve': expected one of violet, blue, white, pink, red" in r.stderr


def test_short_csv_row_names_the_field_count(cli, tmp_path) -> None:
    # a short row was reported as NaN rather than "expected 7 fields, saw 5"
    lines = BENCH.read_text().splitlines(keepends=True)
    header = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    k = header + 5000  # far past the lines the delimiter is sniffed on
    lines[k] = ",".join(lines[k].split(",")[:5]) + "\n"
    p = tmp_path / "short.csv"
    p.write_text("".join(lines))
    r = cli("info", p)
    assert r.exit_code == 3 and f"line {k + 1}: expected 7 fields, saw 5" in r.stderr, r.stderr
    lines[k] = lines[k].rstrip("\n") + ",,\n"  # the same row with its two cells empty: no field-count note
    p.write_text("".join(lines))
    r = cli("info", p)
    assert r.exit_code == 3 and "NaN, Inf or empty" in r.stderr and "fields, saw" not in r.stderr, r.stderr
