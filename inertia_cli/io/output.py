"""Safe output: never overwrite without ``force``; write to a temporary file, then rename.

Every file the tool writes goes through :func:`atomic_output` so that an interrupted or
failed run leaves either the complete new file or nothing (and an existing file untouched).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import OutputError, UsageError

__all__ = ["atomic_output", "atomic_write_text", "atomic_write_bytes", "check_writable", "check_plot_path",
           "PLOT_SUFFIXES"]

#: Figure formats the tool writes (chosen by the file suffix, case-insensitive).
PLOT_SUFFIXES: tuple[str, ...] = (".png", ".svg", ".pdf")


def check_writable(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Check, before any work is done, that ``path`` may be written.

    Raises
    ------
    OutputError
        If the file exists and ``force`` is false, or its folder does not exist.
    """
    p = Path(path)
    if p.exists() and not force:
        raise OutputError(f"{p}: output file exists; use --force to overwrite it")
    if p.exists() and p.is_dir():
        raise OutputError(f"{p}: is a directory, expected a file path")
    if not p.parent.is_dir():
        raise OutputError(f"{p}: folder {p.parent} does not exist")
    return p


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
        if p.exists() and not force:  # appeared while we worked
            raise OutputError(f"{p}: output file appeared during the run; use --force to overwrite it")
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
