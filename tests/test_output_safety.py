"""Output safety (issue 14): inertia never destroys an input, a foreign file or a special file.

Each test reproduces a defect as it was reported, through the command line.
"""

from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

import pytest

from inertia_cli.io.output import MANIFEST_NAME

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "recordings"


@pytest.fixture()
def rec(tmp_path) -> Path:
    d = tmp_path / "d"
    d.mkdir()
    dst = d / "rec.h5"
    shutil.copy(FIXTURES / "static_imu.h5", dst)
    return dst


def test_predict_force_into_the_folder_of_its_input_deletes_nothing(rec, cli, monkeypatch) -> None:
    # defect 1: `cd d && inertia predict rec.csv -o . --runs 2 --force` deleted rec.csv and its neighbours
    (rec.parent / "thesis.tex").write_text("years of work")
    monkeypatch.chdir(rec.parent)
    before = sorted(os.listdir("."))
    r = cli("predict", "rec.h5", "-o", ".", "--runs", "2", "--force", "--quiet")
    assert r.exit_code == 5 and "holds the input rec.h5" in r.stderr
    assert sorted(os.listdir(".")) == before
    # the same with the folder named by any path that holds the input
    r = cli("predict", str(rec), "-o", str(rec.parent), "--runs", "2", "--force", "--quiet")
    assert r.exit_code == 5 and sorted(os.listdir(".")) == before


def test_predict_force_refuses_a_foreign_folder_and_names_its_files(rec, cli, tmp_path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    r = cli("predict", str(rec), "-o", str(out), "--runs", "2", "--force", "--quiet")
    assert r.exit_code == 5 and "thesis.tex" in r.stderr and "not written by inertia" in r.stderr
    assert os.listdir(out) == ["thesis.tex"]


@pytest.mark.parametrize("make", ["fifo", "chardev"])
def test_force_never_replaces_a_special_file(rec, cli, tmp_path, make) -> None:
    # defect 2: `inertia allan rec.h5 -o /dev/full --force` (as root) replaced the device node
    if make == "chardev" and os.geteuid() != 0:
        pytest.skip("mknod of a character device needs root")
    test = stat.S_ISFIFO if make == "fifo" else stat.S_ISCHR
    for command, suffix in (("allan", ".csv"), ("fit", ".json"), ("ingest", ".h5")):
        node = tmp_path / f"node{suffix}"
        if make == "fifo":
            os.mkfifo(node)
        else:
            os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a /dev/null twin
        r = cli(command, str(rec), "-o", str(node), "--force", "--quiet")
        assert r.exit_code == 5 and "not a regular file" in r.stderr, (command, r.stderr)
        assert test(os.lstat(node).st_mode), command
    link = tmp_path / "link.csv"
    link.symlink_to(tmp_path / "node.csv")  # a symlink to a special file is refused the same way
    r = cli("allan", str(rec), "-o", str(link), "--force", "--quiet")
    assert r.exit_code == 5 and link.is_symlink() and test(os.stat(link).st_mode)


def test_dangling_symlink_output_needs_force(rec, cli, tmp_path) -> None:
    # defect 12: a dangling symlink as output was replaced without --force
    link = tmp_path / "out.csv"
    link.symlink_to(tmp_path / "nowhere.csv")
    r = cli("allan", str(rec), "-o", str(link), "--quiet")
    assert r.exit_code == 5 and "--force" in r.stderr and link.is_symlink()
    r = cli("allan", str(rec), "-o", str(link), "--force", "--quiet")
    assert r.exit_code == 0 and link.is_file() and not link.is_symlink()


def test_predict_force_replaces_a_folder_it_wrote(rec, cli, tmp_path) -> None:
    out = tmp_path / "pred"
    r = cli("predict", str(rec), "-o", str(out), "--runs", "2", "--seed", "1", "--quiet")
    assert r.exit_code == 0, r.stderr
    assert (out / MANIFEST_NAME).is_file()
    r = cli("predict", str(rec), "-o", str(out), "--runs", "2", "--seed", "2", "--force", "--quiet")
    assert r.exit_code == 0, r.stderr
