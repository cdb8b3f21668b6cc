"""Plain-text tables of a fitted noise model, in display units (render only, no computing).

The display units are the defaults of :data:`inertia_cli.units.NOISE_DISPLAY_UNITS` (gyro
N deg/sqrt(h), B deg/h, K deg/h/sqrt(h), ...; accelerometer N m/s/sqrt(h), B ug, ...). The JSON
output (``--json``) stays in SI.
"""

from __future__ import annotations

from typing import Any

from ..units import to_display

__all__ = ["render_fit", "format_term", "cross_check_line", "line_rows", "adequacy_line"]

def _g(v: float) -> str:
    return f"{v:.4g}"


def format_term(kind: str, name: str, term: Any) -> tuple[str, str, str, str]:
    """(value, 68 % interval, unit, status) strings of one term in its default display unit."""
    v, unit = to_display(kind, name, term.value)
    if term.status == "absent":
        return "-", "", unit, "absent"
    ci = ""
    if term.ci68 is not None:
        lo, _ = to_display(kind, name, term.ci68[0])
        hi, _ = to_display(kind, name, term.ci68[1])
        ci = f"[{_g(lo)}, {_g(hi)}]"
    value = f"< {_g(v)}" if term.status == "upper-bound" else _g(v)
    return value, ci, unit, term.status


def adequacy_line(name: str, a: Any) -> str:
    """One line: the channel's adequacy verdict first, then its evidence (or the reason)."""
    r = a.get("ratio") or {}
    ev = (f"model/measured ADEV {r.get('min', float('nan')):.3g}-{r.get('max', float('nan')):.3g}, median "
          f"{r.get('median', float('nan')):.3g}; the 95 % CI holds the model at "
          f"{round(a.get('share_in_ci95', 0) * a.get('n_taus', 0))} of {a.get('n_taus', 0)} taus")
    if a.get("verdict") == "poor":
        return f"{name}: model POOR ({ev}): {a.get('reason')}"
    if a.get("caution"):
        return f"{name}: model adequate ({ev}); caution: {a.get('caution')}"
    return f"{name}: model adequate ({ev})"


def cross_check_line(name: str, cc: Any) -> str:
    """One line: do the Allan and PSD fits agree (verdict first), and on what."""
    bad = [t for t, v in cc.items() if not v.get("agree", True)]
    if bad:
        parts = []
        for t in bad:
            v = cc[t]
            z = v.get("z")
            parts.append(f"{t} (PSD/Allan {_g(v['ratio']) if v.get('ratio') is not None else '-'}"
                         + (f", z = {z:+.1f}" if z is not None else "") + ")")
        return (f"{name}: Allan and PSD fits DISAGREE on {', '.join(parts)}: a misfit (structure the terms "
                "lack) or a non-stationary record")
    return f"{name}: Allan and PSD fits agree ({', '.join(cc)}; |z| <= 3)"


def _cc_cells(kind: str, name: str, cc: Any) -> str:
    v = cc.get(name) if cc else None
    if v is None:
        return ""
    val, _ = to_display(kind, name, v["psd"])
    value = f"< {_g(val)}" if v.get("psd_status") == "upper-bound" else _g(val)
    ratio = _g(v["ratio"]) if v.get("ratio") is not None else "-"
    return f"  {value:>12} {ratio:>7}  {'ok' if v.get('agree', True) else 'DISAGREE'}"


def line_rows(kind: str, lines_: Any) -> list[str]:
    """One row per spectral line: frequency, kind, peak amplitude (and rms) in display units."""
    out = []
    for ln in lines_:
        a, unit = to_display(kind, "gm_sigma", ln.amplitude)
        r, _ = to_display(kind, "gm_sigma", ln.rms)
        band = f"{ln.f_lo_hz:.4g}-{ln.f_hi_hz:.4g} Hz"
        p = "p < 1e-12" if ln.p_value < 1e-12 else f"p = {ln.p_value:.2g}"
        out.append(f"{'':<9}   {ln.frequency_hz:9.4g} Hz {ln.kind:<5} peak amplitude {_g(a)} {unit} (rms {_g(r)}), "
                   f"{band}, peak {_g(ln.snr)}x the background, {p}")
    return out


def render_fit(model: Any) -> str:
    """Coefficient table per channel with CIs, statuses, goodness of fit and footnotes."""
    lines: list[str] = []
    dur = f"{model.duration_s / 3600:.3g} h" if model.duration_s else "unknown duration"
    rate = f"{model.sample_rate_hz:g} Hz" if model.sample_rate_hz else "unknown rate"
    first = next(iter(model.channels.values()))
    method = (first.fit or {}).get("method", "?")
    lines.append(f"Noise-model fit ({method}), {len(model.channels)} channel(s), {dur} at {rate}")
    if model.source:
        lines.append(f"source: {model.source}")
    lines.append("values in display units; '< x' is a 95 % upper bound; CI = 68 % interval; JSON (--json) is SI")
    lines.append("")
    header = f"{'channel':<9} {'term':<4} {'value':>12}  {'68 % CI':<25} {'unit':<15} {'status':<16}"
    if any(ch.cross_check for ch in model.channels.values()):
        header += f"  {'PSD fit':>12} {'PSD/AV':>7}  check"
    notes: list[str] = []
    for name, ch in model.channels.items():
        if ch.adequacy:
            lines.append(adequacy_line(name, ch.adequacy))
        if ch.cross_check:
            lines.append(cross_check_line(name, ch.cross_check))
        lines.append(header.rstrip())
        for term in ("Q", "N", "B", "K", "R"):
            t = ch.terms[term]
            value, ci, unit, status = format_term(ch.kind, term, t)
            mark = ""
            if t.message and t.status != "absent":
                notes.append(f"{name} {term}: {t.message}")
                mark = f" [{len(notes)}]"
            lines.append((f"{name:<9} {term:<4} {value:>12}  {ci:<25} {unit:<15} {status + mark:<16}"
                          + _cc_cells(ch.kind, term, ch.cross_check)).rstrip())
        for k, g in enumerate(ch.gauss_markov, start=1):
            s, su = to_display(ch.kind, "gm_sigma", g.sigma)
            ci = ""
            if g.sigma_ci68 is not None:
                ci = f"[{_g(to_display(ch.kind, 'gm_sigma', g.sigma_ci68[0])[0])}, {_g(to_display(ch.kind, 'gm_sigma', g.sigma_ci68[1])[0])}]"
            lines.append(f"{name:<9} {'GM' + str(k):<4} {_g(s):>12}  {ci:<25} {su:<15} {g.status} (sigma)")
            tci = f"[{_g(g.tau_c_ci68[0])}, {_g(g.tau_c_ci68[1])}]" if g.tau_c_ci68 is not None else ""
            lines.append(f"{'':<9} {'':<4} {_g(g.tau_c_s):>12}  {tci:<25} {'s':<15} (correlation time)")
            if g.message:
                notes.append(f"{name} GM{k}: {g.message}")
        fit = ch.fit or {}
        if ch.lines is not None:
            alpha = fit.get("line_alpha")
            far = f", family-wise false-alarm rate {100 * alpha:.3g} %" if alpha else ""
            lines.append(f"{'':<9} spectral lines in the PSD: {len(ch.lines) or 'none'}{far}"
                         + (" (kind: line = coherent, hump = narrow-band noise)" if ch.lines else ""))
            lines += line_rows(ch.kind, ch.lines)
        if fit.get("method") == "psd":
            lines.append(
                f"{'':<9} fit: log-PSD regression on {len((fit.get('psd_bins') or {}).get('f_hz', []))} bins, "
                f"{_g(fit.get('f_min_hz', float('nan')))}-{_g(fit.get('f_max_hz', float('nan')))} Hz "
                f"({fit.get('dof', '?')} dof), reduced chi^2 = {_g(fit.get('reduced_chi2') or float('nan'))}"
            )
            for note in fit.get("notes", []):
                notes.append(f"{name}: {note}")
        if fit.get("method") == "weighted":
            delta = fit.get("delta_avar") or 0.0
            lines.append(
                f"{'':<9} fit: log-AVAR GLS on {len(fit.get('taus_used', []))} taus ({fit.get('dof', '?')} dof), "
                f"chi^2 = {_g(fit.get('chi2_no_delta', float('nan')))} without the discrepancy floor"
                + (f", delta = {100 * delta:.3g} % of AVAR" if delta > 0 else "")
            )
            filt = fit.get("short_tau_filter")
            if filt:
                lines.append(f"{'':<9} sensor low-pass filter at the shortest taus: AVAR "
                             f"{100 * (filt.get('deficit_first_tau') or 0):.3g} % below the white-noise line at the "
                             "first tau (a nuisance term, not Q; left out of synth/predict)")
            for ln in fit.get("lines", []):
                a, unit = to_display(ch.kind, "gm_sigma", ln["amplitude"])
                lines.append(f"{'':<9} spectral line {ln['frequency_hz']:.4g} Hz: peak amplitude {_g(a)} {unit} "
                             f"({'detected' if ln.get('detected') else 'not detected'} in the Allan curve)")
            for ex in fit.get("taus_excluded", []):
                notes.append(f"{name}: tau = {ex['tau_s']:.4g} s left out: {ex['reason']}")
            if fit.get("ci_method") == "bootstrap":
                lines.append(f"{'':<9} 68 % intervals: parametric bootstrap, {fit.get('n_boot')} replicates, "
                             f"seed {fit.get('seed')}")
            for note in fit.get("notes", []):
                notes.append(f"{name}: {note}")
        out = fit.get("outliers") or {}
        if out.get("found"):
            done = (f"{out.get('removed')} replaced by linear interpolation" if out.get("policy") == "remove"
                    else "kept (--outliers remove replaces them)")
            lines.append(f"{'':<9} outliers (health screen): {out['found']} found, {done}")
        lines.append("")
    if notes:
        lines.append("notes:")
        lines += [f"  [{i}] {n}" for i, n in enumerate(notes, start=1)]
    return "\n".join(lines).rstrip() + "\n"
