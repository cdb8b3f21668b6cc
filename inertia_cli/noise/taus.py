"""Averaging-time grids for the deviation estimators.

A grid is a sorted array of distinct averaging factors ``m`` (tau = m / sample_rate_hz).
It never goes beyond what the data supports for the chosen estimator: every returned ``m``
leaves at least one term in the estimator's sum, i.e. at least two clusters of ``m``
samples for the Allan family and three for the Hadamard family (:func:`max_m`).

Grid specifications (:func:`tau_grid`):

``"octave"`` (default)
    m = 1, 2, 4, 8, ... (Stable32 "octave"); close to independent AVAR points.
``"decade"``
    m = 1, 2, 4, 10, 20, 40, 100, ... (Stable32 "decade").
``"log:N"``
    N points per decade, m = unique(round(10**(j/N))), j = 0, 1, ...
``"all"``
    every m from 1 to the maximum: O(N^2) work, only on explicit request (warns).
sequence of floats
    explicit averaging times in seconds, rounded to the nearest multiple of the sample
    interval; times outside the supported range are dropped with a warning.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import InertiaWarning, InsufficientDataError, UsageError

__all__ = ["ESTIMATORS", "max_m", "tau_grid", "parse_tau_spec"]

#: Estimators understood by the engine: overlapping Allan, overlapping Hadamard, modified
#: Allan, non-overlapping Allan and non-overlapping Hadamard deviation.
ESTIMATORS: tuple[str, ...] = ("oadev", "ohdev", "mdev", "adev", "hdev")

#: ``"all"`` on more rate samples than this warns about its O(N^2) cost.
_ALL_WARN_SAMPLES = 2_000


def _check_estimator(estimator: str) -> str:
    if estimator not in ESTIMATORS:
        raise UsageError(f"estimator={estimator!r}: expected one of {', '.join(ESTIMATORS)}")
    return estimator


def max_m(n_samples: int, estimator: str = "oadev") -> int:
    """Largest averaging factor the estimator supports on ``n_samples`` rate samples.

    With N = n_samples + 1 phase points the number of terms is N - 2m (oadev),
    floor((N - 1)/m) - 1 (adev), N - 3m + 1 (mdev), N - 3m (ohdev), floor((N - 1)/m) - 2
    (hdev); the maximum m keeps at least one term.

    Parameters
    ----------
    n_samples : int
        Number of rate samples.
    estimator : str
        One of :data:`ESTIMATORS`.

    Returns
    -------
    int
        The maximum m (0 when the record is too short for even m = 1).
    """
    _check_estimator(estimator)
    n = int(n_samples)
    if estimator in ("oadev", "adev"):
        return max(n // 2, 0)
    if estimator == "mdev":
        return max((n + 1) // 3, 0)
    return max(n // 3, 0)  # ohdev, hdev


def parse_tau_spec(spec: str) -> str | list[float]:
    """Parse a CLI ``--taus`` value: a grid name, ``log:N`` or a comma list of seconds."""
    s = spec.strip()
    if s in ("octave", "decade", "all") or s.startswith("log:"):
        return s
    try:
        return [float(v) for v in s.split(",") if v.strip()]
    except ValueError:
        raise UsageError(
            f"--taus {spec!r}: expected octave, decade, all, log:N or a comma-separated list of taus in s"
        ) from None


def tau_grid(
    spec: str | Sequence[float] | NDArray[np.float64],
    n_samples: int,
    sample_rate_hz: float,
    estimator: str = "oadev",
) -> NDArray[np.int64]:
    """Averaging factors ``m`` for a tau-grid specification.

    Parameters
    ----------
    spec : str or sequence of float [s]
        ``"octave"``, ``"decade"``, ``"log:N"``, ``"all"`` or explicit taus in seconds.
    n_samples : int
        Number of rate samples in the record.
    sample_rate_hz : float [Hz]
        Sample rate (tau0 = 1 / sample_rate_hz).
    estimator : str
        One of :data:`ESTIMATORS`; sets the largest supported m (:func:`max_m`).

    Returns
    -------
    (k,) int64
        Sorted distinct averaging factors, 1 <= m <= max_m.

    Raises
    ------
    InsufficientDataError
        If the record supports no averaging factor, or none of the explicit taus.
    UsageError
        For an unknown grid name or a malformed ``log:N``.

    Examples
    --------
    >>> tau_grid("octave", 1000, 1.0).tolist()
    [1, 2, 4, 8, 16, 32, 64, 128, 256]
    """
    _check_estimator(estimator)
    fs = float(sample_rate_hz)
    if not (math.isfinite(fs) and fs > 0):
        raise UsageError(f"sample_rate_hz={sample_rate_hz!r}: expected a positive finite rate")
    mmax = max_m(n_samples, estimator)
    if mmax < 1:
        raise InsufficientDataError(
            f"{n_samples} samples are too few for {estimator}: need at least "
            f"{3 if estimator in ('ohdev', 'hdev') else 2}"
        )
    if isinstance(spec, str):
        name = spec.strip()
        if name == "octave":
            m = 2 ** np.arange(int(math.floor(math.log2(mmax))) + 1, dtype=np.int64)
        elif name == "decade":
            decades = int(math.floor(math.log10(mmax))) + 1
            m = (np.array([1, 2, 4], dtype=np.int64)[None, :] * 10 ** np.arange(decades, dtype=np.int64)[:, None]).ravel()
        elif name.startswith("log:"):
            try:
                per_decade = int(name[4:])
            except ValueError:
                raise UsageError(f"taus={spec!r}: log:N needs an integer N >= 1 points per decade") from None
            if per_decade < 1:
                raise UsageError(f"taus={spec!r}: log:N needs N >= 1 points per decade")
            j = np.arange(int(math.floor(per_decade * math.log10(mmax))) + 2)
            m = np.unique(np.round(10.0 ** (j / per_decade)).astype(np.int64))
        elif name == "all":
            if n_samples > _ALL_WARN_SAMPLES:
                warnings.warn(
                    f"taus='all' computes {mmax} averaging times on {n_samples} samples: "
                    "O(N^2) work; use octave, decade or log:N unless you really need every tau",
                    InertiaWarning,
                    stacklevel=2,
                )
            m = np.arange(1, mmax + 1, dtype=np.int64)
        else:
            raise UsageError(
                f"taus={spec!r}: expected 'octave', 'decade', 'log:N', 'all' or a list of taus in s"
            )
        m = m[(m >= 1) & (m <= mmax)]
        return np.unique(m)

    taus = np.asarray(spec, dtype=np.float64).ravel()
    if taus.size == 0:
        raise UsageError("taus: the explicit list of averaging times is empty")
    if not np.all(np.isfinite(taus)) or np.any(taus <= 0):
        raise UsageError(f"taus: averaging times must be positive and finite, got {taus.tolist()}")
    raw = taus * fs
    m = np.round(raw).astype(np.int64)
    off = np.abs(m - raw) > 1e-6 * np.maximum(raw, 1.0)
    if np.any(off):
        warnings.warn(
            f"{int(off.sum())} tau(s) are not multiples of the sample interval {1 / fs:.6g} s; "
            "rounded to the nearest multiple",
            InertiaWarning,
            stacklevel=2,
        )
    bad = (m < 1) | (m > mmax)
    if np.any(bad):
        warnings.warn(
            f"dropped {int(bad.sum())} tau(s) outside the supported range "
            f"[{1 / fs:.6g}, {mmax / fs:.6g}] s for {estimator} on {n_samples} samples",
            InertiaWarning,
            stacklevel=2,
        )
    m = np.unique(m[~bad])
    if m.size == 0:
        raise InsufficientDataError(
            f"none of the requested taus is supported by {n_samples} samples at {fs:g} Hz "
            f"({estimator} needs tau <= {mmax / fs:.6g} s)"
        )
    return m
