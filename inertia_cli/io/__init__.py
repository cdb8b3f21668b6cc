"""Recordings I/O: the only place where recording files are read or written.

``read_recording`` reads CSV (also gzip-compressed) and HDF5 recordings into a validated
:class:`~inertia_cli.model.Recording` in SI units; ``open_recording_writer`` and ``write_hdf5``
write them (canonical HDF5 layout or CSV), atomically. Formats and rules:
``docs/data-format.md``.
"""

from __future__ import annotations

from .reader import RecordingStream, read_recording
from .writer import RecordingWriter, open_recording_writer, write_hdf5

__all__ = ["read_recording", "RecordingStream", "open_recording_writer", "RecordingWriter", "write_hdf5"]
