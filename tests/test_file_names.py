"""File names that are not UTF-8 (issue 14, defect 3).

`qualify` of a folder holding a file with a non-UTF-8 byte in its name exited 70 and wrote no
output; `ingest` and `fit` on such a file also exited 70 where the path went into HDF5 / JSON
metadata. The name is now written with the byte as ``\\xNN`` (as ``ls -b`` shows it).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import h5py
import pytest

from inertia_cli.io.textfile import utf8_safe

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "recordings"


@pytest.fixture()
def lot(tmp_path) -> Path:
    d = tmp_path / "lot"
    d.mkdir()
    try:
        shutil.copy(FIXTURES / "static_imu_bench.csv", os.fsdecode(os.fsencode(d) + b"/bad\xffname.csv"))
    except (OSError, UnicodeError):
        pytest.skip("this file system does not take non-UTF-8 file names")
    shutil.copy(FIXTURES / "static_imu.h5", d / "good.h5")
    (d / "spec.toml").write_text("[gyro]\nN_max_deg_rt_h = 1\n")
    return d


def _bad(lot: Path) -> str:
    return os.fsdecode(os.fsencode(lot) + b"/bad\xffname.csv")


def test_qualify_of_a_folder_with_a_non_utf8_name(lot, cli, tmp_path) -> None:
    out = tmp_path / "q.json"
    r = cli("qualify", lot, "--spec", lot / "spec.toml", "--workers", "1", "--seed", "1", "-q",
            "--json", out, "--junit", tmp_path / "q.xml", "--report", tmp_path / "q.html")
    assert r.exit_code == 0, r.stderr
    files = sorted(s["file"] for s in json.loads(out.read_text(encoding="utf-8"))["sensors"])
    assert files == [str(lot / "bad\\xffname.csv"), str(lot / "good.h5")]
    assert "bad\\xffname" in (tmp_path / "q.xml").read_text(encoding="utf-8")
    assert "bad\\xffname" in r.stdout


@pytest.mark.parametrize("suffix", [".h5", ".csv"])
def test_ingest_of_a_non_utf8_name(lot, cli, tmp_path, suffix) -> None:
    out = tmp_path / f"x{suffix}"
    r = cli("ingest", _bad(lot), "-o", out, "-q", "--json")
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["summary"]["path"].endswith("bad\\xffname.csv")
    if suffix == ".h5":
        with h5py.File(out) as f:
            assert "bad\\xffname.csv" in str(f["imu"].attrs["source"])
    r = cli("info", out, "--json")
    assert r.exit_code == 0, r.stderr


def test_fit_and_predict_of_a_non_utf8_name(lot, cli, tmp_path) -> None:
    r = cli("fit", _bad(lot), "-o", tmp_path / "m.json", "-q")
    assert r.exit_code == 0, r.stderr
    assert json.loads((tmp_path / "m.json").read_text(encoding="utf-8"))["source"].endswith("bad\\xffname.csv")
    r = cli("predict", _bad(lot), "-o", tmp_path / "pred", "--runs", "2", "--seed", "1", "-q")
    assert r.exit_code == 0, r.stderr
    assert "bad\\xffname.csv" in (tmp_path / "pred" / "report.html").read_text(encoding="utf-8")


def test_utf8_safe_keeps_text_and_escapes_only_undecodable_bytes() -> None:
    assert utf8_safe("plain") == "plain" and utf8_safe("Zürich µ") == "Zürich µ"
    assert utf8_safe(os.fsdecode(b"a\xff\xfeb")) == "a\\xff\\xfeb"
    assert utf8_safe("x\ud800y") == "x\\ud800y"  # a surrogate that is no escaped byte
