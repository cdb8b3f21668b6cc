"""What the commands do with the health screen before a fit: the ``--outliers keep|remove``
policy, the warning when the verdict is not ok, and the per-channel record that goes into the
model's ``fit.outliers`` (``docs/health.md``, Outliers).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..model import Recording
from .result import RecordingHealth
from .screen import screen_recording

__all__ = ["OUTLIER_POLICIES", "OutlierPolicy", "check_outlier_policy", "declared_units_of", "remove_outliers",
           "report_for_fit", "screen_for_fit"]

OutlierPolicy = Literal["keep", "remove"]
OUTLIER_POLICIES: tuple[str, ...] = ("keep", "remove")


def remove_outliers(recording: Recording, health: RecordingHealth) -> tuple[Recording, dict[str, int]]:
    """Replace every flagged sample by linear interpolation between its unflagged neighbours.

    Returns the new recording and the number of samples replaced per channel.
    """
    chans: dict[str, NDArray[np.float64]] = {}
    counts: dict[str, int] = {}
    for name, a in recording.channels.items():
        h = health.channels.get(name)
        idx = h.outlier_index if h is not None else np.empty(0, dtype=np.int64)
        counts[name] = int(idx.size)
        if not idx.size:
            chans[name] = a
            continue
        good = np.ones(a.size, dtype=bool)
        good[idx] = False
        x = np.array(a, dtype=np.float64)
        keep = np.flatnonzero(good)
        x[idx] = np.interp(idx.astype(np.float64), keep.astype(np.float64), a[keep])
        chans[name] = x
    rec = Recording(recording.time_s, chans, recording.sample_rate_hz, recording.meta, recording.gaps)
    return rec, counts


def check_outlier_policy(policy: str, *, option: str = "--outliers") -> OutlierPolicy:
    """``keep`` or ``remove``; anything else is a UsageError naming the option."""
    from ..errors import UsageError

    if policy not in OUTLIER_POLICIES:
        raise UsageError(f"{option} {policy!r}: expected one of {', '.join(OUTLIER_POLICIES)}")
    return policy  # type: ignore[return-value]


def declared_units_of(recording: Recording) -> dict[str, Any]:
    """The input units of a recording's channels (``meta.input_units``) as resolved UnitSpecs,
    for the gyro unit hint; channels whose unit name does not resolve are left out."""
    from ..errors import InertiaError
    from ..io.columns import resolve_unit

    out: dict[str, Any] = {}
    for name in recording.channel_names:
        unit = recording.meta.input_units.get(name)
        if unit is None:
            continue
        try:
            out[name] = resolve_unit(name, str(unit), where="input_units")
        except InertiaError:
            continue
    return out


def screen_for_fit(recording: Recording, policy: str = "keep", *, source: str | None = None
                   ) -> tuple[Recording, RecordingHealth, dict[str, dict[str, Any]]]:
    """Screen a recording before a fit and apply the outlier policy.

    Warns (:class:`~inertia_cli.errors.InertiaWarning`) when the verdict is not ok, and says
    what happened to the outliers. Returns the recording to fit (outliers replaced by linear
    interpolation with ``policy="remove"``), the health result, and per channel the record
    ``{"policy", "found", "removed"}`` that goes into the model's ``fit["outliers"]``.
    """
    import warnings

    from ..errors import InertiaWarning

    pol = check_outlier_policy(policy)
    health = screen_recording(recording, declared_units=declared_units_of(recording))
    found = {n: c.outliers for n, c in health.channels.items()}
    rec, removed = recording, {n: 0 for n in found}
    if pol == "remove" and sum(found.values()):
        rec, removed = remove_outliers(recording, health)
    return rec, health, report_for_fit(health, pol, removed, source or recording.meta.source or "recording")


def report_for_fit(health: RecordingHealth, policy: str, removed: Mapping[str, int] | None = None,
                   where: str = "recording") -> dict[str, dict[str, Any]]:
    """Warn when the verdict is not ok (saying what happened to the outliers) and return per
    channel ``{"policy", "found", "removed"}`` for the model's ``fit["outliers"]``; shared by
    :func:`screen_for_fit` and the streamed fit (``noise/fit_stream.py``, ``removed`` all 0)."""
    import warnings

    from ..errors import InertiaWarning

    pol = check_outlier_policy(policy)
    found = {n: c.outliers for n, c in health.channels.items()}
    removed = {n: 0 for n in found} if removed is None else dict(removed)
    if health.verdict != "ok":
        n_out = sum(found.values())
        what = ""
        if n_out:
            what = (f" ({n_out} outlier(s) replaced by linear interpolation before the fit)" if pol == "remove" else
                    f" ({n_out} outlier(s) kept in the fit; --outliers remove replaces them by interpolation)")
        warnings.warn(f"{where}: {health.summary()}{what}", InertiaWarning, stacklevel=3)
    return {n: {"policy": pol, "found": found[n], "removed": removed[n]} for n in found}
