"""Benchmark of `inertia qualify`: a lot of 20 recordings of 1 h at 100 Hz, six channels, each
qualified with a 100-run Monte Carlo alignment prediction; wall time with 1 and 2 workers.

    python benchmarks/qualify.py [--sensors 20] [--duration-s 3600] [--rate-hz 100] [--runs 100]
                                 [--workers 1,2] [--keep DIR]

The recordings are synthesized once (not timed) from a tactical-grade model with sensor-to-sensor
spread, written as HDF5, then `api.qualify` is timed for each worker count. It also checks that
the summaries are identical across worker counts. Prints a small table; timings on a shared
machine are noisy (the load average is printed with them).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from inertia_cli import api  # noqa: E402
from inertia_cli.io import write_hdf5  # noqa: E402
from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term  # noqa: E402
from inertia_cli.noise.synth import synthesize_recording  # noqa: E402
from inertia_cli.report.json import dumps_json  # noqa: E402
from inertia_cli.units import DEG_TO_RAD, DPH_TO_RAD_S, RTHOUR_TO_RTS, UG_TO_M_S2  # noqa: E402

SPEC = """
name = "benchmark lot"
[gyro]
N_max_deg_rt_h = 0.01
B_max_deg_h = 0.1
[accel]
N_max_ug_rt_hz = 100
B_max_ug = 50
[quality]
min_duration_s = 1800
[alignment]
runs = {runs}
[alignment.two-stage]
heading_p95_s_max = 900
[alignment.optimization]
heading_p95_s_max = 600
"""


def make_lot(folder: Path, n: int, duration_s: float, rate_hz: float, seed: int = 2026) -> None:
    rng = np.random.default_rng(seed)
    for i, ss in enumerate(np.random.SeedSequence(seed).spawn(n)):
        spread = lambda: float(np.exp(0.1 * rng.standard_normal()))  # noqa: E731
        chans = {}
        for ax in "xyz":
            chans[f"gyro_{ax}"] = ChannelNoise("gyro", {
                "N": Term(0.003 * DEG_TO_RAD / RTHOUR_TO_RTS * spread()),
                "B": Term(0.02 * DPH_TO_RAD_S * spread()),
                "K": Term(0.05 * DPH_TO_RAD_S / RTHOUR_TO_RTS * spread())})
            chans[f"accel_{ax}"] = ChannelNoise("accel", {
                "N": Term(30 * UG_TO_M_S2 * spread()), "B": Term(10 * UG_TO_M_S2 * spread())})
        rec = synthesize_recording(NoiseModel(chans), duration_s, rate_hz, rng=np.random.default_rng(ss),
                                   lat_rad=45 * DEG_TO_RAD)
        write_hdf5(rec, folder / f"sensor{i:02d}.h5")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sensors", type=int, default=20)
    ap.add_argument("--duration-s", type=float, default=3600.0)
    ap.add_argument("--rate-hz", type=float, default=100.0)
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--keep", type=Path, default=None, help="keep the synthesized lot in this folder")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = a.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        if not any(folder.glob("*.h5")):
            make_lot(folder, a.sensors, a.duration_s, a.rate_hz)
        spec = folder / "spec.toml"
        spec.write_text(SPEC.format(runs=a.runs))
        print(f"lot: {a.sensors} x {a.duration_s:g} s at {a.rate_hz:g} Hz, 6 channels "
              f"(synthesized in {time.perf_counter() - t0:.1f} s); {a.runs} Monte Carlo runs per sensor; "
              f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
        texts = {}
        for w in [int(x) for x in a.workers.split(",")]:
            t0 = time.perf_counter()
            summary = api.qualify([folder], spec, seed=1, workers=w, keep_curves=False)
            dt = time.perf_counter() - t0
            texts[w] = dumps_json(summary)
            c = summary["counts"]
            print(f"workers={w}: {dt:8.1f} s wall ({dt / a.sensors:.2f} s per sensor); "
                  f"{c['pass']} pass, {c['marginal']} marginal, {c['fail']} fail, {c['error']} error; "
                  f"load average {os.getloadavg()[0]:.2f}")
        if len(set(texts.values())) > 1:
            import difflib

            (w0, t0_), (w1, t1_) = list(texts.items())[:2]
            diff = [l for l in difflib.unified_diff(t0_.splitlines(), t1_.splitlines(), lineterm="", n=0)
                    if l[:1] in "+-" and not l.startswith(("+++", "---"))]
            print(f"WARNING: summaries differ between worker counts ({len(diff)} lines), e.g.:")
            print("\n".join(diff[:12]))
        else:
            print("summaries identical across worker counts")


if __name__ == "__main__":
    main()
