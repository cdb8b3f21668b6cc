"""Generate the small example recordings in ``fixtures/recordings/`` (seeded, reproducible).

Run from the repository root::

    python scripts/make_fixtures.py [--force]

Each file is a sensor at rest, level and north-pointing, at latitude LAT_DEG, with the axis
convention of ``docs/conventions.md`` (sensor x East, y North, z Up): the gyros read the Earth
rate ``[0, Omega cos L, Omega sin L]`` and the accelerometers ``[0, 0, +g]`` (g = 9.80665 m/s^2),
plus a small constant bias and white noise at the level of the stated sensor grade. White noise
of IEEE 952 coefficient N [unit/sqrt(s)] has per-sample standard deviation N * sqrt(fs)
(``docs/conventions.md``, "Power spectral density").

Files (total well under 2 MB):

``static_imu_bench.csv``
    Navigation-grade IMU, 100 Hz, 120 s, bench units: ``time_s``, gyros in deg/h, accels in g
    (bracket units in the header), comma separated, two metadata comment lines.
``static_imu.h5``
    Same sensor grade, another 120 s (independent noise), canonical HDF5 layout in SI units.
``single_axis_gyro.csv``
    A tactical-grade single-axis gyro on the vertical axis (``gyro_z[deg/s]``), 200 Hz, 60 s,
    no time column (read it with ``--rate 200``).
``example_fog_imu.h5``
    The README's main-job example: a high-grade FOG IMU, 1 h at 10 Hz, canonical HDF5, with
    white noise AND bias instability (flicker) from the team synthesizer
    (``inertia_cli.noise.synth``), so that the fit sees N and B and the alignment prediction is
    meaningful: gyro N 0.0002 deg/sqrt(h), B 0.002 deg/h; accel N 5 ug/sqrt(Hz), B 1 ug.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from inertia_cli.constants import G0_M_S2, OMEGA_IE_RAD_S  # noqa: E402
from inertia_cli.io import open_recording_writer  # noqa: E402
from inertia_cli.io.output import atomic_write_text  # noqa: E402
from inertia_cli.model import RecordingMeta  # noqa: E402
from inertia_cli.units import DEG_TO_RAD, DPH_TO_RAD_S, G_TO_M_S2, RAD_S_TO_DPH, RTHOUR_TO_RTS, UG_TO_M_S2  # noqa: E402

#: Master seed of all fixtures; each file gets its own spawned stream.
SEED = 20261212
#: Latitude of the simulated test bench [deg] (north).
LAT_DEG = 48.0
OUT = ROOT / "fixtures" / "recordings"

# navigation grade: ARW 0.002 deg/sqrt(h), VRW 20 ug/sqrt(Hz); biases 0.01 deg/h, 50 ug
NAV_ARW_RAD_RTS = 0.002 * DEG_TO_RAD / RTHOUR_TO_RTS
NAV_VRW_M_S2_RTHZ = 20.0 * UG_TO_M_S2
NAV_GYRO_BIAS_RAD_S = np.array([0.01, -0.008, 0.012]) * DPH_TO_RAD_S
NAV_ACCEL_BIAS_M_S2 = np.array([50.0, -30.0, 40.0]) * UG_TO_M_S2
# tactical grade single-axis gyro: ARW 0.05 deg/sqrt(h), bias 1 deg/h
TAC_ARW_RAD_RTS = 0.05 * DEG_TO_RAD / RTHOUR_TO_RTS
TAC_BIAS_RAD_S = 1.0 * DPH_TO_RAD_S


def static_imu(rng: np.random.Generator, n: int, fs: float) -> dict[str, np.ndarray]:
    """Six channels [rad/s, m/s^2] of a level, north-pointing nav-grade IMU at rest."""
    lat = LAT_DEG * DEG_TO_RAD
    w_true = np.array([0.0, OMEGA_IE_RAD_S * np.cos(lat), OMEGA_IE_RAD_S * np.sin(lat)])
    f_true = np.array([0.0, 0.0, G0_M_S2])
    gyro = w_true + NAV_GYRO_BIAS_RAD_S + NAV_ARW_RAD_RTS * np.sqrt(fs) * rng.standard_normal((n, 3))
    accel = f_true + NAV_ACCEL_BIAS_M_S2 + NAV_VRW_M_S2_RTHZ * np.sqrt(fs) * rng.standard_normal((n, 3))
    out = {}
    for i, ax in enumerate("xyz"):
        out[f"gyro_{ax}"] = gyro[:, i]
        out[f"accel_{ax}"] = accel[:, i]
    return out


def write_bench_csv(path: Path, rng: np.random.Generator, force: bool) -> None:
    fs, n = 100.0, 12_000
    ch = static_imu(rng, n, fs)
    lines = [
        "# sensor_id: NAV-IMU-0042",
        f"# attributes: {{\"latitude_deg\": {LAT_DEG}, \"grade\": \"navigation\", \"generator\": \"scripts/make_fixtures.py\"}}",
        "time_s,gyro_x[deg/h],gyro_y[deg/h],gyro_z[deg/h],accel_x[g],accel_y[g],accel_z[g]",
    ]
    g = {k: v * RAD_S_TO_DPH for k, v in ch.items() if k.startswith("gyro")}
    a = {k: v / G_TO_M_S2 for k, v in ch.items() if k.startswith("accel")}
    for i in range(n):
        lines.append(
            f"{i / fs:.2f},"
            + ",".join(f"{g[f'gyro_{ax}'][i]:.6f}" for ax in "xyz")
            + ","
            + ",".join(f"{a[f'accel_{ax}'][i]:.9f}" for ax in "xyz")
        )
    atomic_write_text(path, "\n".join(lines) + "\n", force=force)


def write_canonical_h5(path: Path, rng: np.random.Generator, force: bool) -> None:
    fs, n = 100.0, 12_000
    ch = static_imu(rng, n, fs)
    meta = RecordingMeta(
        sensor_id="NAV-IMU-0042",
        lot="LOT-2026-A",
        serial="0042",
        source="scripts/make_fixtures.py",
        input_units={k: ("rad/s" if k.startswith("gyro") else "m/s^2") for k in ch},
        attributes={"latitude_deg": LAT_DEG, "grade": "navigation"},
    )
    order = ["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"]
    with open_recording_writer(path, order, fs, meta=meta, force=force) as w:
        w.append(np.arange(n) / fs, {k: ch[k] for k in order})


def write_single_axis_csv(path: Path, rng: np.random.Generator, force: bool) -> None:
    fs, n = 200.0, 12_000
    lat = LAT_DEG * DEG_TO_RAD
    rate = OMEGA_IE_RAD_S * np.sin(lat) + TAC_BIAS_RAD_S + TAC_ARW_RAD_RTS * np.sqrt(fs) * rng.standard_normal(n)
    deg_s = rate / DEG_TO_RAD
    text = "gyro_z[deg/s]\n" + "\n".join(f"{v:.7f}" for v in deg_s) + "\n"
    atomic_write_text(path, text, force=force)


#: README example: high-grade FOG IMU (IEEE 952 coefficients in display units).
FOG_GYRO_N_DEG_RTH, FOG_GYRO_B_DPH = 0.0002, 0.002
FOG_ACCEL_N_UG_RTHZ, FOG_ACCEL_B_UG = 5.0, 1.0


def write_example_fog_h5(path: Path, rng: np.random.Generator, force: bool) -> None:
    from inertia_cli.noise.model import NoiseModel
    from inertia_cli.noise.synth import synthesize_recording
    from inertia_cli.units import DEG_RTH_TO_RAD_RTS

    fs, duration_s = 10.0, 3600.0
    model = NoiseModel.merge(
        NoiseModel.from_coefficients("gyro", N=FOG_GYRO_N_DEG_RTH * DEG_RTH_TO_RAD_RTS, B=FOG_GYRO_B_DPH * DPH_TO_RAD_S),
        NoiseModel.from_coefficients("accel", N=FOG_ACCEL_N_UG_RTHZ * UG_TO_M_S2, B=FOG_ACCEL_B_UG * UG_TO_M_S2),
    )
    rec = synthesize_recording(model, duration_s, fs, rng=rng, lat_rad=LAT_DEG * DEG_TO_RAD)
    order = ["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"]
    bias = dict(zip(order, [*NAV_GYRO_BIAS_RAD_S * 0.1, *NAV_ACCEL_BIAS_M_S2 * 0.2]))
    meta = RecordingMeta(
        sensor_id="FOG-IMU-0007",
        lot="LOT-2026-B",
        serial="0007",
        source="scripts/make_fixtures.py",
        input_units={k: ("rad/s" if k.startswith("gyro") else "m/s^2") for k in order},
        attributes={"latitude_deg": LAT_DEG, "grade": "navigation (high-grade FOG)"},
    )
    with open_recording_writer(path, order, fs, meta=meta, force=force) as w:
        w.append(rec.time_s, {k: rec.channels[k] + bias[k] for k in order})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--force", action="store_true", help="overwrite existing fixtures")
    ap.add_argument("--out", type=Path, default=OUT, help=f"output folder (default {OUT.relative_to(ROOT)})")
    args = ap.parse_args()
    make_all(args.out, force=args.force)
    for p in sorted(args.out.iterdir()):
        print(f"{p}  {p.stat().st_size / 1024:.0f} KiB")


def make_all(out: Path, *, force: bool = False) -> None:
    """Write the four fixtures into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(SEED).spawn(4)]
    write_bench_csv(out / "static_imu_bench.csv", streams[0], force)
    write_canonical_h5(out / "static_imu.h5", streams[1], force)
    write_single_axis_csv(out / "single_axis_gyro.csv", streams[2], force)
    write_example_fog_h5(out / "example_fog_imu.h5", streams[3], force)


if __name__ == "__main__":
    main()
