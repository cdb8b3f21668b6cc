"""Shared fixtures: ``rng`` (seeded Generator), ``fixtures_dir``, ``shared_dir`` and ``cli``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator; tests that need several independent streams spawn from it."""
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    """The repository's ``fixtures/`` folder."""
    return ROOT / "fixtures"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """``../shared`` beside the repository, else ``/work/shared``; tests using it skip when
    neither exists."""
    for p in (ROOT.parent / "shared", Path("/work/shared")):
        if p.is_dir():
            return p
    pytest.skip("../shared is not available")


@dataclass
class CliResult:
    exit_code: int
    stdout: str
    stderr: str


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., CliResult]:
    """Run ``inertia ARGS...`` in-process through :func:`inertia_cli.cli.main`."""
    from inertia_cli.cli import main

    def run(*args: str) -> CliResult:
        capsys.readouterr()
        code = main([str(a) for a in args])
        out = capsys.readouterr()
        return CliResult(code, out.out, out.err)

    return run
