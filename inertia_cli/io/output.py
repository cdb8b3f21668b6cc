"""Safe output: never overwrite without ``force``; write to a temporary file, then rename.

Every file the tool writes goes through :func:`atomic_output` so that an interrupted or
failed run leaves either the complete new file or nothing (and an existing file untouched).
Commands that write a folder of files use :func:`atomic_output_dir` (the same rule for the
whole folder).
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import OutputError, UsageError

__all__ = ["atomic_output", "atomic_write_text", "atomic_write_bytes", "check_writable", "check_plot_path",
           "PLOT_SUFFIXES", "check_output_dir", "atomic_output_dir", "MANIFEST_NAME"]

#: File that :func:`atomic_output_dir` leaves in every folder it writes, listing the files it wrote.
#: ``--force`` replaces only a folder that carries it and holds nothing else.
MANIFEST_NAME: str = ".inertia-manifest.json"

#: Figure formats the tool writes (chosen by the file suffix, case-insensitive).
PLOT_SUFFIXES: tuple[str, ...] = (".png", ".svg", ".pdf")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_writable(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Check, before any work is done, that ``path`` may be written.

    An output is a regular file or does not exist. Anything else (a folder, a device node, a
    FIFO, a socket, a symlink to one of these) is refused whatever ``force`` says; an existing
    file, or a symlink (even a dangling one), is replaced only with ``force``.

    Raises
    ------
    OutputError
        If the path exists and is not a regular file, exists and ``force`` is false, or its
        folder does not exist.
    """
    p = Path(path)
    if p.exists():
        mode = os.stat(p).st_mode
        if stat.S_ISDIR(mode):
            raise OutputError(f"{p}: is a directory, expected a file path")
        if not stat.S_ISREG(mode):
            raise OutputError(f"{p}: exists and is not a regular file ({_kind(mode)}); an output must be "
                              "a regular file or not exist, even with --force")
    if os.path.lexists(p) and not force:
        raise OutputError(f"{p}: output file exists; use --force to overwrite it")
    if not p.parent.is_dir():
        raise OutputError(f"{p}: folder {p.parent} does not exist")
    return p


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "a special file"


@contextmanager
def atomic_output(path: str | os.PathLike[str], *, force: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` when the block succeeds.

    The temporary file lives in the target folder (so the rename is atomic on POSIX) and is
    removed if the block raises or is interrupted.
    """
    p = check_writable(path, force=force)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    except OSError as exc:
        raise OutputError(f"{p}: cannot create a temporary file in {p.parent}: {exc.strerror}") from exc
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        if os.path.lexists(p) and not force:  # appeared while we worked
            raise OutputError(f"{p}: output file appeared during the run; use --force to overwrite it")
        check_writable(p, force=force)  # still a regular file (or absent), never a device node
        if tmp.exists():  # mkstemp creates 0600: give the file the mode a plain open() would
            os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, p)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"{p}: cannot write: {exc.strerror or exc}") from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str, *, force: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; return the final path."""
    with atomic_output(path, force=force) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *, force: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically; return the final path."""
    with atomic_output(path, force=force) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def check_plot_path(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Check, before any work, that a figure may be written to ``path``.

    The format follows the suffix, one of :data:`PLOT_SUFFIXES` (case-insensitive); then the
    checks of :func:`check_writable` apply.

    Raises
    ------
    UsageError
        If the suffix is not a supported figure format (exit 2).
    OutputError
        As :func:`check_writable` (exit 5).
    """
    p = Path(path)
    if p.suffix.lower() not in PLOT_SUFFIXES:
        got = repr(p.suffix) if p.suffix else "no suffix"
        raise UsageError(f"{p}: plot format from the file suffix must be one of {', '.join(PLOT_SUFFIXES)}, got {got}")
    return check_writable(p, force=force)


def check_output_dir(path: str | os.PathLike[str], *, force: bool = False,
                     inputs: tuple[str | os.PathLike[str], ...] | list[str | os.PathLike[str]] = ()) -> Path:
    """Check, before any work, that the folder ``path`` may be written by :func:`atomic_output_dir`.

    A missing or empty folder is fine. A non-empty one is replaced only with ``force``, and only
    if ``inertia`` wrote it: it carries the manifest :data:`MANIFEST_NAME` and holds nothing that
    the manifest does not list. Any other non-empty folder is refused even with ``force``, naming
    the files that are not ours. A folder that holds (or is) one of ``inputs`` is always refused.

    Raises
    ------
    OutputError
        If ``path`` is a file, holds an input, is non-empty without ``force``, holds files
        ``inertia`` did not write, is the file-system root, or its parent folder does not exist.
    """
    p = Path(path)
    full = Path(os.path.abspath(p))
    if full.parent == full:
        raise OutputError(f"{p}: cannot use the file-system root as an output folder")
    if p.exists() and not p.is_dir():
        raise OutputError(f"{p}: exists and is not a folder")
    real = Path(os.path.realpath(full))
    for inp in inputs:
        ri = Path(os.path.realpath(os.path.abspath(inp)))
        if ri == real or real in ri.parents:
            raise OutputError(f"{p}: output folder holds the input {os.fspath(inp)}; replacing it would delete "
                              "the input: choose another output folder")
    if p.is_dir():
        entries = sorted(e.name for e in p.iterdir())
        if entries and not force:
            raise OutputError(f"{p}: output folder exists and is not empty; use --force to replace it")
        if entries:
            foreign = _foreign_entries(p, entries)
            if foreign:
                shown = ", ".join(foreign[:10]) + (f" and {len(foreign) - 10} more" if len(foreign) > 10 else "")
                why = ("it was not written by inertia (no " + MANIFEST_NAME + ")" if MANIFEST_NAME not in entries
                       else "it holds files inertia did not write")
                raise OutputError(f"{p}: refusing to replace this folder even with --force: {why}: {shown}; "
                                  "move them away or choose another output folder")
    if not full.parent.is_dir():
        raise OutputError(f"{p}: parent folder {full.parent} does not exist")
    return p


def _foreign_entries(folder: Path, entries: list[str]) -> list[str]:
    """The entries of ``folder`` that its manifest does not list (all of them without a manifest)."""
    if MANIFEST_NAME not in entries:
        return entries
    try:
        listed = json.loads((folder / MANIFEST_NAME).read_text(encoding="utf-8"))["files"]
        ours = {str(name) for name in listed} | {MANIFEST_NAME}
    except (OSError, ValueError, KeyError, TypeError):
        return entries  # an unreadable manifest proves nothing
    return [e for e in entries if e not in ours]


def _write_manifest(folder: Path) -> None:
    from .. import __version__

    files = sorted(e.name for e in folder.iterdir() if e.name != MANIFEST_NAME)
    doc = {"schema": "inertia.output-folder/1", "tool": {"name": "inertia", "version": __version__}, "files": files}
    (folder / MANIFEST_NAME).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")


@contextmanager
def atomic_output_dir(path: str | os.PathLike[str], *, force: bool = False,
                      inputs: tuple[str | os.PathLike[str], ...] | list[str | os.PathLike[str]] = ()) -> Iterator[Path]:
    """Yield a new temporary folder; when the block succeeds it becomes the folder ``path``.

    The temporary folder is created beside ``path`` (same file system, so the final rename is
    atomic on POSIX) with ordinary permissions. An existing non-empty ``path`` is refused
    without ``force`` (before the block runs, and again at the end in case it appeared
    meanwhile). With ``force`` the old folder is renamed aside, the new one renamed in, and only
    then the old one deleted; if the second rename fails the old folder is put back. If the block
    raises or is interrupted, the temporary folder is removed and ``path`` is left as it was
    (no empty folder is created). On success the folder carries the manifest
    :data:`MANIFEST_NAME` listing what was written, so a later ``force`` may replace it; a
    folder holding anything else, or holding one of ``inputs``, is never replaced
    (:func:`check_output_dir`).

    Raises
    ------
    OutputError
        As :func:`check_output_dir`, or if a folder cannot be created or renamed (exit 5).

    Examples
    --------
    >>> with atomic_output_dir("results") as tmp:  # doctest: +SKIP
    ...     (tmp / "table.csv").write_text("a,b\n")
    """
    p = check_output_dir(path, force=force, inputs=inputs)
    full = Path(os.path.abspath(p))
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{full.name}.", suffix=".tmp", dir=full.parent))
    except OSError as exc:
        raise OutputError(f"{p}: cannot create a temporary folder in {full.parent}: {exc.strerror}") from exc
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it 0700; the result is an ordinary folder
    try:
        yield tmp
        _write_manifest(tmp)
        check_output_dir(p, force=force, inputs=inputs)  # something may have appeared while we worked
        aside = None
        if full.exists():
            aside = Path(tempfile.mkdtemp(prefix=f".{full.name}.", suffix=".old", dir=full.parent))
            os.replace(full, aside / "previous")
        try:
            os.replace(tmp, full)
        except OSError:
            if aside is not None:
                os.replace(aside / "previous", full)
                aside.rmdir()
            raise
        if aside is not None:
            shutil.rmtree(aside, ignore_errors=True)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"{p}: cannot write the output folder: {exc.strerror or exc}") from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
