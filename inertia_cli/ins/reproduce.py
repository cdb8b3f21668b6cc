"""Reproduction of the paper's Tables 2 and 3 (``inertia reproduce paper``).

Set-up: initial errors pitch 4, roll 4, heading -4 deg; tube +/- 0.05 deg; FOG gyro 1e-3 deg/h
and accelerometer 1e-5 m/s^2 noise in the paper normalisation (per-sample driving std at
10 Hz, :class:`~inertia_cli.ins.scenario.NoiseSpec`); no noise and the five colours; both
aligners with their documented defaults; latitude 45 deg; 900 s runs; steady state over
700-900 s. Two-stage heading times are counted from the start of gyrocompassing (the paper's
266 s fits that reading; the time from t = 0 is reported too).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..units import RAD_TO_DEG
from .scenario import NoiseSpec, Scenario
from .simulate import CHANNELS, AlignmentResult, simulate_alignment

__all__ = ["CASES", "PAPER_TABLE2_S", "PAPER_TABLE3_DEG", "PaperReproduction", "reproduce_paper", "write_reproduction", "DEFAULT_SEED"]

#: Noise cases in the paper's row order.
CASES: tuple[str, ...] = ("none", "white", "pink", "red", "blue", "violet")
#: Fixed root seed of the reproduction (results are repeatable).
DEFAULT_SEED = 20261212
ALIGNER_KEYS = {"two-stage": "TS", "optimization": "O"}

#: Paper Table 2, alignment time [s]: case -> aligner -> (pitch/upsilon, roll/gamma, heading/psi).
PAPER_TABLE2_S: dict[str, dict[str, tuple[float, float, float]]] = {
    "none": {"two-stage": (238, 241, 266), "optimization": (61, 48, 130)},
    "white": {"two-stage": (276, 292, 291), "optimization": (82, 57, 152)},
    "pink": {"two-stage": (303, 362, 300), "optimization": (92, 68, 180)},
    "red": {"two-stage": (363, 433, 308), "optimization": (220, 220, 280)},
    "blue": {"two-stage": (272, 274, 298), "optimization": (94, 67, 153)},
    "violet": {"two-stage": (274, 291, 299), "optimization": (106, 70, 160)},
}
#: Paper Table 3 [deg]: case -> aligner -> (std pitch, roll, heading, mean pitch, roll, heading); None = "-".
PAPER_TABLE3_DEG: dict[str, dict[str, tuple[float | None, ...]]] = {
    "none": {"two-stage": (None, None, None, 0.01, 0.03, -0.03), "optimization": (None, None, None, 0.008, 0.004, 0.015)},
    "white": {"two-stage": (0.015, 0.016, 0.015, 0.02, 0.01, -0.02), "optimization": (0.02, 0.019, 0.023, 0.007, 0.008, -0.01)},
    "pink": {"two-stage": (0.032, 0.031, 0.03, 0.03, 0.02, -0.01), "optimization": (0.041, 0.04, 0.042, 0.01, 0.01, -0.01)},
    "red": {"two-stage": (0.29, 0.32, 0.21, -0.1, -0.12, -0.24), "optimization": (0.31, 0.27, 0.29, 0.011, -0.013, -0.01)},
    "blue": {"two-stage": (0.021, 0.019, 0.018, 0.02, 0.01, -0.01), "optimization": (0.02, 0.018, 0.019, 0.01, 0.01, -0.017)},
    "violet": {"two-stage": (0.020, 0.019, 0.019, 0.02, 0.01, -0.03), "optimization": (0.017, 0.018, 0.018, 0.004, 0.005, -0.01)},
}


def paper_scenario(case: str, runs: int, seed: int) -> Scenario:
    """The paper's set-up for one noise case."""
    noise = NoiseSpec() if case == "none" else NoiseSpec(kind="color", color=case, level=1.0)
    return Scenario(runs=runs, seed=seed, noise=noise, t_max_s=900.0, steady_window_s=(700.0, 900.0))


@dataclass(frozen=True)
class PaperReproduction:
    """Results of every case; rows of Tables 2 and 3 with the paper's numbers beside ours."""

    runs: int
    seed: int
    results: dict[str, AlignmentResult]

    def table2(self) -> list[dict[str, Any]]:
        """One row per (case, aligner): median alignment time per channel [s], ours and paper."""
        rows = []
        for case, res in self.results.items():
            for name, ar in res.aligners.items():
                row: dict[str, Any] = {"noise": case, "aligner": name}
                for i, ch in enumerate(CHANNELS):
                    ts = ar.heading_time_from_stage2() if (ch == "heading" and name == "two-stage") else ar.time_summary(ch)
                    row[f"{ch}_s"] = ts.median_s
                    row[f"{ch}_censored"] = ts.censored
                    row[f"{ch}_paper_s"] = PAPER_TABLE2_S[case][name][i]
                if name == "two-stage":
                    row["heading_from_t0_s"] = ar.time_summary("heading").median_s
                    start = ar.extra["stage2_start_s"]
                    row["stage2_start_s"] = float(np.median(start[np.isfinite(start)])) if np.isfinite(start).any() else None
                rows.append(row)
        return rows

    def table3(self) -> list[dict[str, Any]]:
        """One row per (aligner, case): steady-state std and mean per channel [deg], ours and paper."""
        rows = []
        for name in ("two-stage", "optimization"):
            for case, res in self.results.items():
                ar = res.aligners[name]
                std = ar.steady_std_rad() * RAD_TO_DEG
                mean = ar.window_mean_rad.mean(axis=0) * RAD_TO_DEG
                paper = PAPER_TABLE3_DEG[case][name]
                row: dict[str, Any] = {"aligner": name, "noise": case}
                for i, ch in enumerate(CHANNELS):
                    row[f"std_{ch}_deg"] = float(std[i])
                    row[f"std_{ch}_paper_deg"] = paper[i]
                for i, ch in enumerate(CHANNELS):
                    row[f"mean_{ch}_deg"] = float(mean[i])
                    row[f"mean_{ch}_paper_deg"] = paper[3 + i]
                rows.append(row)
        return rows

    def checks(self) -> dict[str, bool]:
        """The paper's qualitative findings, evaluated on our numbers."""
        t2 = {(r["noise"], r["aligner"]): r for r in self.table2()}
        t3 = {(r["noise"], r["aligner"]): r for r in self.table3()}
        out: dict[str, bool] = {}
        out["optimization faster than two-stage in every channel (no noise)"] = all(
            t2[("none", "optimization")][f"{c}_s"] < t2[("none", "two-stage")][f"{c}_s"] for c in CHANNELS
        )
        out["no-noise times within 20 % of the paper"] = all(
            abs(t2[("none", a)][f"{c}_s"] / t2[("none", a)][f"{c}_paper_s"] - 1) <= 0.2 for a in ALIGNER_KEYS for c in CHANNELS
        )
        if all(case in self.results for case in CASES):
            for a in ALIGNER_KEYS:
                out[f"{a}: red has the largest heading std"] = all(
                    t3[("red", a)]["std_heading_deg"] >= t3[(c, a)]["std_heading_deg"] for c in CASES
                )
                out[f"{a}: heading std red > 5 x pink > white"] = (
                    t3[("red", a)]["std_heading_deg"] > 5 * t3[("pink", a)]["std_heading_deg"]
                    and t3[("pink", a)]["std_heading_deg"] > t3[("white", a)]["std_heading_deg"]
                )
                out[f"{a}: red has the longest (or censored) heading time"] = all(
                    (t2[("red", a)]["heading_s"] or 0) >= (t2[(c, a)]["heading_s"] or 0) for c in CASES
                )
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": "inertia.paper-reproduction/1",
            "runs": self.runs,
            "seed": self.seed,
            "notes": {
                "latitude_deg": 45.0,
                "heading_time_two_stage": "counted from the start of gyrocompassing (hand-over at 250 s); heading_from_t0_s also given",
                "noise_level": "per-sample driving std at 10 Hz: gyro 1e-3 deg/h, accelerometer 1e-5 m/s^2 (Kasdin, Q_d = level^2)",
                "steady_window_s": [700.0, 900.0],
                "time_statistic": "median over runs of the enter-and-stay time; censored runs counted at 900 s",
            },
            "table2": self.table2(),
            "table3": self.table3(),
            "checks": self.checks(),
            "results": {case: res.to_dict() for case, res in self.results.items()},
        }


def reproduce_paper(*, runs: int = 30, seed: int | None = None, progress: Any = None,
                    cases: tuple[str, ...] = CASES) -> PaperReproduction:
    """Run the paper's set-up for each noise case through both aligners.

    Parameters
    ----------
    runs : int
        Monte Carlo runs per case (the same seed, hence the same actuator streams, in every case).
    seed : int, optional
        Root seed (default :data:`DEFAULT_SEED`).
    """
    seed = DEFAULT_SEED if seed is None else int(seed)
    results = {}
    for case in cases:
        results[case] = simulate_alignment(paper_scenario(case, runs, seed), progress=progress)
    return PaperReproduction(runs=runs, seed=seed, results=results)


def reproduction_files(folder: str | Path, cases: tuple[str, ...] = CASES) -> list[Path]:
    """The files :func:`write_reproduction` writes into ``folder``."""
    out = Path(folder)
    names = ["tables.md", "table2.csv", "table3.csv", "reproduction.json"] + [f"transients_{c}.png" for c in cases]
    return [out / n for n in names]


def write_reproduction(rep: PaperReproduction, folder: str | Path, *, force: bool = False) -> list[Path]:
    """Write ``tables.md``, ``table2.csv``, ``table3.csv``, ``reproduction.json`` and one
    ``transients_<case>.png`` per case into the folder ``folder``, atomically
    (:func:`~inertia_cli.io.output.atomic_output_dir`): an existing non-empty folder is refused
    without ``force`` and replaced as a whole with it; a failure leaves ``folder`` as it was.
    Returns the paths of the files in ``folder``."""
    from ..io.output import atomic_output_dir
    from ..report.align_plot import plot_transients
    from ..report.align_report import reproduction_markdown, rows_csv
    from ..report.json import dumps_json

    out = Path(folder)
    d = rep.to_dict()
    texts = {"tables.md": reproduction_markdown(d), "table2.csv": rows_csv(d["table2"]),
             "table3.csv": rows_csv(d["table3"]), "reproduction.json": dumps_json(d)}
    with atomic_output_dir(out, force=force) as tmp:
        for name, text in texts.items():
            (tmp / name).write_text(text, encoding="utf-8")
        for case, res in rep.results.items():
            plot_transients(res, tmp / f"transients_{case}.png", title=f"paper set-up, noise: {case} ({rep.runs} runs)")
    return reproduction_files(out, tuple(rep.results))
