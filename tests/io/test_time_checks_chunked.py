"""The streamed time-axis checks (gaps, jitter, order) chunk by chunk against whole-array numpy."""

from __future__ import annotations

import numpy as np
import pytest

from inertia_cli.errors import InputDataError
from inertia_cli.io.validate import GAP_FACTOR, StreamChecker


def _checker(fs: float, **kw: object) -> StreamChecker:
    return StreamChecker("t.h5", {}, fs, row_name=lambda r: f"sample {r}", at_rest=False, **kw)  # type: ignore[arg-type]


def _feed(ch: StreamChecker, t: np.ndarray, cuts: list[int]) -> None:
    edges = [0, *cuts, t.size]
    for a, b in zip(edges[:-1], edges[1:]):
        ch.update(t[a:b], {})


@pytest.mark.parametrize("cuts", [[], [1], [2, 3, 500], [999], [128, 257, 700]])
def test_gaps_and_jitter_equal_whole_array(rng: np.random.Generator, cuts: list[int]) -> None:
    fs, n = 100.0, 1000
    dt = 1.0 / fs + 1e-5 * rng.normal(size=n - 1)
    dt[[10, 400, 999 - 1]] = [0.5, 0.07, 0.3]  # three gaps (> GAP_FACTOR / fs), one in the last step
    t = np.concatenate(([3.0], 3.0 + np.cumsum(dt)))
    ch = _checker(fs, allow_gaps=True)
    _feed(ch, t, cuts)
    d = np.diff(t)
    is_gap = d > GAP_FACTOR / fs
    assert [(g.index, g.start_s, g.duration_s) for g in ch.gaps] == [
        (int(i + 1), float(t[i]), float(d[i])) for i in np.flatnonzero(is_gap)]
    dev = d[~is_gap] - 1.0 / fs
    assert ch._jit_n == dev.size
    assert ch._jit_max == float(np.abs(dev).max())
    np.testing.assert_allclose(ch._jit_s2, float(np.sum(dev * dev)), rtol=1e-12)


@pytest.mark.parametrize("cuts", [[], [5], [6], [7]])
def test_non_finite_intervals_are_left_out_of_the_jitter(cuts: list[int]) -> None:
    t = np.arange(20) / 10.0
    t[6] = np.nan
    ch = _checker(10.0)
    _feed(ch, t, cuts)
    d = np.diff(t)
    dev = d[np.isfinite(d)] - 0.1
    assert ch._jit_n == dev.size == 17
    np.testing.assert_allclose(ch._jit_s2, float(np.sum(dev * dev)), rtol=1e-12, atol=1e-30)


@pytest.mark.parametrize("cut", [0, 4, 5, 6])
@pytest.mark.parametrize("bad", ["dup", "back"])
def test_order_error_names_the_sample_and_both_times(cut: int, bad: str) -> None:
    t = np.arange(10) / 10.0
    t[5] = t[4] if bad == "dup" else 0.35
    t[6] = np.nan if cut == 6 else t[6]  # a NaN elsewhere does not hide the order error
    ch = _checker(10.0)
    with pytest.raises(InputDataError) as ei:
        _feed(ch, t, [cut] if cut else [])
    msg = str(ei.value)
    assert "sample 5:" in msg and f"time_s={float(t[5])!r}" in msg and f"previous sample at {float(t[4])!r}" in msg
    assert ("duplicate" in msg) == (bad == "dup")
