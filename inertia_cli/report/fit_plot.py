"""Plot of a noise-model fit (``inertia fit --plot fit.png``): render only, no fitting.

Per channel, left: measured overlapping Allan deviation with its 68 % CI bars (EDF from the
fitted model's dominant noise), the fitted total (detected terms only), each term's curve
(upper-bound terms dotted, at their bound), the fit with its nuisance terms (sensor filter,
spectral lines) where it has them, taus left out (dotted vertical lines) and the adequacy
verdict in the title. Right: the measured two-sided PSD (Welch, :func:`inertia_cli.noise.psd.welch_psd`, computed by
``fit_recording``) against the PSD the fitted
model (detected terms) implies (docs/conventions.md), the spectral lines found (shaded band,
marker with frequency and peak amplitude; ``docs/psd-fit.md``) and, for ``--method psd``, the
log-binned PSD that was fitted with the fit. Values in SI, as in the JSON.
Written with matplotlib's Agg backend through :func:`inertia_cli.io.output.atomic_output`.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..io.output import atomic_output, check_plot_path

__all__ = ["plot_fit"]

_COLORS = {"Q": "tab:purple", "N": "tab:blue", "B": "tab:green", "K": "tab:orange", "R": "tab:red"}


def _bound_label(t: Any) -> str:
    """Legend suffix of an upper-bound term: drawn at the value the model uses."""
    if t.joint_bound is not None and t.joint_bound < t.value:
        return " (joint 95 % bound, as used)"
    return " (95 % bound)"


def plot_fit(run: Any, path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Draw ``run`` (a :class:`~inertia_cli.noise.fit.FitRun` with diagnostics) to ``path``.

    The image format follows the suffix (png, pdf, svg; checked before drawing by
    :func:`~inertia_cli.io.output.check_plot_path`).
    """
    check_plot_path(path, force=force)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..errors import UsageError

    if run.allan is None or run.psd is None:
        raise UsageError("plot_fit: the fit was run without diagnostics (api.fit(..., diagnostics=True))")
    model = run.model
    names = list(model.channels)
    fig, axes = plt.subplots(len(names), 2, figsize=(11.0, 3.3 * len(names)), squeeze=False)
    for row, name in enumerate(names):
        full = model.channels[name]
        # the fitted total and the implied PSD use the detected terms only (bounds are not values)
        ch = dataclasses.replace(full, terms={
            k: (t if t.status in ("fitted", "given") else dataclasses.replace(t, status="absent", joint_bound=None))
            for k, t in full.terms.items()
        })
        al = run.allan.channels[name]
        ax = axes[row, 0]
        tau = np.asarray(al.tau_s)
        dev = np.asarray(al.dev)
        yerr = np.vstack([dev - np.asarray(al.dev_lo), np.asarray(al.dev_hi) - dev])
        ax.errorbar(tau, dev, yerr=yerr, fmt="o", ms=3, color="k", ecolor="0.5", capsize=2,
                    label="measured (68 % CI)")
        grid = np.logspace(np.log10(tau[0]), np.log10(tau[-1]), 200)
        ax.loglog(grid, ch.adev(grid), color="k", lw=1.6, label="fitted total")
        comps = full.avar_components(grid)
        for term in ("Q", "N", "B", "K", "R"):
            t = full.terms[term]
            if t.status == "absent" or t.value <= 0:
                continue
            ls = "-" if t.status in ("fitted", "given") else ":"
            ax.loglog(grid, np.sqrt(comps[term]), ls, color=_COLORS[term], lw=1,
                      label=f"{term}{_bound_label(t) if t.status == 'upper-bound' else ''}")
        for k, _ in enumerate(ch.gauss_markov, start=1):
            ax.loglog(grid, np.sqrt(comps[f"GM{k}"]), "--", color="tab:brown", lw=1, label=f"GM{k}")
        fit = full.fit or {}
        if fit.get("avar_model") and (fit.get("short_tau_filter") or fit.get("lines")):
            ax.loglog(fit["taus_used"], np.sqrt(np.asarray(fit["avar_model"], dtype=float)), "x--", color="tab:gray",
                      lw=1, ms=4, label="fit with filter/line terms")
        for ex in fit.get("taus_excluded", []):
            ax.axvline(ex["tau_s"], color="0.7", lw=0.8, ls=":")
        ax.set_ylim(dev.min() / 5, dev.max() * 5)
        ax.set_xlabel("tau [s]")
        ax.set_ylabel(f"Allan deviation [{al.unit}]")
        chi2 = (ch.fit or {}).get("reduced_chi2")
        verdict = (full.adequacy or {}).get("verdict")
        ax.set_title(f"{name}" + (f": model {verdict.upper()}" if verdict else "")
                     + (f"  (reduced chi^2 {chi2:.3g})" if isinstance(chi2, float) else ""),
                     color="tab:red" if verdict == "poor" else "black")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best")

        ax = axes[row, 1]
        f, s = run.psd[name]
        ax.loglog(f, s, color="0.4", lw=0.8, label="measured (Welch, two-sided)")
        ax.loglog(f, ch.psd_two_sided(f, sample_rate_hz=model.sample_rate_hz), color="k", lw=1.6,
                  label="model-implied")
        info = full.fit or {}
        bins = info.get("psd_bins") if info.get("method") == "psd" else None
        if bins:
            ax.loglog(bins["f_hz"], bins["psd"], "o", ms=2.5, color="tab:blue", label="log-binned PSD (fitted)")
            ax.loglog(bins["f_hz"], bins["model"], "-", color="tab:blue", lw=1, label="PSD fit")
        labelled: list[float] = []
        for k, ln in enumerate(full.lines or ()):
            # spectral lines: a marker at the peak, labelled with frequency and peak amplitude
            sel = (f >= ln.f_lo_hz) & (f <= ln.f_hi_hz)
            top = float(np.max(s[sel])) if np.any(sel) else float(np.interp(ln.frequency_hz, f, s))
            ax.axvspan(ln.f_lo_hz, ln.f_hi_hz, color="tab:red", alpha=0.15, lw=0)
            ax.plot([ln.frequency_hz], [top * 1.6], "v", color="tab:red", ms=5,
                    label="spectral line / hump" if k == 0 else None)
            # label the strongest lines (they come strongest first), not two within 20 % in f
            if len(labelled) < 4 and all(abs(np.log(ln.frequency_hz / g)) > 0.18 for g in labelled):
                labelled.append(ln.frequency_hz)
                ax.annotate(f"{ln.frequency_hz:.3g} Hz {ln.kind}\n{ln.amplitude:.2g} {al.unit}",
                            (ln.frequency_hz, top * 1.6), textcoords="offset points", xytext=(3, 4), fontsize=6,
                            color="tab:red")
        ax.set_xlabel("f [Hz]")
        ax.set_ylabel(f"PSD [({al.unit})^2/Hz]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fmt = Path(path).suffix.lstrip(".").lower()
    with atomic_output(path, force=force) as tmp:
        fig.savefig(tmp, dpi=100, format=fmt)
    plt.close(fig)
    return Path(path)
