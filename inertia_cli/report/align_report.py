"""Render alignment results: terminal text, and the paper-reproduction tables (markdown, CSV).

Render only: every number comes from :mod:`inertia_cli.ins`.
"""

from __future__ import annotations

import csv
import io
from typing import Any

from ..units import RAD_TO_DEG

__all__ = ["alignment_text", "reproduction_markdown", "rows_csv", "verdict_rows", "verdict_text", "verdict_summary"]

_ORDER = ("roll", "pitch", "heading")


def _f(x: Any, fmt: str = "{:.1f}") -> str:
    return "-" if x is None else fmt.format(x)


def _deg(x: Any) -> str:
    if x is None:
        return "-"
    return f"{x:.4f}" if abs(x) >= 1e-4 else f"{x:.2e}"


def _time_pair(t: dict[str, Any]) -> str:
    med = _f(t.get("median")) + ("+" if t.get("median_censored") else "")
    p95 = _f(t.get("p95")) + ("+" if t.get("p95_censored") else "")
    return f"{med} / {p95}"


def verdict_rows(d: dict[str, Any]) -> list[dict[str, Any]]:
    """The verdict table of an ``inertia.alignment/1`` dict: one row per aligner and channel,
    the bound's rows first (``aligner = "optimal (bound)"``). Keys: aligner, channel, verdict,
    time (median / p95 [s], ``+`` = censored), final_rms_deg (the bound: its std), x_tube,
    x_bound, dominant (with the coefficient), dominant_short (without), reason."""
    tol = d["scenario"]["tolerance_rad"] * RAD_TO_DEG
    rows: list[dict[str, Any]] = []
    bound = d.get("bound")
    if bound:
        for ch in _ORDER:
            b = bound["channels"][ch]
            dom = b.get("dominant_term") or {}
            rows.append({"aligner": "optimal (bound)", "channel": ch, "verdict": b["verdict"],
                         "time": f"{_f(b.get('time_median_s'))} / {_f(b.get('time_p95_s'))}",
                         "final_rms_deg": b["std_deg"], "x_tube": b["std_deg"] / tol, "x_bound": 1.0,
                         "dominant": _dominant(dom), "dominant_short": _dominant(dom, True), "reason": b["reason"]})
    for name, a in d["aligners"].items():
        for ch in _ORDER:
            c = a["channels"][ch]
            rms = c["final_error_deg"].get("rms")
            rows.append({"aligner": name, "channel": ch, "verdict": c.get("verdict", "-"),
                         "time": _time_pair(c["alignment_time_s"]), "final_rms_deg": rms,
                         "x_tube": None if rms is None else rms / tol, "x_bound": c.get("bound_ratio"),
                         "dominant": _dominant(c.get("dominant_term") or {}),
                         "dominant_short": _dominant(c.get("dominant_term") or {}, True), "reason": c.get("reason", "")})
    return rows


def _dominant(dom: dict[str, Any], short: bool = False) -> str:
    if not dom:
        return "-"
    share = dom.get("share")
    text = (dom.get("name") or dom["description"]) if short else dom["description"]
    return text + ("" if share is None else f" ({100 * share:.0f} %)")


def verdict_summary(alignment: dict[str, Any] | None) -> str:
    """One line per sensor for lot tables: the channels each aligner does not achieve."""
    if not alignment or not alignment.get("aligners"):
        return "not predicted"
    parts = []
    for name, a in alignment["aligners"].items():
        bad = [ch for ch in ("roll", "pitch", "heading") if a["channels"][ch].get("verdict") == "not achievable"]
        parts.append(f"{name}: " + (", ".join(bad) + " not achievable" if bad else "aligned"))
    return "; ".join(parts)


def verdict_text(d: dict[str, Any]) -> str:
    """The verdict first: per aligner and channel aligned or not, time, final error against
    the tube and the bound, the dominant noise term; then the reasons of what failed."""
    sc = d["scenario"]
    tol = sc["tolerance_rad"] * RAD_TO_DEG
    conf = 100 * sc.get("confidence", 0.95)
    rows = verdict_rows(d)
    head = (f"VERDICT (aligned: at least {conf:.0f} % of the {sc['runs']} run(s) enter the +/-{tol:g} deg tube and "
            f"stay in it until t_max = {sc['t_max_s']:g} s; bound: an optimal estimator with this noise model)")
    cols = ["aligner", "channel", "verdict", "time median / p95 [s]", "final RMS [deg]", "x tube", "x bound",
            "dominant noise term"]
    cells = [[r["aligner"], r["channel"], r["verdict"].upper() if r["verdict"] == "not achievable" else r["verdict"],
              r["time"], _deg(r["final_rms_deg"]), _f(r["x_tube"], "{:.2f}"), _f(r["x_bound"], "{:.2f}"),
              r["dominant"]] for r in rows]
    widths = [max(len(str(x)) for x in col) for col in zip(cols, *cells)]
    fmt = lambda r: "  ".join(str(x).ljust(w) for x, w in zip(r, widths)).rstrip()  # noqa: E731
    out = [head, fmt(cols)] + [fmt(c) for c in cells]
    bad = [r for r in rows if r["verdict"] == "not achievable"]
    if bad:
        out.append("why not:")
        out += [f"  {r['aligner']} {r['channel']}: {r['reason']}" for r in bad]
    out.append("(bound row: time = when an optimal aligner is inside the tube with probability 50 % / 95 %; "
               "final RMS = its std at t_max; x bound: against the bound of the aligner's own information set "
               "(optimization: geo-held, gyros read); '+' = the quantile falls on runs not aligned by t_max)")
    return "\n".join(out) + "\n"


def alignment_text(d: dict[str, Any]) -> str:
    """Human-readable summary of an ``inertia.alignment/1`` dictionary: the verdict first
    (:func:`verdict_text`), then the statistics."""
    sc = d["scenario"]
    lines = [verdict_text(d),
        f"alignment simulation: {sc['runs']} run(s), seed {sc['seed']}, latitude {sc['lat_rad'] * RAD_TO_DEG:.3f} deg, "
        f"tube +/-{sc['tolerance_rad'] * RAD_TO_DEG:.4f} deg, t_max {sc['t_max_s']:g} s, noise {sc['noise']['kind']}"
        + (f" ({sc['noise'].get('color')}, level {sc['noise'].get('level')})" if sc["noise"]["kind"] == "color" else ""),
        f"steady-state window {sc['steady_window_s'][0]:g}-{sc['steady_window_s'][1]:g} s",
        "",
        f"{'aligner':<13} {'channel':<8} {'t_align median [s]':>19} {'p95 [s]':>8} {'95% CI median [s]':>19} {'censored':>9} "
        f"{'final mean [deg]':>17} {'final std [deg]':>16} {'final RMS [deg]':>16} {'steady std [deg]':>17}",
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
                f"{_deg(c['final_error_deg'].get('rms')):>16} {_deg(c['steady_state_deg']['std']):>17}"
            )
            if "alignment_time_from_stage2_s" in c:
                t2 = c["alignment_time_from_stage2_s"]
                lines.append(f"{'':<13} {'':<8} {('from stage 2: ' + _f(t2['median'])):>19} {_f(t2['p95']):>8}")
    bound = d.get("bound")
    if bound:
        t = bound["curve"]["t_s"]
        marks = [x for x in (10.0, 60.0, 300.0) if x < t[-1]] + [t[-1]]
        idx = [min(range(len(t)), key=lambda i: abs(t[i] - m)) for m in marks]
        lines.append("")
        lines.append(f"bound (optimal estimator, {bound['model']['states']} states), std [deg] at "
                     + ", ".join(f"{t[i]:g} s" for i in idx) + ":")
        for ch in _ORDER:
            lines.append(f"  {ch:<8} " + "  ".join(_deg(bound["curve"][ch][i]) for i in idx))
    lim = d["information_limit"]
    lines.append("")
    if lim["gyro_white_n_rad_rt_s"] > 0:
        lines.append("special case, white gyro noise only (no bound once the noise is coloured): heading limit "
                     f"N/(Omega cos L sqrt t), N = {lim['gyro_white_n_rad_rt_s']:.3e} rad/sqrt(s):")
        for name, a in lim["aligners"].items():
            lines.append(
                f"  {name:<13} limit {_deg(a['limit_deg'])} deg at t = {a['gyrocompassing_time_s']:.0f} s, achieved std "
                f"{_deg(a['achieved_std_deg'])} deg (x{_f(a['ratio'], '{:.1f}')}), final RMS "
                f"{_deg(a.get('achieved_rms_deg'))} deg (x{_f(a.get('ratio_rms'), '{:.1f}')})"
            )
    else:
        lines.append("white-noise heading limit (special case): no white gyro noise in this scenario")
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
