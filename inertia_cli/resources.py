"""Resource bounds: refuse, before any work, a computation that cannot fit in this machine's memory.

Every command whose memory grows with a setting (Monte Carlo runs, simulation rate and time,
bootstrap replicates, averaging times) estimates what it will hold and calls
:func:`check_memory` once, up front. Past the budget (:data:`MEMORY_FRACTION` of the memory
available now, the smaller of the system's and the cgroup's) the command stops with a
:class:`~inertia_cli.errors.ResourceError` (exit 4) that states the estimate, what is
available and the largest setting that would fit, instead of swelling until the machine
suffers (issue 14, defect 11).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from .errors import ResourceError

__all__ = ["MEMORY_FRACTION", "available_memory_bytes", "check_memory", "format_bytes"]

#: Share of the available memory one command may plan to use.
MEMORY_FRACTION: float = 0.8


def _read_int(path: str) -> int | None:
    try:
        text = Path(path).read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def available_memory_bytes() -> int | None:
    """Memory that can be allocated now [bytes]: ``MemAvailable`` of ``/proc/meminfo``, lowered to
    the room left under a cgroup limit (v2 ``memory.max``, v1 ``memory.limit_in_bytes``); from
    ``sysconf`` elsewhere; ``None`` when it cannot be known (the checks are then skipped)."""
    avail: int | None = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
                break
    except (OSError, ValueError, IndexError):
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, ValueError, OSError):
            avail = None
    for limit_path, usage_path in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                                   ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                    "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        limit, usage = _read_int(limit_path), _read_int(usage_path)
        if limit is not None and usage is not None and limit < 1 << 60:  # "max" / huge: no limit
            room = max(limit - usage, 0)
            avail = room if avail is None else min(avail, room)
            break
    return avail


def format_bytes(n: float) -> str:
    """``2.2e11`` -> ``"222 GB"`` (decimal units, three significant digits)."""
    if not math.isfinite(n):
        return "an unbounded amount"
    for unit, size in (("EB", 1e18), ("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if abs(n) >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def check_memory(what: str, *, per_item_bytes: float, items: int, item: str, fixed_bytes: float = 0.0,
                 fewer: str | None = None, remedy: str = "") -> None:
    """Refuse ``what`` if it needs more memory than this machine can give it.

    Parameters
    ----------
    what : str
        The computation, for the message ("alignment simulation of 10,000,000 runs of 9,001 steps").
    per_item_bytes : float [bytes]
        Memory held per item (run, replicate, tau) until the end.
    items : int
        Number of items asked for.
    item : str
        Name of an item, singular ("run").
    fixed_bytes : float [bytes]
        Memory needed whatever the number of items (working arrays of one batch, time axis).
    fewer : str, optional
        What to lower when fewer items would fit (default "lower the number of <item>s").
    remedy : str
        What to lower when even one item does not fit ("lower the sample rate or the simulated time").

    Raises
    ------
    ResourceError
        Exit 4, stating the estimate, the memory available and how many items would fit.
    """
    avail = available_memory_bytes()
    need = float(fixed_bytes) + float(per_item_bytes) * int(items)
    if avail is None or need <= MEMORY_FRACTION * avail:
        return
    budget = MEMORY_FRACTION * avail
    fit = int((budget - fixed_bytes) // per_item_bytes) if per_item_bytes > 0 and budget > fixed_bytes else 0
    parts = [f"{format_bytes(per_item_bytes)} per {item} for {items:,} {item}{'' if items == 1 else 's'}"]
    if fixed_bytes >= 1e6:
        parts.append(f"{format_bytes(fixed_bytes)} of working arrays")
    msg = (f"{what}: needs an estimated {format_bytes(need)} of memory ({' plus '.join(parts)}); "
           f"{format_bytes(avail)} is available")
    if fit >= 1:
        msg += f": at most about {fit:,} {item}s fit; " + (fewer or f"lower the number of {item}s")
    else:
        msg += f": not even one {item} fits" + (f"; {remedy}" if remedy else "")
    raise ResourceError(msg)
