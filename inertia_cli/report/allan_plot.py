"""Plot of Allan-family deviations (``inertia allan --plot allan.png|svg``): render only.

Log-log deviation versus tau per channel with confidence-interval error bars, reference slope
guides (-1 quantization, -1/2 white noise, 0 bias instability, +1/2 random walk, +1 ramp) and
axis labels with units; gyro and accelerometer channels on separate panels. SI units, or the
conventional display units with ``display_units`` (deg/h, ug or mg). matplotlib (Agg backend)
is imported only when a plot is drawn; the file is written through
:func:`inertia_cli.io.output.atomic_output`, its format following the suffix.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..io.output import atomic_output, check_plot_path
from ..model import channel_kind
from .allan_text import deviation_display_unit

__all__ = ["plot_allan", "SLOPE_GUIDES"]

#: (slope of the deviation, label) of the guide lines.
SLOPE_GUIDES: tuple[tuple[float, str], ...] = (
    (-1.0, "-1 (Q)"),
    (-0.5, "-1/2 (N)"),
    (0.0, "0 (B)"),
    (0.5, "+1/2 (K)"),
    (1.0, "+1 (R)"),
)

_NAME = {
    "oadev": "overlapping Allan deviation",
    "adev": "Allan deviation",
    "mdev": "modified Allan deviation",
    "ohdev": "overlapping Hadamard deviation",
    "hdev": "Hadamard deviation",
}


def _guides(ax: Any, tau: np.ndarray, dev: np.ndarray) -> None:
    t0, t1 = float(tau.min()), float(tau.max())
    if not (t1 > t0 > 0):
        return
    tc = np.sqrt(t0 * t1)
    dc = float(np.exp(np.mean(np.log(dev[dev > 0])))) if np.any(dev > 0) else 1.0
    grid = np.array([t0, t1])
    for slope, label in SLOPE_GUIDES:
        y = dc * (grid / tc) ** slope
        ax.loglog(grid, y, ls=":", lw=0.8, color="0.6", zorder=0)
        ax.annotate(label, (grid[-1], y[-1]), fontsize=7, color="0.45", xytext=(2, 0),
                    textcoords="offset points", va="center")


def plot_allan(
    result: Any, path: str | os.PathLike[str], *, display_units: bool = False, force: bool = False,
    title: str | None = None,
) -> Path:
    """Draw an :class:`~inertia_cli.noise.allan.AllanResult` to ``path`` (.png, .svg or .pdf).

    Returns the written path. Raises :class:`~inertia_cli.errors.UsageError` for another
    suffix, :class:`~inertia_cli.errors.OutputError` if ``path`` exists without ``force``.
    """
    p = check_plot_path(path, force=force)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = [k for k in ("gyro", "accel") if any(channel_kind(n) == k for n in result.channels)]
    fig, axes = plt.subplots(1, len(kinds), figsize=(6.4 * len(kinds), 4.8), squeeze=False)
    what = _NAME.get(result.estimator, result.estimator)
    for ax, kind in zip(axes[0], kinds):
        names = [n for n in result.channels if channel_kind(n) == kind]
        all_dev = np.concatenate([np.asarray(result.channels[n].dev) for n in names])
        unit, f = deviation_display_unit(kind, all_dev) if display_units else (result.channels[names[0]].unit, 1.0)
        taus, devs = [], []
        for n in names:
            ch = result.channels[n]
            tau, dev = np.asarray(ch.tau_s), np.asarray(ch.dev) * f
            yerr = np.vstack([dev - np.asarray(ch.dev_lo) * f, np.asarray(ch.dev_hi) * f - dev])
            ax.errorbar(tau, dev, yerr=yerr, fmt="o-", ms=3, lw=1.0, capsize=2, label=n)
            taus.append(tau)
            devs.append(dev)
        _guides(ax, np.concatenate(taus), np.concatenate(devs))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("averaging time tau [s]")
        ax.set_ylabel(f"{what} [{unit}]")
        ax.set_title(f"{'gyroscopes' if kind == 'gyro' else 'accelerometers'} "
                     f"({100 * result.ci_level:.1f} % CI)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    with atomic_output(p, force=force) as tmp:
        fig.savefig(tmp, format=p.suffix.lower()[1:], dpi=120)
    plt.close(fig)
    return p
