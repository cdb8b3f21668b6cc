"""The types every estimator of :mod:`inertia_cli.noise.fit` shares: its input and its result.

:class:`ChannelData` is what an estimator is given for one channel, :class:`ChannelFit` what it
returns. The contract is written out in the package docstring (:mod:`inertia_cli.noise.fit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..model import ChannelNoise, GaussMarkov, Term
from .common import FIT_TERMS

__all__ = ["ChannelData", "ChannelFit", "AvarFit", "channel_from_fit"]


@dataclass(frozen=True, kw_only=True)
class ChannelData:
    """One channel's statistics, as an estimator receives them (SI units).

    Built by the orchestration (:func:`inertia_cli.noise.fit.fit_noise_model`) from a
    recording or from an Allan result / table, so that no estimator reads files or recordings.

    Attributes
    ----------
    name : str
        Channel name (``gyro_x`` ... ``accel_z``).
    kind : {"gyro", "accel"}
        Sensor kind (messages and units only).
    sample_rate_hz : float [Hz]
        Sample rate of the rate series the statistics come from.
    n_samples : int
        Number of rate samples of that series.
    tau_s : (k,) array [s]
        Averaging times of the overlapping Allan variance points, increasing.
    avar : (k,) array [unit^2]
        Measured overlapping Allan variance at ``tau_s``.
    m : (k,) int array
        Averaging factors tau * sample_rate_hz.
    dev_lo, dev_hi : (k,) arrays [unit], optional
        68 % interval of the Allan deviation at ``tau_s`` (the read-off estimators use it).
    samples : (n,) array [unit], optional
        The rate samples themselves (None when the fit starts from an Allan table); an
        estimator working on the spectrum uses these.
    lines : sequence, optional
        Spectral lines (objects with ``frequency_hz`` [Hz] and ``amplitude`` [unit], the peak
        amplitude) found in the channel, for estimators that model them.
    excluded : sequence of dict, optional
        Taus the orchestration left out before the estimator saw the points, each
        ``{"tau_s": ..., "reason": ...}`` (reported in the ``fit`` block).
    """

    name: str
    kind: str
    sample_rate_hz: float
    n_samples: int
    tau_s: NDArray[np.float64]
    avar: NDArray[np.float64]
    m: NDArray[np.int64]
    dev_lo: NDArray[np.float64] | None = None
    dev_hi: NDArray[np.float64] | None = None
    samples: NDArray[np.float64] | None = None
    lines: tuple[Any, ...] = ()
    excluded: tuple[dict[str, Any], ...] = ()


@dataclass(frozen=True, kw_only=True)
class ChannelFit:
    """What every estimator returns for one channel (SI units).

    ``value`` / ``ci68`` / ``status`` / ``message`` are keyed by all five term names
    (``Q N B K R``): the coefficient c (not c^2), its 68 % interval (or None), the status
    (``"fitted"`` / ``"upper-bound"`` / ``"absent"``, see ``docs/noise-model.md``) and a note
    (why a term is a bound or absent). ``gauss_markov`` holds dicts with ``sigma``,
    ``tau_c_s``, ``sigma_ci68``, ``tau_c_ci68``, ``sigma_ub95``, ``z`` and ``significant``.
    ``tau_s`` / ``avar`` are the points the estimator used and ``model_avar`` the fitted
    model there (None if the estimator has no joint model). ``joint_bound`` maps the
    ``upper-bound`` terms to the value the model uses for them together
    (:attr:`~inertia_cli.noise.model.Term.joint_bound`; empty: each at its own bound). :meth:`fit_info` is the ``fit``
    block of the model JSON; :meth:`to_channel` turns the result into a
    :class:`~inertia_cli.noise.model.ChannelNoise`.
    """

    method: str
    terms: tuple[str, ...]
    value: dict[str, float]
    ci68: dict[str, tuple[float, float] | None]
    status: dict[str, str]
    message: dict[str, str | None]
    tau_s: NDArray[np.float64]
    avar: NDArray[np.float64]
    model_avar: NDArray[np.float64] | None = None
    gauss_markov: tuple[dict[str, Any], ...] = ()
    notes: tuple[str, ...] = field(default_factory=tuple)
    joint_bound: dict[str, float] = field(default_factory=dict)

    def fit_info(self) -> dict[str, Any]:
        """The ``fit`` block of the noise-model JSON (SI)."""
        return {"method": self.method, "taus_used": [float(t) for t in self.tau_s]}

    def to_channel(self, kind: str, extra: dict[str, Any] | None = None) -> ChannelNoise:
        """The fit as a :class:`ChannelNoise` (bias 0) whose ``fit`` block is
        :meth:`fit_info` updated with ``extra``."""
        return channel_from_fit(kind, self, extra=extra or {})


@dataclass(frozen=True, kw_only=True)
class AvarFit(ChannelFit):
    """Result of the Allan-variance fit (:func:`inertia_cli.noise.fit.fit_avar`).

    A :class:`ChannelFit` plus the fit's internals. ``kept`` are the detected IEEE terms and
    ``theta`` / ``theta_cov`` their squared coefficients and Gauss covariance; ``columns`` /
    ``theta_all`` / ``design`` every column of the model (IEEE terms, ``filter`` nuisance,
    ``line<k>``, ``gm<k>``), ``sigma`` the frozen covariance of the log points ``y_log``
    (before the discrepancy floor ``delta``: the fit used sigma + delta^2 I). ``lrt`` is each
    column's likelihood-ratio statistic, ``bounds`` each upper-bound term's profile bound alone
    and jointly with the other bounded terms (the reported value), ``edf`` / ``alpha`` the degrees of freedom and noise
    exponent at each tau, ``chi2`` / ``dof`` at delta and ``chi2_no_delta`` without it.
    """

    method: str = "weighted"
    kept: tuple[str, ...]
    theta: NDArray[np.float64]
    theta_cov: NDArray[np.float64]
    edf: NDArray[np.float64]
    alpha: NDArray[np.int64]
    chi2: float
    dof: int
    reduced_chi2: float
    n_iter: int
    converged: bool
    delta: float = 0.0
    chi2_no_delta: float = math.nan
    lrt: dict[str, float] = field(default_factory=dict)
    bounds: dict[str, dict[str, float]] = field(default_factory=dict)
    lines: tuple[dict[str, Any], ...] = ()
    short_tau_filter: dict[str, Any] | None = None
    excluded: tuple[dict[str, Any], ...] = ()
    columns: tuple[str, ...] = ()
    theta_all: NDArray[np.float64] | None = None
    design: NDArray[np.float64] | None = None
    sigma: NDArray[np.float64] | None = None
    y_log: NDArray[np.float64] | None = None

    def fit_info(self) -> dict[str, Any]:
        """The ``fit`` block of the noise-model JSON (SI)."""
        return {
            "method": "weighted",
            "estimator": "oadev",
            "objective": "log-AVAR GLS, covariance fixed from the data (pass 2), discrepancy floor delta",
            "reduced_chi2": self.chi2_no_delta / self.dof if self.dof > 0 else None,
            "chi2": self.chi2_no_delta,
            "dof": self.dof,
            "chi2_no_delta": self.chi2_no_delta,
            "chi2_at_delta": self.chi2,
            "delta_avar": self.delta,
            "lrt": dict(self.lrt),
            "upper_bounds": {k: dict(v) for k, v in self.bounds.items()},
            "n_iter": self.n_iter,
            "converged": self.converged,
            "taus_used": [float(t) for t in self.tau_s],
            "avar_measured": [float(v) for v in self.avar],
            "avar_model": [float(v) for v in self.model_avar] if self.model_avar is not None else None,
            "edf": [float(v) for v in self.edf],
            "alpha": [int(a) for a in self.alpha],
            "taus_excluded": [dict(e) for e in self.excluded],
            "lines": [dict(ln) for ln in self.lines],
            "short_tau_filter": dict(self.short_tau_filter) if self.short_tau_filter else None,
            "notes": list(self.notes),
        }


def channel_from_fit(kind: str, fit: ChannelFit, *, extra: dict[str, Any]) -> ChannelNoise:
    """A :class:`ChannelNoise` from an estimator's result; ``extra`` updates its ``fit`` block.

    A Gauss-Markov term that is not significant becomes ``upper-bound`` at its 95 % bound (the
    same observability rule as the IEEE terms).
    """
    terms = {
        name: Term(fit.value[name], fit.ci68[name], fit.status[name], fit.message[name],  # type: ignore[arg-type]
                   fit.joint_bound.get(name) if fit.status[name] == "upper-bound" else None)
        for name in FIT_TERMS
    }
    gms = []
    for g in fit.gauss_markov:
        if g["significant"]:
            gms.append(GaussMarkov(g["sigma"], g["tau_c_s"], g["sigma_ci68"], g["tau_c_ci68"], "fitted"))
        else:  # same observability rule as the IEEE terms: report the 95 % bound at this tau_c
            gms.append(GaussMarkov(
                g["sigma_ub95"], g["tau_c_s"], (0.0, g["sigma_ci68"][1]), g["tau_c_ci68"], "upper-bound",
                f"not detected (sigma^2/sd = {g['z']:.2f} < sqrt(2)): sigma is the 95 % upper bound "
                "at the best-fitting correlation time",
            ))
    info = fit.fit_info()
    info.update(extra)
    return ChannelNoise(kind, terms, tuple(gms), 0.0, info)  # type: ignore[arg-type]
