"""One self-contained HTML report for ``inertia predict``, ``qualify --report`` and ``report``.

The page needs no network: styles are inline, every figure is a base64 PNG in a ``data:`` URI.
It renders documents of schema ``inertia.qualify/1`` (a lot) and ``inertia.predict/1`` (one
sensor's prediction); see ``docs/lot.md``. Per sensor: the Allan deviation with its CI and the
fitted model, the coefficient table in SI and display units with 68 % CIs, the checks, the
alignment budget and transients, recording health, data-quality notes. Per lot: the summary table, pass/fail and
the distribution of each coefficient across the lot. Every document's command, tool version,
seed and input SHA-256 are stated so the report can be regenerated. Renders only.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..health.result import clean_text, untested_text
from ..lot.spec import display_unit
from ..lot.stats import MIN_LOT_SENSORS
from ..units import RAD_TO_DEG
from .align_report import verdict_summary

__all__ = ["allan_png", "png_bytes", "remember_png", "render_html", "transients_figure"]

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;margin:1em auto;max-width:1240px;
color:#222;line-height:1.4;padding:0 1em}
h1{font-size:1.5em;border-bottom:2px solid #444;margin:.2em 0 .3em}h2{font-size:1.3em;margin-top:2em;border-bottom:1px solid #aaa}
h3{font-size:1.1em}table{border-collapse:collapse;margin:.5em 0 1em;font-size:.9em}
th,td{border:1px solid #bbb;padding:.2em .5em;text-align:left;vertical-align:top}th{background:#eee}
td.num{text-align:right;font-variant-numeric:tabular-nums}
.pass{background:#d9f2d9}.fail{background:#f7d4d4}.aligner{background:#fde3c4}.marginal{background:#fcefc7}.error{background:#e3d4f2}
.status{font-weight:bold;text-transform:uppercase}code,pre{font-family:ui-monospace,Consolas,monospace;font-size:.85em}
pre{background:#f5f5f5;padding:.5em;white-space:pre-wrap;word-break:break-all}
img{max-width:100%;height:auto}.sensor{page-break-before:always;break-before:page}
.note{color:#555;font-size:.9em}
table.verdict td,table.verdict th{padding:.05em .35em;white-space:nowrap}table.verdict td.w{white-space:normal}
table.verdict{font-size:.8em;line-height:1.3;margin:.3em 0;width:100%}table.verdict th{white-space:normal}
p.warn{background:#fcefc7;border-left:4px solid #c90;padding:.1em .5em;margin:.15em 0;font-size:.85em}
p.driven{font-size:.8em;margin:.1em 0;font-style:italic}p.legend{font-size:.72em;margin:.1em 0 .4em}
ul.why{font-size:.85em;margin:.2em 0 1em}h2.verdict{margin-top:.3em;font-size:1.15em}p.verdict{margin:.1em 0;font-size:.85em}
@media print{body{margin:0;max-width:none;font-size:10pt}h2{page-break-after:avoid}
table,img{page-break-inside:avoid;break-inside:avoid}a{color:inherit;text-decoration:none}
.noprint{display:none}}
"""


# =========================================================================================
# helpers
# =========================================================================================


def _e(x: Any) -> str:
    return html.escape("" if x is None else str(x))


def _num(x: Any, fmt: str = ".4g") -> str:
    if x is None:
        return "&ndash;"
    try:
        f = float(x)
    except (TypeError, ValueError):
        return _e(x)
    return "&ndash;" if not math.isfinite(f) else format(f, fmt)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]], row_class: Sequence[str] | None = None,
           wrap: set[int] | frozenset[int] = frozenset()) -> str:
    out = ["<table><thead><tr>" + "".join(f"<th>{h}</th>" for h in header) + "</tr></thead><tbody>"]
    for i, r in enumerate(rows):
        cls = f' class="{row_class[i]}"' if row_class and row_class[i] else ""
        out.append(f"<tr{cls}>" + "".join(f'<td class="w">{c}</td>' if j in wrap else f"<td>{c}</td>"
                                          for j, c in enumerate(r)) + "</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def png_bytes(fig: Any) -> bytes:
    """Render a matplotlib figure to PNG bytes and close it."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=96, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _img(png: bytes, alt: str = "figure") -> str:
    return f'<img alt="{_e(alt)}" src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}">'


def _png(fig: Any) -> str:
    return _img(png_bytes(fig))


def _figure(width: float = 7.0, height: float = 4.0) -> tuple[Any, Any]:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(width, height))


# =========================================================================================
# per-sensor parts
# =========================================================================================


_PNG_MEMO: dict[str, bytes | None] = {}


def _memo_key(name: str, args: tuple[Any, ...]) -> str:
    import json

    return name + json.dumps(args, sort_keys=True, default=repr)


def remember_png(fn: Any, args: tuple[Any, ...], png: bytes | None) -> None:
    """Seed the figure memo with ``fn(*args)`` rendered elsewhere (``predict``'s helper process,
    :mod:`.figure_worker`), so that report.html embeds the same bytes without drawing again."""
    if len(_PNG_MEMO) >= 8:
        _PNG_MEMO.clear()
    _PNG_MEMO[_memo_key(fn.__name__, args)] = png


def _memo_png(fn: Any) -> Any:
    """Render each figure once per content: ``inertia predict`` writes allan.png and
    transients.png and embeds the same figures in report.html (about 1.5 s each)."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args: Any) -> bytes | None:
        key = _memo_key(fn.__name__, args)
        if key not in _PNG_MEMO:
            if len(_PNG_MEMO) >= 8:
                _PNG_MEMO.clear()
            _PNG_MEMO[key] = fn(*args)
        return _PNG_MEMO[key]

    return wrapper


@_memo_png
def allan_png(allan: Mapping[str, Any] | None, model: Mapping[str, Any] | None) -> bytes | None:
    """PNG of :func:`inertia_cli.report.allan_plot.allan_figure`: the measured Allan deviation
    with its CI per sensor kind, the fitted model (fitted and given terms, solid) and, where
    terms are only bounded, the model with them at their joint 95 % upper bounds (dotted).

    ``allan`` is an ``inertia.allan/1`` dict, ``model`` an ``inertia.noise-model/1`` dict (the
    curves are the model's closed-form AVAR, :meth:`~inertia_cli.noise.model.ChannelNoise.avar`).
    None when there are no curves.
    """
    if not allan or not allan.get("channels"):
        return None
    from .allan_plot import allan_figure

    title = ("measured (dots, CI bars); fitted terms (solid); unseen terms at their joint 95 % upper bounds (dotted)"
             if model else None)
    return png_bytes(allan_figure(allan, model or None, title=title))


def _allan_plot(allan: Mapping[str, Any] | None, model: Mapping[str, Any] | None) -> str:
    png = allan_png(allan, model)
    if png is None:
        return '<p class="note">No Allan deviation curves in the results.</p>'
    return _img(png, "Allan deviation")


def _coefficient_table(model: Mapping[str, Any] | None) -> str:
    if not model:
        return '<p class="note">No noise model (the fit did not run or failed).</p>'
    rows, classes = [], []
    for name, ch in model["channels"].items():
        kind = ch["kind"]
        si_units = ch.get("units") or {}
        for term, t in ch["terms"].items():
            if t.get("status") == "absent":
                continue
            label, f = display_unit(kind, term)
            ci = t.get("ci68")
            ci_si = f"[{_num(ci[0])}, {_num(ci[1])}]" if ci else "&ndash;"
            ci_d = f"[{_num(ci[0] / f)}, {_num(ci[1] / f)}]" if ci and None not in ci else "&ndash;"
            cc = (ch.get("cross_check") or {}).get(term)
            check = "&ndash;"
            if cc:
                bound = "&lt; " if cc.get("psd_status") == "upper-bound" else ""
                ratio = f" (&times;{_num(cc['ratio'], '.3g')})" if cc.get("ratio") is not None else ""
                check = (f"{bound}{_num(cc['psd'] / f)}{ratio} "
                         + ("agree" if cc.get("agree", True) else '<span class="status fail">DISAGREE</span>'))
            rows.append([_e(name), _e(term), f'<span class="num">{_num(t["value"])}</span>', ci_si,
                         _e(si_units.get(term, "")), _num(t["value"] / f), ci_d, _e(label),
                         _e(t.get("status")), check, _e(t.get("message") or "")])
            classes.append("fail" if cc and not cc.get("agree", True)
                           else "marginal" if t.get("status") == "upper-bound" else "")
    head = ["channel", "term", "value (SI)", "68 % CI (SI)", "SI unit", "value", "68 % CI", "unit", "status",
            "PSD fit (display unit, &times; Allan)", "note"]
    fit_rows, fit_classes = [], []
    for n, c in model["channels"].items():
        a = c.get("adequacy") or {}
        r = a.get("ratio") or {}
        fit_rows.append([_e(n), f'<span class="status">{_e(a.get("verdict") or "-")}</span>',
                         _num(r.get("median")), _num(r.get("worst")), _num(a.get("share_in_ci95")),
                         _num((c.get("fit") or {}).get("reduced_chi2")), _num(a.get("delta_avar")),
                         _e(a.get("reason") or (f"caution: {a['caution']}" if a.get("caution") else ""))])
        fit_classes.append("fail" if a.get("verdict") == "poor" else "")
    out = _table(head, rows, classes) + _table(
        ["channel", "model adequacy", "model/measured ADEV median", "worst", "share of taus in 95 % CI",
         "reduced chi-square", "discrepancy floor (AVAR)", "reason"], fit_rows, fit_classes)
    line_rows = []
    for name, ch in model["channels"].items():
        label, f = display_unit(ch["kind"], "gm_sigma")
        for ln in ch.get("lines") or []:
            line_rows.append([_e(name), _num(ln["frequency_hz"], ".4g"), _e(ln.get("kind", "")),
                              f"{_num(ln['amplitude'] / f)} {_e(label)}", f"{_num(ln['amplitude'])} (SI)",
                              f"{_num(ln.get('f_lo_hz'), '.4g')}&ndash;{_num(ln.get('f_hi_hz'), '.4g')} Hz",
                              _num(ln.get("p_value"), ".2g")])
    if any(ch.get("lines") is not None for ch in model["channels"].values()):
        out += "<h4>Spectral lines (PSD; peak amplitude of the equivalent sinusoid, rms = amplitude / &radic;2)</h4>"
        out += (_table(["channel", "frequency [Hz]", "kind", "peak amplitude", "peak amplitude", "band",
                        "p-value"], line_rows) if line_rows else '<p class="note">None found.</p>')
    return out


def _checks_table(checks: Sequence[Mapping[str, Any]]) -> str:
    if not checks:
        return ""
    rows = [[_e(c["check"]), f'<span class="status">{_e(c["status"])}</span>', _num(c.get("measured")),
             _num(c.get("limit")), _e(c.get("unit", "")), _e(c.get("message", ""))] for c in checks]
    return "<h3>Checks</h3>" + _table(["check", "result", "measured", "limit", "unit", "detail"], rows,
                                       [c["status"] for c in checks])


def _time(t: Mapping[str, Any], stat: str) -> str:
    return ("&gt; " if t.get(f"{stat}_censored") else "") + _num(t.get(stat), ".1f")


def _budget_table(alignment: Mapping[str, Any]) -> str:
    rows = []
    for aligner, a in alignment.get("aligners", {}).items():
        for ch, c in a.get("channels", {}).items():
            t = c.get("alignment_time_s", {})
            fe = c.get("final_error_deg", {})
            ci = t.get("ci95_median")
            rows.append([_e(aligner), _e(ch), _time(t, "median"),
                         f"[{_num(ci[0], '.1f')}, {_num(ci[1], '.1f')}]" if ci else "&ndash;",
                         _time(t, "p95"), _e(t.get("censored", 0)), _num(fe.get("mean")),
                         _num(fe.get("std")), _e(a.get("runs", ""))])
    out = _table(["aligner", "channel", "median time [s]", "95 % CI of median [s]", "p95 time [s]", "censored",
                  "final error mean [deg]", "final error std [deg]", "runs"], rows)
    lim = alignment.get("information_limit") or {}
    lrows = [[_e(a), _num(li.get("gyrocompassing_time_s"), ".0f"), _num(li.get("limit_deg")),
              _num(li.get("achieved_std_deg")), _num(li.get("ratio"), ".2f")]
             for a, li in (lim.get("aligners") or {}).items() if li.get("limit_deg") is not None]
    if lrows:
        out += (f'<p class="note">Heading information limit: {_e(lim.get("formula", ""))}. '
                "&gt; marks a time statistic that falls on censored runs (not aligned by the end).</p>"
                + _table(["aligner", "gyrocompassing time [s]", "limit [deg]", "achieved steady std [deg]", "ratio"],
                         lrows))
    return out


def _zero_head(d: Mapping[str, Any]) -> str:
    runs = ((d.get("unseen") or {}).get("zero") or {}).get("runs")
    return "unseen = 0" + (f" ({runs}-run MC)" if runs else "")


def _verdict_section(alignment: Mapping[str, Any], sensor_id: Any, anchor: str, first: bool = True) -> str:
    """The answer first: warnings about the noise model (a POOR fit, unseen terms), then per
    bound, aligner and channel the verdict (and whether terms the record could not see drive
    it), time (median / p95), final error against the tube and the bound, the verdict with the
    unseen terms at zero, the dominant noise terms (bound budget; Monte Carlo re-runs); then why not."""
    from .align_report import VERDICT_LEGEND, angle_text, bound_sets, tube_ratio_text, verdict_header, verdict_rows
    from ..ins.verdict import ratio_text

    d = dict(alignment)
    rows = verdict_rows(d)
    zero = any(r["unseen_zero"] != "-" for r in rows)
    mc = any(r["dominant_mc"] != "-" for r in rows)
    cells, classes = [], []
    for r in rows:
        v = f'<span class="status">{_e(r["verdict"])}</span>' + (" *" if r["driven"] else "")
        c = [_e(r["aligner"]), _e(r["channel"]), v, _e(r["time"]), _e(angle_text(r["final_rms_deg"])),
             _e(tube_ratio_text(r["x_tube"])), _e(ratio_text(r["x_bound"]))]
        dom = _e(r["dominant_short"])
        if r["dominant_mc"] != "-":  # both attributions, labelled, in one cell
            dom = f"bound budget: {dom}<br>MC re-runs: {_e(r['dominant_mc'])}"
        c += ([_e(r["unseen_zero"].split(" (")[0])] if zero else []) + [dom]
        cells.append(c)
        classes.append({"aligned": "pass", "achievable": "pass", "not aligned": "aligner"}.get(r["verdict"], "fail"))
    head = ["aligner", "channel", "verdict", "time median / p95 [s]", "final RMS [deg]", "&times; tube", "&times; bound"]
    head += ([_zero_head(d)] if zero else []) + ["dominant noise term: bound budget" + (" / MC re-runs" if mc else "")]
    wrap = set(range(7, len(head)))  # unseen = 0 and the dominant terms may wrap
    table = _table(head, cells, classes, wrap=wrap)
    table = table.replace("<table>", f'<table class="verdict" id="{_e(anchor)}">', 1)
    lines = verdict_header(d)
    fc = " first" if first else ""  # notes the first screen must show (scripts/check_report_first_screen.py)
    warn = "".join(f'<p class="warn{fc}">{_e(w)}</p>' for w in lines[1:])
    why = [r for r in rows if r["verdict"] in ("not aligned", "not achievable")]
    sets = "; ".join(f"{_e(b.get('label', ''))} = {_e(b.get('information_set', ''))}" for b in bound_sets(d))
    driven = "".join(f'<p class="driven{fc}">* {_e(r["aligner"])} {_e(r["channel"])}: {_e(r["driven"])}; with '
                     f"--unseen zero: {_e(r['unseen_zero'])}</p>" for r in rows if r["driven"])
    return (f'<h2 class="verdict">Verdict: {_e(sensor_id)}</h2>'
            f'<p class="note verdict">{_e(lines[0])}</p>' + warn + table + driven
            + f'<p class="note legend">{_e(VERDICT_LEGEND)} Bound rows: {sets}.</p>'
            + ("<ul class=\"why\">" + "".join(f"<li><b>{_e(r['aligner'])} {_e(r['channel'])}</b>: {_e(r['reason'])}</li>"
                                            for r in why) + "</ul>" if why else ""))


def _bound_budget_table(alignment: Mapping[str, Any]) -> str:
    """The bound budget: per bound (torqued, geo-held) and channel, every source holding at
    least 1 % of the optimal estimator's variance at t_max (the prior included), with its fit
    status (unseen terms marked)."""
    from .align_report import bound_sets
    from ..ins.bound import share_text

    rows, classes = [], []
    for b in bound_sets(dict(alignment)):
        for ch in ("roll", "pitch", "heading"):
            for e in b["channels"][ch].get("budget", []):
                if (e.get("share") or 0) < 0.01 or e["source"] == "numerical floor":
                    continue
                unseen = e.get("status") == "upper-bound"
                rows.append([_e(b.get("label", "")), _e(ch), _e(e.get("description") or e["source"]), _e(e["source"]),
                             "unseen (joint 95 % upper bound)" if unseen else _e(e.get("status") or ""),
                             _num(e.get("std_deg")), _e(share_text(e["share"]))])
                classes.append("marginal" if unseen else "")
    if not rows:
        return ""
    return ("<h3>Which noise term limits an optimal aligner (bound budget)</h3>"
            '<p class="note">Each source\'s share of the bound\'s variance at t_max (exact: the attitude error of the '
            "optimal filter is linear in the independent sources), sources of at least 1 %.</p>"
            + _table(["bound", "channel", "source", "code", "fit status", "std alone [deg]", "share of variance"],
                     rows, classes))


def _contributions_table(contrib: Mapping[str, Any] | None) -> str:
    if not contrib:
        return ""
    rows = []
    for aligner, c in contrib.get("aligners", {}).items():
        for item in c.get("terms", []):
            rows.append([_e(aligner), _e(item.get("name") or item["term"]), _e(item["term"]),
                         "unseen (joint 95 % upper bound)" if item.get("status") == "upper-bound" else _e(item.get("status") or ""),
                         _num(item.get("heading_std_deg")),
                         _num(100 * item["share"], ".1f") if item.get("share") is not None else "&ndash;",
                         "dominant" if item["term"] == c.get("dominant") else ""])
    return ("<h3>Which noise term drives the heading error (Monte Carlo re-runs)</h3>"
            f'<p class="note">{_e(contrib.get("method", ""))}. The bound budget (the optimal estimator\'s variance '
            "per source) is in alignment.json, <code>bound.channels.heading.budget</code>; both dominant terms are in "
            "the verdict table.</p>"
            + _table(["aligner", "noise term", "code", "fit status", "heading std with this term only [deg]",
                      "share of variance [%]", ""], rows))


@_memo_png
def transients_figure(transients: Mapping[str, Any] | None) -> bytes | None:
    """PNG of the Monte Carlo error transients: median and 5-95 % band per aligner and channel,
    with the tolerance tube (from :func:`inertia_cli.lot.predict.transients_summary`)."""
    if not transients or not transients.get("aligners"):
        return None
    import numpy as np

    fig, _ = _figure(8.0, 7.2)
    fig.clf()
    axs = fig.subplots(3, 1, sharex=True)
    t = np.asarray(transients["time_s"], dtype=float)
    tol = transients.get("tolerance_deg")
    for k, (aligner, d) in enumerate(transients["aligners"].items()):
        for ax, ch in zip(axs, ("roll", "pitch", "heading")):
            q = d[ch]
            ax.fill_between(t, q["p05"], q["p95"], color=f"C{k}", alpha=0.25, lw=0)
            ax.plot(t, q["p50"], color=f"C{k}", lw=1, label=f"{aligner} median, 5-95 %")
    for key, style in (("bound", "--"), ("bound_geo_held", "-.")):
        bound = transients.get(key)
        if not bound:
            continue
        tb = np.asarray(bound["time_s"], dtype=float)
        info = bound.get("information", "torqued")
        who = "two-stage, kalman" if info == "torqued" else "optimization"
        for ax, ch in zip(axs, ("roll", "pitch", "heading")):
            kb = float(bound["k"]) * np.asarray(bound[ch], dtype=float)
            ax.plot(tb, kb, color="k", lw=0.9, ls=style,
                    label=f"{info} bound +/-{float(bound['k']):.2g} sigma (optimal, {who})")
            ax.plot(tb, -kb, color="k", lw=0.9, ls=style)
    for ax, ch in zip(axs, ("roll", "pitch", "heading")):
        if tol:
            for sgn in (1, -1):
                ax.axhline(sgn * tol, color="k", ls=":", lw=0.8, label="tolerance tube" if sgn > 0 else None)
            ax.set_ylim(-8 * tol, 8 * tol)
        ax.set_ylabel(f"{ch} error [deg]")
        ax.grid(True, alpha=0.3)
    h, lab = axs[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=2, fontsize=7, frameon=False)  # under the panels: covers no trace
    axs[0].set_title("error transients (zoomed to +/- 8 tolerances)", fontsize=9)
    axs[-1].set_xlabel("time [s]")
    fig.tight_layout(rect=(0.0, 0.1, 1.0, 1.0))
    return png_bytes(fig)


def _health_section(health: Mapping[str, Any] | None, model: Mapping[str, Any] | None) -> str:
    """The recording health screen: verdict, findings, per-channel counts and outlier handling."""
    if not health:
        return ""
    verdict = str(health.get("verdict"))
    css = {"ok": "pass", "warning": "marginal", "bad": "fail"}.get(verdict, "")
    head = f'<h3>Recording health &mdash; <span class="status {css}">{_e(verdict)}</span></h3>'
    findings = health.get("findings") or []
    untested = health.get("untested") or []
    n_ch = len(health.get("channels") or {})
    more = untested_text(untested, n_ch)
    lst = ("<ul>" + "".join(f"<li>[{_e(f.get('severity'))}] {_e(f.get('message'))}</li>" for f in findings) + "</ul>"
           + (f'<p class="note">{_e(more[0].upper() + more[1:])}.</p>' if more else "")
           if findings else f'<p class="note">{_e(clean_text(untested, n_ch).capitalize())}.</p>')
    chans = (model or {}).get("channels", {})
    rows = []
    for ch, c in (health.get("channels") or {}).items():
        rec = ((chans.get(ch) or {}).get("fit") or {}).get("outliers") or {}
        handled = f"{rec.get('removed', 0)} removed" if rec.get("policy") == "remove" else "kept"
        stat = ("yes" if c.get("stationary") else "no") if c.get("stationarity_tested") else "untested"
        steps = c.get("steps") if c.get("steps_tested", True) else "untested"
        rows.append([_e(ch), _e(c.get("outliers")), _e(handled if rec else "-"), _e(steps), _e(stat),
                     _e(c.get("stuck_runs", 0) + c.get("clipped_runs", 0))])
    table = _table(["channel", "outliers", "in the fit", "steps", "stationary", "stuck/clipped runs"], rows) if rows else ""
    return head + lst + table


def _sensor_section(s: Mapping[str, Any], anchor: str, verdict: bool = False) -> str:
    parts = [f'<section class="sensor" id="{_e(anchor)}"><h2>Sensor {_e(s["id"])}'
             + (f' &mdash; <span class="status {_e(s.get("status"))}">{_e(s.get("status"))}</span>'
                if s.get("status") else "") + "</h2>"]
    if verdict and s.get("alignment"):
        parts.append(_verdict_section(s["alignment"], s["id"], f"verdict-{anchor}", first=False)
                     .replace('<h2 class="verdict">', '<h3 class="verdict">', 1)
                     .replace("</h2>", "</h3>", 1))
    rec = s.get("recording") or {}
    info = [["file", f"<code>{_e(s.get('file'))}</code>"], ["SHA-256", f"<code>{_e(s.get('sha256'))}</code>"],
            ["seed", f"<code>{_e(s.get('seed'))}</code>"]]
    if rec:
        info += [["channels", _e(", ".join(rec.get("channels", [])))],
                 ["sample rate", f"{_num(rec.get('sample_rate_hz'))} Hz"],
                 ["duration", f"{_num(rec.get('duration_s'))} s ({_e(rec.get('n_samples'))} samples)"],
                 ["gaps", _e(len(rec.get("gaps", [])))]]
    parts.append(_table(["", ""], info))
    parts.append(_checks_table(s.get("checks", [])))
    parts.append(_health_section(s.get("health"), s.get("model")))
    parts.append("<h3>Allan deviation and fitted model</h3>" + _allan_plot(s.get("allan"), s.get("model")))
    parts.append("<h3>Noise coefficients</h3>" + _coefficient_table(s.get("model")))
    if s.get("alignment"):
        parts.append("<h3>Predicted alignment budget</h3>" + _budget_table(s["alignment"]))
        parts.append(_bound_budget_table(s["alignment"]))
        parts.append(_contributions_table(s.get("contributions")))
        png = transients_figure(s.get("transients"))
        if png is not None:
            parts.append("<h3>Error transients</h3>" + _img(png, "alignment error transients"))
    notes = list(s.get("notes", []))
    if rec.get("gaps"):
        notes.append(f"{len(rec['gaps'])} sampling gap(s): "
                     + ", ".join(f"{_num(g['duration_s'])} s at {_num(g['start_s'])} s" for g in rec["gaps"][:10]))
    parts.append("<h3>Data-quality notes</h3>" + ("<ul>" + "".join(f"<li>{_e(n)}</li>" for n in notes) + "</ul>"
                                                if notes else '<p class="note">None.</p>'))
    parts.append("</section>")
    return "".join(parts)


# =========================================================================================
# lot parts
# =========================================================================================


def _distribution_plots(lot: Mapping[str, Any], sensors: Sequence[Mapping[str, Any]]) -> str:
    coefs = lot.get("coefficients") or {}
    panels = [(ch, term, e) for ch, terms in coefs.items() for term, e in terms.items() if e.get("n")]
    if not panels:
        return '<p class="note">No fitted coefficients to compare across the lot.</p>'
    import numpy as np

    ncol = 3
    nrow = math.ceil(len(panels) / ncol)
    fig, _ = _figure(9.0, 2.4 * nrow)
    fig.clf()
    axs = fig.subplots(nrow, ncol, squeeze=False)
    thr = float(lot.get("outlier_threshold", 3.5))
    for ax, (ch, term, e) in zip(axs.flat, panels):
        kind = "gyro" if ch.startswith("gyro") else "accel"
        label, f = display_unit(kind, term)
        ids = list(e["values"])
        x = np.array([e["values"][i] for i in ids]) / f
        out = {o["sensor"] for o in e.get("outliers", [])}
        jitter = np.linspace(-0.25, 0.25, len(x)) if len(x) > 1 else np.zeros(1)
        colors = ["C3" if i in out else "C0" for i in ids]
        cis = e.get("ci68") or {}
        for xi, yi, i, c in zip(x, jitter, ids, colors):  # each sensor's own 68 % CI
            ci = cis.get(i)
            if ci is not None:
                ax.plot([ci[0] / f, ci[1] / f], [yi, yi], color=c, lw=1)
        ax.scatter(x, jitter, c=colors, s=14, zorder=3)
        med = e["median"] / f
        ax.axvline(med, color="k", lw=1)
        spread = max(e.get("sigma_mad") or 0.0, e.get("ci_half_width") or 0.0)
        if spread and e.get("outliers_tested", True):
            sm = spread / f
            ax.axvspan(med - thr * sm, med + thr * sm, color="0.85", zorder=0)
        ax.set_yticks([])
        ax.set_ylim(-1, 1)
        ax.set_title(f"{ch} {term} [{label}]", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axs.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle(f"coefficients across the lot with their 68 % CIs: median (line), +/- {thr:g} x max(robust sigma, "
                 "median CI half-width) (grey), outliers red",
                 fontsize=9)
    fig.tight_layout()
    return _png(fig)


def _untested_why(e: Mapping[str, Any]) -> str:
    n = int(e.get("n") or 0)
    return f"n = {n} < {MIN_LOT_SENSORS}" if n < MIN_LOT_SENSORS else "no spread"


def _lot_stats_table(lot: Mapping[str, Any]) -> str:
    rows = []
    for ch, terms in (lot.get("coefficients") or {}).items():
        kind = "gyro" if ch.startswith("gyro") else "accel"
        for term, e in terms.items():
            label, f = display_unit(kind, term)
            scale = (lambda v: None if v is None else v / f)
            flagged = ", ".join(f"{o['sensor']} (z {o['z']:+.3g})" for o in e.get("outliers", []))
            tested = e.get("outliers_tested", True)
            rows.append([_e(ch), _e(term), _e(label), _e(e.get("n")), _e(e.get("n_upper_bound", 0)),
                         _num(scale(e.get("median"))), _num(scale(e.get("sigma_mad"))),
                         _num(scale(e.get("ci_half_width"))),
                         _num(scale(e.get("min"))), _num(scale(e.get("max"))),
                         "&ndash;" if not e.get("n") else _e(flagged or "none") if tested else
                         f'<span class="note">not tested ({_e(_untested_why(e))})</span>'])
    return _table(["channel", "term", "unit", "n fitted", "n upper-bound", "median", "robust sigma (1.4826 MAD)",
                   "median 68 % CI half-width", "min", "max", "outliers"], rows)


def _provenance(doc: Mapping[str, Any], sensors: Sequence[Mapping[str, Any]]) -> str:
    tool = doc.get("tool") or {}
    rows = [["command", f"<code>{_e(doc.get('command') or '(library call)')}</code>"],
            ["tool version", _e(f"{tool.get('name', 'inertia')} {tool.get('version', '?')}")],
            ["seed", f"<code>{_e(doc.get('seed'))}</code>"]]
    if doc.get("spec"):
        rows.append(["spec", _e(doc["spec"].get("source") or doc["spec"].get("name") or "")])
    hashes = _table(["input", "SHA-256", "sensor seed"],
                    [[f"<code>{_e(s.get('file'))}</code>", f"<code>{_e(s.get('sha256'))}</code>",
                      f"<code>{_e(s.get('seed'))}</code>"] for s in sensors])
    return "<h3>How to regenerate</h3>" + _table(["", ""], rows) + hashes


def _not_passed_cell(checks: Sequence[Mapping[str, Any]]) -> str:
    """The checks that did not pass, grouped and labelled by status, worst first:
    "ERROR (1): read; FAIL (2): gyro_x.N, ...; MARGINAL (1): gyro_y.B"."""
    groups = []
    for status in ("error", "fail", "marginal"):
        names = [c["check"] for c in checks if c.get("status") == status]
        if names:
            groups.append(f'<span class="status {status}">{status} ({len(names)})</span>: ' + _e(", ".join(names)))
    return "; ".join(groups) or "all checks pass"


def _lot_section(doc: Mapping[str, Any], index: int) -> tuple[str, list[tuple[Mapping[str, Any], str]]]:
    sensors = doc.get("sensors", [])
    anchors = [(s, f"lot{index}-s{i}") for i, s in enumerate(sensors)]
    c = doc.get("counts", {})
    title = (doc.get("spec") or {}).get("name") or "Sensor lot"
    parts = [f"<h2>{_e(title)} &mdash; <span class=\"status {_e(doc.get('status'))}\">{_e(doc.get('status'))}</span></h2>",
             f"<p>{_e(c.get('sensors', len(sensors)))} sensors: {_e(c.get('pass', 0))} pass, "
             f"{_e(c.get('marginal', 0))} marginal, {_e(c.get('fail', 0))} fail, {_e(c.get('error', 0))} error "
             f"(exit code {_e(doc.get('exit_code'))}).</p>"]
    rows, classes = [], []
    for s, a in anchors:
        rows.append([f'<a href="#{a}">{_e(s["id"])}</a>', f'<span class="status">{_e(s["status"])}</span>',
                     _not_passed_cell(s.get("checks", [])), _e(verdict_summary(s.get("alignment"))),
                     f"<code>{_e(s.get('file'))}</code>"])
        classes.append(s["status"])
    parts.append(_table(["sensor", "result", "checks not passed", "alignment verdict", "file"], rows, classes))
    lot = doc.get("lot") or {}
    parts.append("<h3>Coefficients across the lot</h3>" + _lot_stats_table(lot) + _distribution_plots(lot, sensors))
    parts.append(_provenance(doc, sensors))
    return "".join(parts), anchors


def render_html(documents: Sequence[Mapping[str, Any]], *, title: str = "inertia report",
                command: str | None = None) -> str:
    """Render ``inertia.qualify/1`` and ``inertia.predict/1`` documents as one HTML page."""
    from .. import __version__

    first: list[str] = []  # the answer: verdict tables (predict) and lot results (qualify)
    body: list[str] = []
    sensor_parts: list[str] = []
    for i, doc in enumerate(documents):
        schema = doc.get("schema")
        if schema == "inertia.qualify/1":
            text, anchors = _lot_section(doc, i)
            first.append(text)
            sensor_parts += [_sensor_section(s, a, verdict=True) for s, a in anchors]
        elif schema == "inertia.predict/1":
            s = dict(doc["sensor"])
            s["contributions"] = doc.get("contributions")
            anchor = f"pred{i}"
            if s.get("alignment"):
                first.append(_verdict_section(s["alignment"], s["id"], f"verdict-{i}"))
            body.append(f'<h2>Prediction for <a href="#{anchor}">{_e(s["id"])}</a></h2>'
                        + _provenance(doc, [s]))
            if doc.get("budget_text"):
                body.append(f"<pre>{_e(doc['budget_text'])}</pre>")
            sensor_parts.append(_sensor_section(s, anchor))
        else:
            raise ValueError(f"cannot render a document of schema {schema!r}")
    header = f"<h1>{_e(title)}</h1>"
    generated = (f"<p class=\"note\">Generated by inertia {_e(__version__)}"
                 + (f" with <code>{_e(command)}</code>" if command else "") + ". Self-contained: no network access "
                 "needed; print it for sign-off.</p>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>"
            + header + "".join(first) + generated + "".join(body) + "".join(sensor_parts) + "</body></html>\n")
