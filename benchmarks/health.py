"""Benchmark: what the recording health screen adds to ``inertia info``, and its false alarms.

Run from the repository root::

    python benchmarks/health.py [--hours 10] [--keep DIR] [--csv] [--repeat 3] [--stat median|min]
    python benchmarks/health.py --false-alarms 200 [--samples 36000]

Cost: a 10-hour, 100 Hz, six-channel recording (3.6 million rows; gyros white noise plus Earth
rate, accelerometers white noise plus gravity) is written as canonical HDF5 (and with ``--csv``
as the bench CSV of ``benchmarks/ingest.py``), then ``inertia_cli.api.info`` runs on it with and
without the screen, interleaved, ``--repeat`` times each, in this one process; the table gives
the medians of wall and CPU time (all threads) and their ratio, and the screen alone on the
in-memory data in ns per sample. Timings on a loaded machine are noisy: the load average is
printed, and the ratio is measured within one run; ``--stat min`` takes the fastest of the
repeats instead of the median (on a shared machine the least disturbed, closest to the cost
itself). Target (issue 11): the screen adds < 20 %.

False alarms (``--false-alarms N``): N clean 2-hour 100 Hz channels (``--samples``: of that many
samples instead, e.g. 36000 = 1 h at 10 Hz, where the stationarity test works on 16-sample blocks) of each kind (white,
white + flicker, white + random walk, flicker quantized at 8 LSB per sigma like the ADIS16405
gyro, and at 1 LSB per sigma like its accelerometer) are screened; the table gives the fraction
flagged by each check and by any. Design: at most ALPHA = 0.5 % per check, 2 % by any.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _load() -> str:
    try:
        return ", ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:  # pragma: no cover
        return "?"


def make_h5(path: Path, hours: float, fs: float = 100.0, seed: int = 1) -> int:
    """Write the six-channel benchmark recording (SI) as canonical HDF5, in chunks."""
    from inertia_cli.io import open_recording_writer
    from inertia_cli.model import ALL_CHANNELS

    n = int(round(hours * 3600 * fs))
    rng = np.random.default_rng(seed)
    level = {"gyro_x": 0.0, "gyro_y": 4.9e-5, "gyro_z": 5.4e-5, "accel_x": 0.0, "accel_y": 0.0, "accel_z": 9.80665}
    sd = {c: (5.8e-6 if c.startswith("gyro") else 2e-3) for c in ALL_CHANNELS}
    with open_recording_writer(path, ALL_CHANNELS, fs, force=True) as w:
        for s in range(0, n, 262_144):
            k = min(262_144, n - s)
            t = (s + np.arange(k)) / fs
            w.append(t, {c: level[c] + sd[c] * rng.standard_normal(k) for c in ALL_CHANNELS})
    return n


def cost(args: argparse.Namespace) -> None:
    from inertia_cli import api
    from inertia_cli.health import screen_recording
    from inertia_cli.io import read_recording

    folder = args.keep or Path(tempfile.mkdtemp(prefix="inertia-health-"))
    folder.mkdir(parents=True, exist_ok=True)
    files = [folder / f"health_{args.hours:g}h.h5"]
    if not files[0].exists():
        make_h5(files[0], args.hours)
    if args.csv:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from ingest import make_csv  # type: ignore[import-not-found]

        csv = folder / f"bench_{args.hours:g}h.csv"
        if not csv.exists():
            make_csv(csv, args.hours)
        files.append(csv)
    print(f"load average before: {_load()}")
    print(f"{args.stat} of {args.repeat} interleaved runs each")
    print(f"{'file':<22} {'info s (wall)':>14} {'+health s':>10} {'ratio':>7} {'info s (CPU)':>13} {'+health s':>10} {'ratio':>7}")
    for f in files:
        api.info(f, health=False)  # warm the page cache and the imports
        times: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
        for _ in range(args.repeat):
            for h in (False, True):
                w0, c0 = time.perf_counter(), time.process_time()
                api.info(f, health=h)
                times[h].append((time.perf_counter() - w0, time.process_time() - c0))
        stat = min if args.stat == "min" else statistics.median
        w = {h: stat(x[0] for x in v) for h, v in times.items()}
        c = {h: stat(x[1] for x in v) for h, v in times.items()}
        print(f"{f.name:<22} {w[False]:>14.3f} {w[True]:>10.3f} {w[True] / w[False] - 1:>+7.1%} "
              f"{c[False]:>13.3f} {c[True]:>10.3f} {c[True] / c[False] - 1:>+7.1%}")
    rec = read_recording(files[0])
    screen_recording(rec)
    t0 = time.process_time()
    screen_recording(rec)
    dt = time.process_time() - t0
    n = rec.n_samples * len(rec.channels)
    print(f"screen alone on {rec.n_samples:,} rows x {len(rec.channels)} channels in memory: {dt:.3f} s CPU "
          f"= {dt / n * 1e9:.1f} ns per sample")
    print(f"load average after: {_load()}")


def false_alarms(n_per_kind: int, n: int = 720_000) -> None:
    from inertia_cli.health import ALPHA, screen_recording
    from inertia_cli.model import Recording
    from inertia_cli.noise.model import NoiseModel
    from inertia_cli.noise.synth import synthesize_channel

    fs = 100.0
    nw = 1e-4
    sigma = nw * math.sqrt(fs)
    kinds = {
        "white": (NoiseModel.from_coefficients("gyro", N=nw)["gyro_x"], None),
        "flicker": (NoiseModel.from_coefficients("gyro", N=nw, B=nw / math.sqrt(30))["gyro_x"], None),
        "random walk": (NoiseModel.from_coefficients("gyro", N=nw, K=math.sqrt(3) * nw / 30)["gyro_x"], None),
        "8 LSB/sigma": (NoiseModel.from_coefficients("gyro", N=nw, B=nw / 10)["gyro_x"], sigma / 8),
        "1 LSB/sigma": (NoiseModel.from_coefficients("gyro", N=nw, B=nw / 10)["gyro_x"], sigma),
    }
    print(f"false alarms: {n_per_kind} clean channels of {n} samples per kind at 100 Hz; design {ALPHA:.1%} per check, "
          f"{4 * ALPHA:.0%} by any (load {_load()})")
    print(f"{'kind':<14} {'outliers':>9} {'steps':>7} {'non-stat':>9} {'runs':>6} {'any':>6}  (taus tested, s)")
    total = np.zeros(5)
    for k, (kind, (model, lsb)) in enumerate(kinds.items()):
        c = np.zeros(5)
        taus: tuple[float, ...] = ()
        for r in range(n_per_kind):
            x = synthesize_channel(model, n, fs, rng=np.random.default_rng([99, k, r])) + 3e-3
            if lsb is not None:
                x = np.round(x / lsb) * lsb
            h = screen_recording(Recording.from_uniform({"gyro_x": x}, fs)).channels["gyro_x"]
            f = np.array([h.outliers > 0, len(h.steps) > 0, not h.stationary, len(h.runs) > 0], dtype=float)
            c += np.append(f, float(f.any()))
            taus = tuple(s.tau_s for s in h.stationarity)
        total += c
        print(f"{kind:<14} " + " ".join(f"{v / n_per_kind:>{w}.1%}" for v, w in zip(c, (9, 7, 9, 6, 6)))
              + "  " + ", ".join(f"{t:g}" for t in taus))
    m = n_per_kind * len(kinds)
    print(f"{'all':<14} " + " ".join(f"{v / m:>{w}.1%}" for v, w in zip(total, (9, 7, 9, 6, 6))) + f"  ({m} channels)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=10.0)
    ap.add_argument("--keep", type=Path, default=None, help="folder to keep the recordings in (reused if present)")
    ap.add_argument("--csv", action="store_true", help="also time the 270 MB bench CSV")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--stat", choices=("median", "min"), default="median", help="statistic of the repeats")
    ap.add_argument("--false-alarms", type=int, default=0, metavar="N", help="N clean channels per kind instead")
    ap.add_argument("--samples", type=int, default=720_000, help="samples per false-alarm channel (default 2 h at 100 Hz)")
    args = ap.parse_args()
    if args.false_alarms:
        false_alarms(args.false_alarms, args.samples)
    else:
        cost(args)


if __name__ == "__main__":
    main()
