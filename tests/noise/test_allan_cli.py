"""``inertia allan`` wiring: outputs, units, exit codes (the numerics are tested elsewhere)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from inertia_cli import api
from inertia_cli.units import RAD_S_TO_DPH


@pytest.fixture
def rec_csv(tmp_path: Path, rng: np.random.Generator) -> Path:
    n, fs = 4000, 50.0
    t = np.arange(n) / fs
    g = 1e-4 * rng.normal(size=(n, 3))
    a = 1e-3 * rng.normal(size=(n, 3)) + [0.0, 0.0, 9.80665]
    p = tmp_path / "rec.csv"
    header = "time_s,gyro_x[rad/s],gyro_y[rad/s],gyro_z[rad/s],accel_x[m/s^2],accel_y[m/s^2],accel_z[m/s^2]"
    np.savetxt(p, np.c_[t, g, a], delimiter=",", header=header, comments="", fmt="%.17g")
    return p


def test_json_is_si_and_matches_api(cli, rec_csv: Path) -> None:
    r = cli("allan", rec_csv, "--json", "--channels", "gyro_x,accel_z", "--display-units", "--taus", "log:3")
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["schema"] == "inertia.allan/1" and list(d["channels"]) == ["gyro_x", "accel_z"]
    ref = api.allan(rec_csv, taus="log:3", channels=["gyro_x", "accel_z"])
    assert d["channels"]["gyro_x"]["dev"] == pytest.approx(ref.channels["gyro_x"].dev.tolist(), rel=1e-15)
    assert d["channels"]["gyro_x"]["unit"] == "rad/s"


def test_table_display_units_and_csv(cli, rec_csv: Path, tmp_path: Path) -> None:
    out = tmp_path / "allan.csv"
    r = cli("allan", rec_csv, "-o", out, "--display-units", "--estimator", "ohdev", "--ci", "0.9")
    assert r.exit_code == 0, r.stderr
    assert "gyro_x [deg/h]" in r.stdout and "accel_x [ug]" in r.stdout and "90.0 %" in r.stdout
    rows = list(csv.DictReader(out.open()))
    res = api.allan(rec_csv, estimator="ohdev", ci_level=0.9)
    assert len(rows) == sum(ch.tau_s.size for ch in res.channels.values())  # one row per channel and tau
    first = rows[0]
    assert first["channel"] == "gyro_x" and first["unit"] == "rad/s"
    assert float(first["dev"]) == res.channels["gyro_x"].dev[0]  # CSV is SI at full precision
    shown = float(r.stdout.split("gyro_x [deg/h]")[1].splitlines()[2].split()[1])
    assert shown == pytest.approx(res.channels["gyro_x"].dev[0] * RAD_S_TO_DPH, rel=1e-4)
    # never overwrite without --force: exit 5, file untouched
    before = out.read_bytes()
    r2 = cli("allan", rec_csv, "-o", out)
    assert r2.exit_code == 5 and out.read_bytes() == before
    assert cli("allan", rec_csv, "-o", out, "--force").exit_code == 0


def test_plot_and_psd_outputs(cli, rec_csv: Path, tmp_path: Path) -> None:
    png, svg, psd = tmp_path / "a.png", tmp_path / "a.svg", tmp_path / "psd.csv"
    assert cli("allan", rec_csv, "--plot", png, "--psd", psd, "--quiet").exit_code == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert cli("allan", rec_csv, "--plot", svg, "--display-units", "--channels", "accel_y").exit_code == 0
    assert b"<svg" in svg.read_bytes()[:500]
    rows = list(csv.DictReader(psd.open()))
    assert {r["channel"] for r in rows} == {"gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"}
    assert cli("allan", rec_csv, "--plot", tmp_path / "a.jpg").exit_code == 2


def test_usage_errors(cli, rec_csv: Path) -> None:
    assert cli("allan", rec_csv, "--estimator", "totdev").exit_code == 2
    assert cli("allan", rec_csv, "--taus", "weekly").exit_code == 2
    assert cli("allan", rec_csv, "--ci", "1.2").exit_code == 2
    assert cli("allan", rec_csv, "--channels", "gyro_w").exit_code == 2
    r = cli("allan", rec_csv, "--taus", "1e6")
    assert r.exit_code == 4 and "tau" in r.stderr
    r = cli("allan", rec_csv, "--taus", "0.1,1,1e6")
    assert r.exit_code == 0 and "warning: dropped 1 tau" in r.stderr


def test_noise_model_option(cli, rec_csv: Path, tmp_path: Path) -> None:
    from inertia_cli.noise.model import NoiseModel, save_noise_model

    model = NoiseModel.from_coefficients("gyro", N=1e-5, K=1e-4, channels=["gyro_x"])
    path = tmp_path / "model.json"
    save_noise_model(model, path)
    r = cli("allan", rec_csv, "--json", "--channels", "gyro_x", "--noise-model", path)
    assert r.exit_code == 0, r.stderr
    alpha = json.loads(r.stdout)["channels"]["gyro_x"]["alpha"]
    res = api.allan(rec_csv, channels=["gyro_x"], noise_model=model)
    assert alpha == res.channels["gyro_x"].alpha.tolist() and set(res.channels["gyro_x"].alpha_source) == {"model"}
    assert alpha[0] == 0 and alpha[-1] == -2  # crossover sqrt(3) N / K = 0.17 s


def test_allan_bad_plot_suffix_is_refused_before_any_work(cli, tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    import inertia_cli.api as api

    def boom(*a, **k):  # type: ignore[no-untyped-def]
        raise AssertionError("computed although the plot path is bad")

    monkeypatch.setattr(api, "allan", boom)
    out = tmp_path / "a.csv"
    r = cli("allan", tmp_path / "missing.h5", "--plot", tmp_path / "x.xyz", "-o", out)
    assert r.exit_code == 2 and ".png" in r.stderr
    assert not out.exists()
