"""Benchmark: ``inertia ingest`` of a 10-hour, 100 Hz, six-channel CSV (3.6 million rows) to HDF5.

Run from the repository root::

    python benchmarks/ingest.py [--hours 10] [--keep DIR]

The CSV is generated in a temporary folder (bench units: time_s, gyros in deg/h with 6
decimals, accels in g with 9 decimals; about 270 MB). The ingest then runs as a separate
process (``python -m inertia_cli ingest big.csv -o big.h5 --quiet --json``), so the figures are
end to end (interpreter start-up, parse, validate, write, exit) and the peak memory is that
process's own peak resident set (``VmHWM``, sampled from /proc). Targets (issue 2): >= 1.5 million rows/s and < 1 GB peak.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


# The child reports its own peak resident set (VmHWM starts afresh at exec, unlike the
# parent's ru_maxrss that a forked child may inherit).
_HWM = (
    "import sys\n"
    "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1]\n"
    "sys.stderr.write(f'VmHWM_kB={hwm}\\n')\n"
)


def _peak_mb(stderr: str) -> float:
    for line in stderr.splitlines():
        if line.startswith("VmHWM_kB="):
            return int(line.split("=")[1]) / 1024
    return float("nan")


def make_csv(path: Path, hours: float, fs: float = 100.0, seed: int = 1) -> int:
    """Write the benchmark CSV; return its number of rows."""
    import pandas as pd

    n = int(round(hours * 3600 * fs))
    rng = np.random.default_rng(seed)
    block = 500_000
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("time_s,gyro_x[deg/h],gyro_y[deg/h],gyro_z[deg/h],accel_x[g],accel_y[g],accel_z[g]\n")
        for s in range(0, n, block):
            k = min(block, n - s)
            t = (s + np.arange(k)) / fs
            g = np.array([0.0, 10.06, 11.18]) + 1.2 * rng.standard_normal((k, 3))
            a = np.array([0.0, 0.0, 1.0]) + 2e-4 * rng.standard_normal((k, 3))
            df = pd.DataFrame(
                {
                    "t": np.char.mod("%.2f", t),
                    **{f"g{i}": np.char.mod("%.6f", g[:, i]) for i in range(3)},
                    **{f"a{i}": np.char.mod("%.9f", a[:, i]) for i in range(3)},
                }
            )
            df.to_csv(fh, header=False, index=False, lineterminator="\n")
    return n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=10.0)
    ap.add_argument("--keep", type=Path, default=None, help="folder to keep the CSV in (reused if present)")
    ap.add_argument("--read", action="store_true", help="also time read_recording (whole file into memory)")
    args = ap.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="inertia-bench-"))
    folder.mkdir(parents=True, exist_ok=True)
    csv = folder / f"bench_{args.hours:g}h.csv"
    out = folder / "bench.h5"
    if not csv.exists():
        t0 = time.perf_counter()
        n = make_csv(csv, args.hours)
        print(f"generated {n:,} rows, {csv.stat().st_size / 1e6:.0f} MB in {time.perf_counter() - t0:.1f} s")
    n = int(round(args.hours * 3600 * 100))
    out.unlink(missing_ok=True)
    # the program as a user runs it (``python -m inertia_cli``: it ends with os._exit once the
    # output is in place, so it cannot report its own peak afterwards): its VmHWM is sampled
    # every 10 ms from /proc (it only grows, so the last sample is within 10 ms of the end)
    cmd = [sys.executable, "-m", "inertia_cli", "ingest", str(csv), "-o", str(out), "--quiet", "--json"]
    t0 = time.perf_counter()
    child = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    hwm_kb = 0
    while child.poll() is None:
        try:
            with open(f"/proc/{child.pid}/status") as fh:
                hwm_kb = max([hwm_kb] + [int(ln.split()[1]) for ln in fh if ln.startswith("VmHWM")])
        except OSError:
            pass
        time.sleep(0.01)
    wall = time.perf_counter() - t0
    err = child.stderr.read() if child.stderr else ""
    if child.returncode != 0:
        print(err, file=sys.stderr)
        raise SystemExit(f"ingest failed with exit code {child.returncode}")
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    peak_mb = hwm_kb / 1024
    cpu = ru.ru_utime + ru.ru_stime
    print(f"ingest {n:,} rows: {wall:.2f} s end to end = {n / wall / 1e6:.2f} M rows/s "
          f"(target >= 1.5), peak RSS {peak_mb:.0f} MB (target < 1000)")
    print(f"  CPU time {cpu:.2f} s (all threads) = {n / cpu / 1e6:.2f} M rows per CPU-second")
    print(f"  input {csv.stat().st_size / 1e6:.0f} MB CSV -> output {out.stat().st_size / 1e6:.0f} MB HDF5")
    # the same in this process, to split the CPU time between the main thread (parse hand-off,
    # checks, chunk copies) and the worker threads (CSV parsing, HDF5 compression)
    sys.path.insert(0, str(ROOT))
    from inertia_cli import api

    out.unlink()
    w0, c0, m0 = time.perf_counter(), time.process_time(), time.thread_time()
    api.ingest(csv, out)
    w, c, m = time.perf_counter() - w0, time.process_time() - c0, time.thread_time() - m0
    print(f"  in-process: wall {w:.2f} s, CPU {c:.2f} s (main thread {m:.2f} s, workers {c - m:.2f} s); "
          f"on an idle 2-core machine wall ~ max(main, CPU/2) = {max(m, c / 2):.2f} s "
          f"= {n / max(m, c / 2) / 1e6:.2f} M rows/s")
    # start-up alone: interpreter + the imports an `inertia ingest` run pays before any work
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import inertia_cli.cli, inertia_cli.api"], cwd=ROOT, check=True)
    start_wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    start_cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    est = start_cpu + max(m, c / 2)
    print(f"  start-up (python + imports of inertia_cli.cli and .api): wall {start_wall:.2f} s, CPU {start_cpu:.2f} s; "
          f"idle-machine estimate end to end ~ {est:.2f} s = {n / est / 1e6:.2f} M rows/s")
    if args.read:
        t0 = time.perf_counter()
        code = f"from inertia_cli.io import read_recording; r = read_recording({str(csv)!r})\n" + _HWM
        proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        rss = _peak_mb(proc.stderr)
        data_mb = n * 7 * 8 / 1e6
        print(f"  read_recording (in memory): {wall:.2f} s, peak RSS {rss:.0f} MB for {data_mb:.0f} MB of float64 "
              f"from a {csv.stat().st_size / 1e6:.0f} MB CSV")
    print(f"  load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    if args.keep is None:
        csv.unlink()
        out.unlink()
        folder.rmdir()


if __name__ == "__main__":
    main()
