"""inertia: inertial-sensor noise analysis and platform-INS alignment prediction.

The library API is :mod:`inertia_cli.api` (one function per CLI verb, returning
dataclasses); the most used names are re-exported here.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (  # noqa: E402
    ExitCode,
    FitError,
    InertiaError,
    InertiaWarning,
    InputDataError,
    InsufficientDataError,
    OutputError,
    UnitError,
    UsageError,
)
from .model import ALL_CHANNELS, Gap, Recording, RecordingMeta  # noqa: E402

__all__ = [
    "__version__",
    "ExitCode",
    "FitError",
    "InertiaError",
    "InertiaWarning",
    "InputDataError",
    "InsufficientDataError",
    "OutputError",
    "UnitError",
    "UsageError",
    "ALL_CHANNELS",
    "Gap",
    "Recording",
    "RecordingMeta",
]
