"""Our Greenhall EDF, B1 theory and simple EDFs against allantools (the oracle), and the
run-time promise behind them: ``compute_allan`` imports neither allantools nor scipy.stats."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from allantools import ci as at_ci

from inertia_cli.noise import edf as E

REPO = Path(__file__).resolve().parents[2]

_CASES = [
    (alpha, d, ov, mod, m, n)
    for alpha in range(-4, 3)
    for d in (1, 2, 3)
    if alpha + 2 * d > 1
    for ov, mod in ((True, False), (False, False), (True, True))
    for m in (1, 2, 3, 7, 33, 100, 1000, 12_345)
    for n in (1_000, 100_003, 10_000_000)
    if n > (d + 1) * m + 2
]


def test_greenhall_edf_equals_allantools_everywhere_it_answers() -> None:
    """Every case (alpha, d, stride, filter, m, N) of the paper's cases 1-4 allantools computes."""
    checked = 0
    for alpha, d, ov, mod, m, n in _CASES:
        try:
            ref = at_ci.edf_greenhall(alpha, d, m, n, overlapping=ov, modified=mod)
        except NotImplementedError:  # case 4.1: both must refuse
            with pytest.raises(NotImplementedError):
                E.greenhall_edf(alpha, d, m, n, overlapping=ov, modified=mod)
            continue
        except AssertionError:
            # allantools' table-2 lookup asserts for alpha = -4 (its row 6 exists but is not
            # admitted); ours reads the paper's row. Checked below against the basic sum.
            continue
        got = E.greenhall_edf(alpha, d, m, n, overlapping=ov, modified=mod)
        # the same arithmetic in the same order: bit for bit (results did not move when the
        # code moved out of allantools)
        assert got == float(ref), (alpha, d, ov, mod, m, n)
        checked += 1
    assert checked > 500


def test_alpha_minus_4_table_agrees_with_the_exact_basic_sum() -> None:
    """Where allantools asserts (ohdev, alpha = -4, long series) the asymptotic table 2 value is
    within the paper's stated accuracy (a few %) of the exact eq. (13) sum."""
    for m, n in ((33, 100_000), (100, 100_000), (1000, 10_000_000)):
        table = E.greenhall_edf(-4, 3, m, n, overlapping=True, modified=False)
        exact = E.greenhall_edf_simple(-4, 3, m, m, m, n)
        assert table == pytest.approx(exact, rel=0.05)


def test_b1_theory_and_simple_edf_equal_allantools() -> None:
    for n in (8, 9, 20, 29):
        for mu in (2, 1, 0, -1, -2, -3):
            assert E.b1_theory(n, mu) == float(at_ci.b1_theory(n, mu))
    for alpha in (2, 1, 0, -1, -2):
        for m in (1, 4, 100):
            assert E.edf_simple(10_000, m, alpha) == pytest.approx(float(at_ci.edf_simple(10_000, m, alpha)), rel=1e-13)
    assert E.greenhall_edf_simple(2, 2, 100, 100, 100, 10_000) == pytest.approx(
        float(at_ci.edf_greenhall_simple(2, 2, 100, 100, 100, 10_000)), rel=1e-12)


def test_compute_allan_imports_neither_allantools_nor_scipy_stats() -> None:
    code = (
        "import sys, numpy as np\n"
        "from inertia_cli.model import Recording\n"
        "from inertia_cli.noise.allan import compute_allan\n"
        "y = np.random.default_rng(0).normal(size=20000)\n"
        "r = compute_allan(Recording.from_uniform({'gyro_x': y}, 10.0), taus='log:5')\n"
        "for est in ('adev', 'mdev', 'ohdev'):\n"
        "    compute_allan(Recording.from_uniform({'gyro_x': y}, 10.0), estimator=est)\n"
        "print(sorted(m for m in sys.modules if m.startswith(('allantools', 'scipy.stats'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_chi2_interval_equals_scipy_stats() -> None:
    from scipy.stats import chi2

    edf = np.array([0.7, 1.3, 7.0, 250.0, 3e6])
    for p in (0.5, 0.683, 0.95):
        lo, hi = E.chi2_interval(np.ones_like(edf), edf, p)
        np.testing.assert_array_equal(lo, np.sqrt(edf / chi2.ppf(0.5 + p / 2, edf)))  # bit for bit
        np.testing.assert_array_equal(hi, np.sqrt(edf / chi2.ppf(0.5 - p / 2, edf)))
