"""Benchmark of ``inertia fit`` (issue 4).

1. Fit time for six channels of a 3-hour 400 Hz recording (4.32e6 samples per channel),
   including the overlapping Allan computation at the octave taus (target: < 5 s).
2. Synthesis throughput of the team synthesizer for N + B + K (target: >= 10 M samples/s
   per channel).

Run from the repository root: ``python benchmarks/fit.py [--repeat 3]``. Prints the best and
median of the repeats; timings on a shared machine are noisy, so the load average is printed.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from inertia_cli.noise.fit import fit_noise_model  # noqa: E402
from inertia_cli.noise.model import NoiseModel  # noqa: E402
from inertia_cli.noise.synth import synthesize_channel, synthesize_recording  # noqa: E402
from inertia_cli.units import DEG_RTH_TO_RAD_RTS, DPH_RTH_TO_RAD_S_RTS, DPH_TO_RAD_S, UG_TO_M_S2  # noqa: E402


def _model() -> NoiseModel:
    g = NoiseModel.from_coefficients("gyro", N=0.005 * DEG_RTH_TO_RAD_RTS, B=0.02 * DPH_TO_RAD_S,
                                     K=0.002 * DPH_RTH_TO_RAD_S_RTS)
    a = NoiseModel.from_coefficients("accel", N=3e-4, B=20 * UG_TO_M_S2, K=2e-6)
    return NoiseModel.merge(g, a)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--rate", type=float, default=400.0)
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}, cores: {os.cpu_count()}")
    model = _model()
    rec = synthesize_recording(model, args.hours * 3600, args.rate, rng=np.random.default_rng(1), noise_only=True)
    n = rec.n_samples
    import warnings

    warnings.simplefilter("ignore")  # adequacy warnings are not timed output
    import inspect

    # the PSD pass (line search, cross-check; issue 10) is on by default where it exists
    if "cross_check" in inspect.signature(fit_noise_model).parameters:
        variants = {"Allan fit only (no line search, no PSD cross-check)": {"line_alpha": None, "cross_check": False},
                    "default fit (with the PSD line search and cross-check)": {}}
    else:
        variants = {"Allan fit": {}}
    first = next(iter(variants.values()))
    t0 = time.perf_counter()
    fit_noise_model(rec, **first)  # first call in this process: numba cache load, EDF tables, spectral grids
    print(f"{next(iter(variants))}, first call in a fresh process (caches cold): {time.perf_counter() - t0:.2f} s")
    for label, kw in variants.items():
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            fitted = fit_noise_model(rec, **kw)
            times.append(time.perf_counter() - t0)
        print(f"{label}, 6 channels x {n} samples ({args.hours:g} h at {args.rate:g} Hz), Allan included: "
              f"best {min(times):.2f} s, median {np.median(times):.2f} s (target < 5 s)")
    ch = fitted.channels["gyro_x"]
    print("  gyro_x:", {k: (f"{ch.terms[k].value:.3g}", ch.terms[k].status) for k in "NBK"},
          "truth:", {k: f"{model.channels['gyro_x'].value(k):.3g}" for k in "NBK"})

    noise = model.channels["gyro_x"]
    synthesize_channel(noise, 1 << 16, args.rate, rng=np.random.default_rng(0))  # warm-up
    rates = []
    for r in range(args.repeat):
        t0 = time.perf_counter()
        synthesize_channel(noise, n, args.rate, rng=np.random.default_rng(r), include_bias=False)
        rates.append(n / (time.perf_counter() - t0))
    print(f"synthesis N + B + K, {n} samples per channel: best {max(rates) / 1e6:.1f} M samples/s, "
          f"median {np.median(rates) / 1e6:.1f} M samples/s (target >= 10)")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
