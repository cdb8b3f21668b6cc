"""Result and data dataclasses shared across the library.

Conventions (stated once in ``docs/conventions.md``): every array is SI; gyro channels are
angular rates in rad/s, accelerometer channels specific force in m/s^2, time in s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .errors import InputDataError

SensorKind = Literal["gyro", "accel"]

#: Canonical channel names, in canonical order.
GYRO_CHANNELS: tuple[str, ...] = ("gyro_x", "gyro_y", "gyro_z")
ACCEL_CHANNELS: tuple[str, ...] = ("accel_x", "accel_y", "accel_z")
ALL_CHANNELS: tuple[str, ...] = GYRO_CHANNELS + ACCEL_CHANNELS

#: SI unit of each sensor kind, as written in files and JSON.
SI_UNIT: Mapping[str, str] = MappingProxyType({"gyro": "rad/s", "accel": "m/s^2"})

#: Relative tolerance between the declared sample rate and 1 / median(diff(time_s)).
_RATE_RTOL = 1e-3


def channel_kind(name: str) -> SensorKind:
    """Return ``"gyro"`` or ``"accel"`` for a canonical channel name.

    Raises
    ------
    InputDataError
        If ``name`` is not one of :data:`ALL_CHANNELS`.
    """
    if name in GYRO_CHANNELS:
        return "gyro"
    if name in ACCEL_CHANNELS:
        return "accel"
    raise InputDataError(
        f"unknown channel {name!r}: expected one of {', '.join(ALL_CHANNELS)}"
    )


def _readonly(a: NDArray[Any]) -> NDArray[np.float64]:
    v = np.asarray(a, dtype=np.float64).view()
    v.flags.writeable = False
    return v


# =========================================================================================
# Recording (issue 2)
# =========================================================================================


@dataclass(frozen=True, slots=True)
class Gap:
    """A gap in the sampling: samples ``index - 1`` and ``index`` are ``duration_s`` apart."""

    index: int
    start_s: float
    duration_s: float


@dataclass(frozen=True, slots=True)
class RecordingMeta:
    """Descriptive metadata of a recording (never used in computations).

    Attributes
    ----------
    sensor_id, lot, serial
        Identification of the sensor, if known.
    source
        The file the data came from (or a description such as ``"synthesized"``).
    input_units
        The unit each channel had in the source (e.g. ``{"gyro_x": "deg/h"}``), for the report.
    attributes
        Free-form key/value pairs (strings or numbers) carried through to outputs.
    """

    sensor_id: str | None = None
    lot: str | None = None
    serial: str | None = None
    source: str | None = None
    input_units: Mapping[str, str] = field(default_factory=dict)
    attributes: Mapping[str, str | int | float] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class Recording:
    """An immutable recording of an inertial sensor (or triad) at rest.

    Parameters
    ----------
    time_s : (n,) float64 [s]
        Strictly increasing, finite sample times.
    channels : mapping of channel name -> (n,) float64
        Any non-empty subset of :data:`ALL_CHANNELS`; gyro channels in [rad/s], accelerometer
        channels in [m/s^2].
    sample_rate_hz : float [Hz]
        Nominal sample rate; must match ``1 / median(diff(time_s))`` to 0.1 %.
    meta : RecordingMeta
        Identification and provenance.
    gaps : tuple of Gap
        Sampling gaps kept on purpose (``--allow-gaps``); empty for a gap-free recording.

    Notes
    -----
    Arrays are stored as read-only views. Construction checks shapes, names, finiteness and
    the time axis, and raises :class:`~inertia_cli.errors.InputDataError` otherwise.
    """

    time_s: NDArray[np.float64]
    channels: Mapping[str, NDArray[np.float64]]
    sample_rate_hz: float
    meta: RecordingMeta = field(default_factory=RecordingMeta)
    gaps: tuple[Gap, ...] = ()

    def __post_init__(self) -> None:
        src = self.meta.source or "recording"
        t = _readonly(self.time_s)
        if t.ndim != 1 or t.size < 2:
            raise InputDataError(f"{src}: time_s must be a 1-D array of at least 2 samples, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise InputDataError(f"{src}: time_s contains non-finite values")
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0)) + 1
            raise InputDataError(
                f"{src}: time_s must be strictly increasing; sample {i} has t={t[i]!r} after {t[i - 1]!r}"
            )
        fs = float(self.sample_rate_hz)
        if not (np.isfinite(fs) and fs > 0):
            raise InputDataError(f"{src}: sample_rate_hz must be positive and finite, got {self.sample_rate_hz!r}")
        fs_time = 1.0 / float(np.median(dt))
        if abs(fs_time - fs) > _RATE_RTOL * fs:
            raise InputDataError(
                f"{src}: sample_rate_hz={fs!r} does not match the time axis (1/median(dt) = {fs_time:.6g} Hz)"
            )
        if not self.channels:
            raise InputDataError(f"{src}: a recording needs at least one channel")
        chans: dict[str, NDArray[np.float64]] = {}
        for name in ALL_CHANNELS:  # canonical order
            if name not in self.channels:
                continue
            a = _readonly(self.channels[name])
            if a.shape != t.shape:
                raise InputDataError(f"{src}: channel {name} has shape {a.shape}, expected {t.shape}")
            if not np.all(np.isfinite(a)):
                raise InputDataError(f"{src}: channel {name} contains NaN or Inf values")
            chans[name] = a
        unknown = set(self.channels) - set(ALL_CHANNELS)
        if unknown:
            channel_kind(sorted(unknown)[0])  # raises with the list of valid names
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "channels", MappingProxyType(chans))
        object.__setattr__(self, "sample_rate_hz", fs)

    # --- convenience -------------------------------------------------------------------
    @classmethod
    def from_uniform(
        cls,
        channels: Mapping[str, NDArray[np.float64]],
        sample_rate_hz: float,
        *,
        t0_s: float = 0.0,
        meta: RecordingMeta | None = None,
    ) -> Recording:
        """Build a gap-free recording from uniformly sampled channels (time from the rate)."""
        n = len(next(iter(channels.values())))
        time_s = t0_s + np.arange(n, dtype=np.float64) / float(sample_rate_hz)
        return cls(time_s, channels, float(sample_rate_hz), meta or RecordingMeta())

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.time_s.size)

    @property
    def duration_s(self) -> float:
        """Duration [s]: number of samples times the sample interval."""
        return self.n_samples / self.sample_rate_hz

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Present channel names, in canonical order."""
        return tuple(self.channels)

    def names_of(self, kind: SensorKind) -> tuple[str, ...]:
        """Present channels of one sensor kind."""
        return tuple(n for n in self.channels if channel_kind(n) == kind)

    def unit_of(self, name: str) -> str:
        """SI unit string of a channel (``"rad/s"`` or ``"m/s^2"``)."""
        return SI_UNIT[channel_kind(name)]


# =========================================================================================
# Allan deviation results (issue 3) live in inertia_cli.noise.allan; noise model (issue 4)
# in inertia_cli.noise.model; alignment results (issue 5) in inertia_cli.ins. They are
# re-exported from inertia_cli.__init__.
# =========================================================================================
