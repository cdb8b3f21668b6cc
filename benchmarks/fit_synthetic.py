"""Bias and 68 % coverage of the Allan fit on exact-model synthetic data (issue 9 acceptance).

Survey s. 6.2 case: 6 h at 100 Hz, N = 2e-3, B = 5e-4, K = 3e-5 (SI), synthesized by the team
synthesizer (exact expected AVAR at every tau), overlapping AVAR at the octave taus, fitted by
``fit_avar``. Prints per term the mean and sd of estimate/truth, the standard error of the
mean, the share of seeds whose 68 % interval holds the truth, and how often the term is
``fitted``. Works on any checkout with ``noise.fit.fit_avar(tau, avar, m, n)``: run it from
that checkout's root, ``python benchmarks/fit_synthetic.py [--seeds 60] [--first 1000]``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from inertia_cli.noise.allan import allan_deviation  # noqa: E402
from inertia_cli.noise.fit import fit_avar  # noqa: E402
from inertia_cli.noise.model import NoiseModel  # noqa: E402
from inertia_cli.noise.synth import synthesize_channel  # noqa: E402
from inertia_cli.noise.taus import tau_grid  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=60)
    ap.add_argument("--first", type=int, default=1000, help="first SeedSequence entropy")
    ap.add_argument("--hours", type=float, default=6.0)
    ap.add_argument("--rate", type=float, default=100.0)
    args = ap.parse_args()
    print(f"load average: {os.getloadavg()}; code: {Path(__file__).resolve().parents[1]}")
    truth = dict(N=2e-3, B=5e-4, K=3e-5)
    fs, n = args.rate, int(args.hours * 3600 * args.rate)
    m = tau_grid("octave", n, fs, "oadev")
    ch = NoiseModel.from_coefficients("gyro", **truth)["gyro_x"]
    ratio: dict[str, list[float]] = {k: [] for k in truth}
    inside: dict[str, list[bool]] = {k: [] for k in truth}
    fitted: dict[str, int] = {k: 0 for k in truth}
    t_fit = 0.0
    for s in range(args.first, args.first + args.seeds):
        y = synthesize_channel(ch, n, fs, rng=np.random.default_rng(s), include_bias=False)
        dev, _ = allan_deviation(y, fs, m)
        t0 = time.perf_counter()
        fit = fit_avar(m / fs, dev**2, m, n)
        t_fit += time.perf_counter() - t0
        for k, v in truth.items():
            ratio[k].append(fit.value[k] / v)
            lo, hi = fit.ci68[k] if fit.ci68[k] is not None else (math.nan, math.nan)
            inside[k].append(bool(lo <= v <= hi))
            fitted[k] += fit.status[k] == "fitted"
    print(f"{args.seeds} seeds, {args.hours:g} h at {fs:g} Hz, {m.size} octave taus; mean fit time "
          f"{1000 * t_fit / args.seeds:.0f} ms")
    print(f"{'term':<5}{'mean ratio':>11}{'sd':>8}{'se(mean)':>10}{'68% cover':>11}{'fitted':>8}")
    for k in truth:
        r = np.array(ratio[k])
        print(f"{k:<5}{r.mean():>11.4f}{r.std(ddof=1):>8.4f}{r.std(ddof=1) / math.sqrt(r.size):>10.4f}"
              f"{np.mean(inside[k]):>11.2f}{fitted[k]:>8d}")
    print(f"pooled 68 % coverage: {np.mean([inside[k] for k in truth]):.3f}")


if __name__ == "__main__":
    main()
