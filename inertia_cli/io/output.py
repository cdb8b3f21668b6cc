"""Safe output: one declared output set per command, checked before any work, written all or nothing.

A command states its outputs once, in an :class:`OutputSet` (paths, kinds file or folder,
``--force``, and the command's inputs)::

    outs = OutputSet(force=force, inputs=[input]).file("-o/--output", output).plot("--plot", plot)
    with outs:           # every output checked now, before any work
        ...              # work; writers call atomic_output(path) / atomic_output_dir(path) as usual
    # here every output is in place, or (on any error, Ctrl-C or SIGTERM) none is and no temporary remains

Inside ``with outs:`` a write to a declared path through :func:`atomic_output` or
:func:`atomic_output_dir` goes to a hidden temporary beside its target; the targets are
replaced only when the block ends without error and every declared output was written, each
old target kept aside until all renames have succeeded (and put back if one fails). Outside
an active set, :func:`atomic_output` and :func:`atomic_output_dir` are a one-output set of
their own. The rules (``docs/exit-codes.md``, "What ``--force`` may replace"):

- an output file is a regular file or absent: a device node, FIFO, socket or folder (or a
  symlink to one) is refused with exit 5 whatever ``force`` says; an existing file or symlink,
  even a dangling one, is replaced only with ``force``;
- an output folder is replaced (with ``force``) only if ``inertia`` wrote it: it carries
  :data:`MANIFEST_NAME` and holds nothing the manifest does not list;
- no output is an input, or a folder holding one (exit 5);
- no two outputs name the same file (exit 2), and every target folder is writable now (exit 5).
"""

from __future__ import annotations

import contextvars
import json
import os
import shutil
import signal
import stat
import tempfile
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from ..errors import OutputError, UsageError

__all__ = ["OutputSet", "atomic_output", "atomic_write_text", "atomic_write_bytes", "check_writable",
           "check_plot_path", "check_report_path", "PLOT_SUFFIXES", "REPORT_SUFFIXES", "check_output_dir",
           "atomic_output_dir", "MANIFEST_NAME"]

#: File that :func:`atomic_output_dir` leaves in every folder it writes, listing the files it wrote.
#: ``--force`` replaces only a folder that carries it and holds nothing else.
MANIFEST_NAME: str = ".inertia-manifest.json"

#: Figure formats the tool writes (chosen by the file suffix, case-insensitive).
PLOT_SUFFIXES: tuple[str, ...] = (".png", ".svg", ".pdf")

#: Suffixes of the self-contained HTML report (case-insensitive).
REPORT_SUFFIXES: tuple[str, ...] = (".html", ".htm")

PathLike = str | os.PathLike[str]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "a special file"


def _full(path: PathLike) -> Path:
    return Path(os.path.abspath(path))


def _real(path: PathLike) -> Path:
    return Path(os.path.realpath(os.path.abspath(path)))


# =========================================================================================
# checks of one output (before any work, and again just before it is put in place)
# =========================================================================================


def check_writable(path: PathLike, *, force: bool = False) -> Path:
    """Check, before any work is done, that the file ``path`` may be written.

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


def _check_suffix(path: PathLike, allowed: tuple[str, ...], what: str) -> Path:
    p = Path(path)
    if p.suffix.lower() not in allowed:
        got = repr(p.suffix) if p.suffix else "no suffix"
        raise UsageError(f"{p}: {what} from the file suffix must be one of {', '.join(allowed)}, got {got}")
    return p


def check_plot_path(path: PathLike, *, force: bool = False) -> Path:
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
    return check_writable(_check_suffix(path, PLOT_SUFFIXES, "plot format"), force=force)


def check_report_path(path: PathLike, *, force: bool = False) -> Path:
    """Check that the HTML report may be written to ``path`` (suffix .html or .htm, then
    :func:`check_writable`); a ``.pdf`` is a usage error (exit 2), not HTML in a .pdf file."""
    return check_writable(_check_suffix(path, REPORT_SUFFIXES, "the HTML report format"), force=force)


def check_output_dir(path: PathLike, *, force: bool = False, inputs: Iterable[PathLike] = ()) -> Path:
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
    full = _full(p)
    if full.parent == full:
        raise OutputError(f"{p}: cannot use the file-system root as an output folder")
    if p.exists() and not p.is_dir():
        raise OutputError(f"{p}: exists and is not a folder")
    real = _real(full)
    for inp in inputs:
        ri = _real(inp)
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


def _probe_folder(p: Path, folder: Path) -> None:
    """Create and remove a temporary file in ``folder``: a read-only or full file system, or a
    folder we may not write, is found now rather than after the work (``os.access`` says yes
    to root on a read-only mount)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".inertia-probe.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise OutputError(f"{p}: cannot write in folder {folder}: {exc.strerror or exc}") from exc
    os.close(fd)
    os.unlink(name)


# =========================================================================================
# the declared output set
# =========================================================================================


@dataclass(frozen=True)
class _Output:
    option: str
    path: Path
    kind: Literal["file", "folder"]
    check: Callable[[Path], object] | None


@contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM while outputs are put in place or cleaned up (delivered after)."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, OSError, ValueError):  # pragma: no cover - no pthread_sigmask
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


_ACTIVE: contextvars.ContextVar[OutputSet | None] = contextvars.ContextVar("inertia_output_set", default=None)


class OutputSet:
    """The outputs of one command: declared once, checked before any work, written all or nothing.

    Parameters
    ----------
    force : bool
        ``--force``: existing outputs may be replaced (regular files, and folders ``inertia``
        wrote; never special files, foreign folders or inputs).
    inputs : paths
        The command's input files and folders; ``None`` and paths that do not exist are ignored.
        No output may be one of them or hold one.

    Declare outputs with :meth:`file`, :meth:`plot`, :meth:`report` and :meth:`folder` (a
    ``None`` path is skipped, so optional options can be passed as they are), then use the set
    as a context manager: entering runs :meth:`check`; inside it, writes to the declared paths
    through :func:`atomic_output` / :func:`atomic_output_dir` are staged; leaving without an
    error puts every output in place, leaving with one (including ``KeyboardInterrupt`` and
    :class:`~inertia_cli.errors.Terminated`) removes every temporary and changes nothing.
    """

    def __init__(self, *, force: bool = False, inputs: Iterable[PathLike | None] = ()) -> None:
        self.force = bool(force)
        self.inputs = [Path(p) for p in inputs if p is not None and os.path.lexists(p)]
        self._outputs: list[_Output] = []
        self._temps: dict[Path, Path] = {}  # full target -> temporary (created by a writer)
        self._written: set[Path] = set()
        self._token: contextvars.Token[OutputSet | None] | None = None

    # ---- declaring -------------------------------------------------------------------------
    def file(self, option: str, path: PathLike | None, *, check: Callable[[Path], object] | None = None) -> OutputSet:
        """Declare an output file (``check(path)`` runs first, e.g. a format-from-suffix check)."""
        if path is not None:
            self._outputs.append(_Output(option, Path(path), "file", check))
        return self

    def plot(self, option: str, path: PathLike | None) -> OutputSet:
        """Declare a figure file: the suffix must be one of :data:`PLOT_SUFFIXES` (exit 2)."""
        return self.file(option, path, check=lambda p: _check_suffix(p, PLOT_SUFFIXES, "plot format"))

    def report(self, option: str, path: PathLike | None) -> OutputSet:
        """Declare an HTML report file: the suffix must be one of :data:`REPORT_SUFFIXES` (exit 2)."""
        return self.file(option, path, check=lambda p: _check_suffix(p, REPORT_SUFFIXES, "the HTML report format"))

    def folder(self, option: str, path: PathLike | None) -> OutputSet:
        """Declare an output folder (written through :func:`atomic_output_dir`)."""
        if path is not None:
            self._outputs.append(_Output(option, Path(path), "folder", None))
        return self

    @property
    def paths(self) -> list[Path]:
        """The declared output paths, in the order declared."""
        return [o.path for o in self._outputs]

    # ---- checking --------------------------------------------------------------------------
    def check(self) -> OutputSet:
        """Check every output now (the rules in the module docstring); raise on the first problem.

        Raises
        ------
        UsageError
            A bad suffix, or two outputs naming the same file (exit 2).
        OutputError
            An output that is an input, exists without ``force``, is not a regular file, is a
            foreign folder, or lies in a folder that is missing or not writable (exit 5).
        """
        for o in self._outputs:
            if o.check is not None:
                o.check(o.path)
        for i, a in enumerate(self._outputs):
            for b in self._outputs[i + 1:]:
                clash = _clash(a, b) or _clash(b, a)
                if clash:
                    raise UsageError(clash)
        probed: set[Path] = set()
        for o in self._outputs:
            self._check_one(o)
            parent = _full(o.path).parent
            if parent not in probed:
                _probe_folder(o.path, parent)
                probed.add(parent)
        return self

    def _check_one(self, o: _Output) -> None:
        if o.kind == "folder":
            check_output_dir(o.path, force=self.force, inputs=self.inputs)
            return
        for inp in self.inputs:
            if _real(inp) == _real(o.path) or (os.path.exists(o.path) and os.path.samefile(inp, o.path)):
                raise OutputError(f"{o.path}: is the input {os.fspath(inp)}; writing it would replace the input: "
                                  "choose another output file")
        check_writable(o.path, force=self.force)

    # ---- the transaction -------------------------------------------------------------------
    def __enter__(self) -> OutputSet:
        self.check()
        self._token = _ACTIVE.set(self)
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if self._token is not None:
            _ACTIVE.reset(self._token)
            self._token = None
        with _signals_deferred():
            if exc_type is None:
                self._commit()
            else:
                self._discard()

    def _declared(self, path: PathLike, kind: str) -> _Output | None:
        full = _full(path)
        for o in self._outputs:
            if _full(o.path) == full:
                if o.kind != kind:
                    raise RuntimeError(f"output {path} declared as a {o.kind}, written as a {kind}")
                return o
        return None

    def _inside_temp(self, path: PathLike) -> bool:
        full = _full(path)
        return any(t in full.parents for t in self._temps.values())

    @contextmanager
    def _staged(self, path: PathLike, kind: Literal["file", "folder"]) -> Iterator[Path]:
        """Yield a new temporary beside the declared output ``path``; mark it written on success."""
        o = self._declared(path, kind)
        if o is None:
            raise RuntimeError(f"output {path} is not declared in the command's output set")
        full = _full(o.path)
        if full in self._temps:
            raise RuntimeError(f"output {path} written twice")
        try:
            if kind == "folder":
                tmp = Path(tempfile.mkdtemp(prefix=f".{full.name}.", suffix=".tmp", dir=full.parent))
                os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700; the result is an ordinary folder
            else:
                fd, name = tempfile.mkstemp(prefix=f".{full.name}.", suffix=".tmp", dir=full.parent)
                os.close(fd)
                tmp = Path(name)
        except OSError as exc:
            raise OutputError(f"{o.path}: cannot create a temporary {kind} in {full.parent}: {exc.strerror}") from exc
        self._temps[full] = tmp
        try:
            yield tmp
            if kind == "folder":
                _write_manifest(tmp)
        except BaseException as exc:
            with _signals_deferred():
                _remove(tmp)
                del self._temps[full]
            if isinstance(exc, OSError) and not isinstance(exc, OutputError):
                raise OutputError(f"{o.path}: cannot write: {exc.strerror or exc}") from exc
            raise
        self._written.add(full)

    def _discard(self) -> None:
        for tmp in self._temps.values():
            _remove(tmp)
        self._temps.clear()
        self._written.clear()

    def _commit(self) -> None:
        """Put every written output in place, or none (old targets kept aside until all succeed)."""
        missing = [o.option for o in self._outputs if _full(o.path) not in self._written]
        if missing:
            self._discard()
            raise RuntimeError(f"declared outputs not written: {', '.join(missing)}")
        asides: list[tuple[Path, Path]] = []  # (target, folder holding the old target as "previous")
        placed: list[tuple[Path, Path]] = []  # (target, its temporary)
        current = None
        try:
            for o in self._outputs:  # the targets may have changed while we worked
                current = o
                if o.kind == "file" and os.path.lexists(o.path) and not self.force:
                    raise OutputError(f"{o.path}: output file appeared during the run; use --force to overwrite it")
                self._check_one(o)
            for o in self._outputs:
                current = o
                full = _full(o.path)
                if os.path.lexists(full):
                    aside = Path(tempfile.mkdtemp(prefix=f".{full.name}.", suffix=".old", dir=full.parent))
                    os.replace(full, aside / "previous")
                    asides.append((full, aside))
                tmp = self._temps[full]
                if o.kind == "file":  # mkstemp creates 0600: give the file the mode a plain open() would
                    os.chmod(tmp, 0o666 & ~_umask())
                os.replace(tmp, full)
                placed.append((full, tmp))
        except OSError as exc:
            for full, tmp in reversed(placed):  # undo: the new outputs go, the old ones come back
                try:
                    os.replace(full, tmp)
                except OSError:  # pragma: no cover - nothing better to do than to try the others
                    pass
            for full, aside in reversed(asides):
                try:
                    os.replace(aside / "previous", full)
                    aside.rmdir()
                except OSError:  # pragma: no cover
                    pass
            self._discard()
            if isinstance(exc, OutputError):
                raise
            where = current.path if current is not None else "output"
            raise OutputError(f"{where}: cannot write: {exc.strerror or exc}") from exc
        for _, aside in asides:
            shutil.rmtree(aside, ignore_errors=True)
        self._temps.clear()


def _clash(a: _Output, b: _Output) -> str | None:
    """Why ``a`` and ``b`` cannot both be written (the same file, or ``a`` inside the folder ``b``)."""
    ra, rb = _real(a.path), _real(b.path)
    if ra == rb or (os.path.exists(a.path) and os.path.exists(b.path) and os.path.samefile(a.path, b.path)):
        return f"{a.option} and {b.option} name the same file {ra}; give each output its own file"
    if b.kind == "folder" and rb in ra.parents:
        return (f"{a.option} {a.path} is inside the output folder of {b.option} {b.path}, which is written "
                "as a whole; give it a place outside")
    return None


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        p.unlink(missing_ok=True)


# =========================================================================================
# writing one output (staged in the active set, or a one-output set of its own)
# =========================================================================================


@contextmanager
def _alone(own: OutputSet, path: PathLike, kind: Literal["file", "folder"]) -> Iterator[Path]:
    """A one-output set used outside any active set: checked, staged, put in place (not made active,
    so that writes inside the block, such as the files of a folder, are not taken as its outputs)."""
    own.check()
    try:
        with own._staged(path, kind) as tmp:
            yield tmp
    except BaseException:
        with _signals_deferred():
            own._discard()
        raise
    with _signals_deferred():
        own._commit()


@contextmanager
def atomic_output(path: PathLike, *, force: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; it becomes ``path`` when the block succeeds.

    The temporary file lives in the target folder (so the rename is atomic on POSIX) and is
    removed if the block raises or is interrupted. Inside an active :class:`OutputSet` the
    file is put in place with the set's other outputs (and ``force`` is the set's).
    """
    active = _ACTIVE.get()
    if active is not None and not active._inside_temp(path):
        with active._staged(path, "file") as tmp:
            yield tmp
        return
    with _alone(OutputSet(force=force).file(os.fspath(path), path), path, "file") as tmp:
        yield tmp


def atomic_write_text(path: PathLike, text: str, *, force: bool = False) -> Path:
    """Write ``text`` (UTF-8; undecodable file-name bytes as ``\\xNN``) to ``path`` atomically;
    return the final path."""
    from .textfile import utf8_safe

    with atomic_output(path, force=force) as tmp:
        tmp.write_text(utf8_safe(text), encoding="utf-8")
    return Path(path)


def atomic_write_bytes(path: PathLike, data: bytes, *, force: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically; return the final path."""
    with atomic_output(path, force=force) as tmp:
        tmp.write_bytes(data)
    return Path(path)


@contextmanager
def atomic_output_dir(path: PathLike, *, force: bool = False, inputs: Iterable[PathLike] = ()) -> Iterator[Path]:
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
    (:func:`check_output_dir`). Inside an active :class:`OutputSet` the folder is put in place
    with the set's other outputs.

    Raises
    ------
    OutputError
        As :func:`check_output_dir`, or if a folder cannot be created or renamed (exit 5).

    Examples
    --------
    >>> with atomic_output_dir("results") as tmp:  # doctest: +SKIP
    ...     (tmp / "table.csv").write_text("a,b\n")
    """
    active = _ACTIVE.get()
    if active is not None and not active._inside_temp(path):
        with active._staged(path, "folder") as tmp:
            yield tmp
        return
    with _alone(OutputSet(force=force, inputs=inputs).folder(os.fspath(path), path), path, "folder") as tmp:
        yield tmp
