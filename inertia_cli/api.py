"""The library API: one function per CLI verb, taking paths or dataclasses and returning
dataclasses. It never prints, exits or reads ``sys.argv``; randomness comes only through an
explicit ``numpy.random.Generator`` (keyword ``rng``) or an integer ``seed``.
"""

from __future__ import annotations

__all__: list[str] = []

# =========================================================================================
# ingest / info (issue 2)
# =========================================================================================


# =========================================================================================
# allan (issue 3)
# =========================================================================================


# =========================================================================================
# fit / synth (issue 4)
# =========================================================================================


# =========================================================================================
# align / reproduce (issue 5)
# =========================================================================================
import os as _os_align  # noqa: E402 - kept inside this section to avoid merge conflicts
from typing import TYPE_CHECKING as _TC_ALIGN, Any as _AnyA  # noqa: E402

if _TC_ALIGN:  # pragma: no cover
    from .ins.reproduce import PaperReproduction
    from .ins.scenario import Scenario
    from .ins.simulate import AlignmentResult


def align(
    scenario: "Scenario | str | _os_align.PathLike[str] | None" = None,
    *,
    noise_model_path: "str | _os_align.PathLike[str] | None" = None,
    progress: "_AnyA" = None,
    **overrides: "_AnyA",
) -> "AlignmentResult":
    """Simulate platform-INS alignment (``inertia align``); returns an :class:`AlignmentResult`.

    Parameters
    ----------
    scenario : Scenario, path to a TOML scenario, or None (the paper's set-up, noise off)
    noise_model_path : path, optional
        A NoiseModel JSON file (``inertia.noise-model/1``) driving the sensor noise.
    progress : object with ``advance(k)``, optional
    **overrides
        Keyword arguments of :func:`inertia_cli.ins.scenario.apply_overrides` (SI units:
        ``lat_rad``, ``initial_rad`` = (pitch, roll, heading), ``tolerance_rad``, ``t_max_s``,
        ``runs``, ``seed``, ``aligner``, ``optimizer``, ``priority``, ``gyro_bias_rad_s``,
        ``accel_bias_m_s2``, ``noise_color``, ``noise_level``, ...).
    """
    from .ins.scenario import Scenario, apply_overrides
    from .ins.simulate import simulate_alignment

    if scenario is None:
        sc = Scenario()
    elif isinstance(scenario, Scenario):
        sc = scenario
    else:
        sc = Scenario.from_toml(scenario)
    if noise_model_path is not None:
        from .noise.model import load_noise_model

        overrides["noise_model"] = load_noise_model(noise_model_path)
        overrides["noise_model_path"] = str(noise_model_path)
    sc = apply_overrides(sc, **overrides)
    return simulate_alignment(sc, progress=progress)


def reproduce_paper(*, runs: int = 30, seed: int | None = None, progress: "_AnyA" = None) -> "PaperReproduction":
    """Run the paper's set-up (no noise and the five colours) through both aligners."""
    from .ins.reproduce import reproduce_paper as _run

    return _run(runs=runs, seed=seed, progress=progress)


__all__ += ["align", "reproduce_paper"]


# =========================================================================================
# predict / qualify / report (issue 6)
# =========================================================================================
