"""Parametric-bootstrap intervals for the weighted fit, through the team synthesizer."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...errors import UsageError
from ..model import ChannelNoise, Term
from .common import default_edf
from .result import AvarFit
from .spectral import AvarProblem
from .weighted import reweighted_fit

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
    """68 % intervals of the fitted terms by parametric bootstrap.

    ``n_boot`` records of the same length are synthesized (:func:`inertia_cli.noise.synth.
    synthesize_channel`) from the fitted model (fitted terms only), their overlapping AVAR is
    computed at the same ``m`` and refitted with the same terms (same weighting, no
    elimination). The standard deviation s* of each theta over the replicates replaces the
    covariance one: interval [sqrt(max(theta - s*, 0)), sqrt(theta + s*)]. This captures
    what the covariance misses (non-Gaussian AVAR at long tau, the approximate correlation
    model) at the cost of n_boot syntheses.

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
    truth = ChannelNoise(kind, {k: Term(math.sqrt(float(t)), None, "given") for k, t in zip(kept, fit.theta)})  # type: ignore[arg-type]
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
            prob = AvarProblem(tau, dev[:, j] ** 2, m, n_samples, default_edf(), kind, correlated)
            x = reweighted_fit(prob, kept, 0)[0]
            thetas.append(x[: len(kept)])
        done += k
    th = np.array(thetas)
    sd = th.std(axis=0, ddof=1)
    out = {}
    for i, name in enumerate(kept):
        t0 = float(fit.theta[i])
        out[name] = (math.sqrt(max(t0 - sd[i], 0.0)), math.sqrt(t0 + sd[i]))
    return out, th

