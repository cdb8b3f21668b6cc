"""The tabulated constants of the multiscale PSD: the flicker structure function
(``noise/flicker_table.py``) against its integration and against adaptive quadrature of the
defining integral; the decimation filter's taps against their design."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from inertia_cli.noise import flicker_table, logpsd
from inertia_cli.noise.spectra import averaged_flicker_discrete_psd


def test_table_is_the_integration_bit_for_bit() -> None:
    computed = logpsd.integrate_flicker_structure(256)
    table = np.array([float.fromhex(v) for v in flicker_table.FLICKER_STRUCTURE_HEX])
    assert table.shape == (256,)
    assert np.array_equal(table, computed)  # the same float64 bits: the fit's numbers do not move
    # what the module prints on regeneration is what it holds
    src = open(flicker_table.__file__).read()
    assert flicker_table.render_table() in src


@pytest.mark.parametrize("L", [16, 64, 256, 512])
def test_every_segment_length_reads_the_same_numbers(L: int) -> None:
    # the lags do not depend on L (it only cuts them): a prefix of the table, or integrated beyond it
    got = logpsd.flicker_structure(L)
    assert got.shape == (L,)
    assert np.array_equal(got, logpsd.integrate_flicker_structure(L))


@pytest.mark.parametrize("lag", [1, 2, 7, 64, 255])
def test_table_against_quadrature(lag: int) -> None:
    # D(l) = 4 int_0^{1/2} (1 - cos 2 pi u l) S_d(u) du, S_d the aliased averaged flicker
    # spectrum; the midpoint rule on 2^22 points claims a relative error below 1e-6
    def f(u: float) -> float:
        return (1.0 - math.cos(2.0 * math.pi * u * lag)) * float(averaged_flicker_discrete_psd(np.array([u]))[0])

    edges = np.linspace(0.0, 0.5, 4 * lag + 1)  # one piece per quarter period of the cosine
    ref = 4.0 * sum(quad(f, a, b, epsabs=0.0, epsrel=1e-9, limit=200)[0] for a, b in zip(edges[:-1], edges[1:]))
    got = float.fromhex(flicker_table.FLICKER_STRUCTURE_HEX[lag])
    assert got == pytest.approx(ref, rel=1e-6)
    assert float.fromhex(flicker_table.FLICKER_STRUCTURE_HEX[0]) == 0.0


def test_decimation_taps_are_the_design_bit_for_bit() -> None:
    # the tabulated taps (no scipy.signal import in a fit) equal the Kaiser half-band design
    h = logpsd.decimation_filter()
    assert h.shape == (logpsd.DECIMATION_TAPS,)
    assert np.array_equal(h, logpsd.design_decimation_filter())
    assert h.sum() == pytest.approx(1.0, abs=1e-15)  # unit DC gain
    assert np.array_equal(h, h[::-1])  # linear phase
