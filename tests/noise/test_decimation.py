"""Decimation (the phase at multiples of m, collected chunk by chunk) against direct indexing."""

from __future__ import annotations

import numpy as np
import pytest

from inertia_cli.noise.allan_engine import Decimation


@pytest.mark.parametrize("rows", [[0, 1, 2], [1, 2], [0, 2], [2, 0], [1]])
@pytest.mark.parametrize("m", [1, 3, 7, 64])
def test_take_equals_direct_indexing(rng: np.random.Generator, rows: list[int], m: int) -> None:
    n = 1000
    x = rng.normal(size=(3, n))
    count = (n - 1) // m + 1
    dec = Decimation(m, count, rows)
    # a growing buffer that keeps a history, cut at odd offsets
    starts = []
    for e1 in [1, 2, 17, 101, 333, 334, 640, 999, n]:
        p0 = max(0, min(dec.filled * m, e1 - 50))  # the buffer starts at or before the next point
        starts.append(p0)
        done = dec.take(x[:, p0:e1], p0, e1)
    assert max(starts) > 0  # the buffer did move
    assert done
    np.testing.assert_array_equal(dec.data, x[np.ix_(rows, np.arange(count) * m)])
