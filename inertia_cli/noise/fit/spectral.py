"""The covariance model of overlapping Allan-variance points: EDF per point, correlation between
points from the model spectrum (large-record quadratic-form asymptotics).

Shared by the Allan-variance estimators; :class:`AvarProblem` holds one channel's points and
the cached spectral quantities.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..spectra import allan_difference_gain, discrete_psd_two_sided

__all__ = ["AvarProblem", "PSD_TERMS"]


_SPECTRAL_CACHE: dict[tuple[Any, ...], tuple[Any, ...]] = {}


class AvarProblem:
    """One channel's data plus the EDF table and the spectral grid, shared by the fit steps."""

    mixture = True

    def __init__(self, tau_s, avar, m, n_samples, edf_func, kind, correlated):  # type: ignore[no-untyped-def]
        self.tau = np.asarray(tau_s, dtype=np.float64)
        self.y = np.asarray(avar, dtype=np.float64)
        self.m = np.asarray(m, dtype=np.int64)
        self.n = int(n_samples)
        self.fs = float(self.m[0] / self.tau[0])
        self.kind = kind
        self.correlated = correlated
        self._edf_func = edf_func
        self._edf: dict[int, NDArray[np.float64]] = {}
        if correlated:
            # spectral quantities depend only on (n, fs, m): shared by every channel and seed
            key = (self.n, self.fs, tuple(int(v) for v in self.m))
            cached = _SPECTRAL_CACHE.get(key)
            if cached is None:
                f, df = _freq_grid(self.n)
                h2 = allan_difference_gain(self.m[:, None], f[None, :])
                cached = (f, df, h2, {})
                if len(_SPECTRAL_CACHE) > 32:
                    _SPECTRAL_CACHE.clear()
                _SPECTRAL_CACHE[key] = cached
            self.f, self.df, self.h2, self._pairs = cached

    def edf(self, alpha: NDArray[np.int64]) -> NDArray[np.float64]:
        out = np.empty(self.tau.size)
        for a in np.unique(alpha):
            a = int(a)
            if a not in self._edf:
                vals = [float(self._edf_func(a, int(mi), self.n)) for mi in self.m]
                self._edf[a] = np.maximum(np.asarray(vals, dtype=np.float64), 0.5)
            sel = alpha == a
            out[sel] = self._edf[a][sel]
        return out

    def _pair(self, a: str, b: str) -> NDArray[np.float64]:
        key = (a, b) if a <= b else (b, a)
        M = self._pairs.get(key)
        if M is None:
            sa = _discrete_psd(self.f, self.fs, (a,), np.ones(1), ())
            sb = _discrete_psd(self.f, self.fs, (b,), np.ones(1), ())
            M = (self.h2 * (sa * sb * self.df)) @ self.h2.T
            self._pairs[key] = M
        return M

    def _gain(self, a: str) -> NDArray[np.float64]:
        """int |H_i|^2 s_a df for the unit spectrum of term a (its AVAR shape, up to a constant)."""
        key = (a, "")
        g = self._pairs.get(key)
        if g is None:
            sa = _discrete_psd(self.f, self.fs, (a,), np.ones(1), ())
            g = self.h2 @ (sa * self.df)
            self._pairs[key] = g
        return g

    def mixture_edf_factor(self, terms: Sequence[str], x: NDArray[np.float64], dominant: Sequence[str]) -> NDArray[np.float64]:
        """EDF(mixture) / EDF(dominant term alone) at each tau, from the large-record forms.

        The relative variance of an AVAR estimate is V = int |H|^4 S^2 / (int |H|^2 S)^2 (up to
        the record length, which cancels in the ratio). Greenhall's EDF is exact for one power
        law; where several terms contribute, EDF_mix = EDF_dom * V_dom / V_mix.
        """
        act = [(name, float(x[j])) for j, name in enumerate(terms) if name in PSD_TERMS and x[j] > 0]
        k = self.tau.size
        if not self.correlated or len(act) < 2:
            return np.ones(k)
        G = np.zeros(k)
        a = np.zeros(k)
        for i, (na, xa) in enumerate(act):
            a += xa * self._gain(na)
            for nb, xb in act[i:]:
                G += (1.0 if na == nb else 2.0) * xa * xb * np.diag(self._pair(na, nb))
        v_mix = G / a**2
        out = np.ones(k)
        for i, d in enumerate(dominant):
            if d in PSD_TERMS:
                v_dom = self._pair(d, d)[i, i] / self._gain(d)[i] ** 2
                out[i] = v_dom / v_mix[i]
        return out

    def correlation(self, terms: Sequence[str], x: NDArray[np.float64], tau_c: Sequence[float]) -> NDArray[np.float64]:
        """Correlation matrix of the AVAR estimates at the fitted taus under the current model.

        Large-record form of Cov(AVAR_a, AVAR_b) = 2 tr(Q_a S Q_b S) for the quadratic forms
        of Gaussian data: rho_ab = G_ab / sqrt(G_aa G_bb), G_ab = int |H_a|^2 |H_b|^2 S^2 df,
        H_m the transfer function of the overlapping Allan difference and S the model's
        discrete two-sided PSD. (The variances themselves come from Greenhall's EDF, which
        also holds for short records.) The rate ramp is deterministic and left out of S.
        """
        k = self.tau.size
        if not self.correlated:
            return np.eye(k)
        if tau_c:
            S = _discrete_psd(self.f, self.fs, terms, x, tau_c)
            if not np.any(S > 0):
                return np.eye(k)
            G = (self.h2 * (S**2 * self.df)) @ self.h2.T
        else:
            # S = sum_a x_a s_a, so G = sum_ab x_a x_b M_ab with M_ab cached per term pair
            act = [(name, float(x[j])) for j, name in enumerate(terms) if name in PSD_TERMS and x[j] > 0]
            if not act:
                return np.eye(k)
            G = np.zeros((k, k))
            for i, (a, xa) in enumerate(act):
                for b, xb in act[i:]:
                    G += (1.0 if a == b else 2.0) * xa * xb * self._pair(a, b)
        d = np.sqrt(np.diag(G))
        d[d == 0] = 1.0
        P = G / np.outer(d, d)
        np.fill_diagonal(P, 1.0)
        return P


def _freq_grid(n_samples: int, per_octave: int = 256) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Frequencies [cycles/sample] in (1/(8n), 1/2] and quadrature weights.

    Octave bands sampled uniformly with ``per_octave`` points: in the band [f, 2f] this resolves
    the oscillation of |H_m|^2 (period 1/m) for every m <= per_octave/(8f), and for larger m the
    gain there is below 4/(pi m f)^2, negligible against its main lobe.
    """
    bands = []
    hi = 0.5
    while hi > 1.0 / (8.0 * n_samples):
        bands.append(np.linspace(hi / 2, hi, per_octave, endpoint=False))
        hi /= 2
    f = np.sort(np.concatenate(bands))
    return f, np.gradient(f)


#: terms with a stationary spectrum (R, a deterministic ramp, adds no estimation variance)
PSD_TERMS = ("Q", "N", "B", "K")


def _discrete_psd(f, fs, terms, x, tau_c):  # type: ignore[no-untyped-def]
    """Two-sided PSD [unit^2 per cycle/sample] of the sampled rate under the model (no R).

    ``x`` holds the squared coefficients theta of ``terms`` then the GM sigma^2 (correlation
    times ``tau_c``); :func:`inertia_cli.noise.spectra.discrete_psd_two_sided`.
    """
    coef = {name: math.sqrt(float(x[j])) for j, name in enumerate(terms) if name in PSD_TERMS and x[j] > 0}
    gm = [(math.sqrt(float(x[len(terms) + k])), float(tc)) for k, tc in enumerate(tau_c) if x[len(terms) + k] > 0]
    return discrete_psd_two_sided(f, fs, gauss_markov=gm, **coef)

