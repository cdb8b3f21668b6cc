"""A forked worker that runs the Allan engine while ``inertia allan`` reads the file.

``inertia allan FILE.h5`` is one chain on one core: the interpreter and the command line
(~0.35 s), reading, inflating and checking the HDF5 chunks (~0.2 s per 1e7 samples), numba's
start-up (importing it, its target and the kernels' cache: ~0.55 s, all of it Python and the
GIL), then the phase and the kernels. Start-up and reading do not depend on each other, but a
thread cannot overlap them (both hold the GIL). So :func:`prefork`, called by the command line
before it parses anything, forks a process that imports numba and loads the engine's kernels
while the command parses its options and reads the file; :meth:`PassWorker.allan` then hands it
the checked chunks through shared memory and receives the sums of squares. The command keeps
everything else: reading and checking (with their errors), the noise identification and
confidence intervals, the output.

Same numbers: the worker runs the same code (:class:`~inertia_cli.noise.allan.AllanAccumulator`)
on the same machine with bit-identical inputs, so the result is the in-process one bit for bit
(tested). Same errors: the command validates the parameters itself before reading; an error
the worker raises while summing is raised by the command; where both the reading and the
summing fail, the earlier chunk's error wins, as in one process. Warnings raised in the worker
are raised again by the command, in order. Where the worker cannot be used (no ``fork``, numba
already imported in this process, ``INERTIA_WORKER=0``, the worker died or failed on a bug)
the pass runs in-process, with its own values or errors.

Memory: the command copies the samples into a shared buffer of :data:`SHARED_BYTES` (pages
exist only once written), so it never waits for the worker; the worker is used for records
of at most that many bytes of samples (all channels: 1.26e7 samples of one channel, 2.1e6 of
six), about twice the record's size in all (the shared copy and the worker's phase). A longer
record runs in-process, in the bounded memory of :mod:`inertia_cli.io.stream`: there the
start-up the worker hides is a small part of the run, and a worker beside the command would
add its own ~110 MB (measured on 24 h x 400 Hz x 6 channels: 461 MB instead of 348 MB, for a
run 8 % faster).

The worker ignores SIGINT (Ctrl-C reaches the whole process group; the command handles it)
and is killed when the command ends, whatever way it ends; if the command dies, the worker
sees its pipe close and exits.
"""

from __future__ import annotations

import mmap
import os
import pickle
import select
import signal
import struct
import sys
import warnings
from typing import Any

__all__ = ["PassWorker", "WorkerUnavailable", "available", "prefork", "claim", "shutdown", "SHARED_BYTES"]

#: The shared buffer: the worker takes records of at most this many bytes of samples.
SHARED_BYTES = 96 * 2**20

_PREFORKED: PassWorker | None = None


def _send(fd: int, obj: Any) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    data = struct.pack("<Q", len(data)) + data
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _read_exact(fd: int, n: int) -> bytes:
    parts = []
    while n:
        b = os.read(fd, n)
        if not b:
            raise EOFError
        parts.append(b)
        n -= len(b)
    return b"".join(parts)


def _recv(fd: int) -> Any:
    (n,) = struct.unpack("<Q", _read_exact(fd, 8))
    return pickle.loads(_read_exact(fd, n))


# =========================================================================================
# the worker process
# =========================================================================================


class _Rates:
    """What :meth:`AllanAccumulator.update` reads of a chunk: its new samples as (C, k)."""

    __slots__ = ("start", "new", "_y", "_names")

    def __init__(self, start: int, y: Any, names: list[str]) -> None:
        self.start, self.new, self._y, self._names = start, 0, y, names

    def rates(self, names: Any) -> Any:
        assert list(names) == self._names
        return self._y


class _StreamView:
    """The worker's stand-in for the command's :class:`~inertia_cli.io.stream.ChunkStream`:
    its header, the gaps found by the command's checks, and random access to the file (the
    far passes of long records) through a stream of its own opened with the same options."""

    def __init__(self, header: dict[str, Any]) -> None:
        self.channels = list(header["channels"])
        self.sample_rate_hz = header["sample_rate_hz"]
        self.n_samples = header["n_samples"]
        self.chunk_rows = header["chunk_rows"]
        self.path = header["path"]
        self.random_access = header["random_access"]
        self._read_options = header["read_options"]
        self._own: Any = None
        self.gaps: tuple[Any, ...] = ()

    def read_rates(self, start: int, stop: int, names: Any) -> Any:
        if self._own is None:
            from .io.stream import ChunkStream

            self._own = ChunkStream(self.path, chunk_rows=self.chunk_rows, **self._read_options)
        return self._own.read_rates(start, stop, names)

    def close(self) -> None:
        if self._own is not None:
            self._own.close()


class _NoScipyLinalg:
    """A meta-path finder that makes ``import scipy.linalg`` fail (see :func:`_warm`)."""

    @staticmethod
    def find_spec(name: str, path: Any = None, target: Any = None) -> None:
        if name == "scipy.linalg" or name.startswith("scipy.linalg."):
            raise ImportError(f"{name}: not imported by the Allan worker")
        return None


def _warm() -> None:  # pragma: no cover - runs in the worker
    """Import numba and load the kernels every estimator's first chunk calls.

    numba's start-up imports ``scipy.linalg`` (0.15 s, most of it scipy's array-API layer) only
    to learn whether BLAS is there for ``np.dot`` and ``np.linalg`` in compiled code; the
    engine's kernels make no such call, so the worker lets that import fail while numba starts
    (numba then reports no BLAS, in this process only). A kernel that needed BLAS would fail
    to compile here, and the command would run the pass itself.
    """
    sys.meta_path.insert(0, _NoScipyLinalg)  # type: ignore[arg-type]
    try:
        _load_kernels()
    finally:
        sys.meta_path.remove(_NoScipyLinalg)  # type: ignore[arg-type]


def _load_kernels() -> None:  # pragma: no cover - runs in the worker
    import numpy as np

    from .noise import allan, allan_engine  # noqa: F401
    from .noise import allan_kernels as ak

    y = np.zeros(8)
    ak.phase_continue(y, 0.0, 1.0, 0.0, 0.0, np.empty(8))
    x = np.zeros((1, 16))
    m = np.ones(1, dtype=np.int64)
    ak.range_sums(x, 0, m, 2, np.zeros(1, dtype=np.int64), np.full(1, 4, dtype=np.int64), ak.TILE_POINTS,
                  np.zeros((1, 1)))


def _allan_job(cmd_fd: int, out_fd: int, ring: mmap.mmap, start: dict[str, Any],
               early: list[Any]) -> None:  # pragma: no cover - runs in the worker
    from .errors import InertiaError
    from .noise.allan import AllanAccumulator

    view = _StreamView(start["header"])
    names = start["names"]
    index = 0  # the warnings of numba's start-up belong to the first chunk, as in one process
    tagged: list[tuple[int, Any]] = [(0, w) for w in early]
    reply: Any = None
    with warnings.catch_warnings(record=True) as caught:
        try:
            acc = AllanAccumulator(view, **start["options"])
            while True:
                msg = _recv(cmd_fd)
                if msg[0] == "chunk":
                    _, index, offset, first, rows = msg
                    y = _ndarray(ring, offset, len(names), rows)
                    acc.update(_Rates(first, y, names))
                    del y
                    tagged += [(index, w) for w in caught]
                    del caught[:]
                elif msg[0] == "sync":
                    _send(out_fd, ("synced", _warning_list(tagged)))
                elif msg[0] == "end":
                    view.gaps = msg[1]
                    index = msg[2]  # after the command's whole-record checks
                    sums, ids = acc.finish_sums()
                    tagged += [(index, w) for w in caught]
                    _send(out_fd, ("done", (sums, ids), _warning_list(tagged)))
                    return
        except InertiaError as exc:
            tagged += [(index, w) for w in caught]
            reply = ("error", index, exc, _warning_list(tagged))
        except EOFError:
            return
        except Exception as exc:  # a bug: the command runs the pass itself and meets it there
            reply = ("failed", repr(exc))
        finally:
            view.close()
    _send(out_fd, reply)
    _discard(cmd_fd, out_fd)


def _discard(cmd_fd: int, out_fd: int) -> None:  # pragma: no cover - runs in the worker
    """After an error: read what the command still sends until it ends the job (it sees the
    error at its next chunk; it never writes to a closed pipe)."""
    while True:
        try:
            msg = _recv(cmd_fd)
        except EOFError:
            return
        if msg[0] == "sync":
            _send(out_fd, ("synced", []))
        elif msg[0] == "end":
            return


def _warning_list(tagged: list[tuple[int, Any]]) -> list[tuple[int, Any, str, str, int]]:
    """(chunk index, category, text, file, line) of recorded warnings, for the command to raise
    again (:func:`_replay`)."""
    out = []
    for index, w in tagged:
        category = w.category
        try:
            pickle.loads(pickle.dumps(category))
        except Exception:  # an unpicklable category: a plain warning with the same text
            category = UserWarning
        out.append((index, category, str(w.message), str(w.filename), int(w.lineno or 0)))
    return out


def _replay(parent: list[tuple[int, Any, str, str, int]], worker: list[tuple[int, Any, str, str, int]],
            upto: float) -> None:
    """Raise the recorded warnings in the order one process raises them: chunk by chunk, the
    command's (reading and checking chunk i) before the worker's (summing it); only those up
    to chunk ``upto`` (the chunk of an error: one process stops there)."""
    merged = sorted([(w[0], 0, k, w) for k, w in enumerate(parent) if w[0] <= upto]
                    + [(w[0], 1, k, w) for k, w in enumerate(worker) if w[0] <= upto])
    for _, _, _, (_, category, text, filename, lineno) in merged:
        warnings.warn_explicit(text, category, filename, lineno)


def _die_with(parent: int) -> None:  # pragma: no cover - runs in the worker
    """Be killed when the command dies (``PR_SET_PDEATHSIG``), not only at its next message."""
    try:
        import ctypes

        pr_set_pdeathsig = 1
        ctypes.CDLL(None).prctl(pr_set_pdeathsig, signal.SIGKILL)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # it died before the call
        os._exit(0)


def _serve(cmd_fd: int, out_fd: int, ring: mmap.mmap, parent: int) -> None:  # pragma: no cover - runs in the worker
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the command handles Ctrl-C and ends us
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with(parent)
    try:  # everything it has to say goes through the pipe
        devnull = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(devnull, fd)
        os.close(devnull)
    except OSError:
        pass
    with warnings.catch_warnings(record=True) as early:
        try:
            _warm()
        except Exception:  # the job will meet the same problem and report it
            pass
    try:
        msg = _recv(cmd_fd)
    except EOFError:
        return
    if msg[0] == "allan":
        _allan_job(cmd_fd, out_fd, ring, msg[1], list(early))


# =========================================================================================
# the command's side
# =========================================================================================


def available() -> bool:
    """Whether :meth:`PassWorker.fork` can start a worker here: Linux (``fork`` without the
    Objective-C and Accelerate hazards of macOS), one thread (a lock another thread holds at
    the fork stays held in the child), numba not yet imported by this process (its OpenMP
    threads do not survive a fork), ``INERTIA_WORKER`` not 0."""
    import threading

    return (sys.platform.startswith("linux") and hasattr(os, "fork") and threading.active_count() == 1
            and "numba" not in sys.modules and os.environ.get("INERTIA_WORKER", "1") != "0")


class WorkerUnavailable(Exception):
    """The worker died or failed on a bug: run the pass in this process instead."""


class PassWorker:
    """The forked worker (module docstring). Use :func:`prefork` / :func:`claim`."""

    def __init__(self, pid: int, cmd_fd: int, out_fd: int, ring: mmap.mmap) -> None:
        self.pid, self._cmd, self._out, self.ring = pid, cmd_fd, out_fd, ring
        self._closed = False

    @classmethod
    def fork(cls) -> PassWorker | None:
        """Start the worker; None where this process cannot fork one."""
        if not available():
            return None
        import numpy  # noqa: F401 - both processes need it: imported once, before the fork

        try:
            ring = mmap.mmap(-1, SHARED_BYTES)  # shared and anonymous: pages exist once written
            cmd_r, cmd_w = os.pipe()
            out_r, out_w = os.pipe()
        except (OSError, ValueError):  # pragma: no cover
            return None
        for fd in (cmd_w, out_w):  # room for the largest messages (a long list of taus or gaps)
            _widen_pipe(fd)
        _keep_freed_memory()  # in both processes
        parent = os.getpid()
        try:
            pid = os.fork()
        except OSError:  # pragma: no cover - no processes left
            for fd in (cmd_r, cmd_w, out_r, out_w):
                os.close(fd)
            return None
        if pid == 0:  # pragma: no cover - the worker
            code = 0
            try:
                os.close(cmd_w)
                os.close(out_r)
                _serve(cmd_r, out_w, ring, parent)
            except BaseException:
                code = 1
            finally:
                os._exit(code)
        os.close(cmd_r)
        os.close(out_w)
        return cls(pid, cmd_w, out_r, ring)

    # --- messages ---------------------------------------------------------------------------
    def _get(self, timeout: float | None = None) -> Any:
        if timeout is not None and not select.select([self._out], [], [], timeout)[0]:
            return None
        try:
            return _recv(self._out)
        except (EOFError, OSError, pickle.UnpicklingError, struct.error) as exc:
            raise WorkerUnavailable(f"the worker ended ({exc!r})") from None

    def _put(self, obj: Any) -> None:
        try:
            _send(self._cmd, obj)
        except OSError as exc:  # the worker ended: its message (an error?) may still be waiting
            raise WorkerUnavailable(f"the worker ended ({exc!r})") from None

    def takes(self, stream: Any) -> bool:
        """Whether the record fits the shared buffer (a longer one runs in-process, in bounded
        memory; the module docstring says why)."""
        return stream.n_samples is not None and 8 * len(stream.channels) * int(stream.n_samples) <= len(self.ring)

    # --- the Allan pass ---------------------------------------------------------------------------
    def allan(self, stream: Any, options: dict[str, Any], read_options: dict[str, Any]) -> Any:
        """:func:`~inertia_cli.noise.allan.compute_allan_streamed` of ``stream`` with the
        summing in the worker; raises :class:`WorkerUnavailable` where the command must do it."""
        from .errors import InertiaError
        from .noise.allan import AllanAccumulator

        acc = AllanAccumulator(stream, **options)  # the parameters' errors, here and now
        names = list(acc.names)
        c_count = len(names)
        if not self.takes(stream):
            raise WorkerUnavailable("a record longer than the shared buffer")
        header = dict(channels=list(stream.channels), sample_rate_hz=stream.sample_rate_hz,
                      n_samples=stream.n_samples, chunk_rows=stream.chunk_rows, path=stream.path,
                      random_access=stream.random_access, read_options={**read_options, "quiet": True})
        self._put(("allan", dict(header=header, names=names, options=options)))
        worker_error: list[Any] = []
        worker_warnings: list[Any] = []

        def handle(msg: Any) -> None:
            if msg[0] == "error":
                worker_error.append(msg)
            elif msg[0] == "failed":
                raise WorkerUnavailable(f"the worker failed: {msg[1]}")

        def drain() -> None:
            while True:
                msg = self._get(timeout=0.0)
                if msg is None:
                    return
                handle(msg)

        # The command's warnings (reading and checking chunk i: tagged i; the whole-record
        # checks: tagged with the number of chunks) are recorded and raised with the worker's
        # in the order of one process, and only up to the chunk where one process would stop.
        mine: list[Any] = []
        at = 0  # the chunk being read
        own_error: InertiaError | None = None
        with warnings.catch_warnings(record=True) as pending:
            try:
                for index, chunk in enumerate(stream):  # the reading and its checks raise here
                    mine += [(index, w) for w in pending]
                    del pending[:]
                    drain()
                    if worker_error:
                        break
                    rows = int(chunk.stop - chunk.start - chunk.new)
                    offset = 8 * c_count * (chunk.start + chunk.new)  # the record, chunk after chunk
                    _copy_rates(self.ring, offset, chunk, names, rows)
                    self._put(("chunk", index, offset, chunk.start + chunk.new, rows))
                    at = index + 1
                else:
                    gaps = stream.gaps  # the whole-record checks
            except InertiaError as exc:
                own_error = exc
            mine += [(at, w) for w in pending]
        mine_list = _warning_list(mine)
        if own_error is not None and not worker_error:  # did the worker fail at an earlier chunk?
            self._put(("sync",))
            while not worker_error:
                msg = self._get()
                if msg[0] == "synced":
                    worker_warnings = msg[1]
                    break
                handle(msg)
        if worker_error:
            _, upto, exc, worker_warnings = worker_error[0]
            _replay(mine_list, worker_warnings, upto)
            raise exc
        if own_error is not None:
            _replay(mine_list, worker_warnings, at)
            raise own_error
        self._put(("end", gaps, at))
        _prepare_assemble()  # while the worker finishes the sums
        while True:
            msg = self._get()
            if msg[0] == "done":
                _replay(mine_list, msg[2], float("inf"))
                sums, ids = msg[1]
                return acc.assemble(sums, ids)
            handle(msg)
            if worker_error:
                _, upto, exc, worker_warnings = worker_error[0]
                _replay(mine_list, worker_warnings, upto)
                raise exc

    def close(self) -> None:
        """End the worker at once (it holds nothing that needs a clean exit)."""
        if self._closed:
            return
        self._closed = True
        for fd in (self._cmd, self._out):
            try:
                os.close(fd)
            except OSError:  # pragma: no cover
                pass
        try:
            os.kill(self.pid, signal.SIGKILL)
        except OSError:  # pragma: no cover - already gone
            pass
        try:
            os.waitpid(self.pid, 0)
        except (OSError, ChildProcessError):  # pragma: no cover
            pass
        try:
            self.ring.close()
        except (BufferError, ValueError):  # pragma: no cover - a view still exported
            pass


def _ndarray(ring: mmap.mmap, offset: int, c_count: int, rows: int) -> Any:
    import numpy as np

    return np.frombuffer(ring, dtype=np.float64, count=c_count * rows, offset=offset).reshape(c_count, rows)


def _prepare_assemble() -> None:
    """Import what :meth:`AllanAccumulator.assemble` needs (scipy.special for the chi-square
    bounds, ~0.2 s) while the command would otherwise only wait for the worker."""
    try:
        import scipy.special  # noqa: F401
    except ImportError:  # pragma: no cover - assemble raises it
        pass


def _copy_rates(ring: mmap.mmap, offset: int, chunk: Any, names: list[str], rows: int) -> None:
    """The chunk's new samples of ``names`` into the shared buffer at ``offset``, as (C, rows)
    (a function, so that no view of the buffer outlives the copy and the buffer can be closed)."""
    y = _ndarray(ring, offset, len(names), rows)
    for i, nm in enumerate(names):
        y[i] = chunk.channels[nm][chunk.new :]


def _widen_pipe(fd: int) -> None:
    """A pipe of 1 MiB (64 KiB by default), where Linux allows it."""
    try:
        import fcntl

        fcntl.fcntl(fd, getattr(fcntl, "F_SETPIPE_SZ", 1031), 1 << 20)
    except (OSError, ImportError, ValueError):
        pass


# =========================================================================================
# the command line's use: one worker per process, for the command that asked for it
# =========================================================================================


def _keep_freed_memory() -> None:
    """Ask glibc's malloc to keep freed blocks below 32 MiB for reuse (``M_MMAP_THRESHOLD``) and
    return memory to the kernel only beyond 128 MiB free (``M_TRIM_THRESHOLD``).

    The read allocates and frees a few MiB of temporaries per chunk; by default many of them
    are fresh mappings, zeroed by the kernel page by page: about 50,000 page faults and 0.15 s
    of system time per 1e7 samples, half of it with this setting (measured). Elsewhere (no
    glibc) nothing happens.
    """
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # pragma: no cover - not glibc
        return
    m_trim_threshold, m_mmap_threshold = -1, -3
    mallopt(m_mmap_threshold, 32 * 2**20)
    mallopt(m_trim_threshold, 128 * 2**20)


def prefork() -> None:
    """Fork the worker now (the command line calls this before parsing ``inertia allan``)."""
    global _PREFORKED
    if _PREFORKED is None:
        _PREFORKED = PassWorker.fork()


def claim() -> PassWorker | None:
    """The preforked worker, if any (once: a second call gets None)."""
    global _PREFORKED
    worker, _PREFORKED = _PREFORKED, None
    return worker


def shutdown() -> None:
    """End a worker nobody claimed (the command line calls this when it ends)."""
    worker = claim()
    if worker is not None:
        worker.close()
