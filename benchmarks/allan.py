"""Benchmark of the deviation engine against allantools (run: ``python benchmarks/allan.py``).

Prints a table: for 10^6 and 10^7 white rate samples and two tau sets (octave; 100
log-spaced taus from tau0 to N tau0 / 2.5, de-duplicated - the set the issue quotes), our
overlapping ADEV (numba kernels, phase integration included) and ``allantools.oadev`` on the
same data side by side: wall time (best of ``--repeat``), ratio, largest relative difference,
and the tracemalloc peak of each call (extra memory beyond the input). Then the six-channel
case (3 h at 400 Hz = 4.32e6 samples per channel) through :func:`compute_allan` with noise
identification and confidence intervals, and the start-up cost of a fresh process (imports +
first call with numba's on-disk cache warm).

Timings on a shared machine are noisy: the load average is printed with the table.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from inertia_cli.model import Recording  # noqa: E402
from inertia_cli.noise.allan import allan_deviation, compute_allan  # noqa: E402


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _peak_mb(fn) -> float:
    tracemalloc.start()
    tracemalloc.reset_peak()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 1e6


def _log_m(n: int, k: int = 100) -> np.ndarray:
    return np.unique(np.round(np.logspace(0, np.log10(n / 2.5), k)).astype(np.int64))


def _octave_m(n: int) -> np.ndarray:
    return 2 ** np.arange(int(np.log2(n // 2)) + 1, dtype=np.int64)


def single_channel(repeat: int, sizes: list[int], skip_allantools_above: int) -> list[str]:
    import allantools

    fs = 100.0
    rows = [
        "| N | taus | #tau | ours [s] | allantools [s] | ratio | max rel diff | ours peak [MB] | allantools peak [MB] | input [MB] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n in sizes:
        y = np.random.default_rng(1).normal(size=n)
        allan_deviation(y[:10_000], fs, [1, 2], backend="numba")  # compile / load the cache
        for label, m in (("octave", _octave_m(n)), ("100 log", _log_m(n))):
            t_ours, (dev, _) = _best(lambda: allan_deviation(y, fs, m, backend="numba"), repeat)  # type: ignore[misc]
            mem_ours = _peak_mb(lambda: allan_deviation(y, fs, m, backend="numba"))
            if n <= skip_allantools_above:
                t_at, r = _best(lambda: allantools.oadev(y, rate=fs, data_type="freq", taus=m / fs), repeat)
                mem_at = _peak_mb(lambda: allantools.oadev(y, rate=fs, data_type="freq", taus=m / fs))
                k = len(r[1])  # type: ignore[index]
                diff = float(np.max(np.abs(dev[:k] / r[1] - 1.0)))  # type: ignore[index]
                rows.append(f"| {n:.0e} | {label} | {m.size} | {t_ours:.3f} | {t_at:.2f} | {t_at / t_ours:.1f}x "
                            f"| {diff:.1e} | {mem_ours:.0f} | {mem_at:.0f} | {y.nbytes / 1e6:.0f} |")
            else:
                rows.append(f"| {n:.0e} | {label} | {m.size} | {t_ours:.3f} | - | - | - | {mem_ours:.0f} | - | {y.nbytes / 1e6:.0f} |")
            print(rows[-1], flush=True)
    return rows


def six_channels(repeat: int) -> list[str]:
    n, fs = 3 * 3600 * 400, 400.0
    rng = np.random.default_rng(2)
    names = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")
    rec = Recording.from_uniform({nm: 1e-3 * rng.normal(size=n) for nm in names}, fs)
    compute_allan(rec, taus=[1.0])  # warm caches
    rows = ["| case | #tau | compute_allan, 6 channels, with CIs [s] | kernel only [s] |", "|---|---|---|---|"]
    y6 = np.stack([rec.channels[nm] for nm in names], axis=1)
    for label, taus in (("octave", "octave"), ("100 log to T/10", list(_log_m(n // 4) / fs))):
        t_all, res = _best(lambda: compute_allan(rec, taus=taus), repeat)  # type: ignore[misc]
        m = np.rint(res.channels["gyro_x"].tau_s * fs).astype(np.int64)  # type: ignore[union-attr]
        t_k, _ = _best(lambda: allan_deviation(y6, fs, m, backend="numba"), repeat)
        rows.append(f"| 6 x 4.32e6, {label} | {m.size} | {t_all:.2f} | {t_k:.2f} |")
        print(rows[-1], flush=True)
    return rows


def startup() -> str:
    code = ("import time; t=time.perf_counter(); import numpy as np; "
            "from inertia_cli.noise.allan import allan_deviation; "
            "y=np.random.default_rng(0).normal(size=2_000_000); "
            "allan_deviation(y, 100.0, 2**np.arange(20)); print(time.perf_counter()-t)")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True)  # fill cache
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True, text=True)
    return f"fresh process, import + first oadev call on 2e6 samples (numba cache warm): {float(out.stdout):.2f} s"


_AT_CHILD = """
import sys, time, h5py, numpy as np, allantools
path, taus = sys.argv[1], np.array([float(v) for v in sys.argv[2].split(",")])
with h5py.File(path, "r") as f:
    y = f["imu/gyro_x"][:]
    fs = float(f["imu"].attrs["sample_rate_hz"])
t, dev, err, n = allantools.oadev(y, rate=fs, data_type="freq", taus=taus)
print(len(t))
"""


def whole_process(n: int, repeat: int, folder: Path) -> list[str]:
    """``inertia allan FILE.h5 --taus <100 taus> --json`` against a python process that reads the
    same HDF5 with h5py and runs ``allantools.oadev``: both whole processes (interpreter start,
    imports, read, compute), alternated in one run, best of ``repeat``. Ours runs twice: as the
    command runs (the pass worker of ``inertia_cli/pass_worker.py`` sums while the command reads)
    and with ``INERTIA_WORKER=0`` (everything in one process, what it did before).

    Our modules are byte-compiled first, as an installed package's are (pip writes the ``.pyc``
    files; allantools has them): where ``PYTHONDONTWRITEBYTECODE`` is set, as in this sandbox,
    a changed module would otherwise be compiled from source on every run (~0.07 s)."""
    from inertia_cli.io.writer import write_hdf5

    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "inertia_cli")], check=True,
                   capture_output=True)
    fs = 100.0
    path = folder / f"white_{n:.0e}.h5"
    if not path.exists():
        rec = Recording.from_uniform({"gyro_x": 1e-5 * np.random.default_rng(3).normal(size=n)}, fs)
        write_hdf5(rec, path, force=True)
    m = _log_m(n)
    taus = ",".join(repr(float(v) / fs) for v in m)
    ours = [sys.executable, "-m", "inertia_cli", "allan", str(path), "--taus", taus, "--json", "--quiet"]
    theirs = [sys.executable, "-c", _AT_CHILD, str(path), taus]
    env_one = {**os.environ, "INERTIA_WORKER": "0"}
    sides = [("ours", ours, None), ("ours, one process", ours, env_one), ("allantools", theirs, None)]
    outs = [subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, env=env).stdout for _, cmd, env in sides[:2]]
    if outs[0] != outs[1]:  # the worker must not change a digit
        raise SystemExit("the JSON with the pass worker differs from the one-process JSON")
    wall: dict[str, list[float]] = {k: [] for k, _, _ in sides}
    cpu: dict[str, list[float]] = {k: [] for k, _, _ in sides}
    for _ in range(repeat):
        for name, cmd, env in sides:
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, env=env)
            wall[name].append(time.perf_counter() - t0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu[name].append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    best = {k: min(v) for k, v in wall.items()}
    at = best["allantools"]
    row = (f"| {n:.0e} | {m.size} | {best['ours']:.2f} | {at:.2f} | {at / best['ours']:.1f}x "
           f"| {best['ours, one process']:.2f} ({at / best['ours, one process']:.1f}x) "
           f"| {min(cpu['ours']):.2f} | {min(cpu['ours, one process']):.2f} | {min(cpu['allantools']):.2f} "
           f"| {os.getloadavg()[0]:.2f} |")
    print(row, flush=True)
    return ["| N | #tau | inertia allan, whole process [s] | allantools, whole process [s] | ratio "
            "| inertia allan, one process (INERTIA_WORKER=0) [s] | inertia CPU user+sys [s] "
            "| one process CPU [s] | allantools CPU [s] | load |",
            "|---|---|---|---|---|---|---|---|---|---|", row]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="10^6 only, no allantools at 10^7")
    ap.add_argument("--whole-process-only", action="store_true", help="only the whole-process comparison")
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    import tempfile

    with tempfile.TemporaryDirectory(prefix="inertia-bench-") as tmp:
        for line in whole_process(10**6 if args.quick else 10**7, max(args.repeat, 2), Path(tmp)):
            print(line)
    if args.whole_process_only:
        return
    sizes = [10**6] if args.quick else [10**6, 10**7]
    single_channel(args.repeat, sizes, 10**7)
    six_channels(args.repeat)
    print(startup())
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
