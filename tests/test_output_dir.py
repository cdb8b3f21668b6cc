"""inertia_cli.io.output.atomic_output_dir / check_output_dir: a folder of outputs appears
complete or not at all; a non-empty folder is replaced only with force; nothing is left behind
(no empty target folder, no temporary folders) when the work fails or is refused."""

from __future__ import annotations

import os

import pytest

from inertia_cli.errors import OutputError
from inertia_cli.io.output import MANIFEST_NAME, atomic_output_dir, check_output_dir


def _entries(folder) -> list[str]:
    """The entries of ``folder`` other than the manifest atomic_output_dir leaves."""
    return sorted(p.name for p in folder.iterdir() if p.name != MANIFEST_NAME)


def test_new_folder_appears_only_on_success(tmp_path) -> None:
    out = tmp_path / "res"
    with atomic_output_dir(out) as tmp:
        (tmp / "a.txt").write_text("1")
        assert not out.exists() and tmp.parent == tmp_path
    assert _entries(out) == ["a.txt"] and _entries(tmp_path) == ["res"]
    assert (out / MANIFEST_NAME).is_file()
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~umask  # an ordinary folder, not mkdtemp's 0700


def test_failure_leaves_nothing(tmp_path) -> None:
    out = tmp_path / "res"
    with pytest.raises(RuntimeError):
        with atomic_output_dir(out) as tmp:
            (tmp / "a.txt").write_text("1")
            raise RuntimeError("boom")
    assert _entries(tmp_path) == []  # no empty target, no temporary folder


def test_non_empty_folder_refused_without_force_and_replaced_with_it(tmp_path) -> None:
    out = tmp_path / "res"
    with atomic_output_dir(out) as tmp:
        (tmp / "old.txt").write_text("old")
    with pytest.raises(OutputError, match="not empty; use --force"):
        check_output_dir(out)
    with pytest.raises(OutputError, match="not empty"):
        with atomic_output_dir(out):
            pytest.fail("the block must not run")
    with pytest.raises(RuntimeError):
        with atomic_output_dir(out, force=True) as tmp:
            (tmp / "new.txt").write_text("new")
            raise RuntimeError("boom")
    assert _entries(out) == ["old.txt"]  # old folder untouched by a failed forced run
    with atomic_output_dir(out, force=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert _entries(out) == ["new.txt"] and _entries(tmp_path) == ["res"]


def test_force_never_replaces_a_folder_inertia_did_not_write(tmp_path) -> None:
    # issue 14, defect 1: --force on a folder of someone else's files deleted them (a thesis.tex)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    with pytest.raises(OutputError, match=r"not written by inertia.*thesis\.tex"):
        with atomic_output_dir(out, force=True):
            pytest.fail("the block must not run")
    assert (out / "thesis.tex").read_text() == "years of work"
    # a folder inertia wrote, into which the user then put a file of their own: refused, naming it
    res = tmp_path / "res"
    with atomic_output_dir(res) as tmp:
        (tmp / "a.txt").write_text("1")
    (res / "notes.md").write_text("mine")
    with pytest.raises(OutputError, match=r"did not write: notes\.md"):
        check_output_dir(res, force=True)
    assert sorted(_entries(res)) == ["a.txt", "notes.md"]


def test_folder_holding_an_input_is_refused_even_when_ours(tmp_path) -> None:
    # issue 14, defect 1: `predict rec.csv -o . --force` deleted rec.csv
    res = tmp_path / "res"
    with atomic_output_dir(res) as tmp:
        (tmp / "rec.csv").write_text("t,x\n")
    for inp in (res / "rec.csv", res, res / "sub" / "deeper.csv"):
        with pytest.raises(OutputError, match="holds the input"):
            check_output_dir(res, force=True, inputs=[inp])
    assert _entries(res) == ["rec.csv"]
    check_output_dir(res, force=True, inputs=[tmp_path / "elsewhere.csv"])  # an input beside it is fine


def test_empty_folder_is_filled_and_folder_appearing_meanwhile_is_kept(tmp_path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    with atomic_output_dir(empty) as tmp:
        (tmp / "c.txt").write_text("3")
    assert _entries(empty) == ["c.txt"]
    out = tmp_path / "late"
    with pytest.raises(OutputError, match="not empty"):
        with atomic_output_dir(out) as tmp:
            (tmp / "mine.txt").write_text("x")
            out.mkdir()
            (out / "theirs.txt").write_text("y")  # someone else wrote it while we worked
    assert _entries(out) == ["theirs.txt"] and sorted(_entries(tmp_path)) == ["empty", "late"]


def test_bad_targets(tmp_path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match="not a folder"):
        check_output_dir(f, force=True)
    with pytest.raises(OutputError, match="does not exist"):
        check_output_dir(tmp_path / "no" / "res")
    with pytest.raises(OutputError, match="root"):
        check_output_dir("/", force=True)


def test_failed_final_rename_puts_the_old_folder_back(tmp_path, monkeypatch) -> None:
    out = tmp_path / "res"
    with atomic_output_dir(out) as tmp:
        (tmp / "old.txt").write_text("old")
    real_replace = os.replace

    def flaky(src, dst):
        if str(src).endswith(".tmp"):
            raise OSError(28, "No space left on device")
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(OutputError, match="No space left"):
        with atomic_output_dir(out, force=True) as tmp:
            (tmp / "new.txt").write_text("new")
    assert _entries(out) == ["old.txt"] and _entries(tmp_path) == ["res"]


def test_reproduce_refusal_leaves_no_empty_folder(cli, tmp_path) -> None:
    out = tmp_path / "new-out"
    r = cli("reproduce", "paper", "-o", str(out), "--runs", "0", "-q")
    assert r.exit_code == 2 and not out.exists()
    occupied = tmp_path / "occupied"
    occupied.mkdir()
    (occupied / "notes.txt").write_text("mine")
    r = cli("reproduce", "paper", "-o", str(occupied), "--runs", "1", "-q")
    assert r.exit_code == 5 and "--force" in r.stderr and _entries(occupied) == ["notes.txt"]


def test_write_reproduction_failing_midway_leaves_no_folder(tmp_path, monkeypatch) -> None:
    import inertia_cli.report.align_plot as align_plot
    from inertia_cli.ins.reproduce import reproduce_paper, write_reproduction

    rep = reproduce_paper(runs=1, seed=3, cases=("none",))

    def broken_plot(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(align_plot, "plot_transients", broken_plot)
    out = tmp_path / "a" / "rep"
    (tmp_path / "a").mkdir()
    with pytest.raises(OutputError, match="No space left"):
        write_reproduction(rep, out)
    assert _entries(tmp_path / "a") == []  # neither the folder nor a half-written set of tables
    monkeypatch.undo()
    files = write_reproduction(rep, out)
    assert [f.name for f in files] == ["tables.md", "table2.csv", "table3.csv", "reproduction.json",
                                       "transients_none.png"]
    assert all(f.is_file() and f.parent == out for f in files)
