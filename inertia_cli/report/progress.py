"""A minimal progress bar on stderr, hidden when stderr is not a terminal or when quiet."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Progress bar: ``with Progress(total, "reading", quiet=q) as p: p.advance(k)``.

    It draws only when ``stream`` is a TTY and ``quiet`` is false, at most 10 times a second,
    so it costs nothing in pipelines and CI logs. ``total`` may be ``None`` (unknown length).
    """

    def __init__(self, total: float | None, label: str, *, quiet: bool = False, stream: TextIO | None = None) -> None:
        self.total = total
        self.label = label
        self.done = 0.0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = (not quiet) and bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = 0.0
        self._t0 = time.monotonic()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.enabled:
            self._draw(final=True)
            self.stream.write("\n")
            self.stream.flush()

    def advance(self, amount: float = 1.0) -> None:
        """Record ``amount`` more units of work done."""
        self.done += amount
        if self.enabled:
            now = time.monotonic()
            if now - self._last >= 0.1:
                self._last = now
                self._draw()

    def _draw(self, final: bool = False) -> None:
        elapsed = time.monotonic() - self._t0
        if self.total:
            frac = min(1.0, self.done / self.total) if not final else 1.0
            bar = "#" * int(30 * frac)
            msg = f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}% {elapsed:6.1f}s"
        else:
            msg = f"\r{self.label} {self.done:,.0f} {elapsed:6.1f}s"
        self.stream.write(msg)
        self.stream.flush()
