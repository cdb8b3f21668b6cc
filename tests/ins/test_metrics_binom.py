"""The order-statistic CIs use scipy.stats' binomial through the same special functions, bit
for bit, without importing scipy.stats at run time (issue 13: ``predict`` start-up)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from scipy.stats import binom as reference

from inertia_cli.ins import metrics

REPO = Path(__file__).resolve().parents[2]


def test_binomial_equals_scipy_stats_bit_for_bit() -> None:
    for n in (1, 2, 3, 7, 20, 100, 999):
        for p in (0.025, 0.05, 0.5, 0.9, 0.95, 0.975):
            for q in (0.005, 0.025, 0.05, 0.5, 0.95, 0.975, 0.995):
                assert metrics.binom.ppf(q, n, p) == float(reference.ppf(q, n, p))
            for k in range(-2, n + 3):
                assert metrics.binom.cdf(k, n, p) == float(reference.cdf(k, n, p))


def test_metrics_do_not_import_scipy_stats() -> None:
    code = ("import sys, numpy as np\nfrom inertia_cli.ins.metrics import quantile_with_ci\n"
            "quantile_with_ci(np.arange(50.0), 0.95)\nprint('scipy.stats' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
