"""Synthesis benchmark: throughput per channel and peak memory of a long streamed record.

Usage::

    python benchmarks/synth.py                 # throughput (N + B + K and others)
    python benchmarks/synth.py --memory        # + 24 h at 100 Hz, six channels, to HDF5

Throughput is samples per second per channel, best of ``--repeat`` warm runs (the flicker
spectrum of each FFT length is cached after the first call; the cold first call is shown
too). The memory run executes in a fresh subprocess and reports its peak resident set size
(``ru_maxrss``). Timings on a shared machine are noisy: report the load with the numbers.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from inertia_cli.noise.model import ChannelNoise, GaussMarkov, Term  # noqa: E402
from inertia_cli.noise.synth import color_noise, synthesize_channel  # noqa: E402

CASES = {
    "N+B+K": ChannelNoise("gyro", {"N": Term(1e-4), "B": Term(1e-5), "K": Term(1e-7)}),
    "N+K (no flicker)": ChannelNoise("gyro", {"N": Term(1e-4), "K": Term(1e-7)}),
    "all (Q N B K R + GM)": ChannelNoise(
        "gyro", {n: Term(1e-6) for n in "QNBKR"}, (GaussMarkov(1e-5, 10.0),)
    ),
}


def _time(fn, repeat: int) -> tuple[float, float, float]:
    """(cold wall time, best warm wall time, best warm CPU time) [s]."""
    t0 = time.perf_counter()
    fn()
    cold = time.perf_counter() - t0
    best = cpu = float("inf")
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        best = min(best, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return cold, best, cpu


def throughput(sizes: list[int], repeat: int) -> None:
    rng = np.random.default_rng(1)
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print("M/s = million samples per second per channel; 'cpu' uses process CPU time, which is")
    print("less sensitive to other processes on a shared machine than wall time")
    print(f"{'case':26s} {'n':>10s} {'cold M/s':>9s} {'warm M/s':>9s} {'cpu M/s':>8s}")

    def row(name: str, n: int, fn, per_call: int) -> None:
        cold, best, cpu = _time(fn, repeat)
        print(f"{name:26s} {n:10d} {per_call / cold / 1e6:9.1f} {per_call / best / 1e6:9.1f} {per_call / cpu / 1e6:8.1f}")

    for name, ch in CASES.items():
        for n in sizes:
            row(name, n, lambda: synthesize_channel(ch, n, 100.0, rng=rng), n)
    n = sizes[0]
    for color in ("violet", "blue", "white", "pink", "red"):
        row("colour " + color, n, lambda: color_noise(color, n, 10.0, 1e-3, rng=rng), n)
    row("N+B+K n_series=64", 9000,
        lambda: synthesize_channel(CASES["N+B+K"], 9000, 10.0, rng=rng, n_series=64), 64 * 9000)


_MEMORY_CHILD = r"""
import resource, sys, time, numpy as np
sys.path.insert(0, sys.argv[1])
from inertia_cli.noise.model import NoiseModel
from inertia_cli.noise.synth import write_synthesized
from inertia_cli.units import DPH_TO_RAD_S, UG_TO_M_S2
model = NoiseModel.merge(
    NoiseModel.from_coefficients("gyro", N=5e-4 * 2.9e-4, B=1e-3 * DPH_TO_RAD_S, K=1e-4 * 8.08e-8),
    NoiseModel.from_coefficients("accel", N=1e-5, B=10 * UG_TO_M_S2, K=1e-7))
t0 = time.perf_counter()
write_synthesized(sys.argv[2], model, 86400.0, 100.0, rng=np.random.default_rng(1), force=True)
print(f"{time.perf_counter() - t0:.1f} s, peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
"""


def memory() -> None:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "day.h5"
        print("24 h at 100 Hz, six channels (N + B + K), to HDF5:", end=" ", flush=True)
        res = subprocess.run([sys.executable, "-c", _MEMORY_CHILD, str(ROOT), str(out)],
                             capture_output=True, text=True, check=True)
        print(res.stdout.strip(), f"file {out.stat().st_size / 2**20:.0f} MiB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1 << 20, 1 << 22, 10_000_000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--memory", action="store_true")
    args = ap.parse_args()
    throughput(args.sizes, args.repeat)
    if args.memory:
        memory()


if __name__ == "__main__":
    main()
