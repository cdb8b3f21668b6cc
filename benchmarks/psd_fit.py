"""Benchmark of the PSD fit (issue 10): six channels of 3 h at 400 Hz (target: < 3 s).

Rows (best and median of the repeats, wall clock and process CPU time):

1. ``spectral pass``: the one chunked pass over the recording (multiscale PSD, line detector,
   mean and slope of every channel; :func:`inertia_cli.noise.spectral_pass.spectra_of_recording`).
2. ``PSD fit``: the log-PSD regression of every channel with profile intervals and bounds
   (:func:`inertia_cli.noise.fit.psd.fit_channel_spectrum`).
3. ``spectral pass + PSD fit``: the PSD fit proper (target < 3 s).
4. ``fit_noise_model(method="psd")``: the same plus the octave Allan points and the adequacy
   check that ``inertia fit --method psd`` adds.
5. ``fit_noise_model()`` (default): the Allan fit, lines passed to it, and the PSD fit for the
   cross-check.

Run from the repository root: ``python benchmarks/psd_fit.py [--repeat 3]``. The machine is
shared, so the load average is printed; CPU time is the steadier number.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from inertia_cli.noise.fit import fit_noise_model  # noqa: E402
from inertia_cli.noise.fit.psd import fit_channel_spectrum  # noqa: E402
from inertia_cli.noise.model import NoiseModel  # noqa: E402
from inertia_cli.noise.spectral_pass import spectra_of_recording  # noqa: E402
from inertia_cli.noise.synth import synthesize_recording  # noqa: E402
from inertia_cli.units import DEG_RTH_TO_RAD_RTS, DPH_RTH_TO_RAD_S_RTS, DPH_TO_RAD_S, UG_TO_M_S2  # noqa: E402


def _model() -> NoiseModel:
    g = NoiseModel.from_coefficients("gyro", N=0.005 * DEG_RTH_TO_RAD_RTS, B=0.02 * DPH_TO_RAD_S,
                                     K=0.002 * DPH_RTH_TO_RAD_S_RTS)
    a = NoiseModel.from_coefficients("accel", N=3e-4, B=20 * UG_TO_M_S2, K=2e-6)
    return NoiseModel.merge(g, a)


def _time(fn, repeat):  # type: ignore[no-untyped-def]
    wall, cpu = [], []
    out = None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return out, wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--rate", type=float, default=400.0)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    rec = synthesize_recording(_model(), args.hours * 3600.0, args.rate, rng=np.random.default_rng(10),
                               noise_only=True)
    names = list(rec.channel_names)
    # warm-up: imports and the cached model spectra (one-off costs of a first call)
    warm = spectra_of_recording(rec, names[:1])
    fit_channel_spectrum(warm[names[0]], kind="gyro")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{len(names)} channels x {rec.n_samples} samples ({args.hours:g} h at {args.rate:g} Hz); "
          f"load average {load:.2f} on {os.cpu_count()} cores; repeat {args.repeat}")
    spectra, w1, c1 = _time(lambda: spectra_of_recording(rec, names), args.repeat)

    def fits():  # type: ignore[no-untyped-def]
        return {n: fit_channel_spectrum(s, kind=n.split("_")[0]) for n, s in spectra.items()}

    _, w2, c2 = _time(fits, args.repeat)
    _, w4, c4 = _time(lambda: fit_noise_model(rec, method="psd"), args.repeat)
    _, w5, c5 = _time(lambda: fit_noise_model(rec), args.repeat)
    rows = [
        ("spectral pass", w1, c1),
        ("PSD fit (6 channels)", w2, c2),
        ("spectral pass + PSD fit", [a + b for a, b in zip(w1, w2)], [a + b for a, b in zip(c1, c2)]),
        ('fit_noise_model(method="psd")', w4, c4),
        ("fit_noise_model() default (Allan + lines + cross-check)", w5, c5),
    ]
    print(f"| {'step':<56} | wall best [s] | wall median [s] | CPU best [s] |")
    print(f"|{'-' * 58}|---------------|-----------------|--------------|")
    for name, w, c in rows:
        print(f"| {name:<56} | {min(w):13.2f} | {float(np.median(w)):15.2f} | {min(c):12.2f} |")


if __name__ == "__main__":
    main()
