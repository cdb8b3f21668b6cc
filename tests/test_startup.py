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


def test_the_program_ends_with_its_exit_code_and_whole_output(tmp_path: Path) -> None:
    """``python -m inertia_cli`` ends through ``os._exit`` after flushing (cli._end_process): the
    exit code is the command's, stdout (to a pipe and to a file, well beyond a pipe's 64 KiB)
    is whole, and the error message reaches stderr."""
    import json

    import numpy as np

    from inertia_cli.io.writer import write_hdf5
    from inertia_cli.model import Recording

    rec = tmp_path / "r.h5"
    rng = np.random.default_rng(5)
    write_hdf5(Recording.from_uniform({c: 1e-5 * rng.normal(size=50_000) for c in ("gyro_x", "gyro_y", "gyro_z")},
                                      100.0), rec)
    args = [sys.executable, "-m", "inertia_cli", "allan", str(rec), "--taus", "log:80", "--json", "--quiet"]
    piped = subprocess.run(args, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert piped.returncode == 0, piped.stderr
    assert len(piped.stdout) > 1 << 16
    res = json.loads(piped.stdout)
    assert set(res["channels"]) == {"gyro_x", "gyro_y", "gyro_z"}
    out = tmp_path / "out.json"
    with open(out, "w") as fh:
        assert subprocess.run(args, cwd=REPO, stdout=fh, timeout=120).returncode == 0
    assert out.read_text() == piped.stdout
    bad = subprocess.run([sys.executable, "-m", "inertia_cli", "allan", str(tmp_path / "none.h5"), "--quiet"],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 3 and "not found" in bad.stderr
