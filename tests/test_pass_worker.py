"""The Allan pass worker (``inertia_cli/pass_worker.py``, issue 13): ``inertia allan FILE.h5``
sums in a forked process while the command reads; the result must be the in-process one bit
for bit, the errors and warnings the same, and a dead or failing worker must fall back to the
in-process pass.

The worker is forked only by a process that has not imported numba (this pytest process has),
so each check runs a fresh interpreter: first every case through a worker (the script asserts
that numba never entered its own process: the sums were done elsewhere), then every case
in-process, and compares the JSON text of the results (exact equality: the same code on the
same inputs, no tolerance)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from inertia_cli.io.writer import write_hdf5
from inertia_cli.model import Recording

REPO = Path(__file__).resolve().parents[1]
N = 300_001  # three stream chunks of 2^17 rows, the last one short
FS = 100.0

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the worker is forked on Linux only")


def _record(n: int = N, seed: int = 13) -> Recording:
    rng = np.random.default_rng(seed)
    ch = {
        "gyro_x": 2e-6 * rng.normal(size=n) + 5e-9 * np.cumsum(rng.normal(size=n)) + 7e-5,
        "gyro_y": 3e-6 * rng.normal(size=n) + 1e-5,
        "accel_z": 3e-4 * rng.normal(size=n) + 2e-7 * np.cumsum(rng.normal(size=n)) + 9.80665,
    }
    return Recording.from_uniform(ch, FS)


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    d = tmp_path_factory.mktemp("worker")
    out = {}
    for name in ("rec", "nan_first", "nan_late", "backwards", "gap", "huge_first"):
        p = d / f"{name}.h5"
        write_hdf5(_record(), p)
        out[name] = str(p)
    with h5py.File(out["nan_first"], "r+") as f:
        f["imu/gyro_y"][10] = np.nan  # the worker's error (the first chunk's mean), chunk 0
    with h5py.File(out["nan_late"], "r+") as f:
        f["imu/gyro_y"][250_000] = np.nan  # the command's error (whole-record check), at the end
    with h5py.File(out["backwards"], "r+") as f:
        f["imu/time_s"][200_000] = f["imu/time_s"][199_990]  # the command's error, chunk 1
    with h5py.File(out["huge_first"], "r+") as f:
        # finite values whose sum overflows: the worker fails at chunk 0 (the first chunk's mean
        # is not finite) while the command, reading on, would warn about them at the end
        f["imu/gyro_y"][:1000] = 1e306
    with h5py.File(out["gap"], "r+") as f:
        t = f["imu/time_s"][:]
        t[150_000:] += 0.5  # a gap of 50 samples: a warning with --allow-gaps
        f["imu/time_s"][:] = t
    return out


_SCRIPT = r"""
import json, os, sys, warnings
import numpy as np
from inertia_cli import api, pass_worker
from inertia_cli.errors import InertiaError
from inertia_cli.io.stream import ChunkStream
from inertia_cli.noise.allan import compute_allan_streamed
from inertia_cli.report.json import dumps_json

cases = json.loads(sys.argv[1])
mode = sys.argv[2]  # "worker" or "inproc"
PARENT = os.getpid()
if os.environ.get("TEST_SHARED_BYTES"):  # a small shared buffer: the record does not fit it
    pass_worker.SHARED_BYTES = int(os.environ["TEST_SHARED_BYTES"])

if os.environ.get("TEST_WORKER_BUG"):  # a bug that only the worker meets: the command must fall back
    from inertia_cli.noise import allan as _allan
    _update = _allan.AllanAccumulator.update
    def _buggy(self, chunk):
        if os.getpid() != PARENT:
            raise RuntimeError("a bug in the worker")
        return _update(self, chunk)
    _allan.AllanAccumulator.update = _buggy


def run(case):
    kind = case.pop("kind", "api")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if kind == "api":
                kill = case.pop("kill", False)
                if mode == "worker":
                    pass_worker.prefork()
                    assert pass_worker._PREFORKED is not None, "no worker was forked"
                    if kill:
                        os.kill(pass_worker._PREFORKED.pid, 9)
                        os.waitpid(pass_worker._PREFORKED.pid, 0)
                path = case.pop("path")
                res = api.allan(path, **case)
            else:  # a stream of small chunks and a small budget: far passes
                path, chunk_rows, budget = case.pop("path"), case.pop("chunk_rows"), case.pop("memory_bytes")
                if mode == "worker":
                    w = pass_worker.PassWorker.fork()  # before the stream starts its decoding threads
                    assert w is not None
                    try:
                        with ChunkStream(path, chunk_rows=chunk_rows, quiet=True) as st:
                            res = w.allan(st, dict(case, memory_bytes=budget), {"quiet": True})
                    finally:
                        w.close()
                else:
                    with ChunkStream(path, chunk_rows=chunk_rows, quiet=True) as st:
                        res = compute_allan_streamed(st, memory_bytes=budget, **case)
            out = {"json": dumps_json(res)}
        except InertiaError as exc:
            out = {"error": type(exc).__name__, "message": str(exc)}
    out["warnings"] = [f"{w.category.__name__}: {w.message}" for w in caught]
    return out


def one(case):
    try:
        return run(case)
    finally:  # the next fork must find one thread (pass_worker.available)
        from inertia_cli.io import hdf5_chunks
        if hdf5_chunks._POOL is not None:
            hdf5_chunks._POOL.shutdown()
            hdf5_chunks._POOL = None


results = [one(dict(c)) for c in cases]
in_process = bool(os.environ.get("TEST_WORKER_BUG") or os.environ.get("TEST_SHARED_BYTES")
                  or any(c.get("kill") for c in cases))
if mode == "worker" and not in_process:
    assert "numba" not in sys.modules, "the pass ran in the command, not in the worker"
if mode == "worker" and in_process and any("json" in r for r in results):
    assert "numba" in sys.modules, "the pass did not run in the command"
print(json.dumps(results))
"""


def _run(cases: list[dict], mode: str, **env: str) -> list[dict]:
    out = subprocess.run([sys.executable, "-c", _SCRIPT, json.dumps(cases), mode], cwd=REPO, capture_output=True,
                         text=True, timeout=600, env={**os.environ, **env})
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _same(cases: list[dict], **env: str) -> list[dict]:
    got = _run(cases, "worker", **env)
    ref = _run(cases, "inproc")
    for c, a, b in zip(cases, got, ref):
        assert a == b, c
    return got


def test_every_estimator_and_tau_grid_is_bit_identical(files: dict[str, str]) -> None:
    p = files["rec"]
    cases = [dict(path=p, estimator=e) for e in ("oadev", "ohdev", "mdev", "adev", "hdev")]
    cases += [dict(path=p, taus=[0.01, 0.37, 2.0, 55.5, 700.0], channels=["gyro_y"]),
              dict(path=p, taus="log:7", estimator="oadev", ci_level=0.95, channels=["accel_z", "gyro_x"])]
    got = _same(cases)
    assert all("json" in r for r in got)
    assert json.loads(got[0]["json"])["estimator"] == "oadev"


def test_far_passes_are_bit_identical(files: dict[str, str]) -> None:
    # chunks of 4099 rows (boundaries at odd offsets), a 64 KiB budget: a history of 4 chunks,
    # most taus finished by the far passes that read the file again (in the worker: its own stream)
    p = files["rec"]
    cases = [dict(kind="stream", path=p, chunk_rows=4099, memory_bytes=1 << 16, estimator=e, taus="log:5")
             for e in ("oadev", "mdev", "hdev")]
    got = _same(cases)
    assert all("json" in r for r in got)


def test_a_record_longer_than_the_shared_buffer_runs_in_process(files: dict[str, str]) -> None:
    got = _run([dict(path=files["rec"], estimator="ohdev")], "worker", TEST_SHARED_BYTES=str(1 << 20))
    ref = _run([dict(path=files["rec"], estimator="ohdev")], "inproc")
    assert got == ref


def test_errors_are_the_in_process_ones(files: dict[str, str]) -> None:
    cases = [dict(path=files["nan_first"]),  # the worker fails at chunk 0 while the command reads on
             dict(path=files["nan_late"]),  # the command's whole-record check
             dict(path=files["backwards"]),  # the command's check at chunk 1
             dict(path=files["rec"], channels=["accel_y"]),  # a parameter error, before any reading
             dict(path=files["rec"], estimator="tdev"),
             dict(path=files["huge_first"])]  # no warning of the command's later checks either
    got = _same(cases)
    assert [r.get("error") for r in got] == ["InputDataError", "InputDataError", "InputDataError", "UsageError",
                                            "UsageError", "InputDataError"]
    assert "NaN" in got[0]["message"] and "time_s" in got[2]["message"]


def test_warnings_are_raised_again_by_the_command(files: dict[str, str]) -> None:
    got = _same([dict(path=files["gap"], allow_gaps=True)])
    assert any("gap" in w for w in got[0]["warnings"])


def test_a_dead_worker_falls_back_to_the_in_process_pass(files: dict[str, str]) -> None:
    # one case per process: the fallback imports numba, after which no worker is forked
    _same([dict(path=files["rec"], kill=True)])
    _same([dict(path=files["nan_first"], kill=True)])


def test_a_bug_in_the_worker_falls_back_to_the_in_process_pass(files: dict[str, str]) -> None:
    _same([dict(path=files["rec"], estimator="mdev")], TEST_WORKER_BUG="1")


def test_the_command_line_output_is_the_same(files: dict[str, str], tmp_path: Path) -> None:
    """``python -m inertia_cli allan`` with the worker (the default) and without it
    (``INERTIA_WORKER=0``): the same stdout, stderr and exit code, for a result, a warning and an error."""
    for args in (["allan", files["rec"], "--taus", "log:3", "--json", "--quiet"],
                 ["allan", files["gap"], "--allow-gaps", "--quiet"],
                 ["allan", files["nan_first"], "--quiet"]):
        runs = [subprocess.run([sys.executable, "-m", "inertia_cli", *args], cwd=REPO, capture_output=True, text=True,
                               timeout=300, env={**os.environ, "INERTIA_WORKER": w}) for w in ("1", "0")]
        assert [(r.returncode, r.stdout, r.stderr) for r in runs[:1]] == [(r.returncode, r.stdout, r.stderr)
                                                                          for r in runs[1:]], args
    assert runs[0].returncode == 3 and "NaN" in runs[0].stderr
