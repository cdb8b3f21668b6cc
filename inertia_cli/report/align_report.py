"""Render alignment results: terminal text, and the paper-reproduction tables (markdown, CSV).

Render only: every number comes from :mod:`inertia_cli.ins`.
"""

from __future__ import annotations

import csv
import io
from typing import Any

from ..units import RAD_TO_DEG

__all__ = ["alignment_text", "reproduction_markdown", "rows_csv"]

_ORDER = ("roll", "pitch", "heading")


def _f(x: Any, fmt: str = "{:.1f}") -> str:
    return "-" if x is None else fmt.format(x)


def _deg(x: Any) -> str:
    if x is None:
        return "-"
    return f"{x:.4f}" if abs(x) >= 1e-4 else f"{x:.2e}"


def alignment_text(d: dict[str, Any]) -> str:
    """Human-readable summary of an ``inertia.alignment/1`` dictionary."""
    sc = d["scenario"]
    lines = [
        f"alignment simulation: {sc['runs']} run(s), seed {sc['seed']}, latitude {sc['lat_rad'] * RAD_TO_DEG:.3f} deg, "
        f"tube +/-{sc['tolerance_rad'] * RAD_TO_DEG:.4f} deg, t_max {sc['t_max_s']:g} s, noise {sc['noise']['kind']}"
        + (f" ({sc['noise'].get('color')}, level {sc['noise'].get('level')})" if sc["noise"]["kind"] == "color" else ""),
        f"steady-state window {sc['steady_window_s'][0]:g}-{sc['steady_window_s'][1]:g} s",
        "",
        f"{'aligner':<13} {'channel':<8} {'t_align median [s]':>19} {'p95 [s]':>8} {'95% CI median [s]':>19} {'censored':>9} "
        f"{'final mean [deg]':>17} {'final std [deg]':>16} {'steady std [deg]':>17}",
    ]
    for name, a in d["aligners"].items():
        for ch in _ORDER:
            c = a["channels"][ch]
            t = c["alignment_time_s"]
            ci = t["ci95_median"]
            med = _f(t["median"]) + ("+" if t["median_censored"] else "")
            lines.append(
                f"{name:<13} {ch:<8} {med:>19} {_f(t['p95']):>8} {('[' + _f(ci[0]) + ', ' + _f(ci[1]) + ']'):>19} "
                f"{t['censored']:>5}/{a['runs']:<3} {_deg(c['final_error_deg']['mean']):>17} {_deg(c['final_error_deg']['std']):>16} "
                f"{_deg(c['steady_state_deg']['std']):>17}"
            )
            if "alignment_time_from_stage2_s" in c:
                t2 = c["alignment_time_from_stage2_s"]
                lines.append(f"{'':<13} {'':<8} {('from stage 2: ' + _f(t2['median'])):>19} {_f(t2['p95']):>8}")
    lim = d["information_limit"]
    lines.append("")
    if lim["gyro_white_n_rad_rt_s"] > 0:
        lines.append(f"heading information limit N/(Omega cos L sqrt t), N = {lim['gyro_white_n_rad_rt_s']:.3e} rad/sqrt(s):")
        for name, a in lim["aligners"].items():
            lines.append(
                f"  {name:<13} limit {_deg(a['limit_deg'])} deg at t = {a['gyrocompassing_time_s']:.0f} s, achieved std "
                f"{_deg(a['achieved_std_deg'])} deg (x{_f(a['ratio'], '{:.1f}')})"
            )
    else:
        lines.append("heading information limit: no white gyro noise in this scenario")
    lines.append("'+' after a median: the median run did not align by t_max (censored).")
    return "\n".join(lines) + "\n"


def reproduction_markdown(d: dict[str, Any]) -> str:
    """Tables 2 and 3 of the paper beside ours, as markdown."""
    out = [
        "# Paper reproduction: Tables 2 and 3",
        "",
        f"{d['runs']} Monte Carlo run(s) per case, seed {d['seed']}. Ours / paper. Choices: "
        + "; ".join(f"{k}: {v}" for k, v in d["notes"].items())
        + ".",
        "",
        "## Table 2: alignment time [s] (median; `+n` = n runs censored at 900 s)",
        "",
        "| noise | aligner | pitch (upsilon) | roll (gamma) | heading (psi) | heading from t = 0 |",
        "|---|---|---|---|---|---|",
    ]
    for r in d["table2"]:
        cells = []
        for ch in ("pitch", "roll", "heading"):
            cen = f" +{r[f'{ch}_censored']}" if r[f"{ch}_censored"] else ""
            cells.append(f"{_f(r[f'{ch}_s'])}{cen} / {r[f'{ch}_paper_s']:g}")
        t0 = _f(r.get("heading_from_t0_s")) if r["aligner"] == "two-stage" else cells[2].split(" /")[0]
        out.append(f"| {r['noise']} | {r['aligner']} | " + " | ".join(cells) + f" | {t0} |")
    out += [
        "",
        "## Table 3: steady-state std and mean [deg] (window 700-900 s, total over runs)",
        "",
        "| aligner | noise | std pitch | std roll | std heading | mean pitch | mean roll | mean heading |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in d["table3"]:
        cells = [f"{_deg(r[f'std_{c}_deg'])} / {_deg(r[f'std_{c}_paper_deg'])}" for c in ("pitch", "roll", "heading")]
        cells += [f"{_deg(r[f'mean_{c}_deg'])} / {_deg(r[f'mean_{c}_paper_deg'])}" for c in ("pitch", "roll", "heading")]
        out.append(f"| {r['aligner']} | {r['noise']} | " + " | ".join(cells) + " |")
    out += ["", "## The paper's findings, checked on our numbers", ""]
    out += [f"- [{'x' if ok else ' '}] {name}" for name, ok in d["checks"].items()]
    return "\n".join(out) + "\n"


def rows_csv(rows: list[dict[str, Any]]) -> str:
    """Rows (dicts with the same keys) as CSV text."""
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0].keys()), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return buf.getvalue()
