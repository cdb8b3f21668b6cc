"""Model spectra of the IEEE Std 952 noise terms and the Allan-variance transfer kernel.

The one place these formulas are written; :mod:`~inertia_cli.noise.model` (model-implied PSD),
:mod:`~inertia_cli.noise.fit` (correlation of the AVAR points) and
:mod:`~inertia_cli.noise.synth` (spectral synthesis, exact expected AVAR) call them.

Convention (``docs/conventions.md``): every PSD is **two-sided**, S(f) on -fs/2..fs/2 with the
variance the integral over that whole band, so white rate noise of IEEE coefficient N has
S = N^2. Two forms are used:

* continuous, S(f) [unit^2/Hz] at f [Hz] (:func:`psd_two_sided`);
* discrete, S_d(u) [unit^2 per cycle/sample] at the normalized frequency u = f/fs in
  [0, 1/2] (:func:`discrete_psd_two_sided`): the spectrum of the sampled rate sequence, whose
  variance is the integral of S_d over -1/2..1/2 (a constant c^2 is white noise of variance
  c^2). For the continuous terms S_d(u) = fs S(u fs).

Overlapping Allan variance of rate samples at averaging factor m (:func:`allan_difference_gain`):
the difference d_k = mean_m(y)_{k+m} - mean_m(y)_k has the transfer |H_m(u)|^2 =
4 sin^4(pi m u) / (m^2 sin^2(pi u)), and AVAR = E[d^2]/2, so

    E[AVAR(m)] = 1/2 int_{-1/2}^{1/2} |H_m(u)|^2 S_d(u) du = int_0^{1/2} |H_m(u)|^2 S_d(u) du.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "psd_two_sided",
    "discrete_psd_two_sided",
    "quantization_discrete_psd",
    "averaged_flicker_discrete_psd",
    "allan_difference_gain",
]


def psd_two_sided(
    f_hz: ArrayLike,
    *,
    Q: float = 0.0,
    N: float = 0.0,
    B: float = 0.0,
    K: float = 0.0,
    R: float = 0.0,
    gauss_markov: Sequence[tuple[float, float]] = (),
    sample_rate_hz: float | None = None,
) -> NDArray[np.float64]:
    """Continuous two-sided PSD of the rate [unit^2/Hz] of the IEEE 952 model.

    S(f) = (2 pi f)^2 Q^2 / fs + N^2 + B^2/(2 pi |f|) + K^2/(2 pi f)^2 + R^2/(2 pi |f|)^3
    + sum 2 sigma^2 T/(1 + (2 pi f T)^2) (IEEE Std 952-1997 Annex C, two-sided). Terms with a
    zero coefficient are skipped (no 0 * inf at f = 0).

    Parameters
    ----------
    f_hz : array_like [Hz]
    Q, N, B, K, R : float [SI]
        IEEE coefficients (``docs/noise-model.md`` units table).
    gauss_markov : sequence of (sigma [unit], tau_c_s [s])
    sample_rate_hz : float [Hz]
        Needed only when Q > 0 (its PSD involves the sample interval); the caller checks it.
    """
    f = np.abs(np.asarray(f_hz, dtype=np.float64))
    w = 2.0 * np.pi * f
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.full_like(f, N**2)
        if Q > 0:
            s = s + w**2 * Q**2 / float(sample_rate_hz)  # type: ignore[arg-type]
        if B > 0:
            s = s + B**2 / w
        if K > 0:
            s = s + K**2 / w**2
        if R > 0:
            s = s + R**2 / w**3
    for sigma, tau_c in gauss_markov:
        s = s + 2.0 * sigma**2 * tau_c / (1.0 + (2.0 * np.pi * f * tau_c) ** 2)
    return s


def quantization_discrete_psd(u: ArrayLike, sample_rate_hz: float, Q: float) -> NDArray[np.float64]:
    """Discrete two-sided PSD [unit^2 per cycle/sample] of the quantization term, exact.

    The rate (theta_k - theta_{k-1}) fs of white angle noise theta ~ N(0, Q^2):
    4 Q^2 fs^2 sin^2(pi u). Its AVAR is 3 Q^2/tau^2 exactly; for u -> 0 it is fs times the
    continuous (2 pi f)^2 Q^2/fs.
    """
    fs = float(sample_rate_hz)
    return np.asarray(4.0 * Q**2 * fs**2 * np.sin(np.pi * np.asarray(u, dtype=np.float64)) ** 2)


def discrete_psd_two_sided(
    u: ArrayLike,
    sample_rate_hz: float,
    *,
    Q: float = 0.0,
    N: float = 0.0,
    B: float = 0.0,
    K: float = 0.0,
    gauss_markov: Sequence[tuple[float, float]] = (),
) -> NDArray[np.float64]:
    """Discrete two-sided PSD [unit^2 per cycle/sample] of the sampled rate under the model.

    fs S(u fs) of :func:`psd_two_sided` for N, B, K and the Gauss-Markov terms (point sampling,
    aliasing neglected), plus the exact :func:`quantization_discrete_psd` for Q. The rate ramp R
    is deterministic and has no spectrum here. ``u`` in (0, 1/2] (B and K are infinite at 0).
    """
    fs = float(sample_rate_hz)
    uu = np.asarray(u, dtype=np.float64)
    s = fs * psd_two_sided(uu * fs, N=N, B=B, K=K, gauss_markov=gauss_markov)
    if Q > 0:
        s = s + quantization_discrete_psd(uu, fs, Q)
    return s


def _aliased_inverse_cube(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """sum over integers k of 1/|u + k|^3 for 0 < u <= 1/2.

    1/u^3 plus the smooth rest zeta(3, 1+u) + zeta(3, 1-u) (Hurwitz zeta), linearly
    interpolated from an 8193-point table: relative error < 2e-7.
    """
    grid, rest = _alias_table()
    r = 1.0 / u
    return r * r * r + np.interp(u, grid, rest)


@lru_cache(maxsize=1)
def _alias_table() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    from scipy.special import zeta

    u = np.linspace(0.0, 0.5, 8193)
    return u, zeta(3.0, 1.0 + u) + zeta(3.0, 1.0 - u)


def averaged_flicker_discrete_psd(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Discrete two-sided PSD per unit B^2 of *sample-averaged* flicker rate noise, 0 < u <= 1/2.

    The continuous B^2/(2 pi |f|) of :func:`psd_two_sided`, averaged over each sample interval
    (an integrating sensor) and sampled, i.e. fs sum_k sinc^2(u + k) S((u + k) fs):
    S_d(u) / B^2 = (1/(2 pi)) sin^2(pi u)/pi^2 * sum_k 1/|u + k|^3. Its AVAR is exactly the
    flicker plateau (2 ln 2/pi) B^2 for an infinite record.
    """
    return np.sin(np.pi * u) ** 2 / np.pi**2 * _aliased_inverse_cube(u) / (2.0 * np.pi)


def allan_difference_gain(m: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
    """|H_m(u)|^2 = 4 sin^4(pi m u) / (m^2 sin^2(pi u)) of d_k = mean_m(y)_{k+m} - mean_m(y)_k.

    ``m`` and ``u`` broadcast against each other; 0 where sin(pi u) = 0. AVAR = E[d^2]/2, so the
    AVAR kernel of a two-sided discrete PSD over the full circle is half of this (module
    docstring).
    """
    mm = np.asarray(m, dtype=np.float64)
    uu = np.asarray(u, dtype=np.float64)
    su = np.sin(np.pi * uu)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = 4.0 * np.sin(np.pi * mm * uu) ** 4 / (mm**2 * su**2)
    return np.where(su > 0, g, 0.0)
