"""The streamed channel statistics (``io/validate.py`` ChannelStats): fed in chunks cut anywhere,
the two largest and two smallest distinct values and their counts equal the whole array's
(np.unique), and so do the sums; the chunks whose extreme does not reach the second value so
far are skipped after one pass (issue 13), which must change nothing."""

from __future__ import annotations

import numpy as np
import pytest

from inertia_cli.io.validate import ChannelStats


def _top2(a: np.ndarray, largest: bool) -> list[tuple[float, int]]:
    vals, counts = np.unique(a, return_counts=True)
    order = slice(None, None, -1) if largest else slice(None)
    return [(float(v), int(c)) for v, c in list(zip(vals[order], counts[order]))[:2]]


def _fed(a: np.ndarray, cuts: list[int]) -> ChannelStats:
    st = ChannelStats()
    edges = [0, *sorted(cuts), a.size]
    for s, e in zip(edges[:-1], edges[1:]):
        st.update(a[s:e], s)
    return st


@pytest.mark.parametrize("kind", ["white", "quantized", "two-level", "clipped", "constant", "rising"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_extremes_and_counts_equal_the_whole_array(kind: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 20_000
    a = {
        "white": rng.normal(size=n),
        "quantized": np.round(rng.normal(size=n) * 3) / 3,  # many ties at every level
        "two-level": rng.integers(0, 2, size=n) * 0.05,
        "clipped": np.clip(rng.normal(size=n), -1.5, 1.5),  # the extremes recur in later chunks
        "constant": np.full(n, 0.25),
        "rising": np.linspace(-1, 1, n),  # every chunk raises the maximum
    }[kind]
    cuts = sorted(set(rng.integers(1, n, size=int(rng.integers(1, 40))).tolist()))
    st = _fed(a, cuts)
    assert st.top == _top2(a, largest=True)
    assert st.bottom == _top2(a, largest=False)
    one = _fed(a, [])
    assert st.n == one.n == n
    np.testing.assert_allclose(st.mean, np.mean(a), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(st.std, np.std(a, ddof=1), rtol=1e-9, atol=1e-15)
