"""The IEEE Std 952 noise model of a sensor channel and its public JSON format.

Per channel: the five terms Q (quantization), N (angle / velocity random walk), B (bias
instability, flicker), K (rate / acceleration random walk), R (rate ramp), optional
first-order Gauss-Markov terms and a constant bias. Everything is SI (rad/s-based for gyros,
m/s^2-based for accelerometers); the units table is in ``docs/noise-model.md``, conventions in
``docs/conventions.md``. The Allan variance of the model (IEEE Std 952-1997 Annex C) is

    AVAR(tau) = 3 Q^2/tau^2 + N^2/tau + (2 ln 2/pi) B^2 + K^2 tau/3 + R^2 tau^2/2
                + sum over Gauss-Markov terms of the exact first-order GM AVAR,

so that "N is the IEEE 952 coefficient, sigma_A(tau) = N/sqrt(tau)".

The JSON format (schema ``inertia.noise-model/1``) is documented in ``docs/noise-model.md``;
:meth:`NoiseModel.from_dict` checks it strictly and raises
:class:`~inertia_cli.errors.InputDataError` with a message naming the offending key.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputDataError, UnitError, UsageError
from ..model import ACCEL_CHANNELS, ALL_CHANNELS, GYRO_CHANNELS, SensorKind, channel_kind

__all__ = [
    "SCHEMA",
    "TERM_NAMES",
    "TERM_STATUSES",
    "FLICKER_AVAR_FACTOR",
    "avar_basis",
    "Term",
    "GaussMarkov",
    "ChannelNoise",
    "NoiseModel",
    "si_units",
    "load_noise_model",
    "save_noise_model",
]

#: Schema tag of the noise-model JSON format.
SCHEMA = "inertia.noise-model/1"

#: The IEEE Std 952 terms, in the order of the AVAR model.
TERM_NAMES: tuple[str, ...] = ("Q", "N", "B", "K", "R")

TermStatus = Literal["fitted", "upper-bound", "absent", "given"]
#: Allowed values of :attr:`Term.status`.
TERM_STATUSES: tuple[str, ...] = ("fitted", "upper-bound", "absent", "given")

#: 2 ln 2 / pi: flicker (bias-instability) plateau AVAR / B^2 (IEEE Std 952 Annex C);
#: sqrt of it = 0.6643 is the plateau ADEV / B.
FLICKER_AVAR_FACTOR: float = 2.0 * math.log(2.0) / math.pi

_SI_UNITS: Mapping[str, Mapping[str, str]] = {
    "gyro": {
        "Q": "rad", "N": "rad/s^0.5", "B": "rad/s", "K": "rad/s^1.5", "R": "rad/s^2",
        "bias": "rad/s", "gm_sigma": "rad/s", "gm_tau_c": "s",
    },
    "accel": {
        "Q": "m/s", "N": "m/s^1.5", "B": "m/s^2", "K": "m/s^2.5", "R": "m/s^3",
        "bias": "m/s^2", "gm_sigma": "m/s^2", "gm_tau_c": "s",
    },
}


def si_units(kind: SensorKind) -> dict[str, str]:
    """SI unit strings of the model quantities of one sensor kind.

    Keys are the term names ``Q N B K R`` plus ``bias``, ``gm_sigma`` and ``gm_tau_c``.
    """
    if kind not in _SI_UNITS:
        raise InputDataError(f"sensor kind {kind!r}: expected 'gyro' or 'accel'")
    return dict(_SI_UNITS[kind])


# =========================================================================================
# validation helpers
# =========================================================================================


#: Largest coefficient, rate or time a noise model may hold (SI units). Far beyond any sensor
#: (1e10 rad/s^0.5 is absurd), and small enough that squares and products with rates and
#: averaging times stay finite: N = 1e300 overflowed float64 in synthesis and the Allan CIs.
VALUE_MAX_SI: float = 1e10


def _nonneg(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputDataError(f"{what}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0:
        raise InputDataError(f"{what}: expected a finite value >= 0, got {value!r}")
    if v > VALUE_MAX_SI:
        raise InputDataError(f"{what}: {value!r} is out of range; expected a value from 0 to {VALUE_MAX_SI:g} (SI units)")
    return v


def _interval(ci: Any, what: str) -> tuple[float, float] | None:
    if ci is None:
        return None
    if isinstance(ci, (str, bytes)) or not isinstance(ci, Sequence) or len(ci) != 2:
        raise InputDataError(f"{what}: expected [lo, hi] or null, got {ci!r}")
    lo = _nonneg(ci[0], f"{what}[0]")
    hi = _nonneg(ci[1], f"{what}[1]")
    if lo > hi:
        raise InputDataError(f"{what}: lower end {lo!r} is above the upper end {hi!r}")
    return (lo, hi)


def _check_keys(d: Any, what: str, allowed: Iterable[str], required: Iterable[str] = ()) -> None:
    if not isinstance(d, Mapping):
        raise InputDataError(f"{what}: expected an object, got {type(d).__name__}")
    allowed = tuple(allowed)
    unknown = [k for k in d if k not in allowed]
    if unknown:
        raise InputDataError(
            f"{what}: unknown key {unknown[0]!r}; allowed keys are {', '.join(allowed)}"
        )
    for k in required:
        if k not in d:
            raise InputDataError(f"{what}: missing required key {k!r}")


def _check_status(status: Any, what: str) -> Any:
    if status not in TERM_STATUSES:
        raise InputDataError(f"{what}: {status!r} is not one of {', '.join(TERM_STATUSES)}")
    return status


def _opt_str(value: Any, what: str) -> str | None:
    if value is None or isinstance(value, str):
        return value
    raise InputDataError(f"{what}: expected a string or null, got {value!r}")


# =========================================================================================
# Term
# =========================================================================================


@dataclass(frozen=True)
class Term:
    """One IEEE Std 952 coefficient of a channel.

    Parameters
    ----------
    value : float [SI unit of the term, see :func:`si_units`]
        The coefficient (>= 0). For ``status="upper-bound"`` it is the 95 % upper bound.
    ci68 : (lo, hi) or None [same unit]
        68 % confidence interval, if known.
    status : {"fitted", "upper-bound", "absent", "given"}
        ``fitted``: estimated from data; ``upper-bound``: the data cannot see the term and
        ``value`` bounds it; ``absent``: excluded from the model (its value counts as 0);
        ``given``: set by hand (e.g. a datasheet value).
    message : str or None
        Why a term is an upper bound or absent, or any note.
    joint_bound : float or None [same unit]
        ``upper-bound`` terms only: the value the model uses (synthesis, prediction, the
        exports), at most ``value``. When the fitted terms are held at their estimates (as the
        model holds them), the upper bounds of a channel cannot all be at their own bounds at
        once and still pass through the data; ``joint_bound`` is each bounded term scaled by
        the channel's common factor so that they do (``docs/fit.md``, step 8). None: the term
        is used at ``value`` (models written before the field, hand-written bounds).
    """

    value: float
    ci68: tuple[float, float] | None = None
    status: TermStatus = "given"
    message: str | None = None
    joint_bound: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _nonneg(self.value, "term value"))
        object.__setattr__(self, "ci68", _interval(self.ci68, "term ci68"))
        _check_status(self.status, "term status")
        object.__setattr__(self, "message", _opt_str(self.message, "term message"))
        if self.joint_bound is not None:
            jb = _nonneg(self.joint_bound, "term joint_bound")
            if self.status != "upper-bound":
                raise InputDataError(f"term joint_bound: only an upper-bound term has one, got status {self.status!r}")
            if jb > self.value * (1.0 + 1e-12):
                raise InputDataError(f"term joint_bound: expected a value <= the term's own bound {self.value!r}, "
                                     f"got {jb!r}")
            object.__setattr__(self, "joint_bound", jb)

    @property
    def effective(self) -> float:
        """The value the model uses: 0 when ``absent``, :attr:`joint_bound` when an
        ``upper-bound`` term has one, else :attr:`value`."""
        if self.status == "absent":
            return 0.0
        return self.joint_bound if self.joint_bound is not None else self.value

    def to_dict(self) -> dict[str, Any]:
        """JSON object ``{"value", "ci68", "status", "message"}`` (+ ``"joint_bound"`` when set)."""
        out: dict[str, Any] = {
            "value": self.value,
            "ci68": list(self.ci68) if self.ci68 is not None else None,
            "status": self.status,
            "message": self.message,
        }
        if self.joint_bound is not None:
            out["joint_bound"] = self.joint_bound
        return out

    @classmethod
    def from_dict(cls, d: Any, *, where: str = "term") -> Term:
        """Parse a term object (or a bare number, read as ``status="given"``)."""
        if isinstance(d, (int, float)) and not isinstance(d, bool):
            return cls(_nonneg(d, where), None, "given", None)
        _check_keys(d, where, ("value", "ci68", "status", "message", "joint_bound"), ("value",))
        status = _check_status(d.get("status", "given"), f"{where}.status")
        value = _nonneg(d["value"], f"{where}.value")
        jb = d.get("joint_bound")
        if jb is not None:
            jb = _nonneg(jb, f"{where}.joint_bound")
            if status != "upper-bound":
                raise InputDataError(f"{where}.joint_bound: only an upper-bound term has one, got status {status!r}")
            if jb > value * (1.0 + 1e-12):
                raise InputDataError(f"{where}.joint_bound: expected a value <= {where}.value = {value!r}, got {jb!r}")
        return cls(value, _interval(d.get("ci68"), f"{where}.ci68"), status,
                   _opt_str(d.get("message"), f"{where}.message"), jb)


_ABSENT = Term(0.0, None, "absent", None)


# =========================================================================================
# Gauss-Markov
# =========================================================================================


@dataclass(frozen=True)
class GaussMarkov:
    """A first-order Gauss-Markov (exponentially correlated) rate noise.

    Autocorrelation sigma^2 exp(-|dt|/tau_c_s); two-sided PSD 2 sigma^2 tau_c / (1 + (2 pi f
    tau_c)^2); driving-noise intensity q_c^2 = 2 sigma^2 / tau_c.

    Parameters
    ----------
    sigma : float [rad/s or m/s^2]
        Standard deviation of the stationary process (> 0 unless ``status="absent"``).
    tau_c_s : float [s]
        Correlation time (> 0).
    sigma_ci68, tau_c_ci68 : (lo, hi) or None
        68 % confidence intervals, if known.
    status : {"fitted", "upper-bound", "absent", "given"}
    message : str or None
    """

    sigma: float
    tau_c_s: float
    sigma_ci68: tuple[float, float] | None = None
    tau_c_ci68: tuple[float, float] | None = None
    status: TermStatus = "given"
    message: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma", _nonneg(self.sigma, "gauss_markov sigma"))
        tc = _nonneg(self.tau_c_s, "gauss_markov tau_c_s")
        if tc <= 0:
            raise InputDataError(f"gauss_markov tau_c_s: expected a value > 0, got {self.tau_c_s!r}")
        object.__setattr__(self, "tau_c_s", tc)
        object.__setattr__(self, "sigma_ci68", _interval(self.sigma_ci68, "gauss_markov sigma_ci68"))
        object.__setattr__(self, "tau_c_ci68", _interval(self.tau_c_ci68, "gauss_markov tau_c_ci68"))
        _check_status(self.status, "gauss_markov status")
        object.__setattr__(self, "message", _opt_str(self.message, "gauss_markov message"))

    @property
    def effective_sigma(self) -> float:
        """sigma, or 0 when the term is ``absent``."""
        return 0.0 if self.status == "absent" else self.sigma

    def avar(self, tau_s: ArrayLike) -> NDArray[np.float64]:
        """Exact Allan variance of the continuous process averaged over tau [unit^2].

        AVAR(tau) = (sigma T / tau)^2 (2 tau/T - 3 + 4 e^{-tau/T} - e^{-2 tau/T}), T = tau_c
        (equivalently (q_c T)^2/tau [1 - (T/2tau)(3 - 4e^{-tau/T} + e^{-2tau/T})]); peak about
        (0.617 sigma)^2 at tau = 1.893 T.
        """
        tau = np.asarray(tau_s, dtype=np.float64)
        x = tau / self.tau_c_s
        # 2x - 3 + 4e^{-x} - e^{-2x} = 2x + 4 expm1(-x) - expm1(-2x); Taylor series for small x
        bracket = 2.0 * x + 4.0 * np.expm1(-x) - np.expm1(-2.0 * x)
        series = x**3 * (2.0 / 3.0 - x * (0.5 - x * (7.0 / 30.0 - x / 12.0)))
        bracket = np.where(x < 1e-2, series, bracket)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.asarray(self.effective_sigma**2 * bracket / x**2, dtype=np.float64)

    def psd_two_sided(self, f_hz: ArrayLike) -> NDArray[np.float64]:
        """Two-sided PSD [unit^2/Hz]: 2 sigma^2 tau_c / (1 + (2 pi f tau_c)^2)."""
        from .spectra import psd_two_sided

        return psd_two_sided(f_hz, gauss_markov=[(self.effective_sigma, self.tau_c_s)])

    def to_dict(self) -> dict[str, Any]:
        return {
            "sigma": self.sigma,
            "tau_c_s": self.tau_c_s,
            "sigma_ci68": list(self.sigma_ci68) if self.sigma_ci68 is not None else None,
            "tau_c_ci68": list(self.tau_c_ci68) if self.tau_c_ci68 is not None else None,
            "status": self.status,
            "message": self.message,
        }

    @classmethod
    def from_dict(cls, d: Any, *, where: str = "gauss_markov") -> GaussMarkov:
        _check_keys(
            d, where,
            ("sigma", "tau_c_s", "sigma_ci68", "tau_c_ci68", "status", "message"),
            ("sigma", "tau_c_s"),
        )
        status = _check_status(d.get("status", "given"), f"{where}.status")
        tc = _nonneg(d["tau_c_s"], f"{where}.tau_c_s")
        if tc <= 0:
            raise InputDataError(f"{where}.tau_c_s: expected a value > 0, got {d['tau_c_s']!r}")
        return cls(
            _nonneg(d["sigma"], f"{where}.sigma"),
            tc,
            _interval(d.get("sigma_ci68"), f"{where}.sigma_ci68"),
            _interval(d.get("tau_c_ci68"), f"{where}.tau_c_ci68"),
            status,
            _opt_str(d.get("message"), f"{where}.message"),
        )


# =========================================================================================
# ChannelNoise
# =========================================================================================


#: AVAR per unit squared coefficient, d AVAR / d(c^2), of each IEEE Std 952 term (Annex C).
_AVAR_PER_C2: Mapping[str, Any] = {
    "Q": lambda tau: 3.0 / tau**2,
    "N": lambda tau: 1.0 / tau,
    "B": lambda tau: np.full_like(tau, FLICKER_AVAR_FACTOR),
    "K": lambda tau: tau / 3.0,
    "R": lambda tau: tau**2 / 2.0,
}


def avar_basis(tau_s: ArrayLike, terms: Sequence[str] = TERM_NAMES) -> NDArray[np.float64]:
    """Design matrix of the IEEE Std 952 AVAR model: the one place the basis is written.

    Parameters
    ----------
    tau_s : (k,) array_like [s]
        Averaging times.
    terms : sequence of str
        Subset of ``Q N B K R``, in the column order wanted.

    Returns
    -------
    (k, len(terms)) array
        Column j is d AVAR / d (c_j^2): ``3/tau^2, 1/tau, 2 ln2/pi, tau/3, tau^2/2``
        (IEEE Std 952-1997 Annex C), so ``avar_basis(tau) @ c**2`` is the model AVAR.

    Raises
    ------
    UsageError
        For a name that is not one of ``Q N B K R``.
    """
    tau = np.atleast_1d(np.asarray(tau_s, dtype=np.float64))
    cols = []
    for name in terms:
        if name not in _AVAR_PER_C2:
            raise UsageError(f"terms: unknown noise term {name!r}; expected one of {', '.join(TERM_NAMES)}")
        cols.append(_AVAR_PER_C2[name](tau))
    return np.column_stack(cols) if cols else np.zeros((tau.size, 0))


@dataclass(frozen=True)
class ChannelNoise:
    """Noise model of one channel: IEEE Std 952 terms, Gauss-Markov terms and a bias.

    Parameters
    ----------
    kind : {"gyro", "accel"}
    terms : mapping of "Q" "N" "B" "K" "R" -> Term
        Missing names are filled in as ``absent`` (value 0); the stored dict always has the
        five names in :data:`TERM_NAMES` order.
    gauss_markov : tuple of GaussMarkov
        First-order Gauss-Markov rate terms, added to the AVAR.
    bias : float [rad/s or m/s^2]
        Constant bias (any sign). It does not enter the AVAR.
    fit : dict or None
        Fit information written by ``inertia fit`` (``reduced_chi2``, ``taus_used``, ...):
        free-form, JSON-serializable; stored as plain JSON types (numpy arrays become lists,
        NaN becomes None), so that a model equals itself after a file round trip.
    adequacy : dict or None
        How well the fitted model explains the measured Allan curve (written by ``inertia
        fit``, ``docs/fit.md``): ``verdict`` (``adequate`` / ``poor``), ``reason``, ratios,
        ... Free-form JSON like ``fit``; None for models not fitted to data.
    lines : tuple of SpectralLine or None
        Narrow-band lines found in the channel's PSD (``inertia fit``; ``docs/psd-fit.md``),
        strongest first; None when the spectrum was not searched. Informational: the model's
        AVAR, PSD and synthesis do not include them.
    cross_check : dict or None
        The Allan-fit and PSD-fit estimates side by side, per term
        (``{"Q": {"avar", "psd", "ratio", "agree", ...}, ...}``, ``docs/psd-fit.md``);
        free-form JSON like ``fit``; None when no cross-check was made.
    """

    kind: SensorKind
    terms: dict[str, Term] = field(default_factory=dict)
    gauss_markov: tuple[GaussMarkov, ...] = ()
    bias: float = 0.0
    fit: dict[str, Any] | None = None
    adequacy: dict[str, Any] | None = None
    lines: tuple[Any, ...] | None = None
    cross_check: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        if self.kind not in _SI_UNITS:
            raise InputDataError(f"channel kind {self.kind!r}: expected 'gyro' or 'accel'")
        terms: dict[str, Term] = {}
        for name in self.terms:
            if name not in TERM_NAMES:
                raise InputDataError(f"unknown noise term {name!r}: expected one of {', '.join(TERM_NAMES)}")
        for name in TERM_NAMES:
            t = self.terms.get(name, _ABSENT)
            if not isinstance(t, Term):
                raise InputDataError(f"term {name}: expected a Term, got {type(t).__name__}")
            terms[name] = t
        object.__setattr__(self, "terms", terms)
        gm = tuple(self.gauss_markov)
        for g in gm:
            if not isinstance(g, GaussMarkov):
                raise InputDataError(f"gauss_markov: expected GaussMarkov items, got {type(g).__name__}")
        object.__setattr__(self, "gauss_markov", gm)
        b = self.bias
        if isinstance(b, bool) or not isinstance(b, (int, float, np.integer, np.floating)) or not math.isfinite(b):
            raise InputDataError(f"bias: expected a finite number, got {b!r}")
        object.__setattr__(self, "bias", float(b))
        if self.fit is not None:
            if not isinstance(self.fit, Mapping):
                raise InputDataError(f"fit: expected an object or null, got {type(self.fit).__name__}")
            from ..report.json import to_jsonable

            # plain JSON types (numpy arrays -> lists, NaN -> None): what a file round trip gives
            object.__setattr__(self, "fit", to_jsonable(dict(self.fit)))
        if self.adequacy is not None:
            if not isinstance(self.adequacy, Mapping):
                raise InputDataError(f"adequacy: expected an object or null, got {type(self.adequacy).__name__}")
            from ..report.json import to_jsonable

            object.__setattr__(self, "adequacy", to_jsonable(dict(self.adequacy)))
        if self.lines is not None:
            from .lines import SpectralLine

            lines = tuple(self.lines)
            for ln in lines:
                if not isinstance(ln, SpectralLine):
                    raise InputDataError(f"lines: expected SpectralLine items, got {type(ln).__name__}")
            object.__setattr__(self, "lines", lines)
        if self.cross_check is not None:
            if not isinstance(self.cross_check, Mapping):
                raise InputDataError(f"cross_check: expected an object or null, got {type(self.cross_check).__name__}")
            from ..report.json import to_jsonable

            object.__setattr__(self, "cross_check", to_jsonable(dict(self.cross_check)))

    # --- values ------------------------------------------------------------------------
    def value(self, name: str) -> float:
        """Coefficient ``name`` in SI units, 0 when the term is absent."""
        if name not in TERM_NAMES:
            raise InputDataError(f"unknown noise term {name!r}: expected one of {', '.join(TERM_NAMES)}")
        return self.terms[name].effective

    def units(self) -> dict[str, str]:
        """SI unit strings (see :func:`si_units`)."""
        return si_units(self.kind)

    @property
    def is_zero(self) -> bool:
        """True when the channel has no noise at all (all terms and GM sigmas are 0)."""
        return all(self.value(n) == 0 for n in TERM_NAMES) and all(
            g.effective_sigma == 0 for g in self.gauss_markov
        )

    # --- Allan variance ----------------------------------------------------------------
    def avar_components(self, tau_s: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """AVAR of each term separately [unit^2]: keys ``Q N B K R`` then ``GM1``, ``GM2`` ..."""
        tau = np.asarray(tau_s, dtype=np.float64)
        if np.any(~np.isfinite(tau)) or np.any(tau <= 0):
            raise InputDataError("tau_s: expected finite averaging times > 0")
        basis = avar_basis(tau.ravel()).reshape(*tau.shape, len(TERM_NAMES))
        out = {name: self.value(name) ** 2 * basis[..., j] for j, name in enumerate(TERM_NAMES)}
        for i, g in enumerate(self.gauss_markov, start=1):
            out[f"GM{i}"] = g.avar(tau)
        return out

    def avar(
        self,
        tau_s: ArrayLike,
        *,
        terms: Iterable[str] | None = None,
        gauss_markov: bool = True,
    ) -> NDArray[np.float64]:
        """Closed-form Allan variance [unit^2] at averaging times ``tau_s`` [s].

        AVAR = 3Q^2/tau^2 + N^2/tau + (2 ln2/pi) B^2 + K^2 tau/3 + R^2 tau^2/2 (IEEE Std 952
        Annex C) plus the exact first-order Gauss-Markov AVAR of each GM term.

        Parameters
        ----------
        tau_s : array_like [s]
            Averaging times (> 0); any shape.
        terms : iterable of term names, optional
            Only these IEEE terms (default all five).
        gauss_markov : bool
            Include the Gauss-Markov terms (default True).
        """
        comp = self.avar_components(tau_s)
        names = TERM_NAMES if terms is None else tuple(terms)
        for n in names:
            if n not in TERM_NAMES:
                raise InputDataError(f"unknown noise term {n!r}: expected one of {', '.join(TERM_NAMES)}")
        total = np.zeros(np.shape(tau_s), dtype=np.float64)
        for n in names:
            total = total + comp[n]
        if gauss_markov:
            for i in range(1, len(self.gauss_markov) + 1):
                total = total + comp[f"GM{i}"]
        return total

    def adev(self, tau_s: ArrayLike, **kwargs: Any) -> NDArray[np.float64]:
        """Closed-form Allan deviation [unit]: ``sqrt(avar(tau_s, **kwargs))``."""
        return np.sqrt(self.avar(tau_s, **kwargs))

    # --- PSD -----------------------------------------------------------------------------
    def psd_two_sided(self, f_hz: ArrayLike, *, sample_rate_hz: float | None = None) -> NDArray[np.float64]:
        """Model-implied two-sided PSD of the rate [unit^2/Hz] (``docs/conventions.md``).

        :func:`inertia_cli.noise.spectra.psd_two_sided` of this channel's effective terms:
        (2 pi f)^2 Q^2/fs + N^2 + B^2/(2 pi |f|) + K^2/(2 pi f)^2 + R^2/(2 pi |f|)^3 + the
        Gauss-Markov Lorentzians. White N gives S = N^2. The quantization term depends on the
        sample interval 1/fs, so ``sample_rate_hz`` is required when Q > 0. At f = 0 the B, K,
        R terms are infinite.
        """
        from .spectra import psd_two_sided

        Q, N, B, K, R = (self.value(n) for n in TERM_NAMES)
        if Q > 0 and (sample_rate_hz is None or not sample_rate_hz > 0):
            raise InputDataError(
                "psd_two_sided: the quantization term Q needs sample_rate_hz (its PSD is "
                "(2 pi f)^2 Q^2 / fs)"
            )
        gm = [(g.effective_sigma, g.tau_c_s) for g in self.gauss_markov]
        return psd_two_sided(f_hz, Q=Q, N=N, B=B, K=K, R=R, gauss_markov=gm, sample_rate_hz=sample_rate_hz)

    # --- JSON ----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "terms": {n: self.terms[n].to_dict() for n in TERM_NAMES},
            "gauss_markov": [g.to_dict() for g in self.gauss_markov],
            "bias": self.bias,
            "units": self.units(),
            "fit": self.fit,
            **({"adequacy": self.adequacy} if self.adequacy is not None else {}),
            **({"lines": [ln.to_dict() for ln in self.lines]} if self.lines is not None else {}),
            **({"cross_check": self.cross_check} if self.cross_check is not None else {}),
        }

    @property
    def verdict(self) -> str | None:
        """``adequate`` / ``poor`` from the fit's adequacy check, None when there is none."""
        return None if self.adequacy is None else self.adequacy.get("verdict")

    @classmethod
    def from_dict(cls, d: Any, *, where: str = "channel") -> ChannelNoise:
        _check_keys(d, where, ("kind", "terms", "gauss_markov", "bias", "units", "fit", "adequacy", "lines", "cross_check"),
                    ("kind", "terms"))
        kind = d["kind"]
        if kind not in _SI_UNITS:
            raise InputDataError(f"{where}.kind: {kind!r} is not 'gyro' or 'accel'")
        terms_d = d["terms"]
        _check_keys(terms_d, f"{where}.terms", TERM_NAMES)
        terms = {n: Term.from_dict(v, where=f"{where}.terms.{n}") for n, v in terms_d.items()}
        gm_d = d.get("gauss_markov") or []
        if not isinstance(gm_d, list):
            raise InputDataError(f"{where}.gauss_markov: expected a list, got {type(gm_d).__name__}")
        gm = tuple(GaussMarkov.from_dict(g, where=f"{where}.gauss_markov[{i}]") for i, g in enumerate(gm_d))
        bias = d.get("bias", 0.0)
        if bias is None:
            bias = 0.0
        if isinstance(bias, bool) or not isinstance(bias, (int, float)) or not math.isfinite(bias):
            raise InputDataError(f"{where}.bias: expected a finite number, got {bias!r}")
        units = d.get("units")
        if units is not None:
            expected = _SI_UNITS[kind]
            if not isinstance(units, Mapping):
                raise InputDataError(f"{where}.units: expected an object, got {type(units).__name__}")
            for k, u in units.items():
                if k not in expected:
                    raise InputDataError(f"{where}.units: unknown key {k!r}; allowed keys are {', '.join(expected)}")
                if u != expected[k]:
                    raise UnitError(
                        f"{where}.units.{k}: {u!r} is not the SI unit {expected[k]!r}; model files "
                        "hold SI values only (see docs/noise-model.md)"
                    )
        fit = d.get("fit")
        if fit is not None and not isinstance(fit, Mapping):
            raise InputDataError(f"{where}.fit: expected an object or null, got {type(fit).__name__}")
        adequacy = d.get("adequacy")
        if adequacy is not None and not isinstance(adequacy, Mapping):
            raise InputDataError(f"{where}.adequacy: expected an object or null, got {type(adequacy).__name__}")
        lines_d = d.get("lines")
        lines = None
        if lines_d is not None:
            from .lines import SpectralLine

            if not isinstance(lines_d, list):
                raise InputDataError(f"{where}.lines: expected a list, got {type(lines_d).__name__}")
            lines = tuple(SpectralLine.from_dict(x, where=f"{where}.lines[{i}]") for i, x in enumerate(lines_d))
        cross = d.get("cross_check")
        if cross is not None and not isinstance(cross, Mapping):
            raise InputDataError(f"{where}.cross_check: expected an object or null, got {type(cross).__name__}")
        return cls(kind, terms, gm, float(bias), dict(fit) if fit is not None else None,
                   dict(adequacy) if adequacy is not None else None, lines,
                   dict(cross) if cross is not None else None)


# =========================================================================================
# NoiseModel
# =========================================================================================


@dataclass(frozen=True)
class NoiseModel:
    """Noise models of the channels of an IMU (or one sensor).

    Parameters
    ----------
    channels : mapping of canonical channel name -> ChannelNoise
        Any non-empty subset of ``gyro_x ... accel_z``; each channel's ``kind`` must match its
        name. Stored in canonical order.
    sample_rate_hz : float or None [Hz]
        Sample rate of the data the model was fitted on (informative).
    duration_s : float or None [s]
        Duration of that data (informative).
    source : str or None
        Where the model came from (a file name, "datasheet", ...).
    """

    channels: dict[str, ChannelNoise]
    sample_rate_hz: float | None = None
    duration_s: float | None = None
    source: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.channels, Mapping) or not self.channels:
            raise InputDataError("noise model: needs at least one channel")
        chans: dict[str, ChannelNoise] = {}
        for name in self.channels:
            channel_kind(name)  # raises InputDataError for unknown names
        for name in ALL_CHANNELS:
            if name not in self.channels:
                continue
            ch = self.channels[name]
            if not isinstance(ch, ChannelNoise):
                raise InputDataError(f"channel {name}: expected a ChannelNoise, got {type(ch).__name__}")
            if ch.kind != channel_kind(name):
                raise InputDataError(f"channel {name}: kind {ch.kind!r} does not match the channel name")
            chans[name] = ch
        object.__setattr__(self, "channels", chans)
        for attr in ("sample_rate_hz", "duration_s"):
            v = getattr(self, attr)
            if v is not None:
                fv = _nonneg(v, attr)
                if fv <= 0:
                    raise InputDataError(f"{attr}: expected a value > 0 or null, got {v!r}")
                object.__setattr__(self, attr, fv)
        object.__setattr__(self, "source", _opt_str(self.source, "source"))

    def __getitem__(self, name: str) -> ChannelNoise:
        try:
            return self.channels[name]
        except KeyError:
            raise InputDataError(
                f"channel {name!r} is not in the noise model (it has {', '.join(self.channels)})"
            ) from None

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Channel names in canonical order."""
        return tuple(self.channels)

    # --- construction --------------------------------------------------------------------
    @classmethod
    def from_coefficients(
        cls,
        kind: SensorKind,
        Q: float = 0.0,
        N: float = 0.0,
        B: float = 0.0,
        K: float = 0.0,
        R: float = 0.0,
        *,
        channels: Sequence[str] | None = None,
        bias: float = 0.0,
        gauss_markov: Sequence[GaussMarkov] | Sequence[tuple[float, float]] = (),
        sample_rate_hz: float | None = None,
        duration_s: float | None = None,
        source: str | None = None,
    ) -> NoiseModel:
        """A model with the same ``given`` coefficients (SI) on every channel of one kind.

        Parameters
        ----------
        kind : {"gyro", "accel"}
        Q, N, B, K, R : float [SI, see :func:`si_units`]
        channels : sequence of channel names, optional
            Default: the three channels of ``kind``.
        bias : float [rad/s or m/s^2]
        gauss_markov : GaussMarkov items or (sigma, tau_c_s) pairs

        Examples
        --------
        >>> from inertia_cli.units import DPH_TO_RAD_S
        >>> m = NoiseModel.from_coefficients("gyro", N=1e-5, B=1e-3 * DPH_TO_RAD_S)
        >>> m.channel_names
        ('gyro_x', 'gyro_y', 'gyro_z')
        """
        if kind not in _SI_UNITS:
            raise InputDataError(f"kind {kind!r}: expected 'gyro' or 'accel'")
        names = tuple(channels) if channels is not None else (GYRO_CHANNELS if kind == "gyro" else ACCEL_CHANNELS)
        for n in names:
            if channel_kind(n) != kind:
                raise InputDataError(f"channel {n!r} is not a {kind} channel")
        values = {"Q": Q, "N": N, "B": B, "K": K, "R": R}
        terms = {n: Term(_nonneg(v, f"coefficient {n}"), None, "given", None) for n, v in values.items()}
        gm = tuple(g if isinstance(g, GaussMarkov) else GaussMarkov(float(g[0]), float(g[1])) for g in gauss_markov)
        ch = ChannelNoise(kind, terms, gm, bias)
        return cls({n: ch for n in names}, sample_rate_hz, duration_s, source)

    @classmethod
    def merge(cls, *models: NoiseModel, source: str | None = None) -> NoiseModel:
        """Combine models with disjoint channels (e.g. a gyro and an accelerometer model)."""
        chans: dict[str, ChannelNoise] = {}
        for m in models:
            for name, ch in m.channels.items():
                if name in chans:
                    raise InputDataError(f"merge: channel {name} appears in more than one model")
                chans[name] = ch
        rates = {m.sample_rate_hz for m in models if m.sample_rate_hz is not None}
        durs = {m.duration_s for m in models if m.duration_s is not None}
        srcs = [m.source for m in models if m.source]
        return cls(
            chans,
            rates.pop() if len(rates) == 1 else None,
            durs.pop() if len(durs) == 1 else None,
            source if source is not None else ("; ".join(srcs) if srcs else None),
        )

    # --- JSON ----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The public JSON object (schema ``inertia.noise-model/1``, SI values)."""
        return {
            "schema": SCHEMA,
            "sample_rate_hz": self.sample_rate_hz,
            "duration_s": self.duration_s,
            "source": self.source,
            "channels": {n: ch.to_dict() for n, ch in self.channels.items()},
        }

    @classmethod
    def from_dict(cls, d: Any, *, where: str = "noise model") -> NoiseModel:
        """Parse and validate the JSON object; raises InputDataError naming the bad key."""
        _check_keys(d, where, ("schema", "sample_rate_hz", "duration_s", "source", "channels"), ("schema", "channels"))
        if d["schema"] != SCHEMA:
            raise InputDataError(f"{where}: schema {d['schema']!r} is not supported (expected {SCHEMA!r})")
        chans_d = d["channels"]
        if not isinstance(chans_d, Mapping) or not chans_d:
            raise InputDataError(f"{where}.channels: expected a non-empty object of channels")
        chans = {}
        for name, cd in chans_d.items():
            if name not in ALL_CHANNELS:
                raise InputDataError(
                    f"{where}.channels: unknown channel {name!r}; expected names among {', '.join(ALL_CHANNELS)}"
                )
            if isinstance(cd, Mapping) and cd.get("kind") not in (None, channel_kind(name)):
                raise InputDataError(
                    f"{where}.channels.{name}.kind: {cd.get('kind')!r} does not match the channel name"
                )
            chans[name] = ChannelNoise.from_dict(cd, where=f"{where}.channels.{name}")
        return cls(chans, d.get("sample_rate_hz"), d.get("duration_s"), d.get("source"))


def save_noise_model(model: NoiseModel, path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Write ``model`` as JSON to ``path`` atomically (never overwrites without ``force``)."""
    from ..io.output import atomic_write_text
    from ..report.json import dumps_json

    return atomic_write_text(path, dumps_json(model.to_dict()), force=force)


def load_noise_model(path: str | os.PathLike[str]) -> NoiseModel:
    """Read and validate a noise-model JSON file.

    Raises
    ------
    InputDataError
        If the file cannot be read, is not JSON, or does not follow the schema.
    """
    from ..io.textfile import load_json

    p = Path(path)
    return NoiseModel.from_dict(load_json(p, "noise model"), where=str(p))
