"""Benchmark: 1000 Monte Carlo runs of 900 s, all three aligners, noise from a NoiseModel.

Run from the repository root: ``python benchmarks/align.py [--runs N] [--t-max-s T]
[--aligner all|both|...] [--split]``. Targets: issue 5, both aligners x 600 s under 20 s;
issue 12, all three aligners (two-stage, optimization, kalman) x 900 s under 30 s. Prints the
wall time of the noise synthesis + aligners + metrics + bound, the load, and the headline
results; ``--split`` also times each aligner alone in the same process (ratios on a loaded
machine are more telling than absolute times).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from inertia_cli.ins.scenario import NoiseSpec, Scenario  # noqa: E402
from inertia_cli.ins.simulate import CHANNELS, simulate_alignment  # noqa: E402
from inertia_cli.noise.model import NoiseModel  # noqa: E402
from inertia_cli.units import DEG_TO_RAD, DPH_TO_RAD_S, RAD_TO_DEG, RTHOUR_TO_RTS  # noqa: E402


def fog_model() -> NoiseModel:
    """Navigation-grade FOG + servo accelerometer ("physical" preset of the design note, section 7)."""
    gyro = NoiseModel.from_coefficients(
        "gyro", N=5e-4 * DEG_TO_RAD / RTHOUR_TO_RTS, B=1e-3 * DPH_TO_RAD_S, K=1e-4 * DPH_TO_RAD_S / RTHOUR_TO_RTS
    )
    accel = NoiseModel.from_coefficients("accel", N=1e-5, B=1e-5)
    return NoiseModel(channels={**gyro.channels, **accel.channels}, sample_rate_hz=None, duration_s=None,
                      source="benchmarks/align.py FOG preset")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--t-max-s", type=float, default=900.0)
    ap.add_argument("--aligner", default="all")
    ap.add_argument("--split", action="store_true", help="also time each aligner alone")
    args = ap.parse_args()
    sc = Scenario(runs=args.runs, t_max_s=args.t_max_s, aligner=args.aligner,
                  noise=NoiseSpec(kind="model", model=fog_model()))
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    res = simulate_alignment(sc, seed=1)
    res.to_dict()  # verdicts and the bound (cached after the Kalman aligner's recursion)
    wall = time.perf_counter() - t0
    print(f"align benchmark: {args.runs} runs x {args.t_max_s:g} s at {sc.sample_rate_hz:g} Hz, aligners "
          f"{', '.join(sc.aligners)}, NoiseModel (FOG preset): {wall:.2f} s wall ({os.cpu_count()} CPUs, load "
          f"{load0:.1f} before, {os.getloadavg()[0]:.1f} after)")
    if args.split:
        for name in sc.aligners:
            t1 = time.perf_counter()
            simulate_alignment(Scenario(runs=args.runs, t_max_s=args.t_max_s, aligner=name,  # type: ignore[arg-type]
                                        noise=sc.noise), seed=1)
            print(f"  {name:<13} alone: {time.perf_counter() - t1:.2f} s")
    for name, ar in res.aligners.items():
        parts = []
        for ch in CHANNELS:
            ts = ar.time_summary(ch)
            parts.append(f"{ch} median {ts.median_s:.1f} s (censored {ts.censored})")
        std = ar.steady_std_rad() * RAD_TO_DEG
        print(f"  {name:<13} " + ", ".join(parts) + f"; steady std [deg] {std.round(5).tolist()}")


if __name__ == "__main__":
    main()
