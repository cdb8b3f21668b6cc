"""Model spectra and the AVAR kernel (noise/spectra.py), the one copy used by model, fit, synth.

Independent truth: the IEEE Std 952 closed-form AVARs. E[AVAR(m)] = int_0^1/2 |H_m|^2 S_d du
must give N^2/tau for white noise, 3 Q^2/tau^2 for the differenced white angle, and the flicker
plateau (2 ln 2/pi) B^2 for sample-averaged flicker, at every m (numerical quadrature, rtol 1e-6).
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

import inertia_cli
from inertia_cli.noise.model import FLICKER_AVAR_FACTOR, NoiseModel
from inertia_cli.noise.spectra import (
    allan_difference_gain,
    averaged_flicker_discrete_psd,
    discrete_psd_two_sided,
    psd_two_sided,
    quantization_discrete_psd,
)

FS = 100.0


def _avar(m: int, spectrum) -> float:  # type: ignore[no-untyped-def]
    """int_0^1/2 |H_m(u)|^2 S_d(u) du, split at the zeros of sin(pi m u)."""
    edges = np.arange(0, m + 1) / (2.0 * m)
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        val, _ = quad(lambda u: float(allan_difference_gain(m, u) * spectrum(u)), a, b, epsabs=0, epsrel=1e-10, limit=200)
        total += val
    return total


@pytest.mark.parametrize("m", [1, 2, 5, 16])
def test_kernel_and_discrete_psd_give_the_closed_form_avar(m: int) -> None:
    tau = m / FS
    N, Q, B = 2e-3, 3e-5, 1e-4
    assert _avar(m, lambda u: discrete_psd_two_sided(u, FS, N=N)) == pytest.approx(N**2 / tau, rel=1e-6)
    assert _avar(m, lambda u: quantization_discrete_psd(u, FS, Q)) == pytest.approx(3 * Q**2 / tau**2, rel=1e-6)
    assert _avar(m, lambda u: B**2 * averaged_flicker_discrete_psd(np.atleast_1d(u))[0]) == pytest.approx(
        FLICKER_AVAR_FACTOR * B**2, rel=1e-5)


def test_continuous_and_discrete_forms_agree_and_model_uses_them() -> None:
    u = np.array([1e-4, 1e-3, 0.01, 0.2, 0.5])
    kw = dict(N=2e-3, B=1e-4, K=3e-6, gauss_markov=[(1e-4, 30.0)])
    np.testing.assert_allclose(discrete_psd_two_sided(u, FS, **kw), FS * psd_two_sided(u * FS, **kw), rtol=1e-14)
    # the exact quantization form tends to fs times the continuous one as u -> 0
    small = np.array([1e-5, 1e-4])
    np.testing.assert_allclose(quantization_discrete_psd(small, FS, 1e-5),
                               FS * psd_two_sided(small * FS, Q=1e-5, sample_rate_hz=FS), rtol=1e-6)
    ch = NoiseModel.from_coefficients("gyro", Q=1e-5, N=2e-3, B=1e-4, K=3e-6, R=1e-7,
                                      gauss_markov=[(1e-4, 30.0)])["gyro_x"]
    f = np.logspace(-3, 1.5, 30)
    np.testing.assert_array_equal(
        ch.psd_two_sided(f, sample_rate_hz=FS),
        psd_two_sided(f, Q=1e-5, N=2e-3, B=1e-4, K=3e-6, R=1e-7, gauss_markov=[(1e-4, 30.0)], sample_rate_hz=FS))
    # two-sided: white N is N^2 (docs/conventions.md)
    assert psd_two_sided(3.0, N=2e-3) == pytest.approx(4e-6, rel=1e-15)
    assert allan_difference_gain(4, 0.0) == 0.0 and allan_difference_gain(4, 0.25) == pytest.approx(0.0, abs=1e-30)
    assert allan_difference_gain(1, 0.5) == pytest.approx(4.0)


def test_spectra_are_written_once() -> None:
    """fit (now the package noise/fit/) and synth.py used to carry their own model spectrum and AVAR kernel."""
    pkg = Path(inertia_cli.__file__).parent / "noise"
    gone = {str(f.relative_to(pkg)): {"_avar_filter_gain", "welch_psd_two_sided"} for f in (pkg / "fit").glob("*.py")}
    gone["synth.py"] = {"_allan_kernel", "_aliased_inverse_cube", "_alias_table"}
    for name, funcs in gone.items():
        tree = ast.parse((pkg / name).read_text())
        defined = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
        assert not defined & funcs, (name, defined & funcs)
        text = (pkg / name).read_text()
        assert "sin(np.pi * f * m) ** 4" not in text and "sin(np.pi * m[:, None] * u[None, :]) ** 4" not in text
