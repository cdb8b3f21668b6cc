"""Deviation engine against independent published results: Stable32 tables and NBS14.

Data provenance: fixtures/reference/stable32/README.md. Tolerances: Stable32 prints 5
significant digits (5e-5 relative floor), so deviations are checked to 1e-4; NBS14 values are
published to 7 digits, checked to 1e-6. CI bounds of the octave tables are checked to 2e-3
(Stable32 rounding of three printed numbers plus its chi-square evaluation).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from inertia_cli.model import Recording
from inertia_cli.noise.allan import allan_deviation, compute_allan

S32 = Path(__file__).resolve().parents[2] / "fixtures" / "reference" / "stable32"
BACKENDS = ("numpy", "numba")


def _table(path: Path) -> dict[str, np.ndarray]:
    t = np.loadtxt(path, comments="#")
    return {
        "m": t[:, 0].astype(np.int64),
        "n": t[:, 2].astype(np.int64),
        "alpha": t[:, 3].astype(np.int64),
        "lo": t[:, 4],
        "dev": t[:, 5],
        "hi": t[:, 6],
    }


@pytest.fixture(scope="module")
def phasedat_rate() -> np.ndarray:
    x = np.loadtxt(S32 / "phasedat" / "PHASE.DAT", comments="#")
    assert x.size == 1001
    return np.diff(x)  # tau0 = 1 s: y_k = (x_{k+1} - x_k) / tau0


@pytest.fixture(scope="module")
def ocxo_rate() -> np.ndarray:
    f = np.loadtxt(S32 / "ocxo" / "ocxo_frequency.txt", comments="#")
    assert f.size == 19982
    return (f - f.mean()) / f.mean()  # Stable32's normalisation to fractional frequency


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("estimator", ["oadev", "adev", "mdev", "hdev"])
@pytest.mark.parametrize("suffix", ["", "_octave"])
def test_phasedat_deviations_and_term_counts(phasedat_rate, estimator, suffix, backend) -> None:
    ref = _table(S32 / "phasedat" / f"phase_dat_{estimator}{suffix}.txt")
    dev, n = allan_deviation(phasedat_rate, 1.0, ref["m"], estimator, backend=backend)
    np.testing.assert_allclose(dev, ref["dev"], rtol=1e-4)
    np.testing.assert_array_equal(n, ref["n"])


@pytest.mark.parametrize("estimator", ["oadev", "adev", "mdev", "hdev"])
def test_phasedat_octave_confidence_intervals(phasedat_rate, estimator) -> None:
    ref = _table(S32 / "phasedat" / f"phase_dat_{estimator}_octave.txt")
    rec = Recording.from_uniform({"gyro_x": phasedat_rate}, 1.0)
    given = compute_allan(
        rec, taus=ref["m"].astype(float), estimator=estimator, noise_model={"gyro_x": ref["alpha"]}
    ).channels["gyro_x"]
    np.testing.assert_allclose(given.dev_lo, ref["lo"], rtol=2e-3)
    np.testing.assert_allclose(given.dev_hi, ref["hi"], rtol=2e-3)
    # identified from the data: lag-1 ACF wherever >= 30 averages exist, same alpha as Stable32
    ours = compute_allan(rec, taus=ref["m"].astype(float), estimator=estimator).channels["gyro_x"]
    lag1 = np.array([s == "lag1" for s in ours.alpha_source])
    assert lag1.sum() >= 5
    np.testing.assert_array_equal(ours.alpha[lag1], ref["alpha"][lag1])
    np.testing.assert_allclose(ours.dev_lo[lag1], ref["lo"][lag1], rtol=2e-3)
    np.testing.assert_allclose(ours.dev_hi[lag1], ref["hi"][lag1], rtol=2e-3)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("estimator", ["oadev", "adev"])
def test_ocxo_all_tau_deviations(ocxo_rate, estimator, backend) -> None:
    ref = _table(S32 / "ocxo" / f"stable32_{estimator}_alltau.txt")
    dev, n = allan_deviation(ocxo_rate, 1.0, ref["m"], estimator, backend=backend)
    np.testing.assert_allclose(dev, ref["dev"], rtol=1e-4)
    np.testing.assert_array_equal(n, ref["n"])


@pytest.mark.parametrize("estimator", ["oadev", "adev", "mdev", "hdev"])
def test_ocxo_octave_tables(ocxo_rate, estimator) -> None:
    """Octave tables: term counts exact, alpha of every lag-1 row, CI width to 2e-3.

    These tables come from Stable32's differently normalised input (.001, see the fixture
    README) and agree with the data only to ~1.3e-3, so the CI is compared as the ratio
    bound / deviation, which depends only on EDF and chi-square.
    """
    ref = _table(S32 / "ocxo" / f"{estimator}_octave.txt")
    rec = Recording.from_uniform({"accel_z": ocxo_rate}, 1.0)
    r = compute_allan(rec, taus=ref["m"].astype(float), estimator=estimator).channels["accel_z"]
    np.testing.assert_array_equal(r.n_terms, ref["n"])
    np.testing.assert_allclose(r.dev, ref["dev"], rtol=2e-3)
    lag1 = np.array([s == "lag1" for s in r.alpha_source])
    assert lag1.sum() >= 9
    np.testing.assert_array_equal(r.alpha[lag1], ref["alpha"][lag1])
    g = compute_allan(
        rec, taus=ref["m"].astype(float), estimator=estimator, noise_model={"accel_z": ref["alpha"]}
    ).channels["accel_z"]
    np.testing.assert_allclose(g.dev_lo / g.dev, ref["lo"] / ref["dev"], rtol=2e-3)
    np.testing.assert_allclose(g.dev_hi / g.dev, ref["hi"] / ref["dev"], rtol=2e-3)


def _nbs14_1000() -> np.ndarray:
    """NBS14 1000-point set from its recipe (NIST SP 1065 p. 108)."""
    n = 1234567890
    out = np.empty(1000)
    for i in range(1000):
        out[i] = n / (2**31 - 1)
        n = (16807 * n) % (2**31 - 1)
    return out


def _nbs14_reference() -> list[dict[str, str]]:
    with open(S32 / "nbs14" / "nbs14_reference.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("statistic", ["ADEV", "OADEV", "MDEV", "HDEV", "OHDEV"])
@pytest.mark.parametrize("dataset", ["nbs14_1000pt", "nbs14_10pt"])
def test_nbs14_published_values(statistic, dataset, backend) -> None:
    if dataset == "nbs14_1000pt":
        y = _nbs14_1000()
        assert y[0] == pytest.approx(0.5748904731939036, rel=1e-15)
    else:
        y = np.loadtxt(S32 / "nbs14" / "nbs14_10pt_freq.csv", delimiter=",", skiprows=1)[:, 1]
    rows = [r for r in _nbs14_reference() if r["dataset"] == dataset and r["statistic"] == statistic]
    assert rows
    m = [int(float(r["tau_s"])) for r in rows]
    dev, _ = allan_deviation(y, 1.0, m, statistic.lower(), backend=backend)
    np.testing.assert_allclose(dev, [float(r["value"]) for r in rows], rtol=1e-6)


def test_nbs14_10pt_phase_and_frequency_agree() -> None:
    """The 10-point set is given as phase and as frequency; rate = diff(phase) / tau0."""
    x = np.loadtxt(S32 / "nbs14" / "nbs14_10pt_phase.csv", delimiter=",", skiprows=1)[:, 1]
    y = np.loadtxt(S32 / "nbs14" / "nbs14_10pt_freq.csv", delimiter=",", skiprows=1)[:, 1]
    for est in ("oadev", "adev", "mdev"):
        a, _ = allan_deviation(np.diff(x), 1.0, [1, 2], est)
        b, _ = allan_deviation(y, 1.0, [1, 2], est)
        np.testing.assert_allclose(a, b, rtol=1e-6)
