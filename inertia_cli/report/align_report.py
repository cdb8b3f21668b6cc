"""Render alignment results: terminal text, and the paper-reproduction tables (markdown, CSV).

Render only: every number comes from :mod:`inertia_cli.ins`.
"""

from __future__ import annotations

import csv
import io
from typing import Any

from ..ins.verdict import ratio_text
from ..units import RAD_TO_DEG

__all__ = ["alignment_text", "reproduction_markdown", "rows_csv", "verdict_rows", "verdict_text", "verdict_summary",
           "verdict_header", "bound_sets", "VERDICT_LEGEND", "angle_text",
           "tube_ratio_text"]

_ORDER = ("roll", "pitch", "heading")


def _f(x: Any, fmt: str = "{:.1f}") -> str:
    return "-" if x is None else fmt.format(x)


def _deg(x: Any) -> str:
    """The paper tables' angle format (``reproduce paper``; its output is kept unchanged)."""
    if x is None:
        return "-"
    return f"{x:.4f}" if abs(x) >= 1e-4 else f"{x:.2e}"


def _time_pair(t: dict[str, Any]) -> str:
    med = _f(t.get("median")) + ("+" if t.get("median_censored") else "")
    p95 = _f(t.get("p95")) + ("+" if t.get("p95_censored") else "")
    return f"{med} / {p95}"


def angle_text(x: Any) -> str:
    """An angle in a verdict or statistics table: at least 3 significant figures."""
    if x is None:
        return "-"
    if x == 0 or abs(x) >= 1000:
        return f"{x:.0f}"
    text = f"{x:#.4g}"  # keep trailing zeros: 0.0008200, not 0.00082
    return text[:-1] if text.endswith(".") else text


def _short(dom: dict[str, Any] | None) -> str:
    """"east gyro rate random walk (45 %)" (the name, :func:`~inertia_cli.ins.error_model.noise_term_name`)."""
    from ..ins.bound import share_text

    if not dom:
        return "-"
    share = dom.get("share")
    return (dom.get("name") or dom.get("description") or dom.get("source", "?")) + (
        "" if share is None else f" ({share_text(share)})")


def _zero_cell(c: dict[str, Any], bound: bool) -> str:
    z = c.get("unseen_zero")
    if not z or z.get("verdict") is None:
        return "-"
    if bound:
        return f"{z['verdict']} {angle_text(z.get('std_deg'))}"
    return f"{z['verdict']} {angle_text(z.get('final_rms_deg'))} ({z.get('runs')} runs)"


def bound_sets(d: dict[str, Any]) -> list[dict[str, Any]]:
    """The bound dicts of an ``inertia.alignment/1`` dict: torqued, then geo-held if present."""
    return [b for b in (d.get("bound"), d.get("bound_geo_held")) if b]


def _bound_label(b: dict[str, Any]) -> str:
    return b.get("label") or f"bound ({b.get('information', 'torqued')})"


def verdict_rows(d: dict[str, Any]) -> list[dict[str, Any]]:
    """The verdict table of an ``inertia.alignment/1`` dict: one row per aligner and channel,
    the bounds' rows first (``aligner = "bound (torqued)"``, and ``"bound (geo-held)"`` when
    the optimization aligner ran). Keys: aligner, is_bound, channel, verdict, limited_by, time
    (median / p95 [s], ``+`` = censored), final_rms_deg (the bound: its std), x_tube, x_bound
    (None when the bound is numerically zero), dominant (bound budget, with the coefficient),
    dominant_short (bound budget, name and share), dominant_mc (Monte Carlo re-runs, heading,
    or "-"), unseen_zero (the verdict and value with the unseen terms at zero, or "-"), driven
    (the words when driven by unseen terms, else None), reason."""
    tol = d["scenario"]["tolerance_rad"] * RAD_TO_DEG
    rows: list[dict[str, Any]] = []
    for bound in bound_sets(d):
        for ch in _ORDER:
            b = bound["channels"][ch]
            dom = b.get("dominant_term") or {}
            rows.append({"aligner": _bound_label(bound), "is_bound": True, "channel": ch, "verdict": b["verdict"],
                         "limited_by": b.get("limited_by"),
                         "time": f"{_f(b.get('time_median_s'))} / {_f(b.get('time_p95_s'))}",
                         "final_rms_deg": b["std_deg"], "x_tube": b["std_deg"] / tol,
                         "x_bound": None if b.get("degenerate") else 1.0,
                         "dominant": _dominant(dom), "dominant_short": _short(dom), "dominant_mc": "-",
                         "unseen_zero": _zero_cell(b, True), "driven": b.get("driven_by_unseen"),
                         "reason": b["reason"]})
    for name, a in d["aligners"].items():
        for ch in _ORDER:
            c = a["channels"][ch]
            rms = c["final_error_deg"].get("rms")
            rows.append({"aligner": name, "is_bound": False, "channel": ch, "verdict": c.get("verdict", "-"),
                         "limited_by": c.get("limited_by"),
                         "time": _time_pair(c["alignment_time_s"]), "final_rms_deg": rms,
                         "x_tube": None if rms is None else rms / tol, "x_bound": c.get("bound_ratio"),
                         "dominant": _dominant(c.get("dominant_term") or {}),
                         "dominant_short": _short(c.get("dominant_term")),
                         "dominant_mc": _short(c.get("dominant_term_mc")) if c.get("dominant_term_mc") else "-",
                         "unseen_zero": _zero_cell(c, False), "driven": c.get("driven_by_unseen"),
                         "reason": c.get("reason", "")})
    return rows


def _dominant(dom: dict[str, Any], short: bool = False) -> str:
    if not dom:
        return "-"
    if short:
        return _short(dom)
    from ..ins.bound import share_text

    share = dom.get("share")
    return dom["description"] + ("" if share is None else f" ({share_text(share)})")


#: The legend under the verdict table (text and report).
VERDICT_LEGEND = (
    "(NOT ACHIEVABLE: the sensor is the limit, the bound itself is outside the tube. NOT ALIGNED: the aligner is the "
    "limit, the bound of its hardware is inside the tube. Bound rows: the optimal estimator with this noise model, "
    "time = in the tube with probability 50 % / 95 %, final RMS = its std at t_max; x bound: against the bound of "
    "the aligner's own hardware, '-' when that bound is numerically zero (no sensor noise). Dominant: 'bound budget' "
    "= largest share of the optimal estimator's variance at t_max (the initial error when it barely improves on "
    "it); 'MC re-runs' = largest share of this aligner's heading variance with the Monte Carlo re-run one term "
    "(all axes) at a time. '+' = the quantile falls on runs not aligned by t_max.)")


def tube_ratio_text(x: Any) -> str:
    """A multiple of the tube: two decimals, whole numbers from 100."""
    return "-" if x is None else (f"{x:.2f}" if x < 100 else f"{x:.0f}")


def _not_passed(verdict: str) -> bool:
    return verdict in ("not aligned", "not achievable")


def verdict_summary(alignment: dict[str, Any] | None) -> str:
    """One line per sensor for lot tables: the channels each aligner does not align, split into
    sensor-limited (not achievable) and aligner-limited (not aligned)."""
    if not alignment or not alignment.get("aligners"):
        return "not predicted"
    parts = []
    for name, a in alignment["aligners"].items():
        groups = []
        for word, why in (("not achievable", "sensor-limited"), ("not aligned", "aligner-limited")):
            bad = [ch for ch in _ORDER if a["channels"][ch].get("verdict") == word]
            if bad:
                groups.append(f"{', '.join(bad)} {word} ({why})")
        parts.append(f"{name}: " + ("; ".join(groups) if groups else "aligned"))
    return " | ".join(parts)


def verdict_header(d: dict[str, Any]) -> list[str]:
    """The lines above the verdict table: the rule, then what the first screen must say about
    the noise model (a POOR fit; terms the record could not see)."""
    sc = d["scenario"]
    tol = sc["tolerance_rad"] * RAD_TO_DEG
    conf = 100 * sc.get("confidence", 0.95)
    out = [f"VERDICT (aligned: at least {conf:.0f} % of the {sc['runs']} run(s) enter the +/-{tol:g} deg tube and "
           f"stay in it until t_max = {sc['t_max_s']:g} s)"]
    out += [f"WARNING: {w}" for w in d.get("warnings") or []]
    un = d.get("unseen") or {}
    if un.get("policy") == "zero" and un.get("terms"):
        out.append(f"NOTE: terms the record could not see ({', '.join(un['terms'])}) are ignored (--unseen zero): "
                   "these verdicts are the optimistic end of the range")
    elif un.get("policy") == "bound" and un.get("terms"):
        out.append(f"NOTE: terms the record could not see ({', '.join(un['terms'])}) are at their joint 95 % upper bounds "
                   "(conservative); 'unseen = 0': the verdict with them at zero (optimistic); *: a verdict they drive")
    return out


def verdict_text(d: dict[str, Any]) -> str:
    """The verdict first: per aligner and channel aligned or not, time, final error against
    the tube and the bound, the dominant noise terms (bound budget and Monte Carlo re-runs,
    labelled), the verdict with unseen terms at zero; then the reasons of what failed."""
    rows = verdict_rows(d)
    zero = any(r["unseen_zero"] != "-" for r in rows)
    mc = any(r["dominant_mc"] != "-" for r in rows)
    cols = ["aligner", "channel", "verdict", "time median / p95 [s]", "final RMS [deg]", "x tube", "x bound"]
    runs0 = ((d.get("unseen") or {}).get("zero") or {}).get("runs")
    cols += ([f"unseen = 0 ({runs0}-run MC)" if runs0 else "unseen = 0"] if zero else []) + ["dominant: bound budget"]
    cols += ["dominant: MC re-runs"] if mc else []
    cells = []
    for r in rows:
        v = r["verdict"].upper() if _not_passed(r["verdict"]) else r["verdict"]
        v += " *" if r["driven"] else ""
        c = [r["aligner"], r["channel"], v, r["time"], angle_text(r["final_rms_deg"]),
             tube_ratio_text(r["x_tube"]), ratio_text(r["x_bound"])]
        c += ([r["unseen_zero"].split(" (")[0]] if zero else []) + [r["dominant_short"]] + ([r["dominant_mc"]] if mc else [])
        cells.append(c)
    widths = [max(len(str(x)) for x in col) for col in zip(cols, *cells)]
    fmt = lambda r: "  ".join(str(x).ljust(w) for x, w in zip(r, widths)).rstrip()  # noqa: E731
    out = verdict_header(d) + [fmt(cols)] + [fmt(c) for c in cells]
    driven = [r for r in rows if r["driven"]]
    if driven:
        out.append("* driven by terms the record could not see:")
        out += [f"  {r['aligner']} {r['channel']}: {r['driven']}; with --unseen zero: {r['unseen_zero']}" for r in driven]
    bad = [r for r in rows if _not_passed(r["verdict"])]
    if bad:
        out.append("why not:")
        out += [f"  {r['aligner']} {r['channel']}: {r['reason']}" for r in bad]
    out.append(VERDICT_LEGEND + (" Bound rows: " + "; ".join(f"{_bound_label(b)} = {b.get('information_set', '')}"
                                                            for b in bound_sets(d)) + "." if bound_sets(d) else ""))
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
                f"{t['censored']:>5}/{a['runs']:<3} {angle_text(c['final_error_deg']['mean']):>17} {angle_text(c['final_error_deg']['std']):>16} "
                f"{angle_text(c['final_error_deg'].get('rms')):>16} {angle_text(c['steady_state_deg']['std']):>17}"
            )
            if "alignment_time_from_stage2_s" in c:
                t2 = c["alignment_time_from_stage2_s"]
                lines.append(f"{'':<13} {'':<8} {('from stage 2: ' + _f(t2['median'])):>19} {_f(t2['p95']):>8}")
    for bound in bound_sets(d):
        t = bound["curve"]["t_s"]
        marks = [x for x in (10.0, 60.0, 300.0) if x < t[-1]] + [t[-1]]
        idx = [min(range(len(t)), key=lambda i: abs(t[i] - m)) for m in marks]
        lines.append("")
        lines.append(f"{_bound_label(bound)}: optimal estimator, {bound['model']['states']} states, "
                     f"{bound.get('information_set', '')}; std [deg] at " + ", ".join(f"{t[i]:g} s" for i in idx) + ":")
        for ch in _ORDER:
            lines.append(f"  {ch:<8} " + "  ".join(angle_text(bound["curve"][ch][i]) for i in idx))
    lim = d["information_limit"]
    lines.append("")
    if lim["gyro_white_n_rad_rt_s"] > 0:
        lines.append("special case, white gyro noise only (no bound once the noise is coloured): heading limit "
                     f"N/(Omega cos L sqrt t), N = {lim['gyro_white_n_rad_rt_s']:.3e} rad/sqrt(s):")
        for name, a in lim["aligners"].items():
            lines.append(
                f"  {name:<13} limit {angle_text(a['limit_deg'])} deg at t = {a['gyrocompassing_time_s']:.0f} s, achieved std "
                f"{angle_text(a['achieved_std_deg'])} deg (x{ratio_text(a['ratio'], '{:.1f}')}), final RMS "
                f"{angle_text(a.get('achieved_rms_deg'))} deg (x{ratio_text(a.get('ratio_rms'), '{:.1f}')})"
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
