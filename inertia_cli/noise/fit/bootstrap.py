"""Parametric-bootstrap intervals for the weighted fit, through the team synthesizer."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...errors import UsageError
from ..model import ChannelNoise, Term
from .allan_gls import point_estimate
from .common import FIT_TERMS
from .result import AvarFit

__all__ = ["bootstrap_intervals"]


def bootstrap_intervals(
    fit: AvarFit,
    m: NDArray[np.int64],
    n_samples: int,
    sample_rate_hz: float,
    *,
    rng: np.random.Generator,
    n_boot: int = 100,
    kind: str = "gyro",
    correlated: bool = True,
) -> tuple[dict[str, tuple[float, float]], NDArray[np.float64]]:
    """68 % intervals of the detected terms by parametric bootstrap.

    ``n_boot`` records of the same length are synthesized (:func:`inertia_cli.noise.synth.
    synthesize_channel`) from the fitted model (the IEEE terms at their full-model estimates;
    lines and the filter nuisance are not synthesized), their overlapping AVAR is computed at
    the same ``m`` and refitted by the whole estimator (covariance re-estimated each time,
    :func:`~.allan_gls.point_estimate`). The standard deviation s* of each detected theta over
    the replicates gives the interval [sqrt(max(theta - s*, 0)), sqrt(theta + s*)]. This
    captures what the Gauss approximation misses (non-Gaussian AVAR at long tau, the
    approximate correlation model) at the cost of n_boot syntheses.

    Returns
    -------
    (intervals by term name, (n_boot, len(kept)) array of replicate thetas)
    """
    from ..allan import allan_deviation
    from ..synth import synthesize_channel

    if fit.gauss_markov:
        raise UsageError("bootstrap intervals are not implemented with Gauss-Markov terms")
    if n_boot < 10:
        raise UsageError(f"n_boot={n_boot}: at least 10 replicates are needed for a standard deviation")
    kept = list(fit.kept)
    assert fit.theta_all is not None
    full = {nm: float(v) for nm, v in zip(fit.columns, fit.theta_all) if nm in FIT_TERMS}
    truth = ChannelNoise(kind, {k: Term(math.sqrt(max(v, 0.0)), None, "given") for k, v in full.items()})  # type: ignore[arg-type]
    m = np.asarray(m, dtype=np.int64)
    tau = m / float(sample_rate_hz)
    batch = int(max(1, min(n_boot, 20_000_000 // max(int(n_samples), 1))))
    thetas = []
    done = 0
    while done < n_boot:
        k = min(batch, n_boot - done)
        y = synthesize_channel(truth, int(n_samples), float(sample_rate_hz), rng=rng, n_series=k, include_bias=False)
        dev, _ = allan_deviation(np.ascontiguousarray(y.T), float(sample_rate_hz), m)
        dev = dev.reshape(m.size, k)
        for j in range(k):
            est = point_estimate(tau, dev[:, j] ** 2, m, n_samples, terms=fit.terms, kind=kind, correlated=correlated)
            thetas.append([est.get(name, 0.0) for name in kept])
        done += k
    th = np.array(thetas, dtype=np.float64).reshape(len(thetas), len(kept))
    sd = th.std(axis=0, ddof=1)
    out = {}
    for i, name in enumerate(kept):
        t0 = float(fit.theta[i])
        out[name] = (math.sqrt(max(t0 - sd[i], 0.0)), math.sqrt(t0 + sd[i]))
    return out, th
