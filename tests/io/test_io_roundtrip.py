"""Round trips: writer -> reader is the identity (values, time, rate, metadata) for every format."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from inertia_cli.errors import OutputError
from inertia_cli.io import open_recording_writer, read_recording, write_hdf5
from inertia_cli.model import Recording, RecordingMeta


def _recording(rng: np.random.Generator, n: int = 1500, fs: float = 100.0) -> Recording:
    ch = {
        "gyro_x": 1e-4 * rng.standard_normal(n) + 3e-5,
        "gyro_z": 1e-4 * rng.standard_normal(n) + 5.6e-5,
        "accel_x": 1e-3 * rng.standard_normal(n),
        "accel_y": 1e-3 * rng.standard_normal(n),
        "accel_z": 9.80665 + 1e-3 * rng.standard_normal(n),
    }
    meta = RecordingMeta(
        sensor_id="SN-7", lot="L1", serial="0007", source="bench.csv",
        input_units={"gyro_x": "deg/h"}, attributes={"operator": "kp", "temp_c": 21.5},
    )
    return Recording.from_uniform(ch, fs, t0_s=12.5, meta=meta)


def _assert_same(a: Recording, b: Recording) -> None:
    assert a.channel_names == b.channel_names
    assert np.array_equal(a.time_s, b.time_s)
    for n in a.channel_names:
        assert np.array_equal(a.channels[n], b.channels[n]), n
    assert a.sample_rate_hz == b.sample_rate_hz
    assert a.meta == b.meta
    assert a.gaps == b.gaps


@pytest.mark.parametrize("suffix", [".h5", ".csv", ".csv.gz"])
def test_streaming_writer_round_trip_is_exact(tmp_path: Path, rng: np.random.Generator, suffix: str) -> None:
    rec = _recording(rng)
    out = tmp_path / f"rec{suffix}"
    with open_recording_writer(out, rec.channel_names, rec.sample_rate_hz, meta=rec.meta) as w:
        for s in range(0, rec.n_samples, 400):  # uneven chunks across the file
            w.append(rec.time_s[s : s + 400], {n: a[s : s + 400] for n, a in rec.channels.items()})
    assert w.n_samples == rec.n_samples
    back = read_recording(out, chunk_rows=333)
    _assert_same(rec, back)


def test_write_hdf5_canonical_layout(tmp_path: Path, rng: np.random.Generator) -> None:
    rec = _recording(rng)
    out = write_hdf5(rec, tmp_path / "r.h5")
    with h5py.File(out, "r") as f:
        g = f["imu"]
        assert g.attrs["format"] == "inertia.recording/1"
        assert g.attrs["sample_rate_hz"] == 100.0
        assert g.attrs["sensor_id"] == "SN-7"
        assert sorted(g.keys()) == sorted(["time_s", *rec.channel_names])
        for n in rec.channel_names:
            assert g[n].dtype == np.float64 and g[n].compression == "gzip" and g[n].chunks is not None
            assert g[n].attrs["unit"] == ("rad/s" if n.startswith("gyro") else "m/s^2")
        assert g["time_s"].attrs["unit"] == "s"
    _assert_same(rec, read_recording(out))


def test_uniform_time_when_append_gets_none(tmp_path: Path) -> None:
    out = tmp_path / "u.h5"
    x = np.sin(np.arange(500) * 0.1)
    with open_recording_writer(out, ["gyro_y"], 50.0) as w:
        w.append(None, {"gyro_y": x[:200] * 1e-4})
        w.append(None, {"gyro_y": x[200:] * 1e-4})
    back = read_recording(out)
    assert np.array_equal(back.time_s, np.arange(500) / 50.0)


def test_writer_refuses_existing_file_and_leaves_nothing_on_failure(tmp_path: Path, rng: np.random.Generator) -> None:
    rec = _recording(rng)
    out = tmp_path / "r.h5"
    write_hdf5(rec, out)
    before = out.read_bytes()
    with pytest.raises(OutputError, match="--force"):
        write_hdf5(rec, out)
    assert out.read_bytes() == before
    with pytest.raises(RuntimeError):
        with open_recording_writer(out, ["gyro_x"], 100.0, force=True) as w:
            w.append(np.arange(10) / 100.0, {"gyro_x": np.zeros(10)})
            raise RuntimeError("interrupted")
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.h5"]
    write_hdf5(rec, out, force=True)  # --force overwrites
    assert read_recording(out).n_samples == rec.n_samples


def test_hdf5_compression_is_lossless_for_every_kind_of_data(tmp_path: Path, rng: np.random.Generator) -> None:
    """Our direct-chunk deflate streams must decode through HDF5's own filter pipeline."""
    n = 3 * 65536 + 1234  # several whole chunks and a partial one
    ch = {
        "gyro_x": 5e-5 + 5e-6 * rng.standard_normal(n),  # noise: stored + Huffman planes
        "gyro_y": 1e-5 * np.round(3 * rng.standard_normal(n)),  # coarsely quantized
        "gyro_z": np.where(np.arange(n) % 1000 == 0, 1e-4, 2e-4),  # nearly constant
        "accel_z": 9.80665 + 1e-3 * np.sin(np.arange(n) * 1e-3),  # smooth
    }
    rec = Recording.from_uniform(ch, 100.0)
    out = write_hdf5(rec, tmp_path / "k.h5")
    with h5py.File(out, "r") as f:
        for name, a in ch.items():
            ds = f["imu"][name]
            assert ds.compression == "gzip" and ds.shuffle
            np.testing.assert_array_equal(ds[:], a)
            np.testing.assert_array_equal(ds[65530:65540], a[65530:65540])  # across a chunk edge
        np.testing.assert_array_equal(f["imu"]["time_s"][:], rec.time_s)
    assert out.stat().st_size < 0.9 * 5 * 8 * n  # it did compress


@pytest.mark.parametrize("suffix", [".h5", ".csv.gz"])
def test_interrupted_write_leaves_nothing(tmp_path: Path, suffix: str) -> None:
    out = tmp_path / f"big{suffix}"
    with pytest.raises(KeyboardInterrupt):
        with open_recording_writer(out, ["gyro_x"], 100.0) as w:
            for k in range(5):
                w.append(None, {"gyro_x": np.full(70_000, 1e-4 * k)})
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_ingest_json_and_round_trip_through_the_cli(cli, tmp_path: Path, fixtures_dir: Path) -> None:  # type: ignore[no-untyped-def]
    import json

    src = fixtures_dir / "recordings" / "static_imu_bench.csv"
    out = tmp_path / "b.h5"
    r = cli("ingest", src, "-o", out, "--json")
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["schema"] == "inertia.ingest/1" and d["output"] == str(out)
    assert d["summary"]["schema"] == "inertia.recording-summary/1"
    assert d["summary"]["channels"]["gyro_x"]["unit"] == "rad/s"
    assert d["summary"]["channels"]["gyro_x"]["input_unit"] == "deg/h"
    r2 = cli("info", out, "--json")
    d2 = json.loads(r2.stdout)
    for name, ch in d["summary"]["channels"].items():  # same numbers, whichever file is read
        for key in ("mean", "min", "max"):
            assert d2["channels"][name][key] == ch[key], (name, key)
        assert d2["channels"][name]["std"] == pytest.approx(ch["std"], rel=1e-12)
    text = cli("info", out).stdout
    assert "sensor       id NAV-IMU-0042" in text and "deg/h" in text and " mg" in text and " ug" in text


class _FakeTTY:
    def __init__(self) -> None:
        self.text = ""

    def isatty(self) -> bool:
        return True

    def write(self, s: str) -> int:
        self.text += s
        return len(s)

    def flush(self) -> None:
        pass


@pytest.mark.parametrize("quiet", [False, True])
def test_progress_bar_only_on_a_terminal_and_not_quiet(monkeypatch, fixtures_dir: Path, quiet: bool) -> None:  # type: ignore[no-untyped-def]
    import sys

    tty = _FakeTTY()
    monkeypatch.setattr(sys, "stderr", tty)
    read_recording(fixtures_dir / "recordings" / "static_imu_bench.csv", quiet=quiet)
    assert ("reading static_imu_bench.csv" in tty.text) is (not quiet)
