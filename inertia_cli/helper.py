"""A helper process that takes work off ``inertia predict``'s critical path.

``inertia predict`` computes one chain (read, fit, Monte Carlo, serialise) on one core. Work
that only needs the fit can run beside the Monte Carlo on a second core: the two figures (the
Allan deviation with the fitted model, the transients; about 2 s of matplotlib with its
import) and the alignment bounds (the error models and covariance recursions of both
information sets, for the model and for its unseen terms at zero; about 1 s with numba's
start-up). :class:`Helper` starts one process when the command starts (it imports matplotlib
and loads the bound's kernels while the recording is read and fitted) and runs submitted
calls one after the other; :meth:`Helper.result` returns a call's value. Every call is a
plain function of picklable inputs run by the same code on the same machine, so its value is
the one an in-process call gives (the PNG bytes, the bound's arrays: bit for bit); nothing
random runs there.

The helper is a fresh interpreter (``python -c``, the caller's ``sys.path``) that imports no
``__main__`` (a script calling :func:`inertia_cli.api.predict` at module level is not run
again, as ``multiprocessing``'s spawn would), fed pickled calls on its stdin and answering on
a pipe of its own (nothing it prints can mix in); it is a child of the caller, so its CPU time
is counted as the command's. Where it cannot start, dies or a call fails in it, the call runs
in-process instead (with its own value or errors). The caller's exit, an interrupt or an error
ends it.
"""

from __future__ import annotations

import os
import pickle
import struct
import subprocess
import sys
import threading
from collections.abc import Callable
from typing import Any, BinaryIO

__all__ = ["Helper"]

_BOOT = ("import sys, pickle; sys.path[:] = pickle.loads(bytes.fromhex(sys.argv[1])); "
         "from inertia_cli.helper import _serve; _serve(int(sys.argv[2]))")


def _send(f: BinaryIO, obj: Any) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    f.write(struct.pack("<Q", len(data)) + data)
    f.flush()


def _recv(f: BinaryIO) -> Any:
    head = f.read(8)
    if len(head) < 8:
        raise EOFError
    (n,) = struct.unpack("<Q", head)
    data = f.read(n)
    if len(data) < n:
        raise EOFError
    return pickle.loads(data)


def _warm() -> None:  # pragma: no cover - runs in the helper process
    """Import what the calls need before the first one is asked for."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401

    from .ins import bound
    from .report import align_plot, allan_plot, html  # noqa: F401

    bound.warm_kernels()


def _serve(result_fd: int) -> None:  # pragma: no cover - runs in the helper process
    """The helper's loop: read ``(ticket, fn, args)`` from stdin, answer ``(ticket, ok, value)``."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the caller ends it (Ctrl-C reaches the whole group)
    out = os.fdopen(result_fd, "wb")
    tasks = sys.stdin.buffer
    try:
        _warm()
    except Exception:  # a call will fail and run in the caller instead
        pass
    while True:
        try:
            ticket, fn, args = _recv(tasks)
        except EOFError:
            return
        try:
            value, ok = fn(*args), True
        except Exception as exc:
            value, ok = repr(exc), False
        try:
            _send(out, (ticket, ok, value))
        except (BrokenPipeError, OSError):
            return


class Helper:
    """One helper process running submitted calls (module docstring).

    Use as a context manager; ``enabled=False`` runs every call in-process (same values).
    """

    def __init__(self, *, enabled: bool = True) -> None:
        self._proc: subprocess.Popen[bytes] | None = None
        self._jobs: dict[int, tuple[Callable[..., Any], tuple[Any, ...]]] = {}
        self._done: dict[int, tuple[bool, Any]] = {}
        self._cond = threading.Condition()
        self._alive = False
        self._next = 0
        if not enabled:
            return
        try:
            r, w = os.pipe()
        except OSError:  # pragma: no cover - no pipes here: everything runs in-process
            return
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-c", _BOOT, pickle.dumps(list(sys.path)).hex(), str(w)],
                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, pass_fds=(w,), close_fds=True)
        except (OSError, ValueError):  # pragma: no cover - no processes (or no pass_fds, Windows): in-process
            self._proc = None
            os.close(r)
            return
        finally:
            os.close(w)
        self._results = os.fdopen(r, "rb")
        self._alive = True
        self._reader = threading.Thread(target=self._read, name="inertia-helper-reader", daemon=True)
        self._reader.start()
        self._queue: list[bytes] = []
        self._writer = threading.Thread(target=self._write, args=(self._proc.stdin,), name="inertia-helper-writer",
                                        daemon=True)
        self._writer.start()

    # -- the two pipe threads: neither the caller nor the helper ever blocks on a full pipe --
    def _read(self) -> None:
        try:
            while True:
                ticket, ok, value = _recv(self._results)
                with self._cond:
                    self._done[ticket] = (ok, value)
                    self._cond.notify_all()
        except Exception:  # EOF (the helper ended or died) or a broken message
            pass
        with self._cond:
            self._alive = False
            self._cond.notify_all()

    def _write(self, stdin: Any) -> None:
        while True:
            with self._cond:
                while not self._queue:
                    self._cond.wait()
                msg = self._queue.pop(0)
            if not msg:  # close
                break
            try:
                stdin.write(msg)
                stdin.flush()
            except (BrokenPipeError, OSError, ValueError):
                break
        try:
            stdin.close()
        except (OSError, ValueError):
            pass

    def submit(self, fn: Callable[..., Any], *args: Any) -> int:
        """Ask for ``fn(*args)`` (a module-level function, picklable arguments); returns a ticket."""
        ticket = self._next
        self._next += 1
        self._jobs[ticket] = (fn, args)
        if self._alive:
            try:
                data = pickle.dumps((ticket, fn, args), protocol=pickle.HIGHEST_PROTOCOL)
            except Exception:  # not picklable: it will run in-process
                return ticket
            with self._cond:
                self._queue.append(struct.pack("<Q", len(data)) + data)
                self._cond.notify_all()
        return ticket

    def result(self, ticket: int) -> Any:
        """The value of a submitted call; where the helper failed (or died), the plain call in
        this process, with its own value or errors."""
        fn, args = self._jobs.pop(ticket)
        with self._cond:
            while ticket not in self._done and self._alive:
                self._cond.wait()
            ok, value = self._done.pop(ticket, (False, None))
        return value if ok else fn(*args)

    def close(self, *, abort: bool = False) -> None:
        proc, self._proc = self._proc, None
        if proc is None:
            return
        with self._cond:
            self._queue.append(b"")  # the writer closes the helper's stdin: it ends after its call
            self._cond.notify_all()
        # Every result that was asked for has been read (or is abandoned: an interrupt, an error or
        # unread results), and the helper computes nothing else: it is ended at once rather than
        # waited for through its interpreter's shutdown (about 0.5 s of matplotlib and numba).
        proc.kill()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:  # pragma: no cover
            proc.kill()
            proc.wait()
        self._writer.join(timeout=5)
        self._reader.join(timeout=5)
        self._results.close()

    def __enter__(self) -> "Helper":
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        self.close(abort=exc_type is not None)
