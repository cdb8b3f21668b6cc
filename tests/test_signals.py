"""Signals (issue 14, defect 10): SIGTERM is handled like Ctrl-C: temporaries removed, exit 143 (130).

A `timeout` or a cancelled CI job killing `inertia ingest` left a 313 MB hidden `.x.h5.*.tmp`.
Each test runs the real command in a subprocess, waits until its temporary output exists (the
work is under way), sends the signal and checks the exit code and that nothing is left.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest


def _big_csv(path: Path, blocks: int = 2000) -> Path:
    """A 2-million-row six-channel CSV without a time column (rows repeat; ``--rate`` gives time),
    written in a fraction of a second; ``inertia ingest`` needs a few seconds for it."""
    rng = np.random.default_rng(14)
    block = rng.normal(size=(1000, 6)) * 1e-3
    block[:, 5] += 9.8
    text = "".join(",".join(f"{v:.6e}" for v in row) + "\n" for row in block)
    with open(path, "w", encoding="ascii") as f:
        f.write("gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z\n")
        for _ in range(blocks):
            f.write(text)
    return path


def _default_signals() -> None:
    """In the child: SIGINT and SIGTERM at their defaults, as in a terminal. A test suite run as a
    background job (``pytest &``, nohup) inherits SIGINT ignored, and a command then rightly keeps
    ignoring it (tested below), which is not what these tests are about."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _signal_when_temporary_appears(args: list[str], folder: Path, signum: int) -> tuple[int, str]:
    proc = subprocess.Popen([sys.executable, "-m", "inertia_cli", *args], cwd=folder, preexec_fn=_default_signals,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    try:
        while not any(p.name.endswith(".tmp") for p in folder.iterdir()):
            if proc.poll() is not None:
                pytest.fail(f"finished before any temporary appeared (rc {proc.returncode}): {proc.stderr.read()}")
            if time.monotonic() > deadline:
                pytest.fail("no temporary output appeared within 60 s")
            time.sleep(0.01)
        time.sleep(0.2)  # well into the writing
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_during_ingest_removes_the_temporary_file(tmp_path, signum, code) -> None:
    src = _big_csv(tmp_path / "big.csv")
    rc, err = _signal_when_temporary_appears(
        ["ingest", "big.csv", "-o", "x.h5", "--rate", "1000", "--gyro-unit", "rad/s", "--accel-unit", "m/s^2", "-q"],
        tmp_path, signum)
    assert rc == code, err
    assert "Traceback" not in err and ("terminated" if code == 143 else "interrupted") in err
    assert sorted(p.name for p in tmp_path.iterdir()) == [src.name]  # no x.h5, no .x.h5.*.tmp


def test_sigterm_keeps_an_existing_output_with_force(tmp_path) -> None:
    _big_csv(tmp_path / "big.csv")
    old = tmp_path / "x.h5"
    old.write_bytes(b"previous result")
    rc, err = _signal_when_temporary_appears(
        ["ingest", "big.csv", "-o", "x.h5", "--rate", "1000", "--gyro-unit", "rad/s", "--accel-unit", "m/s^2",
         "-q", "--force"], tmp_path, signal.SIGTERM)
    assert rc == 143, err
    assert old.read_bytes() == b"previous result"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.csv", "x.h5"]


def test_ignored_sigint_stays_ignored() -> None:
    # a background job started with SIGINT ignored (nohup, `&` in a script) must not start catching it
    code = ("import signal; signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
            "from inertia_cli.cli import main\n"
            "import sys; rc = main(['--version'])\n"
            "assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN\n"
            "assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ})
    assert r.returncode == 0, r.stderr


def _marked_processes(mark: str) -> list[int]:
    """Pids of the processes whose environment carries ``INERTIA_TEST_MARK=mark``."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if f"INERTIA_TEST_MARK={mark}".encode() in (d / "environ").read_bytes().split(b"\0"):
                    pids.append(int(d.name))
            except OSError:
                continue
    return pids


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_stops_qualify_workers_at_once(tmp_path, signum, code) -> None:
    # the process pool used to finish every sensor under way (and queued) before exiting
    if not Path("/proc/self/environ").exists():
        pytest.skip("needs /proc to see the worker processes")
    from inertia_cli.io import write_hdf5
    from inertia_cli.io import read_recording

    rec = read_recording(Path(__file__).resolve().parents[1] / "fixtures" / "recordings" / "static_imu.h5")
    lot = tmp_path / "lot"
    lot.mkdir()
    for i in range(8):
        write_hdf5(rec, lot / f"s{i}.h5")
    spec = tmp_path / "spec.toml"
    spec.write_text("[gyro]\nN_max_deg_rt_h = 1\n[alignment]\nruns = 30\nheading_std_deg_max = 1\n")
    mark = f"{os.getpid()}-{signum}"
    proc = subprocess.Popen([sys.executable, "-m", "inertia_cli", "qualify", str(lot), "--spec", str(spec),
                             "--workers", "2", "-q", "--seed", "1", "--json", str(tmp_path / "q.json")],
                            env={**os.environ, "INERTIA_TEST_MARK": mark}, preexec_fn=_default_signals,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while len(_marked_processes(mark)) < 4:  # the command, the fork server and two workers
            assert proc.poll() is None and time.monotonic() < deadline, "the workers did not start"
            time.sleep(0.05)
        time.sleep(1.0)  # the workers are busy with their first sensors (several seconds each)
        t0 = time.monotonic()
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=60)
        waited = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    assert waited < 5.0, f"took {waited:.1f} s to stop"  # finishing the lot takes about 30 s here
    time.sleep(0.5)
    assert _marked_processes(mark) == []  # no worker left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lot", "spec.toml"]  # no q.json, no temporary


def test_an_interrupt_swallowed_by_a_finaliser_is_delivered_again(monkeypatch) -> None:
    """The handler's KeyboardInterrupt raised inside a weakref callback or finaliser reaches
    ``sys.unraisablehook`` instead of the command (CI saw "Exception ignored ... Traceback" from
    weakref.py, and the ingest carried on). The hook sends the signal again (so it is raised at
    the next statement) and prints nothing; other unraisable errors go to the previous hook."""
    import types

    from inertia_cli import cli
    from inertia_cli.errors import Terminated

    sent: list[tuple[int, int]] = []
    passed: list[object] = []
    monkeypatch.setattr(cli.os, "kill", lambda pid, sig: sent.append((pid, sig)))
    received = [signal.SIGINT]
    hook = cli._redeliver_interrupts(received, passed.append)
    hook(types.SimpleNamespace(exc_type=KeyboardInterrupt, exc_value=KeyboardInterrupt()))
    assert received == [] and passed == []
    time.sleep(0.5)  # sent from a timer thread
    assert sent == [(os.getpid(), signal.SIGINT)]
    received.append(signal.SIGTERM)
    hook(types.SimpleNamespace(exc_type=Terminated, exc_value=Terminated()))
    time.sleep(0.5)
    assert sent[-1] == (os.getpid(), signal.SIGTERM) and received == []
    other = types.SimpleNamespace(exc_type=ValueError, exc_value=ValueError("x"))
    hook(other)
    assert passed == [other]
    hook(types.SimpleNamespace(exc_type=KeyboardInterrupt, exc_value=KeyboardInterrupt()))  # no signal recorded
    time.sleep(0.2)
    assert len(sent) == 2 and len(passed) == 2


def test_main_redelivers_a_signal_raised_inside_a_weakref_callback(tmp_path) -> None:
    """End to end: SIGINT arrives while a weakref callback runs in the command: the command
    still stops with exit 130, without a traceback."""
    code = (
        "import os, signal, sys, time, weakref\n"
        "from inertia_cli import cli\n"
        "class T: pass\n"
        "def cb(_):\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "    for _ in range(1000): pass\n"  # the handler runs here, inside the callback
        "def run(*a, **k):\n"
        "    t = T(); r = weakref.ref(t, cb); del t\n"
        "    time.sleep(5)\n"
        "    print('carried on')\n"
        "cli.app = run\n"
        "sys.exit(cli.main(['info']))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60,
                          preexec_fn=_default_signals)
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr and "carried on" not in proc.stdout
    assert "interrupted" in proc.stderr
