"""The README example's prediction (seed 1, 100 runs) keeps its numbers (issue 13: predict made
faster "with the same numbers for the same seed").

The pin (``fixtures/golden/predict_example_seed1.json``, generator ``predict_pin.py`` beside this
test) was written by the code before the speed-up. Everything the Monte Carlo produces (draws,
aligner errors and times, transients, the attribution re-runs) and the fit must be equal
exactly; the bound (covariance recursion and error budget, now a compiled kernel that sums in a
different order than numpy's BLAS) to a relative 1e-12, or 1e-15 absolute for budget sources
with a negligible share (its rounding differences are about 1e-15 of each channel's total). Every string (verdicts, reasons with their formatted numbers) must be equal exactly.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from predict_pin import PIN, pinned_numbers, run_example  # noqa: E402

#: Relative tolerance of the numbers derived from the bound's covariance recursion.
BOUND_RTOL = 1e-12
#: ... and absolute tolerance: a budget source whose share is negligible (1e-17 of the channel's
#: variance) carries the rounding of the channel's total, relative 1e-15 of the total, not of
#: itself; its std [deg] and share are then compared to 1e-15.
BOUND_ATOL = 1e-15
#: Keys whose numbers come from the bound (the recursion or its error budget).
_BOUND_KEYS = ("bound", "bound_geo_held", "bound_std_deg", "bound_ratio", "dominant_term")


def _compare(got: Any, want: Any, path: str, from_bound: bool, diffs: list[str]) -> None:
    if isinstance(want, dict):
        if not isinstance(got, dict) or set(got) != set(want):
            diffs.append(f"{path}: keys {sorted(set(got) ^ set(want)) if isinstance(got, dict) else type(got)}")
            return
        for k in want:
            _compare(got[k], want[k], f"{path}.{k}", from_bound or k in _BOUND_KEYS or "bound" in k, diffs)
    elif isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            diffs.append(f"{path}: length {len(got) if isinstance(got, list) else type(got)} != {len(want)}")
            return
        for i, (g, w) in enumerate(zip(got, want)):
            _compare(g, w, f"{path}[{i}]", from_bound, diffs)
    elif isinstance(want, float) and isinstance(got, float) and from_bound:
        if not math.isclose(got, want, rel_tol=BOUND_RTOL, abs_tol=BOUND_ATOL):
            diffs.append(f"{path}: {got!r} != {want!r} (rtol {BOUND_RTOL}, atol {BOUND_ATOL})")
    elif got != want or type(got) is not type(want):
        diffs.append(f"{path}: {got!r} != {want!r}")


@pytest.mark.slow
def test_readme_example_keeps_its_numbers_for_seed_1() -> None:
    want = json.loads(PIN.read_text(encoding="utf-8"))
    got = json.loads(json.dumps(pinned_numbers(run_example())))
    diffs: list[str] = []
    _compare(got, want, "predict", False, diffs)
    assert not diffs, f"{len(diffs)} differences, first: " + "; ".join(diffs[:10])


def test_the_comparison_catches_a_changed_number() -> None:
    """The comparison itself: a Monte Carlo number must match exactly, a bound number to 1e-12
    (or 1e-15 absolute), a string exactly."""
    want = {"aligners": {"x": {"rms": 0.1, "verdict": "aligned"}}, "bound": {"std_deg": 0.2, "tiny": 1e-20}}
    cases = (({"rms": 0.1 * (1 + 1e-15)}, {}, 1), ({}, {"std_deg": 0.2 * (1 + 1e-14)}, 0),
             ({}, {"std_deg": 0.2 * (1 + 1e-9)}, 1), ({}, {"tiny": 2e-20}, 0), ({}, {"tiny": 1e-20 + 2e-15}, 1),
             ({"verdict": "not aligned"}, {}, 1), ({"rms": 0.1}, {}, 0))
    for aligner, bound, n in cases:
        got = {"aligners": {"x": {**want["aligners"]["x"], **aligner}}, "bound": {**want["bound"], **bound}}
        diffs: list[str] = []
        _compare(got, want, "p", False, diffs)
        assert len(diffs) == n, (got, diffs)
