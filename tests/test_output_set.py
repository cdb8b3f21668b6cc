"""The declared output set (issue 14, defects 4-7): every output checked before any work, the
set written all or nothing, no two outputs on one file, a full or closed stdout is exit 5.

The defects are reproduced through the command line as they were reported; the OutputSet
class itself is tested at the end.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from inertia_cli.errors import OutputError, UsageError
from inertia_cli.io.output import OutputSet, atomic_output, atomic_output_dir, atomic_write_text

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "recordings"
SPEC = "[gyro]\nN_max_deg_rt_h = 1\n"


@pytest.fixture()
def rec(tmp_path) -> Path:
    dst = tmp_path / "rec.h5"
    shutil.copy(FIXTURES / "static_imu.h5", dst)
    return dst


@pytest.fixture()
def spec(tmp_path) -> Path:
    p = tmp_path / "spec.toml"
    p.write_text(SPEC)
    return p


@contextlib.contextmanager
def _mounted_tmpfs(where: Path, options: str):
    """A tmpfs mounted at ``where`` (root only); skip the test where that is not possible."""
    where.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode(errors='replace').strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


@pytest.fixture()
def readonly_dir(tmp_path):
    """A folder nobody may write in: a read-only tmpfs as root (root ignores permission bits),
    else a folder with mode 0500."""
    ro = tmp_path / "ro"
    if os.geteuid() != 0:
        ro.mkdir()
        ro.chmod(0o500)
        yield ro
        ro.chmod(0o700)
        return
    with _mounted_tmpfs(ro, "ro,size=64k") as d:
        yield d


def _no_work(monkeypatch, *targets: str) -> None:
    """Make the work itself fail loudly: the command must stop before it."""
    def boom(*args, **kwargs):
        raise AssertionError("the work started although an output cannot be written")

    for target in targets:
        monkeypatch.setattr(target, boom)


# ---- defect 4: outputs are checked before any work ----------------------------------------


def test_readonly_output_folder_is_refused_before_any_work(rec, spec, readonly_dir, cli, monkeypatch) -> None:
    # qualify --report found it after 6.2 s, predict after 10 s, allan after the whole computation
    _no_work(monkeypatch, "inertia_cli.io.read_recording", "inertia_cli.api.qualify")
    cases = [("allan", str(rec), "-o", str(readonly_dir / "a.csv")),
             ("allan", str(rec), "--plot", str(readonly_dir / "a.png")),
             ("predict", str(rec), "-o", str(readonly_dir / "pred"), "--runs", "2"),
             ("qualify", str(rec), "--spec", str(spec), "--report", str(readonly_dir / "q.html")),
             ("fit", str(rec), "-o", str(readonly_dir / "m.json")),
             ("ingest", str(rec), "-o", str(readonly_dir / "x.h5"))]
    for args in cases:
        r = cli(*args, "--quiet")
        assert r.exit_code == 5, (args, r.stderr)
        assert "cannot write in folder" in r.stderr and str(readonly_dir) in r.stderr, r.stderr
    assert os.listdir(readonly_dir) == []


def test_output_in_a_missing_folder_is_refused_before_any_work(rec, cli, monkeypatch, tmp_path) -> None:
    _no_work(monkeypatch, "inertia_cli.io.read_recording")
    r = cli("allan", str(rec), "--psd", str(tmp_path / "no" / "p.csv"), "--quiet")
    assert r.exit_code == 5 and "does not exist" in r.stderr


def test_output_that_is_the_input_is_refused(rec, cli, monkeypatch) -> None:
    _no_work(monkeypatch, "inertia_cli.io.read_recording")
    before = rec.read_bytes()
    r = cli("ingest", str(rec), "-o", str(rec), "--force", "--quiet")
    assert r.exit_code == 5 and "is the input" in r.stderr
    link = rec.parent / "alias.h5"
    link.symlink_to(rec)
    r = cli("ingest", str(link), "-o", str(rec), "--force", "--quiet")  # the same file under another name
    assert r.exit_code == 5 and "is the input" in r.stderr
    assert rec.read_bytes() == before


# ---- defect 5: a failed run leaves no part of a multi-file output set ---------------------


def test_full_disk_leaves_no_part_of_the_allan_outputs(rec, cli, tmp_path) -> None:
    # allan -o a.csv --psd p.csv --plot a.png on a full disk left a.csv (9 kB; the PSD CSV is
    # 165 kB and the plot 145 kB, so a 64 kB file system takes the first and not the others)
    with _mounted_tmpfs(tmp_path / "small", "size=64k") as d:
        r = cli("allan", str(rec), "-o", str(d / "a.csv"), "--psd", str(d / "p.csv"), "--plot", str(d / "a.png"), "-q")
        assert r.exit_code == 5 and "No space left on device" in r.stderr, r.stderr
        assert os.listdir(d) == []  # neither a.csv nor any temporary


def test_full_disk_leaves_no_part_of_the_qualify_outputs(rec, spec, cli, tmp_path) -> None:
    # qualify --junit A --json B --report C left A and B (1.5 kB, 55 kB; the report is 250 kB)
    with _mounted_tmpfs(tmp_path / "small", "size=128k") as d:
        (d / "B.json").write_text("the previous summary")
        r = cli("qualify", str(rec), "--spec", str(spec), "--workers", "1", "--seed", "1", "--force", "-q",
                "--junit", str(d / "A.xml"), "--json", str(d / "B.json"), "--report", str(d / "C.html"))
        assert r.exit_code == 5 and "No space left on device" in r.stderr, r.stderr
        assert os.listdir(d) == ["B.json"] and (d / "B.json").read_text() == "the previous summary"


def test_failure_of_the_last_output_leaves_none(rec, cli, tmp_path, monkeypatch) -> None:
    # the same without a tmpfs: the plot (the last output) fails after the CSVs were written
    import matplotlib.figure

    def broken(fig, *args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", broken)
    r = cli("allan", str(rec), "-o", str(tmp_path / "a.csv"), "--psd", str(tmp_path / "p.csv"),
            "--plot", str(tmp_path / "a.png"), "-q")
    assert r.exit_code == 5 and "No space left" in r.stderr
    assert sorted(os.listdir(tmp_path)) == ["rec.h5"]


# ---- defect 6: the same path for two outputs -----------------------------------------------


def test_same_file_for_two_outputs_is_a_usage_error(rec, spec, cli, tmp_path, monkeypatch) -> None:
    # allan -o X --psd X wrote one file and then exited 5; with --force the Allan CSV was lost
    _no_work(monkeypatch, "inertia_cli.io.read_recording", "inertia_cli.api.qualify")
    x = tmp_path / "X"
    for force in ((), ("--force",)):
        r = cli("allan", str(rec), "-o", str(x), "--psd", str(x), "-q", *force)
        assert r.exit_code == 2 and "-o/--output and --psd name the same file" in r.stderr
        assert not x.exists()
    r = cli("qualify", str(rec), "--spec", str(spec), "--json", str(x), "--junit", str(x), "-q")
    assert r.exit_code == 2 and "--junit and --json name the same file" in r.stderr
    r = cli("allan", str(rec), "-o", str(x), "--psd", str(tmp_path / "." / "X"), "-q")  # another spelling
    assert r.exit_code == 2
    r = cli("align", "-o", str(x), "--plot", str(tmp_path / "X.png"), "-q", "--runs", "0")
    assert r.exit_code == 2 and "name the same" not in r.stderr  # distinct outputs: the --runs error
    assert not x.exists()


# ---- defect 7: a full or closed stdout -------------------------------------------------------


def test_full_stdout_is_exit_5(rec) -> None:
    # inertia info rec.h5 --json > /dev/full was exit 70
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "inertia_cli", "info", str(rec), "--json"], stdout=full,
                           stderr=subprocess.PIPE, text=True)
    assert r.returncode == 5, r.stderr
    assert r.stderr.strip() == "inertia: error: stdout: cannot print the result: No space left on device"


def test_closed_stdout_is_exit_5(rec) -> None:
    r = subprocess.run(f'"{sys.executable}" -m inertia_cli info "{rec}" --json >&-', shell=True,
                       stderr=subprocess.PIPE, text=True)
    assert r.returncode == 5, r.stderr
    assert "stdout is closed" in r.stderr and "Traceback" not in r.stderr


# ---- the OutputSet itself ---------------------------------------------------------------------


def test_set_puts_all_outputs_in_place_or_none(tmp_path) -> None:
    a, b, d = tmp_path / "a.txt", tmp_path / "b.txt", tmp_path / "out"
    b.write_text("old b")
    outs = OutputSet(force=True).file("--a", a).file("--b", b).folder("--d", d)
    with pytest.raises(RuntimeError, match="boom"):
        with outs:
            atomic_write_text(a, "new a")
            with atomic_output_dir(d) as tmp:
                (tmp / "f.txt").write_text("f")
            assert not a.exists() and not d.exists()  # staged, not yet in place
            raise RuntimeError("boom")
    assert sorted(os.listdir(tmp_path)) == ["b.txt"] and b.read_text() == "old b"
    with OutputSet(force=True).file("--a", a).file("--b", b).folder("--d", d):
        atomic_write_text(a, "new a")
        atomic_write_text(b, "new b")
        with atomic_output_dir(d) as tmp:
            (tmp / "f.txt").write_text("f")
    assert a.read_text() == "new a" and b.read_text() == "new b" and (d / "f.txt").read_text() == "f"
    assert sorted(os.listdir(tmp_path)) == ["a.txt", "b.txt", "out"]


def test_set_failing_rename_restores_every_old_output(tmp_path, monkeypatch) -> None:
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    b.write_text("old b")
    real = os.replace

    def flaky(src, dst):
        if Path(dst) == b and str(src).endswith(".tmp"):
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(OutputError, match="b.txt: cannot write: No space left"):
        with OutputSet(force=True).file("--a", a).file("--b", b):
            atomic_write_text(a, "new a")
            atomic_write_text(b, "new b")
    assert a.read_text() == "old a" and b.read_text() == "old b"
    assert sorted(os.listdir(tmp_path)) == ["a.txt", "b.txt"]


def test_set_refuses_undeclared_unwritten_and_nested_paths(tmp_path) -> None:
    with pytest.raises(RuntimeError, match="not declared"):
        with OutputSet().file("--a", tmp_path / "a"):
            atomic_write_text(tmp_path / "other", "x")
    with pytest.raises(RuntimeError, match="not written: --b"):
        with OutputSet().file("--a", tmp_path / "a").file("--b", tmp_path / "b"):
            atomic_write_text(tmp_path / "a", "x")
    assert os.listdir(tmp_path) == []
    with pytest.raises(UsageError, match="--f .* is inside the output folder of --d"):
        OutputSet().folder("--d", tmp_path / "d").file("--f", tmp_path / "d" / "x.csv").check()
    with pytest.raises(UsageError, match="plot format"):
        OutputSet().plot("--plot", tmp_path / "a.jpg").check()
    with pytest.raises(UsageError, match="HTML report"):
        OutputSet().report("--report", tmp_path / "q.pdf").check()


def test_file_appearing_during_the_run_is_kept(tmp_path) -> None:
    a = tmp_path / "a.txt"
    with pytest.raises(OutputError, match="appeared during the run"):
        with atomic_output(a) as tmp:
            tmp.write_text("mine")
            a.write_text("theirs")
    assert a.read_text() == "theirs" and os.listdir(tmp_path) == ["a.txt"]
