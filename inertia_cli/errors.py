"""Exception hierarchy and documented exit codes (see ``docs/exit-codes.md``).

Every error the tool raises on purpose is an :class:`InertiaError` carrying the
process exit code the CLI returns for it. The subclasses also inherit from the
matching built-in exception, so library users can catch ``ValueError`` or
``OSError`` as they are used to (the python-control habit).
"""

from __future__ import annotations

from enum import IntEnum

__all__ = [
    "ExitCode",
    "InertiaError",
    "UsageError",
    "InputDataError",
    "UnitError",
    "InsufficientDataError",
    "FitError",
    "OutputError",
    "ResourceError",
    "InertiaWarning",
    "Terminated",
]


class ExitCode(IntEnum):
    """Process exit codes of the ``inertia`` command."""

    #: The command did its job (and every check passed).
    OK = 0
    #: The tool worked and a check failed (``qualify`` found a sensor out of spec).
    CHECK_FAILED = 1
    #: Bad command line or bad option value (click's own code).
    USAGE = 2
    #: Bad input data: unreadable file, bad cells, implausible units, gaps...
    INPUT_DATA = 3
    #: The data is valid but too short or too poor for the requested computation.
    NOT_COMPUTABLE = 4
    #: An output could not be written (exists without ``--force``, no space...).
    OUTPUT = 5
    #: A bug: anything not raised on purpose (EX_SOFTWARE).
    INTERNAL = 70
    #: Interrupted by the user (SIGINT).
    INTERRUPTED = 130
    #: Terminated by SIGTERM (``timeout``, a cancelled CI job): 128 + 15, as a shell reports it.
    TERMINATED = 143


class InertiaError(Exception):
    """Base class of all errors raised on purpose by ``inertia_cli``."""

    exit_code: ExitCode = ExitCode.INTERNAL


class UsageError(InertiaError, ValueError):
    """An option or parameter value is invalid (exit code 2)."""

    exit_code = ExitCode.USAGE


class InputDataError(InertiaError, ValueError):
    """Input data is malformed or implausible (exit code 3)."""

    exit_code = ExitCode.INPUT_DATA


class UnitError(InputDataError):
    """Declared units are unknown or inconsistent with the data (exit code 3)."""


class InsufficientDataError(InertiaError, ValueError):
    """Data is valid but not enough for the computation asked for (exit code 4)."""

    exit_code = ExitCode.NOT_COMPUTABLE


class FitError(InertiaError, RuntimeError):
    """A model fit could not be computed (exit code 4)."""

    exit_code = ExitCode.NOT_COMPUTABLE


class ResourceError(InertiaError, MemoryError):
    """The computation asked for would not fit in this machine's memory (exit code 4); the
    message states the estimate (:func:`inertia_cli.resources.check_memory`)."""

    exit_code = ExitCode.NOT_COMPUTABLE


class OutputError(InertiaError, OSError):
    """An output could not be written (exit code 5)."""

    exit_code = ExitCode.OUTPUT


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: raised like Ctrl-C's ``KeyboardInterrupt`` so that every ``finally`` and
    context manager runs (temporary outputs are removed), then the command exits 143."""


class InertiaWarning(UserWarning):
    """Warning category for data-quality and convention notes."""
