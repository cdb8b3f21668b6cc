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
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..io.output import atomic_output, check_plot_path
from ..model import channel_kind
from .allan_text import deviation_display_unit

__all__ = ["allan_figure", "plot_allan", "SLOPE_GUIDES"]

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


def _curves(result: Any) -> tuple[str, float, dict[str, tuple[str, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]]:
    """(estimator, ci_level, {name: (unit, tau, dev, lo, hi)}) of an AllanResult or of its
    ``inertia.allan/1`` dict (missing bounds become NaN)."""
    def arr(v: Any) -> np.ndarray:
        if v is None:
            return np.array([], dtype=float)
        return np.asarray([np.nan if x is None else x for x in np.asarray(v, dtype=object).tolist()], dtype=float)

    if isinstance(result, Mapping):
        chans = result.get("channels") or {}
        out = {}
        for n, c in chans.items():
            dev = arr(c["dev"])
            lo, hi = arr(c.get("dev_lo")), arr(c.get("dev_hi"))
            out[n] = (c.get("unit", ""), arr(c["tau_s"]), dev, lo if lo.size else np.full_like(dev, np.nan),
                      hi if hi.size else np.full_like(dev, np.nan))
        return str(result.get("estimator", "oadev")), float(result.get("ci_level", 0.683)), out
    out = {n: (ch.unit, np.asarray(ch.tau_s, dtype=float), np.asarray(ch.dev, dtype=float),
               np.asarray(ch.dev_lo, dtype=float), np.asarray(ch.dev_hi, dtype=float))
           for n, ch in result.channels.items()}
    return result.estimator, float(result.ci_level), out


def allan_figure(
    result: Any, model: Any = None, *, display_units: bool = False, title: str | None = None,
) -> Any:
    """The matplotlib Figure of an Allan result: one panel per sensor kind (gyro, accel), each
    channel's deviation with its confidence-interval error bars (joined by lines when there is
    no model) and the slope guides.

    ``result`` is an :class:`~inertia_cli.noise.allan.AllanResult` or its ``inertia.allan/1``
    dict. With ``model`` (a :class:`~inertia_cli.noise.model.NoiseModel` or its
    ``inertia.noise-model/1`` dict) each modelled channel also gets the model's closed-form
    deviation: fitted and given terms solid, and, where terms are only bounded (status
    ``upper-bound``), the model with them at their bounds dotted. The caller saves or embeds
    the figure and closes it (``matplotlib.pyplot.close``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    estimator, ci_level, curves = _curves(result)
    full = seen = None
    if model is not None:
        from ..lot.predict import drop_unseen
        from ..noise.model import NoiseModel

        full = model if isinstance(model, NoiseModel) else NoiseModel.from_dict(model)
        seen = drop_unseen(full)[0]
    kinds = [k for k in ("gyro", "accel") if any(channel_kind(n) == k for n in curves)]
    fig, axes = plt.subplots(1, max(len(kinds), 1), figsize=(6.4 * max(len(kinds), 1), 4.8), squeeze=False)
    what = _NAME.get(estimator, estimator)
    for ax, kind in zip(axes[0], kinds):
        names = [n for n in curves if channel_kind(n) == kind]
        all_dev = np.concatenate([curves[n][2] for n in names])
        unit, f = deviation_display_unit(kind, all_dev) if display_units else (curves[names[0]][0], 1.0)
        taus, devs = [], []
        for i, n in enumerate(names):
            _, tau, dev, lo, hi = curves[n]
            dev = dev * f
            yerr = np.nan_to_num(np.vstack([dev - lo * f, hi * f - dev]), nan=0.0)
            ax.errorbar(tau, dev, yerr=yerr, fmt="o" if full is not None else "o-", ms=3, lw=1.0, capsize=2, label=n, color=f"C{i}")
            if full is not None and seen is not None and n in full.channels and tau.size:
                t = np.geomspace(tau.min(), tau.max(), 200)
                ax.loglog(t, np.sqrt(seen.channels[n].avar(t)) * f, "-", color=f"C{i}", lw=1.5, alpha=0.8)
                if any(x.status == "upper-bound" for x in full.channels[n].terms.values()):
                    ax.loglog(t, np.sqrt(full.channels[n].avar(t)) * f, ":", color=f"C{i}", lw=1.0)
            taus.append(tau)
            devs.append(dev)
        _guides(ax, np.concatenate(taus), np.concatenate(devs))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("averaging time tau [s]")
        ax.set_ylabel(f"{what} [{unit}]")
        ax.set_title(f"{'gyroscopes' if kind == 'gyro' else 'accelerometers'} "
                     f"({100 * ci_level:.1f} % CI)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def plot_allan(
    result: Any, path: str | os.PathLike[str], *, display_units: bool = False, force: bool = False,
    title: str | None = None, model: Any = None,
) -> Path:
    """Draw :func:`allan_figure` of ``result`` (and ``model``) to ``path`` (.png, .svg or .pdf).

    Returns the written path. Raises :class:`~inertia_cli.errors.UsageError` for another
    suffix, :class:`~inertia_cli.errors.OutputError` if ``path`` exists without ``force``.
    """
    p = check_plot_path(path, force=force)
    import matplotlib.pyplot as plt

    fig = allan_figure(result, model, display_units=display_units, title=title)
    try:
        with atomic_output(p, force=force) as tmp:
            fig.savefig(tmp, format=p.suffix.lower()[1:], dpi=120)
    finally:
        plt.close(fig)
    return p
