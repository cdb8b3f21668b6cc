"""Atomic output folders: build every file in a hidden temporary folder, then rename it.

``inertia predict -o OUTDIR`` writes several files; a failed or interrupted run must leave either
the complete new folder or the old state untouched. The temporary folder sits beside OUTDIR (same
file system, so the rename is atomic). An existing non-empty OUTDIR is refused without ``force``
(exit 5); with ``force`` the old folder is moved aside, replaced, and only then deleted.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import OutputError

__all__ = ["atomic_output_dir", "check_output_dir"]


def check_output_dir(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Check, before any work, that folder ``path`` may be written (see module notes)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{p}: exists and is not a folder")
    if p.is_dir() and any(p.iterdir()) and not force:
        raise OutputError(f"{p}: output folder exists and is not empty; use --force to replace it")
    if not p.absolute().parent.is_dir():
        raise OutputError(f"{p}: parent folder {p.absolute().parent} does not exist")
    return p


@contextmanager
def atomic_output_dir(path: str | os.PathLike[str], *, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder; on success it becomes ``path`` (module notes)."""
    p = check_output_dir(path, force=force)
    parent = p.absolute().parent
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{p.name}.", suffix=".tmp", dir=parent))
    except OSError as exc:
        raise OutputError(f"{p}: cannot create a temporary folder in {parent}: {exc.strerror}") from exc
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it 0700; the result is an ordinary folder
    try:
        yield tmp
        check_output_dir(p, force=force)  # something may have appeared while we worked
        old = None
        if p.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{p.name}.", suffix=".old", dir=parent))
            os.replace(p, old / "previous")
        os.replace(tmp, p)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"{p}: cannot write the output folder: {exc.strerror or exc}") from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
