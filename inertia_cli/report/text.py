"""Plain-text tables of a fitted noise model, in display units (render only, no computing).

The display units are the defaults of :data:`inertia_cli.units.NOISE_DISPLAY_UNITS` (gyro
N deg/sqrt(h), B deg/h, K deg/h/sqrt(h), ...; accelerometer N m/s/sqrt(h), B ug, ...). The JSON
output (``--json``) stays in SI.
"""

from __future__ import annotations

from typing import Any

from ..units import to_display

__all__ = ["render_fit", "format_term"]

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
    header = f"{'channel':<9} {'term':<4} {'value':>12}  {'68 % CI':<25} {'unit':<15} status"
    notes: list[str] = []
    for name, ch in model.channels.items():
        lines.append(header)
        for term in ("Q", "N", "B", "K", "R"):
            t = ch.terms[term]
            value, ci, unit, status = format_term(ch.kind, term, t)
            mark = ""
            if t.message and t.status != "absent":
                notes.append(f"{name} {term}: {t.message}")
                mark = f" [{len(notes)}]"
            lines.append(f"{name:<9} {term:<4} {value:>12}  {ci:<25} {unit:<15} {status}{mark}")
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
        if fit.get("method") == "weighted":
            lines.append(
                f"{'':<9} fit: reduced chi^2 = {fit.get('reduced_chi2', float('nan')):.3g} "
                f"on {len(fit.get('taus_used', []))} octave taus ({fit.get('dof', '?')} dof), "
                f"{fit.get('n_iter', '?')} reweighting iterations"
            )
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
