"""Package basics: exit-code table, error hierarchy, constants, units, safe output, CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from inertia_cli import __version__, constants, units
from inertia_cli.errors import (
    ExitCode,
    FitError,
    InputDataError,
    InsufficientDataError,
    OutputError,
    UnitError,
)
from inertia_cli.io.output import atomic_output, atomic_write_text
from inertia_cli.model import Recording
from inertia_cli.report.json import dumps_json


def test_exit_codes_are_the_documented_ones() -> None:
    assert [int(c) for c in ExitCode] == [0, 1, 2, 3, 4, 5, 70, 130, 143]
    doc = (Path(__file__).resolve().parents[1] / "docs" / "exit-codes.md").read_text()
    for code in ExitCode:
        assert f"| {int(code)} |" in doc, f"exit code {int(code)} missing from docs/exit-codes.md"


def test_errors_subclass_builtins_and_carry_codes() -> None:
    assert issubclass(InputDataError, ValueError) and InputDataError.exit_code == 3
    assert issubclass(UnitError, InputDataError) and UnitError.exit_code == 3
    assert issubclass(InsufficientDataError, ValueError) and InsufficientDataError.exit_code == 4
    assert issubclass(FitError, RuntimeError) and FitError.exit_code == 4
    assert issubclass(OutputError, OSError) and OutputError.exit_code == 5


def test_constants_and_units_by_hand() -> None:
    # Schuler period 84.4 min for g = 9.80665, R = 6.371e6 m
    assert 2 * math.pi / constants.SCHULER_RAD_S / 60 == pytest.approx(84.4, abs=0.05)
    assert units.DPH_TO_RAD_S == pytest.approx(4.84813681109536e-06, rel=1e-12)  # pi/180/3600
    assert 15.0 * units.DPH_TO_RAD_S == pytest.approx(7.2722052e-5, rel=1e-7)
    assert units.ARCSEC_TO_RAD == pytest.approx(4.84813681109536e-06, rel=1e-12)
    assert units.MG_TO_M_S2 == pytest.approx(9.80665e-3)
    assert units.UG_TO_M_S2 * 1e6 == pytest.approx(9.80665)
    assert units.RAD_TO_DEG * units.DEG_TO_RAD == pytest.approx(1.0)


def test_recording_validates_and_is_readonly() -> None:
    rec = Recording.from_uniform({"gyro_z": np.zeros(100), "accel_z": np.full(100, 9.8)}, 10.0)
    assert rec.channel_names == ("gyro_z", "accel_z")
    assert rec.duration_s == pytest.approx(10.0)
    with pytest.raises(ValueError):
        rec.channels["gyro_z"][0] = 1.0
    with pytest.raises(InputDataError, match="strictly increasing"):
        Recording(np.array([0.0, 0.1, 0.1]), {"gyro_x": np.zeros(3)}, 10.0)
    with pytest.raises(InputDataError, match="does not match"):
        Recording(np.arange(5) * 0.1, {"gyro_x": np.zeros(5)}, 100.0)
    with pytest.raises(InputDataError, match="unknown channel"):
        Recording(np.arange(5) * 0.1, {"gyro_q": np.zeros(5)}, 10.0)
    with pytest.raises(InputDataError, match="NaN"):
        Recording(np.arange(3) * 0.1, {"gyro_x": np.array([0, np.nan, 0])}, 10.0)


def test_atomic_output_refuses_overwrite_and_cleans_up(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    atomic_write_text(target, "one")
    with pytest.raises(OutputError, match="--force"):
        atomic_write_text(target, "two")
    assert target.read_text() == "one"
    with pytest.raises(RuntimeError):
        with atomic_output(target, force=True) as tmp:
            tmp.write_text("partial")
            raise RuntimeError("boom")
    assert target.read_text() == "one"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]
    atomic_write_text(target, "three", force=True)
    assert target.read_text() == "three"


def test_json_is_stable_and_strict() -> None:
    text = dumps_json({"schema": "x/1", "a": np.float64(1.5), "b": np.array([1, 2]), "c": float("nan")})
    assert json.loads(text) == {"schema": "x/1", "a": 1.5, "b": [1, 2], "c": None}
    assert text.index("schema") < text.index('"a"')


def test_cli_version_and_help(cli) -> None:  # type: ignore[no-untyped-def]
    r = cli("--version")
    assert r.exit_code == 0 and r.stdout.strip() == f"inertia {__version__}"
    r = cli("--help")
    assert r.exit_code == 0 and "Usage" in r.stdout
    r = cli("no-such-command")
    assert r.exit_code == 2


def test_atomic_output_has_the_usual_file_mode(tmp_path: Path) -> None:
    import os
    import stat

    mask = os.umask(0o022)
    try:
        p = atomic_write_text(tmp_path / "mode.txt", "x")
    finally:
        os.umask(mask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


def test_no_test_skips_when_one_of_our_own_modules_fails_to_import() -> None:
    """An ImportError in ``inertia_cli`` must fail the tests loudly, not skip them: no
    ``pytest.importorskip("inertia_cli...")`` and no module-level ``pytest.skip`` in tests/."""
    import re

    tests_dir = Path(__file__).parent
    offenders = []
    for path in sorted(tests_dir.rglob("*.py")):
        if path.name == Path(__file__).name:  # this test names the patterns it looks for
            continue
        text = path.read_text(encoding="utf-8")
        for lineno, line in enumerate(text.splitlines(), 1):
            if re.search(r"importorskip\(\s*['\"]inertia_cli", line) or "allow_module_level=True" in line:
                offenders.append(f"{path.relative_to(tests_dir)}:{lineno}: {line.strip()}")
    assert offenders == []


def test_api_imports_are_one_block_at_the_top() -> None:
    """inertia_cli/api.py: every module-level import sits in the block at the top (heavy
    imports stay lazy inside the functions); no section-local aliased re-imports."""
    import ast

    import inertia_cli.api as api_mod

    tree = ast.parse(Path(api_mod.__file__).read_text(encoding="utf-8"))
    body = tree.body[1:] if isinstance(tree.body[0], ast.Expr) else tree.body  # docstring
    first_other = next(i for i, node in enumerate(body)
                       if not isinstance(node, (ast.Import, ast.ImportFrom, ast.If)))
    late = [node.lineno for node in body[first_other:]
            if isinstance(node, (ast.Import, ast.ImportFrom))
            or (isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test))]
    assert late == [], f"module-level imports after the top block at lines {late}"
