"""Non-stationarity: the Allan variance of the record's segments compared by an F test.

:func:`stationarity_tests` cuts the block series (steps taken out) into :data:`N_SEGMENTS`
segments of two halves each and tests, per tau, whether ln AVAR differs between the segments
more than between the halves of a segment. The taus are 1, 16 and 64 samples (from the sums
kept inside each block, :data:`~inertia_cli.health.blocks.WITHIN_BLOCK_TAUS`) and 1, 4, 16, ...
blocks, while each half holds :data:`STATIONARITY_MIN_CLUSTERS` clusters of tau: so the test
runs from 16 halves x 2 blocks x 256 samples = 8192 samples on, the tau grid growing with the
record. ``docs/health.md`` (Non-stationarity) has the why.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from ..distributions import f_sf
from .result import ALPHA, StationarityTest

__all__ = ["N_SEGMENTS", "STATIONARITY_MIN_BLOCKS", "STATIONARITY_MIN_CLUSTERS", "STATIONARITY_MIN_SPREAD",
           "stationarity_tests"]

#: Stationarity: the record is cut into this many segments, each in two halves.
N_SEGMENTS: int = 8
#: Stationarity: a tau is tested when each half segment holds this many tau-long clusters.
STATIONARITY_MIN_CLUSTERS: int = 32
#: Stationarity: the test runs when each half segment holds this many blocks (2 blocks of 256
#: samples = 32 clusters of 16 samples: the shortest tau beyond one sample can be tested).
STATIONARITY_MIN_BLOCKS: int = 2
#: Stationarity: a significant difference between segments counts only when the estimated
#: segment-to-segment spread of ln AVAR exceeds this (0.1 = about 5 % in ADEV): a long
#: record resolves changes too small to matter for a fit.
STATIONARITY_MIN_SPREAD: float = 0.1


def stationarity_tests(y: NDArray[np.float64], within: Mapping[int, tuple[NDArray[np.float64], NDArray[np.float64]]],
                       block_samples: int, sample_rate_hz: float) -> tuple[StationarityTest, ...]:
    """Per-tau homogeneity of the Allan variance over N_SEGMENTS segments.

    ``y`` are the block means (blocks of ``block_samples`` samples at ``sample_rate_hz`` [Hz]);
    ``within`` maps a tau in samples (shorter than a block) to the per-block sums of squared
    differences at that tau and their counts (AVAR = sum / (2 count)).

    Each segment is cut into two halves of whole blocks; u = ln AVAR(tau) of each half. Under
    stationarity the 2J values are iid, nearly normal (each has a large EDF), so the segment
    means v_j and the within-segment differences w_j are independent and F = [sum (v_j - mean
    v)^2 / (J-1)] / [sum w_j^2 / (4J)] follows F(J-1, J), whatever the noise type and without an
    EDF model. Taus: those of ``within``, and 1, 4, 16, ... blocks, while each half holds
    STATIONARITY_MIN_CLUSTERS clusters of tau; nothing is tested below STATIONARITY_MIN_BLOCKS
    blocks per half. A tau is flagged when p < ALPHA / (number of taus) and the spread of the
    segments beyond their noise, sqrt(S_B - S_W), is at least STATIONARITY_MIN_SPREAD.
    """
    J = N_SEGMENTS
    hb = y.size // (2 * J)
    if hb < STATIONARITY_MIN_BLOCKS:
        return ()
    n_used = 2 * J * hb
    tau0 = 1.0 / sample_rate_hz
    u_all: list[tuple[float, NDArray[np.float64]]] = []
    for tau_n, (s, cnt) in sorted(within.items()):
        if hb * block_samples < STATIONARITY_MIN_CLUSTERS * tau_n:
            continue
        s2 = s[:n_used].reshape(2 * J, hb).sum(axis=1)
        n2 = cnt[:n_used].reshape(2 * J, hb).sum(axis=1)
        if np.all(s2 > 0):
            u_all.append((tau_n * tau0, np.log(s2 / (2.0 * n2))))
    yh = y[:n_used].reshape(2 * J, hb)
    c = np.concatenate((np.zeros((2 * J, 1)), np.cumsum(yh, axis=1)), axis=1)
    L = 1
    while hb >= STATIONARITY_MIN_CLUSTERS * L:
        s = (c[:, L:] - c[:, :-L]) / L
        d = s[:, L:] - s[:, :-L]
        a = 0.5 * np.mean(d * d, axis=1)
        if np.all(a > 0):
            u_all.append((L * block_samples * tau0, np.log(a)))
        L *= 4
    out = []
    for tau, u in u_all:
        v = 0.5 * (u[0::2] + u[1::2])
        w = u[0::2] - u[1::2]
        sb = float(np.sum((v - v.mean()) ** 2) / (J - 1))
        sw = float(np.sum(w * w) / (4 * J))
        f = sb / sw if sw > 0 else math.inf
        p = f_sf(f, J - 1, J) if math.isfinite(f) else 0.0
        spread = math.sqrt(max(sb - sw, 0.0))
        ratio = math.exp(0.5 * float(v.max() - v.min()))
        flagged = p < ALPHA / len(u_all) and spread >= STATIONARITY_MIN_SPREAD
        out.append(StationarityTest(tau, f, p, spread, ratio, flagged))
    return tuple(out)
