"""Wiring of the health screen: ``info`` / ``ingest`` JSON and table, ``fit`` / ``predict`` /
``qualify`` warnings and ``--outliers``, the spec's ``[health]`` limits, the HTML report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from inertia_cli.units import DEG_TO_RAD

FS = 100.0
SIGMA = 1e-3


@pytest.fixture(scope="module")
def spiky(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """30 min of a single gyro (white noise, 1e-3 rad/s per sample) with 12 spikes of 40 sigma
    and a bias step of 2 sigma at 20 min; noise-only (no gravity check)."""
    from inertia_cli.io import write_hdf5
    from inertia_cli.model import Recording, RecordingMeta

    rng = np.random.default_rng(31)
    n = int(1800 * FS)
    x = 1e-4 + SIGMA * rng.standard_normal(n)
    x[rng.choice(n, 12, replace=False)] += 40 * SIGMA
    x[int(1200 * FS):] += 2 * SIGMA
    p = tmp_path_factory.mktemp("health") / "spiky.h5"
    write_hdf5(Recording.from_uniform({"gyro_z": x}, FS, meta=RecordingMeta(attributes={"noise_only": 1})), p)
    return p


def test_info_json_has_health(cli, spiky: Path) -> None:  # type: ignore[no-untyped-def]
    r = cli("info", spiky, "--json")
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    h = d["channels"]["gyro_z"]["health"]
    assert isinstance(h["outliers"], int) and h["outliers"] == 12
    assert isinstance(h["steps"], int) and h["steps"] == 1
    assert isinstance(h["stationary"], bool) and h["stationary"]
    assert h["step_list"][0]["time_s"] == pytest.approx(1200, abs=30)
    assert d["health"]["verdict"] == "warning"
    checks = {f["check"] for f in d["health"]["findings"]}
    assert checks == {"outliers", "steps"}
    for f in d["health"]["findings"]:
        assert set(f) == {"check", "channel", "severity", "message"} and f["channel"] == "gyro_z"


def test_info_table_says_it_in_words(cli, spiky: Path) -> None:  # type: ignore[no-untyped-def]
    r = cli("info", spiky)
    assert r.exit_code == 0
    out = r.stdout
    assert "health       warning (2 findings, below)" in out
    assert "outliers  steps  stationary" in out
    assert "12 outlier(s)" in out and "1 bias step(s)" in out and "[warning]" in out


def test_ingest_json_has_health(cli, spiky: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    r = cli("ingest", spiky, "-o", tmp_path / "o.h5", "--json")
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["summary"]["health"]["verdict"] == "warning"
    assert d["summary"]["channels"]["gyro_z"]["health"]["outliers"] == 12


def test_clean_file_says_ok(cli, fixtures_dir: Path) -> None:  # type: ignore[no-untyped-def]
    # the README example: 1 h at 10 Hz (36,000 samples): every check ran, nothing found
    r = cli("info", fixtures_dir / "recordings" / "example_fog_imu.h5")
    assert r.exit_code == 0
    assert "health       ok (no outliers, steps, non-stationarity, stuck runs or unit problems)\n" in r.stdout
    assert "untested" not in r.stdout
    d = json.loads(cli("info", fixtures_dir / "recordings" / "example_fog_imu.h5", "--json").stdout)
    assert d["health"] == {"verdict": "ok", "alpha": 0.005, "findings": [], "untested": []}
    for c in d["channels"].values():
        h = c["health"]
        assert h["stationarity_tested"] and h["stationary"] and h["steps_tested"]
        assert [t["tau_s"] for t in h["stationarity"]] == pytest.approx([0.1, 1.6, 6.4])


def test_too_short_to_test_says_untested(cli, fixtures_dir: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    # static_imu.h5: 12,000 samples: the stationarity test runs (from 8192), the step test does
    # not (it needs 64 blocks of 256 samples): the line names only what ran, then what did not
    r = cli("info", fixtures_dir / "recordings" / "static_imu.h5")
    assert r.exit_code == 0
    assert ("health       ok (no outliers, non-stationarity, stuck runs or unit problems; untested, the record is "
            "too short: steps (needs 16384 samples))") in r.stdout
    rows = [ln.split() for ln in r.stdout.splitlines() if ln.strip().startswith(("gyro_", "accel_"))]
    assert rows and all(row[-3:] == ["0", "untested", "yes"] for row in rows)
    d = json.loads(cli("info", fixtures_dir / "recordings" / "static_imu.h5", "--json").stdout)
    assert d["health"]["untested"] == [{"check": "steps", "channels": list(d["channels"]), "min_samples": 16384}]
    # 5,000 samples: neither; the summary must not claim "no non-stationarity"
    from inertia_cli.io import write_hdf5
    from inertia_cli.model import Recording, RecordingMeta

    x = 1e-4 + SIGMA * np.random.default_rng(3).standard_normal(5000)
    p = tmp_path / "short.h5"
    write_hdf5(Recording.from_uniform({"gyro_z": x}, FS, meta=RecordingMeta(attributes={"noise_only": 1})), p)
    r = cli("info", p)
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("  health"))
    assert line == ("  health       ok (no outliers, stuck runs or unit problems; untested, the record is too short: "
                    "steps (needs 16384 samples), non-stationarity (needs 8192 samples))")
    assert "non-stationarity," not in line.split(";")[0]
    row = next(ln for ln in r.stdout.splitlines() if ln.strip().startswith("gyro_z")).split()
    assert row[-2:] == ["untested", "untested"]


def test_fit_warns_and_removes(cli, spiky: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    r = cli("fit", spiky, "-o", tmp_path / "keep.json")
    assert r.exit_code == 0
    assert "inertia: warning:" in r.stderr and "recording health: warning" in r.stderr
    assert "12 outlier(s) kept in the fit; --outliers remove" in r.stderr
    assert "outliers (health screen): 12 found, kept" in r.stdout
    r = cli("fit", spiky, "--outliers", "remove", "-o", tmp_path / "rm.json", "--quiet")
    assert r.exit_code == 0 and "12 outlier(s) replaced by linear interpolation" in r.stderr
    model = json.loads((tmp_path / "rm.json").read_text())
    assert model["channels"]["gyro_z"]["fit"]["outliers"] == {"policy": "remove", "found": 12, "removed": 12}
    keep = json.loads((tmp_path / "keep.json").read_text())
    assert keep["channels"]["gyro_z"]["fit"]["outliers"] == {"policy": "keep", "found": 12, "removed": 0}


@pytest.mark.parametrize("command", ["fit", "predict", "qualify"])
def test_bad_outlier_policy_is_a_usage_error(cli, spiky: Path, tmp_path: Path, command: str) -> None:  # type: ignore[no-untyped-def]
    extra = {"fit": [], "predict": ["-o", tmp_path / "p"], "qualify": ["--spec", tmp_path / "none.toml"]}[command]
    r = cli(command, spiky, *extra, "--outliers", "drop")
    assert r.exit_code == 2 and "--outliers 'drop': expected one of keep, remove" in r.stderr
    assert not (tmp_path / "p").exists()


def test_predict_records_health_and_report_shows_it(cli, spiky: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    scenario = tmp_path / "short.toml"
    scenario.write_text("[run]\nt_max_s = 60\n")  # a wiring test: short runs, few of them
    out = tmp_path / "pred"
    r = cli("predict", spiky, "-o", out, "--runs", "2", "--seed", "1", "--scenario", scenario, "--quiet",
            "--outliers", "remove")
    assert r.exit_code == 0, r.stderr
    assert "recording health: warning" in r.stderr
    doc = json.loads((out / "predict.json").read_text())
    assert doc["sensor"]["health"]["verdict"] == "warning"
    assert doc["sensor"]["health"]["channels"]["gyro_z"]["outliers"] == 12
    assert doc["sensor"]["model"]["channels"]["gyro_z"]["fit"]["outliers"]["removed"] == 12
    html = (out / "report.html").read_text()
    assert "Recording health" in html and "12 outlier(s)" in html and "12 removed" in html


def _spec(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "spec.toml"
    p.write_text(body)
    return p


def test_qualify_health_limits(cli, spiky: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    spec = _spec(tmp_path, "[health]\nmax_outlier_rate = 1e-5\nmax_steps = 0\nrequire_stationary = true\n")
    r = cli("qualify", spiky, "--spec", spec, "--json", "-", "--workers", "1", "--seed", "3", "--quiet")
    assert r.exit_code == 1, r.stderr
    d = json.loads(r.stdout)
    s = d["sensors"][0]
    checks = {c["check"]: c for c in s["checks"]}
    rate = 12 / (1800 * FS)
    assert checks["health.gyro_z.outlier_rate"]["status"] == "fail"  # 6.7e-5 > 1e-5
    assert checks["health.gyro_z.outlier_rate"]["measured"] == pytest.approx(rate)
    assert checks["health.gyro_z.steps"]["status"] == "fail"
    assert checks["health.gyro_z.stationary"]["status"] == "pass"
    assert s["health"]["channels"]["gyro_z"]["outliers"] == 12
    assert any("recording health: warning" in n for n in s["notes"])
    assert d["spec"]["health"] == {"max_outlier_rate": 1e-5, "max_steps": 0, "require_stationary": True}
    # a looser spec passes the same sensor
    spec2 = _spec(tmp_path, "[health]\nmax_outlier_rate = 1e-3\nmax_steps = 1\n")
    r = cli("qualify", spiky, "--spec", spec2, "--json", "-", "--workers", "1", "--seed", "3", "--quiet",
            "--outliers", "remove")
    assert r.exit_code == 0, r.stderr
    s = json.loads(r.stdout)["sensors"][0]
    assert s["model"]["channels"]["gyro_z"]["fit"]["outliers"]["removed"] == 12


def test_qualify_short_record_stationarity_untested(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """Below 8192 samples require_stationary is marginal and says "untested"; the report's health
    section does not claim "no non-stationarity"."""
    from inertia_cli.io import write_hdf5
    from inertia_cli.model import Recording, RecordingMeta

    x = 1e-4 + SIGMA * np.random.default_rng(5).standard_normal(6000)
    p = tmp_path / "short.h5"
    write_hdf5(Recording.from_uniform({"gyro_z": x}, FS, meta=RecordingMeta(attributes={"noise_only": 1})), p)
    spec = _spec(tmp_path, "[health]\nrequire_stationary = true\nmax_steps = 0\n")
    html = tmp_path / "q.html"
    r = cli("qualify", p, "--spec", spec, "--json", "-", "--workers", "1", "--seed", "3", "--quiet", "--report", html)
    assert r.exit_code == 0, r.stderr
    checks = {c["check"]: c for c in json.loads(r.stdout)["sensors"][0]["checks"]}
    st = checks["health.gyro_z.stationary"]
    assert st["status"] == "marginal"
    assert st["message"] == ("gyro_z: stationarity untested: the record (6000 samples) is shorter than the 8192 "
                             "samples the test needs")
    assert checks["health.gyro_z.steps"]["status"] == "marginal"
    assert checks["health.gyro_z.steps"]["message"].startswith("gyro_z: steps untested: the record (6000 samples)")
    text = html.read_text()
    assert "No outliers, stuck runs or unit problems found" not in text  # the old wording
    assert ("No outliers, stuck runs or unit problems; untested, the record is too short: steps (needs 16384 "
            "samples), non-stationarity (needs 8192 samples).") in text
    assert "<td>untested</td><td>untested</td>" in text  # steps and stationary columns


@pytest.mark.parametrize(("body", "message"), [
    ("[health]\nmax_outliers = 3\n", "unknown key health.'max_outliers'"),
    ("[health]\nmax_outlier_rate = 2\n", "health.max_outlier_rate must be a fraction 0 ... 1"),
    ("[health]\nmax_steps = -1\n", "health.max_steps must be a non-negative integer"),
    ("[health]\nrequire_stationary = 1\n", "health.require_stationary"),
])
def test_bad_health_spec(cli, spiky: Path, tmp_path: Path, body: str, message: str) -> None:  # type: ignore[no-untyped-def]
    r = cli("qualify", spiky, "--spec", _spec(tmp_path, body), "--quiet")
    assert r.exit_code == 3 and message in r.stderr


def test_deg_s_read_as_rad_s_verdict_bad(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(4)
    n = 20_000
    rows = ["time_s,gx,gy,gz"] + [
        f"{i / FS!r},{0.38 + 0.4 * a:.5f},{-0.44 + 0.4 * b:.5f},{-0.27 + 0.4 * c:.5f}"
        for i, (a, b, c) in enumerate(rng.standard_normal((n, 3)).tolist())]
    p = tmp_path / "adis_like.csv"
    p.write_text("\n".join(rows) + "\n")
    cols = ["--columns", "gyro_x=gx,gyro_y=gy,gyro_z=gz"]
    r = cli("info", p, *cols, "--gyro-unit", "rad/s", "--json")
    assert r.exit_code == 0
    d = json.loads(r.stdout)
    assert d["health"]["verdict"] == "bad"
    unit = [f for f in d["health"]["findings"] if f["check"] == "units"][0]
    assert unit["severity"] == "bad" and "the values look like deg/s, not rad/s (--gyro-unit deg/s)" in unit["message"]
    assert "look like deg/s" in r.stderr  # the reader's own check says so too
    ok = json.loads(cli("info", p, *cols, "--gyro-unit", "deg/s", "--json").stdout)
    assert ok["health"]["verdict"] == "ok"
    # the mean of n samples of sd 0.4 deg/s: within 4 standard errors
    assert ok["channels"]["gyro_x"]["mean"] == pytest.approx(0.38 * DEG_TO_RAD, abs=4 * 0.4 / np.sqrt(n) * DEG_TO_RAD)
