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

__all__ = ["plot_transients", "symlog_ticks"]

_ROWS = (("roll", 1, "roll (about North, paper gamma)"), ("pitch", 0, "pitch (about East, paper upsilon)"),
         ("heading", 2, "heading (about Up, paper psi)"))


def symlog_ticks(ax: Any, tol_deg: float) -> None:
    """Ticks of a symmetric-log error axis (linear within a tenth of the tube) that never
    overlap: 0, +/- the tube, then whole decades from 10 x the tube's decade, labelled plainly
    ("0.05", "1", "10"); no ticks inside the linear zone besides 0."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    lo, hi = ax.get_ylim()
    top = max(abs(lo), abs(hi))
    first = 10.0 ** (np.floor(np.log10(tol_deg)) + 1.0)
    if first / tol_deg < 4.0:  # a decade too close to the tube's label: start one later
        first *= 10.0
    decades = [d for d in first * 10.0 ** np.arange(0, 6) if d <= top * 1.0001]
    pos = [tol_deg] + decades
    ax.yaxis.set_major_locator(FixedLocator(sorted([-v for v in pos] + [0.0] + pos)))
    ax.yaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: "0" if v == 0 else f"{v:g}"))


def plot_transients(result: Any, path: str | os.PathLike[str], *, force: bool = False, title: str | None = None) -> Path:
    """Write a PNG/PDF/SVG of the transients of ``result`` (an :class:`AlignmentResult`).

    The vertical axis is symmetric-log (linear within a tenth of the tube), so the 4-degree
    start and the +/- tolerance tube are both readable; its ticks are 0, the tube and whole
    decades (:func:`symlog_ticks`). Each panel's title gives the channel and its median
    alignment time; one legend under the panels (it covers no trace). The bound drawn is the
    one of the aligner's hardware (torqued, or geo-held for the optimization aligner).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = result.scenario
    tol = sc.tolerance_rad * RAD_TO_DEG
    t = result.history_time_s
    names = list(result.aligners)
    fig, axes = plt.subplots(3, len(names), figsize=(5.5 * len(names), 8.6), sharex=True, squeeze=False)
    handles: dict[str, Any] = {}
    for j, name in enumerate(names):
        ar = result.aligners[name]
        h = ar.history_rad.astype(float) * RAD_TO_DEG  # (runs, m, 3)
        bound = result.bound_for(name) if hasattr(result, "bound_for") else None
        for i, (chname, ch, label) in enumerate(_ROWS):
            ax = axes[i][j]
            handles.setdefault("tube", ax.axhspan(-tol, tol, color="tab:green", alpha=0.15, lw=0,
                                                  label=f"tube +/-{tol:g} deg"))
            if h.shape[0] > 1:
                lo, med, hi = np.percentile(h[:, :, ch], [5, 50, 95], axis=0)
                handles.setdefault("band", ax.fill_between(t, lo, hi, color="tab:blue", alpha=0.3, lw=0,
                                                           label="5-95 % of runs"))
                (line,) = ax.plot(t, med, color="tab:blue", lw=1.0, label="median of runs")
            else:
                (line,) = ax.plot(t, h[0, :, ch], color="tab:blue", lw=1.0, label="error")
            handles.setdefault("line", line)
            ts = ar.time_summary(chname)
            if not ts.median_censored:
                handles.setdefault("t", ax.axvline(ts.median_s, color="tab:red", lw=0.8, ls="--",
                                                   label="median alignment time"))
                when = f"t_align {ts.median_s:.0f} s (median)"
            else:
                when = f"median run not aligned ({ts.censored}/{ar.runs} censored)"
            ax.set_title(f"{name}: {chname}, {when}", fontsize=8.5)
            if bound is not None:
                bs = bound.std_rad[:, ch] * RAD_TO_DEG
                k = bound.k
                style = "--" if bound.information == "torqued" else "-."
                (bl,) = ax.plot(bound.time_s, k * bs, color="k", lw=0.9, ls=style,
                                label=f"{bound.information} bound +/-{k:.2g} sigma (optimal estimator)")
                ax.plot(bound.time_s, -k * bs, color="k", lw=0.9, ls=style)
                handles.setdefault(f"bound {bound.information}", bl)
            start = ar.extra.get("stage2_start_s")
            if start is not None and np.isfinite(start).any():
                handles.setdefault("g", ax.axvline(float(np.median(start[np.isfinite(start)])), color="0.4", lw=0.8,
                                                   ls=":", label="gyrocompassing starts"))
            ax.set_yscale("symlog", linthresh=tol / 10.0, linscale=0.5)
            symlog_ticks(ax, tol)
            ax.grid(True, which="major", alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"{label} [deg]", fontsize=8)
        axes[-1][j].set_xlabel("time [s]")
    fig.legend(list(handles.values()), [x.get_label() for x in handles.values()], loc="lower center",
               ncol=min(4, len(handles)), fontsize=8, frameon=False)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0.0, 0.07, 1.0, 1.0))
    with atomic_output(path, force=force) as tmp:
        fmt = Path(path).suffix.lstrip(".").lower() or "png"
        fig.savefig(tmp, dpi=110, format=fmt)
    plt.close(fig)
    return Path(path)
