"""CLI start-up stays light: importing the CLI (``inertia --help`` / ``--version``) does not
import numpy; the package's numpy-backed re-exports load lazily on first use (PEP 562)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_cli_import_does_not_import_numpy() -> None:
    assert _run("import inertia_cli.cli, sys; print('numpy' in sys.modules)") == "False"


def test_version_does_not_import_numpy() -> None:
    code = "import sys\nfrom inertia_cli.cli import main\nmain(['--version'])\nprint('numpy' in sys.modules)"
    assert _run(code).splitlines()[-1] == "False"


def test_lazy_re_exports_still_work() -> None:
    import inertia_cli
    from inertia_cli import model

    assert inertia_cli.Recording is model.Recording and inertia_cli.ALL_CHANNELS == model.ALL_CHANNELS
    assert set(inertia_cli.__all__) <= set(dir(inertia_cli))
    out = _run("import inertia_cli, sys; r = inertia_cli.RecordingMeta; print('numpy' in sys.modules)")
    assert out == "True"  # the first access imports the model (and numpy)
    try:
        inertia_cli.NoSuchName  # noqa: B018
    except AttributeError as exc:
        assert "NoSuchName" in str(exc)
    else:
        raise AssertionError("unknown attribute must raise AttributeError")
