"""Helpers for the io tests: realistic static-IMU data written as CSV text."""

from __future__ import annotations

import numpy as np

#: Earth rate at 48 deg N in deg/h, per axis (x East, y North, z Up)
EARTH_DPH = np.array([0.0, 15.041067 * np.cos(np.radians(48)), 15.041067 * np.sin(np.radians(48))])


def static_table(n: int = 300, seed: int = 7) -> dict[str, np.ndarray]:
    """Bench-unit columns of a level IMU at rest: time [s] at 100 Hz, gyros [deg/h], accels [g]."""
    rng = np.random.default_rng(seed)
    cols = {"time_s": np.arange(n) / 100.0}
    for i, ax in enumerate("xyz"):
        cols[f"gyro_{ax}"] = EARTH_DPH[i] + 1.2 * rng.standard_normal(n)
    for i, ax in enumerate("xyz"):
        cols[f"accel_{ax}"] = (1.0 if ax == "z" else 0.0) + 2e-4 * rng.standard_normal(n)
    return cols


def csv_text(cols: dict[str, np.ndarray], header: list[str] | None = None, sep: str = ",") -> str:
    names = header or list(cols)
    rows = [sep.join(names)]
    arrays = list(cols.values())
    for i in range(len(arrays[0])):
        rows.append(sep.join(repr(float(a[i])) for a in arrays))
    return "\n".join(rows) + "\n"


BENCH_HEADER = ["time_s"] + [f"gyro_{a}[deg/h]" for a in "xyz"] + [f"accel_{a}[g]" for a in "xyz"]
