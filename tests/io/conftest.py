"""Fixtures for the io tests (helpers live in io_helpers.py)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from io_helpers import BENCH_HEADER, csv_text, static_table


@pytest.fixture
def write_csv(tmp_path: Path) -> Callable[..., Path]:
    """``write_csv(text, name="rec.csv") -> path`` in a fresh temporary folder."""

    def write(text: str, name: str = "rec.csv") -> Path:
        p = tmp_path / name
        p.write_text(text, encoding="utf-8")
        return p

    return write


@pytest.fixture
def bench_csv(write_csv: Callable[..., Path]) -> Path:
    """A valid 300-sample bench CSV (deg/h, g, bracket headers)."""
    return write_csv(csv_text(static_table(), BENCH_HEADER))
