"""The scipy-free tail functions of :mod:`inertia_cli.distributions`, against scipy (the oracle)."""

from __future__ import annotations

import pytest
from scipy import stats

from inertia_cli.distributions import betainc, f_sf, normal_isf, t_isf, t_sf


@pytest.mark.parametrize("p", [0.25, 1e-3, 1e-7, 2.5e-9, 1e-14])
def test_normal_isf(p: float) -> None:
    assert normal_isf(p) == pytest.approx(stats.norm.isf(p), rel=1e-12)


@pytest.mark.parametrize("dof", [1.0, 3.0, 31.0, 1405.0, 1e5])
@pytest.mark.parametrize("p", [0.05, 1e-4, 1e-8])
def test_t_quantile_and_tail(dof: float, p: float) -> None:
    t = t_isf(p, dof)
    assert t == pytest.approx(stats.t.isf(p, dof), rel=1e-8)  # bisection to 1e-9
    assert t_sf(t, dof) == pytest.approx(p, rel=1e-8)
    assert t_sf(-t, dof) == pytest.approx(1 - t_sf(t, dof), rel=1e-12)  # symmetry


@pytest.mark.parametrize(("f", "d1", "d2"), [(1.0, 7, 8), (9.5, 7, 8), (1e3, 7, 8), (3.0, 2, 1000), (0.2, 30, 4)])
def test_f_tail(f: float, d1: int, d2: int) -> None:
    assert f_sf(f, d1, d2) == pytest.approx(stats.f.sf(f, d1, d2), rel=1e-10)


def test_betainc_edges_and_errors() -> None:
    assert betainc(2.0, 3.0, 0.0) == 0.0 and betainc(2.0, 3.0, 1.0) == 1.0
    assert f_sf(0.0, 3, 4) == 1.0
    for bad in (lambda: normal_isf(0.0), lambda: t_isf(0.7, 3), lambda: betainc(-1, 1, 0.5), lambda: t_sf(1, 0)):
        with pytest.raises(ValueError):
            bad()
