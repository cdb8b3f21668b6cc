"""Benchmark: a recording larger than comfortable memory (issue 13), streamed against in memory.

Run from the repository root (needs ~2 GB of disk where the file goes; check ``df -h``)::

    python benchmarks/large.py [--hours 24] [--rate 400] [--dir /work/tmp] [--keep]
                               [--only allan|fit|info|ingest] [--repeat K] [--no-memory-path]

Writes a 24 h x 400 Hz x 6-channel canonical HDF5 in chunks (white noise plus a random walk on
every channel, 1 g on accel_z, Earth rate on the gyros; 3.5e7 samples per channel, ~1.9 GB),
then times, each as a separate process, and reports wall time, CPU time (user + sys) and peak
memory (the larger of ``ru_maxrss`` of its largest process and the peak of the process tree's
summed proportional set size, sampled every 20 ms: ``inertia allan`` runs a worker beside the
command):

* ``inertia allan FILE --json`` and ``inertia fit FILE --json`` (the streamed path),
* ``inertia info FILE --json`` and ``inertia ingest FILE -o COPY.h5 --json`` (streamed; the copy
  is deleted), and
* the in-memory path of the same numbers: ``read_recording``, then ``api.allan`` / ``api.fit``
  on the recording (what the commands did before), in one process.

Targets: streamed peak < 450 MB each, streamed time <= 1.5 x the in-memory time. The load
average is printed with every row (the machine is shared); the file is deleted afterwards
unless ``--keep``.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# runs a command as its child and prints: exit code, wall time, the peak RSS of its largest
# process (``ru_maxrss``, kB), CPU time (user + sys, which the other jobs on a shared machine
# distort less than the wall time) and the peak of the whole process tree's memory (kB): the
# sum of the proportional set sizes (shared pages split between the processes that map them)
# of the command and its descendants, sampled every 20 ms - ``inertia allan FILE.h5`` runs a
# worker process beside the command (inertia_cli/pass_worker.py), which ru_maxrss does not add
_WRAP = (
    "import os, resource, subprocess, sys, time\n"
    "def tree(pid):\n"
    "    out, todo = [], [pid]\n"
    "    while todo:\n"
    "        p = todo.pop(); out.append(p)\n"
    "        try:\n"
    "            for t in os.listdir(f'/proc/{p}/task'):\n"
    "                todo += [int(c) for c in open(f'/proc/{p}/task/{t}/children').read().split()]\n"
    "        except OSError:\n"
    "            pass\n"
    "    return out\n"
    "def pss(pid):\n"
    "    try:\n"
    "        for line in open(f'/proc/{pid}/smaps_rollup'):\n"
    "            if line.startswith('Pss:'):\n"
    "                return int(line.split()[1])\n"
    "    except OSError:\n"
    "        pass\n"
    "    return 0\n"
    "t = time.perf_counter()\n"
    "p = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)\n"
    "peak = 0\n"
    "while p.poll() is None:\n"
    "    peak = max(peak, sum(pss(q) for q in tree(p.pid)))\n"
    "    time.sleep(0.02)\n"
    "err = p.stderr.read()\n"
    "w = time.perf_counter() - t\n"
    "sys.stderr.write(err[-2000:])\n"
    "u = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
    "print(p.returncode, w, u.ru_maxrss, u.ru_utime + u.ru_stime, peak)\n"
)

# the same API calls as the commands, on the recording read whole into memory (what
# `inertia allan` / `inertia fit` did before issue 13: read_recording, then the computation;
# fit includes the health screen, as `inertia fit` does)
_IN_MEMORY = (
    "import sys\n"
    "from inertia_cli import api\n"
    "from inertia_cli.io import read_recording\n"
    "rec = read_recording(sys.argv[2])\n"
    "if sys.argv[1] == 'allan':\n"
    "    api.allan(rec)\n"
    "else:\n"
    "    api.fit(rec)\n"
)


def write_file(path: Path, hours: float, fs: float, seed: int = 13) -> int:
    """White + random-walk static IMU record written chunk by chunk; returns the sample count."""
    from inertia_cli.io.writer import open_recording_writer

    n = int(round(hours * 3600 * fs))
    rng = np.random.default_rng(seed)
    names = ["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"]
    white = np.array([2e-6] * 3 + [3e-4] * 3)  # rad/s, m/s^2 per sample
    walk = np.array([5e-10] * 3 + [2e-7] * 3)
    level = np.array([0.0, 5.2e-5, 5.2e-5, 0.0, 0.0, 9.80665])  # Earth rate at ~45 deg, 1 g
    state = np.zeros(6)
    block = 1 << 20
    with open_recording_writer(path, names, fs, force=True) as w:
        for s in range(0, n, block):
            k = min(block, n - s)
            steps = rng.standard_normal((k, 6)) * walk
            rw = state + np.cumsum(steps, axis=0)
            state = rw[-1]
            vals = level + rw + rng.standard_normal((k, 6)) * white
            w.append((s + np.arange(k)) / fs, {nm: np.ascontiguousarray(vals[:, i]) for i, nm in enumerate(names)})
    return n


def measure(cmd: list[str]) -> tuple[float, float, float]:
    """(wall [s], peak memory [MB], CPU user + sys [s]) of ``cmd`` run as a child process; the
    peak memory is the larger of the largest process's peak RSS and the process tree's peak PSS."""
    out = subprocess.run([sys.executable, "-c", _WRAP, *cmd], cwd=ROOT, capture_output=True, text=True)
    rc, wall, kb, cpu, tree_kb = out.stdout.split()
    if int(rc) != 0:
        print(out.stderr, file=sys.stderr)
        raise SystemExit(f"{' '.join(cmd[:4])} ... failed with exit code {rc}")
    return float(wall), max(int(kb), int(tree_kb)) / 1024.0, float(cpu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--rate", type=float, default=400.0)
    ap.add_argument("--dir", type=Path, default=Path("/work/tmp"))
    ap.add_argument("--keep", action="store_true", help="keep (and reuse) the file")
    ap.add_argument("--no-memory-path", action="store_true", help="skip the in-memory runs (they need ~4 GB)")
    ap.add_argument("--only", choices=["allan", "fit", "info", "ingest"], help="time one command only")
    ap.add_argument("--repeat", type=int, default=1, help="run each command this many times (the rows show each run)")
    args = ap.parse_args()
    args.dir.mkdir(parents=True, exist_ok=True)
    path = args.dir / f"large_{args.hours:g}h_{args.rate:g}hz.h5"
    if not path.exists():
        t0 = time.perf_counter()
        n = write_file(path, args.hours, args.rate)
        print(f"wrote {n:,} samples x 6 channels, {path.stat().st_size / 1e9:.2f} GB in {time.perf_counter() - t0:.0f} s")
    inertia = [sys.executable, "-m", "inertia_cli"]
    rows = ["| run | wall [s] | CPU [s] | peak RSS [MB] | load |", "|---|---|---|---|---|"]
    results: dict[str, tuple[float, float, float]] = {}
    runs = [("allan", "streamed", [*inertia, "allan", str(path), "--json", "--quiet"]),
            ("fit", "streamed", [*inertia, "fit", str(path), "--json", "--quiet"])]
    # info and ingest (HDF5 -> canonical HDF5) stream too: their peak must not grow with the record
    ingested = args.dir / (path.stem + "_ingested.h5")
    runs += [("info", "streamed", [*inertia, "info", str(path), "--json"]),
             ("ingest", "streamed", [*inertia, "ingest", str(path), "-o", str(ingested), "--force", "--json"])]
    if not args.no_memory_path:
        runs += [("allan", "in memory", [sys.executable, "-c", _IN_MEMORY, "allan", str(path)]),
                 ("fit", "in memory", [sys.executable, "-c", _IN_MEMORY, "fit", str(path)])]
    runs = [r for r in runs if args.only in (None, r[0])]
    try:
        for _ in range(args.repeat):
            for verb, how, cmd in runs:
                wall, mb, cpu = measure(cmd)
                old = results.get(f"{verb} {how}")
                # several runs: the least wall and CPU time (the least disturbed), the largest peak
                results[f"{verb} {how}"] = (wall, mb, cpu) if old is None else (min(wall, old[0]), max(mb, old[1]),
                                                                                   min(cpu, old[2]))
                rows.append(f"| {verb} {how} | {wall:.1f} | {cpu:.1f} | {mb:.0f} | {os.getloadavg()[0]:.2f} |")
                print(rows[-1], flush=True)
    finally:
        ingested.unlink(missing_ok=True)
        if not args.keep:
            path.unlink(missing_ok=True)
    print("\n".join(rows))
    for verb in ("allan", "fit"):
        s, m = results.get(f"{verb} streamed"), results.get(f"{verb} in memory")
        if s and m:
            print(f"{verb}: streamed peak {s[1]:.0f} MB (target < 450), time ratio streamed / in memory "
                  f"{s[0] / m[0]:.2f} (target <= 1.5), CPU time ratio {s[2] / m[2]:.2f}")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
