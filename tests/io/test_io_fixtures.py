"""The bundled recordings: reproducible from their generator, and physically what they claim."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from inertia_cli.io import read_recording

ROOT = Path(__file__).resolve().parents[2]
NAMES = ("static_imu_bench.csv", "static_imu.h5", "single_axis_gyro.csv")


def _generator():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("make_fixtures", ROOT / "scripts" / "make_fixtures.py")
    mod = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def test_fixtures_regenerate_byte_for_byte(tmp_path: Path, fixtures_dir: Path) -> None:
    _generator().make_all(tmp_path)
    for name in NAMES:
        assert (tmp_path / name).read_bytes() == (fixtures_dir / "recordings" / name).read_bytes(), name
    total = sum((fixtures_dir / "recordings" / n).stat().st_size for n in NAMES)
    assert total < 2_000_000


@pytest.mark.parametrize("name", ["static_imu_bench.csv", "static_imu.h5"])
def test_static_imu_fixture_shows_earth_rate_and_gravity(cli, fixtures_dir: Path, name: str) -> None:  # type: ignore[no-untyped-def]
    """Level, north-pointing IMU at 48 deg N: gyro = Omega [0, cos L, sin L] + bias, accel = [0, 0, g] + bias.

    The mean of 12 000 samples with per-sample noise 1.2 deg/h (gyro) / 200 ug (accel) has a
    standard error of 0.011 deg/h / 1.8 ug; we allow 5 standard errors.
    """
    r = cli("info", fixtures_dir / "recordings" / name, "--json")
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["n_samples"] == 12000 and d["sample_rate_hz"] == 100.0 and d["n_gaps"] == 0
    omega_dph = 7.292115e-5 * 180 / math.pi * 3600  # 15.041 deg/h
    lat = math.radians(48.0)
    bias_dph = (0.01, -0.008, 0.012)
    expect_dph = (0.0, omega_dph * math.cos(lat), omega_dph * math.sin(lat))
    dph = math.pi / 180 / 3600
    for i, ax in enumerate("xyz"):
        ch = d["channels"][f"gyro_{ax}"]
        assert ch["mean"] / dph == pytest.approx(expect_dph[i] + bias_dph[i], abs=5 * 1.2 / math.sqrt(12000))
        # white noise: ARW 0.002 deg/sqrt(h) -> sigma = N sqrt(fs) = 0.002 * 60 * 10 deg/h per sample
        assert ch["std"] / dph == pytest.approx(1.2, rel=5 / math.sqrt(2 * 12000))
    ug = 9.80665e-6
    for i, (ax, bias_ug) in enumerate(zip("xyz", (50.0, -30.0, 40.0))):
        ch = d["channels"][f"accel_{ax}"]
        expect = (9.80665 if ax == "z" else 0.0) + bias_ug * ug
        assert ch["mean"] == pytest.approx(expect, abs=5 * 200 * ug / math.sqrt(12000))
        assert ch["std"] / ug == pytest.approx(200.0, rel=5 / math.sqrt(2 * 12000))


def test_single_axis_fixture_needs_rate_and_reads_vertical_earth_rate(fixtures_dir: Path) -> None:
    rec = read_recording(fixtures_dir / "recordings" / "single_axis_gyro.csv", rate_hz=200)
    assert rec.channel_names == ("gyro_z",) and rec.n_samples == 12000 and rec.duration_s == 60.0
    dph = math.pi / 180 / 3600
    mean_dph = float(np.mean(rec.channels["gyro_z"])) / dph
    expect = 15.041067 * math.sin(math.radians(48)) + 1.0  # Earth rate on the vertical + 1 deg/h bias
    sigma_dph = 0.05 * 60 * math.sqrt(200)  # ARW 0.05 deg/sqrt(h) at 200 Hz
    assert mean_dph == pytest.approx(expect, abs=5 * sigma_dph / math.sqrt(12000))
