"""Benchmark: how fast ``inertia allan`` answers Ctrl-C (SIGINT) and SIGTERM mid-computation.

Run from the repository root::

    python benchmarks/interrupt.py [--n 10000000] [--after 4]

Writes a 1e7-sample HDF5 (white noise, one gyro channel) in a temporary folder, starts
``inertia allan FILE --estimator mdev --taus log:50 --json`` (about 20 s of kernel work), sends
the signal ``--after`` seconds later and reports the time from the signal to the process's exit
and its exit code (130 for SIGINT; 143 for SIGTERM where the output-safety handler is installed).
The kernels run in pieces of at most ~2^25 point-taus, returning to the interpreter between them.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000_000)
    ap.add_argument("--after", type=float, default=4.0)
    args = ap.parse_args()
    from inertia_cli.io.writer import write_hdf5
    from inertia_cli.model import Recording

    with tempfile.TemporaryDirectory(prefix="inertia-bench-") as tmp:
        path = Path(tmp) / "white.h5"
        write_hdf5(Recording.from_uniform({"gyro_x": 1e-5 * np.random.default_rng(1).normal(size=args.n)}, 100.0), path)
        cmd = [sys.executable, "-m", "inertia_cli", "allan", str(path), "--estimator", "mdev", "--taus", "log:50",
               "--json", "--quiet"]
        for name, sig in (("SIGINT", signal.SIGINT), ("SIGTERM", signal.SIGTERM)):
            p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            time.sleep(args.after)
            if p.poll() is not None:
                raise SystemExit(f"allan finished in under {args.after} s; use a larger --n")
            t0 = time.perf_counter()
            p.send_signal(sig)
            p.wait()
            dt = time.perf_counter() - t0
            err = (p.stderr.read() if p.stderr else "").strip().splitlines()
            print(f"{name}: exit {p.returncode} {dt:.2f} s after the signal ({err[-1] if err else ''}); "
                  f"load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
