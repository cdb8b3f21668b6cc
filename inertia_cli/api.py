"""The library API: one function per CLI verb, taking paths or dataclasses and returning
dataclasses. It never prints, exits or reads ``sys.argv``; randomness comes only through an
explicit ``numpy.random.Generator`` (keyword ``rng``) or an integer ``seed``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover - typing only; the API imports numpy lazily
    from .model import Recording
    from .noise.allan import AllanResult

__all__: list[str] = []

# =========================================================================================
# ingest / info (issue 2)
# =========================================================================================


# =========================================================================================
# allan (issue 3)
# =========================================================================================


def allan(
    recording: Recording,
    *,
    taus: str | Sequence[float] = "octave",
    estimator: str = "oadev",
    ci_level: float = 0.683,
    channels: Sequence[str] | None = None,
    noise_model: Any = None,
) -> AllanResult:
    """Allan-family deviation with confidence intervals of a recording (``inertia allan``).

    A thin wrapper of :func:`inertia_cli.noise.allan.compute_allan`; see it for the
    parameters. Returns an :class:`~inertia_cli.noise.allan.AllanResult` (SI units).
    """
    from .noise.allan import compute_allan

    return compute_allan(
        recording, taus=taus, estimator=estimator, ci_level=ci_level, channels=channels,
        noise_model=noise_model,
    )


__all__ += ["allan"]


# =========================================================================================
# fit / synth (issue 4)
# =========================================================================================


# =========================================================================================
# align / reproduce (issue 5)
# =========================================================================================


# =========================================================================================
# predict / qualify / report (issue 6)
# =========================================================================================
