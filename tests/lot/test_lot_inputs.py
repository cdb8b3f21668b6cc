"""Input discovery and per-sensor seeds of `inertia qualify`."""

from __future__ import annotations

import pytest

from inertia_cli.errors import InputDataError
from inertia_cli.lot.qualify import discover_inputs, file_sha256, sensor_seed


def test_discovery_of_files_folders_and_globs(tmp_path) -> None:
    (tmp_path / "lot" / "sub").mkdir(parents=True)
    for name in ("a.csv", "b.csv.gz", "sub/c.h5", "sub/d.hdf5", "notes.md", "log.txt.bak", ".hidden.csv"):
        (tmp_path / "lot" / name).write_text("x")
    (tmp_path / "other.dat").write_text("x")
    lot = tmp_path / "lot"
    names = [p.name for p in discover_inputs([lot])]
    assert names == ["a.csv", "b.csv.gz", "c.h5", "d.hdf5"]
    # an explicit file is always taken; duplicates collapse; output sorted
    got = discover_inputs([tmp_path / "other.dat", lot / "a.csv", lot])
    assert [p.name for p in got] == ["a.csv", "b.csv.gz", "c.h5", "d.hdf5", "other.dat"]
    assert [p.name for p in discover_inputs([str(lot / "**" / "*.h*")])] == ["c.h5", "d.hdf5"]
    with pytest.raises(InputDataError, match="no such file"):
        discover_inputs([tmp_path / "missing.csv"])
    with pytest.raises(InputDataError, match="matches no file"):
        discover_inputs([str(tmp_path / "*.nothing")])
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputDataError, match="no recordings found"):
        discover_inputs([tmp_path / "empty"])


def test_sensor_seed_depends_on_content_and_lot_seed_only(tmp_path) -> None:
    a, b, c = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "c.csv"
    a.write_text("same")
    b.write_text("same")
    c.write_text("other")
    ha, hb, hc = (file_sha256(p) for p in (a, b, c))
    assert ha == "0967115f2813a3541eaef77de9d9d5773f1c0c04314b0bbfe4ff3b3b1c55b5d5"  # sha256(b"same")
    assert ha == hb and sensor_seed(7, ha) == sensor_seed(7, hb)
    assert sensor_seed(7, ha) != sensor_seed(7, hc)
    assert sensor_seed(7, ha) != sensor_seed(8, ha)
    assert 0 <= sensor_seed(7, ha) < 2**64


def test_predict_output_folder_goes_through_the_shared_atomic_output_dir(tmp_path, cli) -> None:
    # the folder logic itself is tested in tests/test_output_dir.py; here: predict uses it, so
    # it refuses the file-system root and a non-empty folder before reading the recording
    res = cli("predict", tmp_path / "missing.csv", "-o", "/", "--force", "--quiet")
    assert res.exit_code == 5 and "root" in res.stderr, res.stderr
    out = tmp_path / "pred"
    out.mkdir()
    (out / "old.txt").write_text("old")
    res = cli("predict", tmp_path / "missing.csv", "-o", out, "--quiet")
    assert res.exit_code == 5 and "not empty" in res.stderr, res.stderr
    assert sorted(p.name for p in out.iterdir()) == ["old.txt"]


def test_shared_sensor_ids_are_made_unique_by_file_name_then_path() -> None:
    from inertia_cli.lot.qualify import _unique_ids

    sensors = [{"id": "IMU-1", "file": "a/x.h5"}, {"id": "IMU-1", "file": "a/y.csv.gz"},
               {"id": "IMU-2", "file": "b/z.h5"}, {"id": "w", "file": "c/w.h5"}, {"id": "w", "file": "d/w.h5"}]
    _unique_ids(sensors)
    assert [s["id"] for s in sensors] == ["IMU-1 [x]", "IMU-1 [y]", "IMU-2", "w (c/w.h5)", "w (d/w.h5)"]


@pytest.mark.parametrize("kind", ["binary", "directory"])
def test_unreadable_spec_exits_3_naming_the_file(tmp_path, cli, fixtures_dir, kind) -> None:
    spec = tmp_path / "spec.toml"
    if kind == "binary":
        spec.write_bytes(b"\xff\xfe\x00\x01judge")
    else:
        spec.mkdir()
    rec = fixtures_dir / "recordings" / "single_axis_gyro.csv"
    res = cli("qualify", rec, "--spec", spec, "--quiet")
    assert res.exit_code == 3, res.stderr
    assert str(spec) in res.stderr and "spec file" in res.stderr


@pytest.mark.parametrize("kind", ["binary", "not json"])
def test_unreadable_results_file_exits_3_naming_the_file(tmp_path, cli, kind) -> None:
    results = tmp_path / "lot.json"
    results.write_bytes(b"\xff\xfe\x00\x01{}" if kind == "binary" else b"{not json")
    res = cli("report", results, "-o", tmp_path / "r.html")
    assert res.exit_code == 3, res.stderr
    assert str(results) in res.stderr and "results file" in res.stderr
    assert not (tmp_path / "r.html").exists()
