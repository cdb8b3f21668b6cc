"""Alignment transients (the paper's figures 7 and 8): error of the three channels for each
aligner with the tolerance tube and the bound (+/- k sigma of the optimal estimator, k for the
scenario's confidence); for Monte Carlo the 5-95 % band and the median over runs.

Render only (matplotlib, Agg); written through :func:`inertia_cli.io.output.atomic_output`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..io.output import atomic_output
from ..units import RAD_TO_DEG

__all__ = ["plot_transients"]

_ROWS = (("roll", 1, "roll (about North, paper gamma)"), ("pitch", 0, "pitch (about East, paper upsilon)"),
         ("heading", 2, "heading (about Up, paper psi)"))


def plot_transients(result: Any, path: str | os.PathLike[str], *, force: bool = False, title: str | None = None) -> Path:
    """Write a PNG/PDF/SVG of the transients of ``result`` (an :class:`AlignmentResult`).

    The vertical axis is symmetric-log (linear within a tenth of the tube), so the 4-degree
    start and the +/- tolerance tube are both readable.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = result.scenario
    tol = sc.tolerance_rad * RAD_TO_DEG
    t = result.history_time_s
    names = list(result.aligners)
    fig, axes = plt.subplots(3, len(names), figsize=(5.5 * len(names), 8.0), sharex=True, squeeze=False)
    for j, name in enumerate(names):
        ar = result.aligners[name]
        h = ar.history_rad.astype(float) * RAD_TO_DEG  # (runs, m, 3)
        for i, (_, ch, label) in enumerate(_ROWS):
            ax = axes[i][j]
            ax.axhspan(-tol, tol, color="tab:green", alpha=0.15, lw=0, label=f"tube +/-{tol:g} deg")
            if h.shape[0] > 1:
                lo, med, hi = np.percentile(h[:, :, ch], [5, 50, 95], axis=0)
                ax.fill_between(t, lo, hi, color="tab:blue", alpha=0.3, lw=0, label="5-95 % of runs")
                ax.plot(t, med, color="tab:blue", lw=1.0, label="median")
            else:
                ax.plot(t, h[0, :, ch], color="tab:blue", lw=1.0, label="error")
            ts = ar.time_summary(("pitch", "roll", "heading")[ch])
            if not ts.median_censored:
                ax.axvline(ts.median_s, color="tab:red", lw=0.8, ls="--", label=f"t_align {ts.median_s:.0f} s (median)")
            else:
                ax.plot([], [], " ", label=f"median run not aligned ({ts.censored}/{ar.runs} censored)")
            bound = result.bound_for(name) if hasattr(result, "bound_for") else None
            if bound is not None:
                bs = bound.std_rad[:, ch] * RAD_TO_DEG
                k = bound.k
                ax.plot(bound.time_s, k * bs, color="k", lw=0.9, ls="--",
                        label=f"bound +/-{k:.2g} sigma (optimal estimator)")
                ax.plot(bound.time_s, -k * bs, color="k", lw=0.9, ls="--")
            start = ar.extra.get("stage2_start_s")
            if start is not None and np.isfinite(start).any():
                ax.axvline(float(np.median(start[np.isfinite(start)])), color="0.4", lw=0.8, ls=":", label="gyrocompassing")
            ax.set_yscale("symlog", linthresh=tol / 10.0, linscale=0.5)
            ax.grid(True, which="both", alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"{label} [deg]", fontsize=8)
            if i == 0:
                ax.set_title(f"{name} ({ar.runs} run{'s' if ar.runs > 1 else ''})")
            ax.legend(fontsize=7, loc="upper right")
        axes[-1][j].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    with atomic_output(path, force=force) as tmp:
        fmt = Path(path).suffix.lstrip(".").lower() or "png"
        fig.savefig(tmp, dpi=110, format=fmt)
    plt.close(fig)
    return Path(path)
