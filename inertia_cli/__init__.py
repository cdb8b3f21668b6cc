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
from typing import TYPE_CHECKING, Any  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs; at run time see __getattr__
    from .model import ALL_CHANNELS, Gap, Recording, RecordingMeta

#: Re-exports loaded on first access (PEP 562), so that ``import inertia_cli`` (and the CLI's
#: ``--help`` / ``--version``) does not import numpy: name -> defining submodule.
_LAZY = {"ALL_CHANNELS": "model", "Gap": "model", "Recording": "model", "RecordingMeta": "model"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from importlib import import_module

        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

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
