"""The log-AVAR generalised least squares machinery of the Allan fit (:mod:`.allan_gls`).

:class:`LogGls` solves min |W (y - ln(A theta + offset))|^2 over theta >= 0 for a fixed
whitening W (Gauss-Newton, each step a non-negative least-squares problem);
:func:`log_moments` gives the mean and variance of ln(chi^2_nu / nu);
:func:`finite_record_correlation` damps the large-record correlation of the points where the
record holds few independent differences.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls
from scipy.special import polygamma, psi

from ...errors import FitError

__all__ = ["LogGls", "log_moments", "finite_record_correlation"]


class LogGls:
    """min |W (y - ln(A theta + offset))|^2 over theta >= 0, for a fixed whitening W."""

    def __init__(self, y: NDArray[np.float64], cov: NDArray[np.float64]) -> None:
        self.y = y
        self.set_cov(cov)
        self.n_solves = 0

    def set_cov(self, cov: NDArray[np.float64]) -> None:
        L = np.linalg.cholesky(cov)
        self.W = np.linalg.solve(L, np.eye(L.shape[0]))

    def chi2_of(self, model: NDArray[np.float64]) -> float:
        if not np.all(model > 0):
            return math.inf
        r = self.W @ (self.y - np.log(model))
        return float(r @ r)

    def _nnls(self, Z: NDArray[np.float64], c: NDArray[np.float64]) -> NDArray[np.float64]:
        scale = np.linalg.norm(Z, axis=0)
        scale[~(scale > 0)] = 1.0
        x, _ = nnls(Z / scale, c, maxiter=50 * max(Z.shape[1], 1))
        return x / scale

    def start(self, A: NDArray[np.float64], offset: NDArray[np.float64] | float = 0.0) -> NDArray[np.float64]:
        """Variance-space NNLS with weights 1/d (d = exp(y)): a log-scale fit, convex."""
        d = np.exp(self.y)
        if A.shape[1] == 0:
            return np.zeros(0)
        x = self._nnls(self.W @ (A / d[:, None]), self.W @ (1.0 - np.asarray(offset) / d))
        neg = np.any(A < 0, axis=0)
        if np.any(neg) and not np.all(A @ x + offset > 0):
            x[neg] = 0.0
        return x

    def solve(self, A: NDArray[np.float64], x0: NDArray[np.float64] | Sequence[NDArray[np.float64]] | None = None,
              offset: NDArray[np.float64] | float = 0.0, max_iter: int = 200) -> tuple[NDArray[np.float64], float, int]:
        """Gauss-Newton from the best of the NNLS start and the given start(s). Each step solves
        the linearised problem exactly (NNLS), so its direction descends; the step is halved
        until the Armijo condition holds. Stops when the linearised decrease is negligible.
        Returns (theta, chi2, iterations)."""
        self.n_solves += 1
        off = np.asarray(offset, dtype=np.float64)
        if A.shape[1] == 0:
            return np.zeros(0), self.chi2_of(np.broadcast_to(off, self.y.shape).astype(np.float64)), 0
        starts = [self.start(A, off)]
        if x0 is not None:
            given = [x0] if isinstance(x0, np.ndarray) else list(x0)
            starts += [np.maximum(np.asarray(v, dtype=np.float64), 0.0) for v in given]
        best = None
        for xs in starts:
            f = self.chi2_of(A @ xs + off)
            if best is None or f < best[1]:
                best = (xs, f)
        assert best is not None
        x, f = best
        if not math.isfinite(f):
            pos = A.copy()
            pos[pos < 0] = 0.0
            x = self.start(pos, off)
            f = self.chi2_of(A @ x + off)
            if not math.isfinite(f):
                raise FitError("the fit found no positive model for the Allan variance")
        it = 0
        for it in range(1, max_iter + 1):
            mod = A @ x + off
            c = self.y - np.log(mod) + 1.0 - off / mod
            Z = self.W @ (A / mod[:, None])
            wc = self.W @ c
            xn = self._nnls(Z, wc)
            rl = wc - Z @ xn
            pred = f - float(rl @ rl)  # decrease of the linearised objective (>= 0)
            if pred <= 1e-12 * max(1.0, f):
                break
            step = xn - x
            t, accepted = 1.0, False
            while t > 1e-8:
                xt = np.maximum(x + t * step, 0.0)
                ft = self.chi2_of(A @ xt + off)
                if ft <= f - 1e-4 * t * pred:
                    accepted = True
                    break
                t *= 0.5
            if not accepted:
                break
            x, f = xt, ft
        return x, f, it

    def fisher_cov(self, A: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """(J^T W^T W J)^+ at theta (J = dlnAVAR/dtheta = A / model): the Gauss approximation."""
        mod = A @ x
        J = self.W @ (A / mod[:, None])
        F = J.T @ J
        d = np.sqrt(np.diag(F))
        d[d == 0] = 1.0
        return np.linalg.pinv(F / np.outer(d, d), rcond=1e-13) / np.outer(d, d)


def log_moments(nu: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """E ln(chi2_nu/nu) = psi(nu/2) - ln(nu/2) and Var = psi'(nu/2)."""
    h = 0.5 * nu
    return psi(h) - np.log(h), polygamma(1, h)


def finite_record_correlation(rho: NDArray[np.float64], m: NDArray[np.int64], n: int) -> NDArray[np.float64]:
    """Damp the large-record correlation where the record holds few independent differences.

    The asymptotic rho (:meth:`~.spectral.AvarProblem.correlation`) assumes m << n. At the
    longest taus of an octave grid, r = (n + 1 - 2m)/m (terms per averaging length) is 0-3
    and the measured correlation of ln AVAR with its neighbour is lower: for white noise and
    random walk alike, Monte Carlo (600 records of 8192 and 72000 samples) gives 0.6 / 0.7 of
    the asymptotic value at r < 0.3 and 0.85-0.9 at r ~ 2.4. rho_ij is multiplied by
    sqrt(w_i w_j), w(r) = 1 - 0.6 exp(-r/2), which reproduces those within the Monte Carlo
    error (tests/noise/test_fit.py).
    """
    r = (n + 1 - 2 * np.asarray(m, dtype=np.float64)) / np.asarray(m, dtype=np.float64)
    w = 1.0 - 0.6 * np.exp(-np.maximum(r, 0.0) / 2.0)
    out = rho * np.sqrt(np.outer(w, w))
    np.fill_diagonal(out, 1.0)
    return out
