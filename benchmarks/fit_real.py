"""Issue 9 acceptance numbers on the real sensors in ../shared/data/real (prints tables).

- ADIS16405 units 2 and 3 (raw recordings): per channel the fitted coefficients, the ratio of
  the model's ADEV (as synth/predict use it: upper bounds at their bounds) to the measured one
  at the octave taus from 0.02 s to T/30 (median, min, max), the same for synthesized records
  (``--seeds`` records, seeds 100 * unit + k; one record's ADEV at T/30 scatters by about
  16 %): the median over seeds of the per-record median ratio, the median over seeds of each
  record's [min, max], and the share of seeds whose every tau is within [0.6, 1.6]; gyro B
  against the floor read-off (min ADEV beyond 10 s / 0.664,
  over all taus and over 10 s..T/10), and the adequacy verdict with its discrepancy floor.
- NavChip (avar package table): per axis the joint fit, the avlr recipe applied to the fitted
  model, and both against the published pooled avlr values; the model/table ratio.
- imu_utils curves (xsens, gx4, 16448): model/curve ratio for tau >= 10/rate up to T/30.

Run from the repository root: ``python benchmarks/fit_real.py [--seeds 20] [--only adis]``.
Prints the load average and the wall and CPU time.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from inertia_cli.io import read_recording  # noqa: E402
from inertia_cli.io.allan_table import read_allan_table  # noqa: E402
from inertia_cli.noise.allan import deviations_from_phase, phase_from_rates  # noqa: E402
from inertia_cli.noise.fit import fit_noise_model  # noqa: E402
from inertia_cli.noise.synth import synthesize_recording  # noqa: E402
from inertia_cli.noise.taus import tau_grid  # noqa: E402
from inertia_cli.units import to_display  # noqa: E402

REAL = next((p / "data" / "real" for p in (ROOT.parent / "shared", Path("/work/shared")) if (p / "data" / "real").is_dir()), None)
ADIS_COLUMNS = "gyro_x=gx_deg_s,gyro_y=gy_deg_s,gyro_z=gz_deg_s,accel_x=ax_g,accel_y=ay_g,accel_z=az_g"
AVLR = {"gyro": {"N": 5.945877e-05, "Q": 7.208553e-06, "K": 3.062325e-05}, "accel": {"N": 5.233402e-04, "K": 6.422082e-05}}
SCALES = {"gyro": {"Q": range(1, 5), "N": range(6, 9), "K": range(10, 14)}, "accel": {"N": range(1, 7), "K": range(14, 17)}}


def octave_adev(rec):  # type: ignore[no-untyped-def]
    fs, n = rec.sample_rate_hz, rec.n_samples
    m = tau_grid("octave", n, fs, "oadev")
    names = list(rec.channel_names)
    dev, _ = deviations_from_phase(phase_from_rates([rec.channels[c] for c in names], 1 / fs), 1 / fs, m, "oadev")
    return m / fs, {c: dev[:, i] for i, c in enumerate(names)}


def coeffs(ch) -> str:  # type: ignore[no-untyped-def]
    out = []
    for t in "QNBKR":
        term = ch.terms[t]
        if term.status == "absent":
            continue
        v, u = to_display(ch.kind, t, term.value)
        jb = getattr(term, "joint_bound", None)
        if term.status == "upper-bound" and jb is not None and jb < term.value:
            vj, _ = to_display(ch.kind, t, jb)
            out.append(f"{t}<{v:.3g}({vj:.3g})")
        else:
            out.append(f"{t}{'<' if term.status == 'upper-bound' else '='}{v:.3g}")
    return " ".join(out)


def adis(n_seeds: int) -> None:
    print("== ADIS16405: model ADEV / measured, octave taus 0.02 s .. T/30 ==")
    print(f"{'unit':<5}{'channel':<9}{'coefficients (display units)':<48}{'model med [min,max]':<24}"
          f"{f'{n_seeds} synth med [min,max] in':<30}{'B/floor all, <=T/10':<20}verdict")
    for unit in (2, 3):
        rec = read_recording(REAL / f"adis16405_imu{unit}.csv.gz", columns=ADIS_COLUMNS, gyro_unit="deg/s",
                             accel_unit="g")
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = fit_noise_model(rec)
        dt = time.perf_counter() - t0
        tau, meas = octave_adev(rec)
        sel = (tau >= 0.02 - 1e-12) & (tau <= rec.duration_s / 30)
        syn_r: dict[str, list[np.ndarray]] = {c: [] for c in model.channels}
        for k in range(n_seeds):
            seed = 100 + unit if n_seeds == 1 else 100 * unit + k
            syn_rec = synthesize_recording(model, rec.duration_s, rec.sample_rate_hz, rng=np.random.default_rng(seed),
                                           noise_only=True)
            _, syn = octave_adev(syn_rec)
            for c in model.channels:
                syn_r[c].append(syn[c][sel] / meas[c][sel])
        for name, ch in model.channels.items():
            r = ch.adev(tau[sel]) / meas[name][sel]
            rs_all = np.array(syn_r[name])
            within = np.mean(np.all((rs_all >= 0.6) & (rs_all <= 1.6), axis=1))
            syn_txt = (f"{np.median(np.median(rs_all, axis=1)):.3f} [{np.median(rs_all.min(axis=1)):.2f},"
                       f"{np.median(rs_all.max(axis=1)):.2f}] {100 * within:.0f}%")
            bf = ""
            if ch.kind == "gyro":
                f_all = meas[name][tau > 10].min() / 0.664
                f_t10 = meas[name][(tau > 10) & (tau <= rec.duration_s / 10)].min() / 0.664
                bf = f"{ch.value('B') / f_all:.2f}, {ch.value('B') / f_t10:.2f} ({ch.terms['B'].status[0]})"
            a = ch.adequacy
            caution = " caution" if a.get("caution") else ""
            print(f"{unit:<5}{name:<9}{coeffs(ch):<48}{np.median(r):.3f} [{r.min():.2f},{r.max():.2f}]".ljust(86)
                  + syn_txt.ljust(30) + f"{bf:<20}{a['verdict']}{caution}"
                  f" (delta {100 * a['delta_avar']:.3g} %)")
        print(f"     fit time, 6 channels (Allan included): {dt:.2f} s")


def recipe(term: str, tau: np.ndarray, sig: np.ndarray) -> float:
    if term == "N":
        return math.exp(np.mean(np.log(sig) + 0.5 * np.log(tau)))
    if term == "Q":
        return math.exp(np.mean(np.log(sig) + np.log(tau))) / math.sqrt(3)
    return math.sqrt(3) * math.exp(np.mean(np.log(sig) - 0.5 * np.log(tau)))


def navchip() -> None:
    print("\n== NavChip (avar table, 250 Hz, n = 3,105,250): fit / pooled avlr, avlr recipe on the fitted model / avlr ==")
    cols = "gyro_x=Gyro. X,gyro_y=Gyro. Y,gyro_z=Gyro. Z,accel_x=Accel. X,accel_y=Accel. Y,accel_z=Accel. Z"
    tab = read_allan_table(REAL / "navchip_av.csv", columns=cols, rate_hz=250)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = fit_noise_model(tab)
    for name, ch in model.channels.items():
        tc = tab.channels[name]
        madev = ch.adev(tc.tau_s)
        parts = []
        for t, sc in SCALES[ch.kind].items():
            idx = np.array(list(sc)) - 1
            parts.append(f"{t}: fit {ch.terms[t].value:.3g} ({ch.terms[t].value / AVLR[ch.kind][t]:.2f}{'<' if ch.terms[t].status == 'upper-bound' else ''})"
                         f" recipe {recipe(t, tc.tau_s[idx], madev[idx]) / AVLR[ch.kind][t]:.2f}")
        r = madev / tc.adev
        sel = tc.tau_s <= tc.n_samples / 250 / 30
        print(f"{name:<9}" + " | ".join(parts) + f" | B {ch.value('B'):.3g} | ratio med {np.median(r):.3f}, "
              f"[{r[sel].min():.2f},{r[sel].max():.2f}] up to T/30 | {ch.adequacy['verdict']} (delta "
              f"{100 * ch.adequacy['delta_avar']:.3g} %)")
    ks = [model.channels[c].terms["K"].value for c in ("accel_x", "accel_y", "accel_z")]
    print(f"accel K geometric mean / avlr: {math.exp(np.mean(np.log(ks))) / AVLR['accel']['K']:.2f} "
          f"({', '.join(model.channels[c].terms['K'].status for c in ('accel_x', 'accel_y', 'accel_z'))})")


def imu_utils() -> None:
    print("\n== imu_utils curves: model / curve for tau >= 10/rate (median; [min, max] up to T/30) ==")
    spec = {"xsens": (100.0, 524287), "gx4": (1 / 0.002017963589, 1049530), "16448": (200.0, 524288)}
    cols = ",".join([f"gyro_{a}=gyr_{a}_adev_deg_h" for a in "xyz"] + [f"accel_{a}=acc_{a}_adev_m_s2" for a in "xyz"])
    for sensor, (fs, m_max) in spec.items():
        n = 2 * m_max
        tab = read_allan_table(REAL / f"imu_utils_{sensor}_adev.csv", columns=cols, gyro_unit="deg/h", rate_hz=fs,
                               samples=n)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = fit_noise_model(tab)
        row = []
        for name, ch in model.channels.items():
            tc = tab.channels[name]
            r = ch.adev(tc.tau_s) / tc.adev
            s10 = tc.tau_s >= 10 / fs
            sel = s10 & (tc.tau_s <= n / fs / 30)
            row.append(f"{name} {np.median(r[s10]):.2f} [{r[sel].min():.2f},{r[sel].max():.2f}] {ch.adequacy['verdict'][0]}")
        print(f"{sensor:<6}" + " | ".join(row))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="synthesized records per ADIS unit (1: seed 100 + unit)")
    ap.add_argument("--only", choices=("adis", "navchip", "imu_utils"), default=None)
    args = ap.parse_args()
    if REAL is None:
        sys.exit("../shared/data/real not found")
    print(f"load average at start: {os.getloadavg()}")
    t_wall, t_cpu = time.perf_counter(), os.times()
    if args.only in (None, "adis"):
        adis(args.seeds)
    if args.only in (None, "navchip"):
        navchip()
    if args.only in (None, "imu_utils"):
        imu_utils()
    c = os.times()
    print(f"\nwall {time.perf_counter() - t_wall:.1f} s, CPU (user+sys) {c.user - t_cpu.user + c.system - t_cpu.system:.1f} s;"
          f" load average at end: {os.getloadavg()}")
