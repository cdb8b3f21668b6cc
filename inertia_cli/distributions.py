"""Tail probabilities and quantiles of the normal, Student t and F distributions, without scipy.

The recording health screen (:mod:`inertia_cli.health`) runs in every ``inertia info``; importing
``scipy.special`` alone costs about a quarter of a second, more than the screen itself. These few
functions are all it needs: the regularized incomplete beta function by its continued fraction
(Numerical Recipes, 3rd ed., sec. 6.4, modified Lentz), the t and F tails from it (Abramowitz &
Stegun 26.5.27 and 26.6.2), and quantiles by bisection. Accuracy is about 1e-12 relative, far
beyond what a false-alarm threshold needs; ``tests/test_distributions.py`` checks them against
scipy.
"""

from __future__ import annotations

import math
from functools import lru_cache
from statistics import NormalDist

__all__ = ["MAD_TO_SIGMA", "normal_isf", "t_sf", "t_isf", "f_sf", "betainc"]

#: 1 / Phi^-1(3/4): scales a median absolute deviation to the standard deviation of normal data
#: (the lot statistics and the health screen's noise scale).
MAD_TO_SIGMA: float = 1.482602218505602

_STD_NORMAL = NormalDist()
_EPS = 1e-15
_TINY = 1e-300


def normal_isf(p: float) -> float:
    """Upper quantile of the standard normal: z with P(Z > z) = p, 0 < p < 1."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p = {p!r}: expected 0 < p < 1")
    return -_STD_NORMAL.inv_cdf(p)  # inv_cdf(p) of a small p keeps its precision, 1 - p would not


def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > _TINY else _TINY)
    h = d
    for m in range(1, 10_000):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > _TINY else _TINY)
        c = 1.0 + aa / c
        c = c if abs(c) > _TINY else _TINY
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > _TINY else _TINY)
        c = 1.0 + aa / c
        c = c if abs(c) > _TINY else _TINY
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS:
            return h
    raise ArithmeticError(f"incomplete beta continued fraction did not converge (a={a}, b={b}, x={x})")  # pragma: no cover


def betainc(a: float, b: float, x: float) -> float:
    """Regularized incomplete beta function I_x(a, b), a, b > 0, 0 <= x <= 1."""
    if not (a > 0 and b > 0):
        raise ValueError(f"betainc: a = {a!r}, b = {b!r}; expected positive parameters")
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    ln_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(ln_front) * _betacf(a, b, x) / a
    return 1.0 - math.exp(ln_front) * _betacf(b, a, 1.0 - x) / b


def t_sf(t: float, dof: float) -> float:
    """P(T > t) for Student's t with ``dof`` degrees of freedom."""
    if not dof > 0:
        raise ValueError(f"dof = {dof!r}: expected > 0")
    tail = 0.5 * betainc(0.5 * dof, 0.5, dof / (dof + t * t))
    return tail if t >= 0 else 1.0 - tail


@lru_cache(maxsize=256)
def t_isf(p: float, dof: float) -> float:
    """Upper quantile of Student's t: t with P(T > t) = p, 0 < p < 0.5 (bisection to 1e-9)."""
    if not 0.0 < p < 0.5:
        raise ValueError(f"p = {p!r}: expected 0 < p < 0.5")
    lo, hi = 0.0, max(2.0 * normal_isf(p), 1.0)
    while t_sf(hi, dof) > p:  # heavy tails of few degrees of freedom
        lo, hi = hi, 2.0 * hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if t_sf(mid, dof) > p:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-9 * hi:
            break
    return 0.5 * (lo + hi)


def f_sf(f: float, dfn: float, dfd: float) -> float:
    """P(F > f) for the F distribution with (dfn, dfd) degrees of freedom."""
    if not (dfn > 0 and dfd > 0):
        raise ValueError(f"F distribution: dfn = {dfn!r}, dfd = {dfd!r}; expected positive")
    if f <= 0:
        return 1.0
    return betainc(0.5 * dfd, 0.5 * dfn, dfd / (dfd + dfn * f))
