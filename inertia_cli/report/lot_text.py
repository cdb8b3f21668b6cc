"""Plain-text rendering of ``inertia qualify`` and ``inertia predict`` results (stdout)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ..lot.spec import display_unit
from ..lot.stats import MIN_LOT_SENSORS

__all__ = ["qualify_text", "budget_text"]


def _grid(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)] if rows else [len(h) for h in header]
    line = lambda r: "  ".join(str(x).ljust(w) for x, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])


def _g(x: Any) -> str:
    return "-" if x is None else f"{x:.4g}"


def _t(t: Mapping[str, Any], stat: str) -> str:
    """A time statistic, prefixed with '>' when it falls on censored runs."""
    v = t.get(stat)
    return ("> " if t.get(f"{stat}_censored") else "") + _g(v)


def qualify_text(summary: Mapping[str, Any]) -> str:
    """The sensor table, every check that did not pass, and the lot statistics with outliers."""
    from .align_report import verdict_summary

    rows = []
    predicted = any(s.get("alignment") for s in summary["sensors"])
    for s in summary["sensors"]:
        st = [c["status"] for c in s["checks"]]
        rows.append([s["id"], s["status"].upper(),
                     f"{st.count('pass')}/{st.count('marginal')}/{st.count('fail')}/{st.count('error')}"]
                    + ([verdict_summary(s.get("alignment"))] if predicted else []))
    out = [_grid(["sensor", "result", "checks pass/marginal/fail/error"] + (["alignment verdict"] if predicted else []),
                 rows), ""]
    rank = {"error": 0, "fail": 1, "marginal": 2}
    bad = [(s["id"], c) for s in summary["sensors"]
           for c in sorted((c for c in s["checks"] if c["status"] != "pass"), key=lambda c: rank.get(c["status"], 3))]
    if bad:
        out.append("checks not passed (worst first per sensor):")
        out += [f"  {sid}  {c['check']}  {c['status'].upper()}: {c['message']}" for sid, c in bad]
        out.append("")
    srows, bounded = [], 0
    for ch, terms in summary["lot"]["coefficients"].items():
        for term, e in terms.items():
            if not e["n"]:
                bounded += 1
                continue
            label, f = display_unit("gyro" if ch.startswith("gyro") else "accel", term)
            sc = lambda v: None if v is None else v / f  # noqa: E731
            flagged = ", ".join(f"{o['sensor']} (z {o['z']:+.3g})" for o in e["outliers"]) or "-"
            srows.append([ch, term, label, str(e["n"]), _g(sc(e["median"])), _g(sc(e["sigma_mad"])),
                          _g(sc(e.get("ci_half_width"))),
                          flagged if e.get("outliers_tested", True) else
                          f"untested ({'n < ' + str(MIN_LOT_SENSORS) if e['n'] < MIN_LOT_SENSORS else 'no spread'})"])
    if srows:
        out.append(f"lot statistics (outlier: |x - median| > {summary['lot']['outlier_threshold']:g} sigma, sigma the "
                   "robust spread 1.4826 MAD floored by the 68 % CI half-widths; from "
                   f"{MIN_LOT_SENSORS} sensors on; docs/lot.md):")
        out.append(_grid(["channel", "term", "unit", "n", "median", "robust sigma", "CI half-width", "outliers"], srows))
    if bounded:
        out.append(f"({bounded} channel/term pairs with upper bounds only are not listed; see --json / --report)")
    if srows or bounded:
        out.append("")
    c = summary["counts"]
    out.append(f"{c['sensors']} sensors: {c['pass']} pass, {c['marginal']} marginal, {c['fail']} fail, "
               f"{c['error']} error -> {summary['status'].upper()} (exit {summary['exit_code']}); seed {summary['seed']}")
    return "\n".join(out) + "\n"


def dominant_lines(alignment: Mapping[str, Any], contributions: Mapping[str, Any] | None) -> list[str]:
    """Per aligner, the dominant heading noise term by both attributions, labelled: the bound
    budget (the optimal estimator on the aligner's hardware) and, when run, the Monte Carlo
    re-runs (this aligner, one term at a time)."""
    from ..ins.bound import share_text

    out = []
    for aligner, a in alignment.get("aligners", {}).items():
        h = a.get("channels", {}).get("heading", {})
        parts = []
        for key, label in (("dominant_term", "bound budget"), ("dominant_term_mc", "Monte Carlo re-runs")):
            dom = h.get(key)
            if dom:
                unseen = " (unseen: at its joint 95 % upper bound)" if dom.get("status") == "upper-bound" else ""
                share = "" if dom.get("share") is None else f" {share_text(dom['share'])}"
                parts.append(f"{label}: {dom.get('name') or dom.get('description')} ({dom['source']}){unseen}{share}")
        if parts:
            out.append(f"{aligner} heading, dominant noise term: " + "; ".join(parts))
    if contributions:
        out.append("(bound budget: share of the optimal estimator's heading variance on the aligner's hardware; Monte "
                   "Carlo re-runs: share of this aligner's heading variance with one term, all axes, at a time)")
    return out


def budget_text(alignment: Mapping[str, Any], contributions: Mapping[str, Any] | None = None,
                notes: Sequence[str] = ()) -> str:
    """The alignment budget: the verdict first (:func:`~inertia_cli.report.align_report.verdict_text`),
    then per aligner and channel median / p95 time and final error std."""
    from .align_report import angle_text, verdict_text

    rows = []
    for aligner, a in alignment.get("aligners", {}).items():
        for ch, c in a.get("channels", {}).items():
            t, fe = c.get("alignment_time_s", {}), c.get("final_error_deg", {})
            rows.append([aligner, ch, _t(t, "median"), _t(t, "p95"), f"{t.get('censored', 0)}/{a.get('runs', '?')}",
                         angle_text(fe.get("std")), angle_text(fe.get("mean")), angle_text(fe.get("rms"))])
    out = [verdict_text(dict(alignment)) if alignment.get("scenario") and alignment.get("aligners") else "",
           _grid(["aligner", "channel", "median time [s]", "p95 time [s]", "censored/runs", "final std [deg]",
                  "final mean [deg]", "final RMS [deg]"], rows)]
    for aligner, a in alignment.get("aligners", {}).items():
        t2 = a.get("channels", {}).get("heading", {}).get("alignment_time_from_stage2_s")
        if t2:
            out.append(f"{aligner}: heading time counted from the start of gyrocompassing: median {_t(t2, 'median')} s, "
                       f"p95 {_t(t2, 'p95')} s")
    lim = alignment.get("information_limit") or {}
    for aligner, li in (lim.get("aligners") or {}).items():
        if li.get("limit_deg") is not None:
            out.append(f"{aligner}: heading std {_g(li.get('achieved_std_deg'))} deg vs the white-gyro-noise "
                       f"special case N/(Omega cos L sqrt t) {_g(li['limit_deg'])} deg after "
                       f"{_g(li.get('gyrocompassing_time_s'))} s of gyrocompassing (ratio {_g(li.get('ratio'))}; "
                       "not a bound for coloured noise: see the verdict's bound)")
    out += dominant_lines(alignment, contributions)
    out += [f"note: {n}" for n in notes]
    return "\n".join(out) + "\n"
