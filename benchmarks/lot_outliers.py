"""Benchmark: false-alarm rate and power of the lot outlier rule (``inertia_cli.lot.stats``).

Run from the repository root::

    python benchmarks/lot_outliers.py [--lots 20000] [--seed 1]

Each lot holds n clean sensors of one coefficient: true values theta_i ~ N(mu, tau^2) (tau the
sensor-to-sensor spread; 0 = every sensor has the same true model), measured x_i = theta_i +
s * e_i with e_i ~ N(0, 1), and each sensor reports a 68 % CI of half-width s * exp(0.1 * g_i),
g_i ~ N(0, 1) (a CI width that is itself estimated to about 10 %). ``robust_summary`` (the
function ``inertia qualify`` uses) judges every lot at the default threshold 3.5; the table
gives, per n and tau / s, the fraction of sensors flagged and of lots with at least one flag
(one coefficient; a lot report has one such test per channel and fitted term), for the rule
(robust spread floored by the CI half-widths, flags from MIN_LOT_SENSORS sensors on) and for
the previous rule (1.4826 MAD alone, from 3 sensors). The power rows add one sensor whose true
value is d * s (tau = 0) or d * tau (tau = 3 s) above the lot's and give the fraction of lots
in which it is flagged.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _lots(rng: np.random.Generator, n_lots: int, n: int, tau: float, planted: float | None) -> list[tuple]:
    theta = tau * rng.standard_normal((n_lots, n))
    if planted is not None:
        theta[:, 0] = planted
    x = 1.0 + 1e-3 * (theta + rng.standard_normal((n_lots, n)))  # s = 1e-3 around 1.0
    h = 1e-3 * np.exp(0.1 * rng.standard_normal((n_lots, n)))
    return [(x[k], h[k]) for k in range(n_lots)]


def _flags(lots: list[tuple], threshold: float, new: bool) -> np.ndarray:
    from inertia_cli.lot.stats import MAD_TO_SIGMA, robust_summary

    n = lots[0][0].size
    ids = [f"s{i:03d}" for i in range(n)]
    out = np.zeros((len(lots), n), dtype=bool)
    for k, (x, h) in enumerate(lots):
        if new:
            r = robust_summary(dict(zip(ids, x)), threshold, dict(zip(ids, h)))
            for o in r["outliers"]:
                out[k, ids.index(o["sensor"])] = True
        else:  # the previous rule: |x - median| > threshold * 1.4826 MAD, from 3 values, MAD > 0
            med = np.median(x)
            sig = MAD_TO_SIGMA * np.median(np.abs(x - med))
            if n >= 3 and sig > 0:
                out[k] = np.abs(x - med) > threshold * sig
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lots", type=int, default=20000, help="lots per cell")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threshold", type=float, default=3.5)
    args = ap.parse_args()
    from inertia_cli.lot.stats import MIN_LOT_SENSORS

    rng = np.random.default_rng(args.seed)
    sizes = (4, 5, 6, 8, 10, 20, 50)
    taus = (0.0, 1.0, 3.0, 100.0)
    print(f"false alarms, {args.lots} lots per cell, threshold {args.threshold:g}; "
          f"cells: sensors flagged / lots with a flag (rule: floor + n >= {MIN_LOT_SENSORS}; previous: MAD alone)")
    print(f"{'n':>3} " + " ".join(f"{'tau/s = ' + format(t, 'g'):>27}" for t in taus))
    print(f"{'':>3} " + " ".join(f"{'rule':>13} {'previous':>13}" for _ in taus))
    for n in sizes:
        cells = []
        for tau in taus:
            lots = _lots(rng, args.lots, n, tau, None)
            for new in (True, False):
                f = _flags(lots, args.threshold, new)
                cells.append(f"{f.mean():>6.2%}/{f.any(axis=1).mean():>6.2%}")
        print(f"{n:>3} " + " ".join(cells))
    print()
    print("power: one sensor planted d above the lot (fraction of lots in which it is flagged, rule)")
    ds = (3.0, 4.0, 5.0, 7.0, 10.0)
    print(f"{'n':>3} {'tau/s':>6} " + " ".join(f"{'d = ' + format(d, 'g'):>9}" for d in ds) + "   (d in s if tau = 0, else in tau)")
    for n in (5, 10, 20):
        for tau in (0.0, 3.0):
            row = []
            for d in ds:
                lots = _lots(rng, max(args.lots // 10, 500), n, tau, d * (tau if tau else 1.0))
                row.append(f"{_flags(lots, args.threshold, True)[:, 0].mean():>9.1%}")
            print(f"{n:>3} {tau:>6g} " + " ".join(row))


if __name__ == "__main__":
    main()
