"""Reading small text input files (scenarios, noise models, specs) with messages a user can act on.

Every problem becomes an :class:`~inertia_cli.errors.InputDataError` (exit 3) whose message names
the file, what it is ("scenario", "noise model", ...) and the problem: missing, a directory, not
readable, not UTF-8, or a TOML/JSON syntax error with its line and column. Nothing here raises
``OSError`` or ``UnicodeDecodeError`` (which the CLI would report as an internal error, exit 70).
"""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path
from typing import Any

from ..errors import InputDataError

__all__ = ["read_text", "load_toml", "load_json", "utf8_safe"]


def utf8_safe(text: str) -> str:
    """``text`` with every undecodable file-name byte shown as ``\\xNN``, so it can be written as UTF-8.

    Python decodes a file name that is not UTF-8 with lone surrogates (PEP 383: byte 0xff becomes
    U+DCFF); such a string cannot be written to a UTF-8 file, JSON, XML or an HDF5 attribute.
    Here the byte comes back as the four characters ``\\xff`` (as ``ls -b`` shows it); any other
    text is returned unchanged.

    Examples
    --------
    >>> utf8_safe(os.fsdecode(b"lot/bad\\xffname.h5"))
    'lot/bad\\\\xffname.h5'
    """
    if text.isascii():
        return text
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        try:
            return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
        except UnicodeEncodeError:  # a surrogate that is no escaped byte (from JSON "\\ud800")
            return text.encode("utf-8", "backslashreplace").decode("utf-8")
    return text


def read_text(path: str | os.PathLike[str], what: str) -> str:
    """Return the content of the UTF-8 text file ``path``.

    Parameters
    ----------
    path : path of the file
    what : str
        What the file is, for the message ("scenario", "noise model", "spec").

    Raises
    ------
    InputDataError
        "cannot read the <what> file <path>: <problem>" when the file is missing, is a
        directory, cannot be read, or is not UTF-8 text.
    """
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise InputDataError(f"cannot read the {what} file {p}: no such file") from exc
    except IsADirectoryError as exc:
        raise InputDataError(f"cannot read the {what} file {p}: it is a directory, expected a file") from exc
    except PermissionError as exc:
        raise InputDataError(f"cannot read the {what} file {p}: permission denied") from exc
    except UnicodeDecodeError as exc:
        bad = exc.object[exc.start:exc.start + 1].hex()
        raise InputDataError(
            f"cannot read the {what} file {p}: not UTF-8 text (byte 0x{bad} at offset {exc.start}); "
            "is it a binary file?"
        ) from exc
    except OSError as exc:
        if p.is_dir():  # some platforms report a directory as EACCES/EISDIR variants
            raise InputDataError(f"cannot read the {what} file {p}: it is a directory, expected a file") from exc
        raise InputDataError(f"cannot read the {what} file {p}: {exc.strerror or exc}") from exc


def load_toml(path: str | os.PathLike[str], what: str) -> dict[str, Any]:
    """Read and parse the TOML file ``path`` (see :func:`read_text` for ``what``).

    Raises
    ------
    InputDataError
        As :func:`read_text`, or "<what> file <path>: not valid TOML (<reason> (at line L, column C))".
    """
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputDataError(f"{what} file {Path(path)}: not valid TOML ({exc})") from exc


def load_json(path: str | os.PathLike[str], what: str) -> Any:
    """Read and parse the JSON file ``path`` (see :func:`read_text` for ``what``).

    Raises
    ------
    InputDataError
        As :func:`read_text`, or "<what> file <path>: not valid JSON (<reason> at line L, column C)".
    """
    text = read_text(path, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputDataError(
            f"{what} file {Path(path)}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})"
        ) from exc
    except RecursionError as exc:  # pathologically nested input
        raise InputDataError(f"{what} file {Path(path)}: not valid JSON (nested too deeply)") from exc
