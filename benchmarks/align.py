"""Benchmark: 1000 Monte Carlo runs of 600 s, both aligners, noise from a NoiseModel.

Run from the repository root: ``python benchmarks/align.py [--runs N] [--t-max-s T]``.
Target (issue 5): under 20 s on the development machine. Prints the wall time of the noise
synthesis + both aligners + metrics, and the headline results.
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
    ap.add_argument("--t-max-s", type=float, default=600.0)
    args = ap.parse_args()
    sc = Scenario(runs=args.runs, t_max_s=args.t_max_s, noise=NoiseSpec(kind="model", model=fog_model()))
    t0 = time.perf_counter()
    res = simulate_alignment(sc, seed=1)
    wall = time.perf_counter() - t0
    print(f"align benchmark: {args.runs} runs x {args.t_max_s:g} s at {sc.sample_rate_hz:g} Hz, both aligners, "
          f"NoiseModel (FOG preset): {wall:.2f} s wall ({os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f})")
    for name, ar in res.aligners.items():
        parts = []
        for ch in CHANNELS:
            ts = ar.time_summary(ch)
            parts.append(f"{ch} median {ts.median_s:.1f} s (censored {ts.censored})")
        std = ar.steady_std_rad() * RAD_TO_DEG
        print(f"  {name:<13} " + ", ".join(parts) + f"; steady std [deg] {std.round(5).tolist()}")


if __name__ == "__main__":
    main()
