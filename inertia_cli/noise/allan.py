"""Allan-family deviations of rate data, with confidence intervals.

A rate channel (gyro rad/s, accelerometer m/s^2) is the "frequency" series y_k of time and
frequency metrology; its integral x_j = tau0 * sum_{k<j} (y_k - mean(y)) (j = 0..n) is the
"phase" (docs/conventions.md). All estimators are functions of the phase differences, so
removing the mean rate before integrating changes none of them but keeps the phase small
(a gyro's bias or the Earth rate would otherwise swamp the differences in rounding error).

Estimators (N = n + 1 phase points, tau = m tau0, NIST SP 1065 section 5.2):

=========  =====================================================  =====================
name       variance                                               terms
=========  =====================================================  =====================
oadev      sum (x[i+2m] - 2x[i+m] + x[i])^2 / (2 tau^2 T)         T = N - 2m (eq. 11)
adev       the same at stride m                                   T = (N-1)//m - 1 (eq. 8)
mdev       sum_j (sum_{i=j}^{j+m-1} D_i)^2 / (2 m^2 tau^2 T)      T = N - 3m + 1 (eq. 14)
ohdev      sum (x[i+3m] - 3x[i+2m] + 3x[i+m] - x[i])^2/(6 tau^2 T) T = N - 3m (eq. 19)
hdev       the same at stride m                                   T = (N-1)//m - 2 (eq. 18)
=========  =====================================================  =====================

All channels of a recording are integrated into one (N, C) phase array and every tau is
evaluated in one fused, tiled, multi-threaded pass (numba, :mod:`.allan_kernels`), or by the
pure-numpy path (``backend="numpy"``), which is also the oracle the kernels are tested
against. Confidence intervals: :mod:`.edf` (Greenhall EDF for the dominant noise type at
each tau, chi-square bounds). See docs/allan.md.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import InertiaWarning, InputDataError, InsufficientDataError, UsageError
from ..model import SI_UNIT, Recording, channel_kind
from . import edf as _edf
from .taus import ESTIMATORS, max_m, tau_grid

__all__ = [
    "ESTIMATORS",
    "SCHEMA",
    "ChannelAllan",
    "AllanResult",
    "allan_deviation",
    "compute_allan",
    "compute_allan_streamed",
    "AllanAccumulator",
    "assemble_result",
    "check_tau_count",
    "phase_from_rates",
]

#: JSON schema name of :meth:`AllanResult.to_dict`.
SCHEMA = "inertia.allan/1"

Backend = Literal["auto", "numba", "numpy"]

#: "auto" uses the numba kernels when N * channels * taus exceeds this (below it numba's
#: import and cache-load time, ~0.4 s, would dominate).
_NUMBA_MIN_WORK = 5_000_000
#: Noise identification uses at most this many consecutive m-averages (from the start of
#: the record): the lag-1 ACF then has a standard error of ~0.006, far below the 0.25
#: spacing of its decision thresholds, and the ID costs little even on dense tau grids.
_ID_MAX_AVERAGES = 1 << 15
#: rows per chunk of the numpy path (bounds its temporaries).
_NUMPY_CHUNK = 1 << 18

_ORDER = {"oadev": 2, "adev": 2, "mdev": 2, "ohdev": 3, "hdev": 3}
_OVERLAPPING = {"oadev": True, "adev": False, "mdev": True, "ohdev": True, "hdev": False}


# =========================================================================================
# results
# =========================================================================================


def _ro(a: Any, dtype: Any = np.float64) -> NDArray[Any]:
    v = np.array(a, dtype=dtype)
    v.flags.writeable = False
    return v


@dataclass(frozen=True)
class ChannelAllan:
    """Deviation curve of one channel.

    Attributes
    ----------
    unit : str
        SI unit of the deviation (the channel's unit: ``"rad/s"`` or ``"m/s^2"``).
    tau_s : (k,) float64 [s]
        Averaging times.
    dev, dev_lo, dev_hi : (k,) float64 [unit]
        Deviation and its lower / upper confidence bound at the result's ``ci_level``.
    n_terms : (k,) int64
        Number of terms in the estimator's sum (Stable32's "#" column).
    alpha : (k,) int64
        Power-law exponent of the dominant noise used for the EDF (S_y ~ f^alpha).
    edf : (k,) float64
        Greenhall equivalent degrees of freedom.
    alpha_source : tuple of str
        Where each alpha came from: ``"lag1"`` (lag-1 ACF of the data), ``"b1"`` (B1 ratio,
        8-29 averages), ``"neighbour"`` (too few averages: alpha of the next shorter tau),
        ``"model"`` (the given noise model's AVAR slope) or ``"given"`` (explicit alphas).
    """

    unit: str
    tau_s: NDArray[np.float64]
    dev: NDArray[np.float64]
    dev_lo: NDArray[np.float64]
    dev_hi: NDArray[np.float64]
    n_terms: NDArray[np.int64]
    alpha: NDArray[np.int64]
    edf: NDArray[np.float64]
    alpha_source: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The channel object of the ``inertia.allan/1`` JSON (SI units)."""
        return {
            "unit": self.unit,
            "tau_s": self.tau_s.tolist(),
            "dev": self.dev.tolist(),
            "dev_lo": self.dev_lo.tolist(),
            "dev_hi": self.dev_hi.tolist(),
            "n_terms": [int(v) for v in self.n_terms],
            "alpha": [int(v) for v in self.alpha],
        }


@dataclass(frozen=True)
class AllanResult:
    """Deviation curves of a recording.

    Attributes
    ----------
    estimator : str
        One of :data:`ESTIMATORS`.
    ci_level : float
        Two-sided coverage of ``dev_lo`` .. ``dev_hi``.
    sample_rate_hz : float [Hz]
    n_samples : int
        Rate samples per channel.
    channels : dict of str -> ChannelAllan
        In canonical channel order.
    """

    estimator: str
    ci_level: float
    sample_rate_hz: float
    n_samples: int
    channels: dict[str, ChannelAllan] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The ``inertia.allan/1`` JSON object (values in SI units)."""
        return {
            "schema": SCHEMA,
            "estimator": self.estimator,
            "ci_level": self.ci_level,
            "sample_rate_hz": self.sample_rate_hz,
            "channels": {name: ch.to_dict() for name, ch in self.channels.items()},
        }


# =========================================================================================
# kernels: phase, sums of squared differences
# =========================================================================================


def _use_numba(backend: Backend, work: int) -> bool:
    if backend == "numpy":
        return False
    if backend not in ("auto", "numba"):
        raise UsageError(f"backend={backend!r}: expected 'auto', 'numba' or 'numpy'")
    if backend == "auto" and work < _NUMBA_MIN_WORK:
        return False
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is optional
        if backend == "numba":
            raise UsageError("backend='numba' requested but numba is not installed") from None
        return False
    return True


def phase_from_rates(
    rates: Sequence[NDArray[np.float64]], tau0_s: float, *, backend: Backend = "auto"
) -> NDArray[np.float64]:
    """Integrate rate channels into one (C, n + 1) phase array, mean rate removed.

    Parameters
    ----------
    rates : sequence of C (n,) arrays [unit]
        Rate channels of equal length.
    tau0_s : float [s]
        Sample interval.

    Returns
    -------
    (C, n + 1) float64 [unit * s]
        x[c, 0] = 0, x[c, j] = tau0 * sum_{k<j} (y_k - mean(y)); Kahan-compensated on the
        numba path.

    Raises
    ------
    InputDataError
        If a channel has NaN or Inf values.
    UsageError
        If the channel lengths differ.
    """
    n = int(np.asarray(rates[0]).shape[0])
    c_count = len(rates)
    x = np.empty((c_count, n + 1), dtype=np.float64)
    use_nb = _use_numba(backend, n * c_count * 8)

    def one(c: int) -> None:
        y = np.asarray(rates[c], dtype=np.float64)
        if y.shape != (n,):
            raise UsageError(f"rate channel {c} has shape {y.shape}, expected ({n},)")
        mean = float(np.mean(y))
        if not math.isfinite(mean):
            raise InputDataError(f"rate channel {c} contains NaN or Inf values")
        if use_nb:
            from .allan_kernels import phase_continue

            x[c, 0] = 0.0
            phase_continue(y, mean, float(tau0_s), 0.0, 0.0, x[c, 1:])
        else:
            x[c, 0] = 0.0
            np.cumsum(y - mean, out=x[c, 1:])
            x[c, 1:] *= float(tau0_s)

    if use_nb and c_count > 1:
        # the compiled integrator releases the GIL: channels integrate on two threads
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=2) as pool:
            list(pool.map(one, range(c_count)))
    else:
        for c in range(c_count):
            one(c)
    return x


#: Largest taus x channels of one result: beyond it the result arrays and their JSON/CSV text
#: (~220 bytes per tau and channel) approach a gigabyte (``--taus all`` on long records).
MAX_RESULT_POINTS = 2_000_000
#: Largest point-taus of one computation (~1e9 per second on two cores: about 15 minutes).
MAX_WORK_POINT_TAUS = 1e12


def check_tau_count(m: NDArray[np.int64], n_samples: int, c_count: int, estimator: str) -> None:
    """Refuse (exit 4) a grid whose result or work would not fit a workstation (``--taus all``).

    Raises
    ------
    InsufficientDataError
        Stating the memory the results would need and the work of the sums.
    """
    k = int(m.size)
    result_bytes = 220.0 * k * c_count
    work = float(n_samples) * k * c_count if estimator not in ("adev", "hdev") else float(n_samples) * c_count * math.log(max(k, 2))
    if k * c_count > MAX_RESULT_POINTS or work > MAX_WORK_POINT_TAUS:
        hours = work / 1e9 / 3600.0
        raise InsufficientDataError(
            f"taus: {k} averaging times x {c_count} channel(s) on {n_samples} samples: the results alone would need "
            f"about {result_bytes / 1e9:.1f} GB of memory and the sums about {work:.1e} point operations "
            f"(~{hours:.1f} h); at most {MAX_RESULT_POINTS} taus x channels and {MAX_WORK_POINT_TAUS:.0e} operations "
            "are computed. Use --taus log:N (N per decade, e.g. log:100) or an explicit list"
        )


def _n_terms(n_phase: int, m: NDArray[np.int64], estimator: str) -> NDArray[np.int64]:
    from .allan_engine import n_terms

    return n_terms(n_phase, m, estimator)


def _diff(x: NDArray[np.float64], lo: int, hi: int, m: int, d: int) -> NDArray[np.float64]:
    if d == 2:
        return x[:, lo + 2 * m : hi + 2 * m] - 2.0 * x[:, lo + m : hi + m] + x[:, lo:hi]
    return (
        x[:, lo + 3 * m : hi + 3 * m] - 3.0 * x[:, lo + 2 * m : hi + 2 * m] + 3.0 * x[:, lo + m : hi + m] - x[:, lo:hi]
    )


def _sums_numpy(x: NDArray[np.float64], m: NDArray[np.int64], estimator: str) -> NDArray[np.float64]:
    c_count, n_phase = x.shape
    d = _ORDER[estimator]
    out = np.zeros((m.size, c_count))
    for k, mk in enumerate(int(v) for v in m):
        if estimator in ("adev", "hdev"):
            dd = np.diff(x[:, ::mk], n=d, axis=1)
            out[k] = np.einsum("ij,ij->i", dd, dd)
        elif estimator == "mdev":
            dd = _diff(x, 0, n_phase - 2 * mk, mk, 2)
            cs = np.concatenate([np.zeros((c_count, 1)), np.cumsum(dd, axis=1)], axis=1)
            w = cs[:, mk:] - cs[:, :-mk]
            out[k] = np.einsum("ij,ij->i", w, w)
        else:
            total = n_phase - d * mk
            for lo in range(0, total, _NUMPY_CHUNK):
                dd = _diff(x, lo, min(lo + _NUMPY_CHUNK, total), mk, d)
                out[k] += np.einsum("ij,ij->i", dd, dd)
    return out


def _sums_numba(x: NDArray[np.float64], m: NDArray[np.int64], estimator: str) -> NDArray[np.float64]:
    """The engine over the whole in-memory phase, in pieces of bounded work (Ctrl-C between)."""
    from .allan_engine import AllanEngine

    eng = AllanEngine(m, estimator, x.shape[1], x.shape[0], history_points=x.shape[1], id_rows=[], tau0_s=1.0)
    eng.update(np.ascontiguousarray(x), 0, x.shape[1])
    return eng.finish()[0]


def deviations_from_phase(
    x: NDArray[np.float64],
    tau0_s: float,
    m: NDArray[np.int64],
    estimator: str = "oadev",
    *,
    backend: Backend = "auto",
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Deviations of every channel of a phase array ``x`` (C, n + 1) at averaging factors ``m``.

    Returns ``(dev (k, C), n_terms (k,))``. See :func:`allan_deviation`.
    """
    if estimator not in ESTIMATORS:
        raise UsageError(f"estimator={estimator!r}: expected one of {', '.join(ESTIMATORS)}")
    c_count, n_phase = x.shape
    m = np.asarray(m, dtype=np.int64).ravel()
    mmax = max_m(n_phase - 1, estimator)
    if m.size == 0:
        raise UsageError("m: the list of averaging factors is empty")
    if np.any(m < 1) or np.any(m > mmax):
        raise InsufficientDataError(
            f"averaging factors must lie in [1, {mmax}] for {estimator} on {n_phase - 1} samples, "
            f"got {m.min()}..{m.max()}"
        )
    work = n_phase * c_count * m.size
    sums = _sums_numba(x, m, estimator) if _use_numba(backend, work) else _sums_numpy(x, m, estimator)
    terms = _n_terms(n_phase, m, estimator)
    return dev_from_sums(sums, m, terms, tau0_s, estimator), terms


def dev_from_sums(
    sums: NDArray[np.float64], m: NDArray[np.int64], terms: NDArray[np.int64], tau0_s: float, estimator: str
) -> NDArray[np.float64]:
    """Deviations (K, C) from the kernels' sums of squares (normalisations of NIST SP 1065)."""
    tau = m.astype(np.float64) * float(tau0_s)
    if estimator == "mdev":
        norm = 2.0 * (m.astype(np.float64) ** 2) * tau**2 * terms
    elif _ORDER[estimator] == 2:
        norm = 2.0 * tau**2 * terms
    else:
        norm = 6.0 * tau**2 * terms
    return np.sqrt(sums / norm[:, None])


def allan_deviation(
    rate: NDArray[np.float64],
    sample_rate_hz: float,
    m: NDArray[np.int64] | Sequence[int],
    estimator: str = "oadev",
    *,
    backend: Backend = "auto",
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Allan-family deviation of rate data at the averaging factors ``m``.

    Parameters
    ----------
    rate : (n,) or (n, k) float64 [unit]
        Rate samples (gyro rad/s, accelerometer m/s^2); columns are channels.
    sample_rate_hz : float [Hz]
        Sample rate; tau = m / sample_rate_hz.
    m : (K,) int
        Averaging factors, 1 <= m <= :func:`~inertia_cli.noise.taus.max_m`.
    estimator : str
        ``"oadev"`` (default), ``"ohdev"``, ``"mdev"``, ``"adev"`` or ``"hdev"``.
    backend : {"auto", "numba", "numpy"}
        Kernel; "auto" uses numba for large inputs.

    Returns
    -------
    dev : (K,) or (K, k) float64 [unit]
    n_terms : (K,) int64
        Terms in each sum (same for every channel).

    Examples
    --------
    >>> import numpy as np
    >>> y = np.random.default_rng(1).normal(0.0, 1.0, 100_000)
    >>> dev, n = allan_deviation(y, 1.0, [1, 10])
    >>> bool(abs(dev[0] - 1.0) < 0.01), n.tolist()
    (True, [99999, 99981])
    """
    fs = float(sample_rate_hz)
    if not (math.isfinite(fs) and fs > 0):
        raise UsageError(f"sample_rate_hz={sample_rate_hz!r}: expected a positive finite rate")
    r = np.asarray(rate, dtype=np.float64)
    if r.ndim not in (1, 2) or r.shape[0] < 2:
        raise UsageError(f"rate: expected shape (n,) or (n, k) with n >= 2, got {r.shape}")
    cols = [r] if r.ndim == 1 else [r[:, c] for c in range(r.shape[1])]
    x = phase_from_rates(cols, 1.0 / fs, backend=backend)
    dev, terms = deviations_from_phase(x, 1.0 / fs, np.asarray(m), estimator, backend=backend)
    return (dev[:, 0] if r.ndim == 1 else dev), terms


# =========================================================================================
# noise identification and confidence intervals
# =========================================================================================


def _alpha_from_avar_slope(avar: Any, tau_s: NDArray[np.float64], estimator: str) -> NDArray[np.int64]:
    """alpha of the dominant noise from the local log-log slope mu of a model AVAR.

    AVAR ~ tau^mu with mu = -alpha - 1 for -3 < alpha < 1; mu <= -1.5 (white or flicker PM,
    IEEE 952 quantization Q) maps to alpha = +2.
    """
    f = 1.05
    a_hi = np.asarray(avar(tau_s * f), dtype=np.float64)
    a_lo = np.asarray(avar(tau_s / f), dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = np.log(a_hi / a_lo) / (2.0 * math.log(f))
    mu = np.where(np.isfinite(mu), mu, -1.0)
    alpha = np.where(mu <= -1.5, 2, np.round(-mu - 1.0)).astype(np.int64)
    lo, hi = _edf.ALPHA_RANGE[estimator]
    return np.clip(alpha, lo, hi)


def _model_alphas(
    noise_model: Any, name: str, tau_s: NDArray[np.float64], estimator: str
) -> tuple[NDArray[np.int64], str] | None:
    """Alphas for channel ``name`` from ``noise_model`` (see :func:`compute_allan`), or None."""
    if noise_model is None:
        return None
    lo, hi = _edf.ALPHA_RANGE[estimator]
    chans = getattr(noise_model, "channels", None)
    if chans is not None and not isinstance(noise_model, Mapping):
        ch = chans.get(name) if isinstance(chans, Mapping) else None
        if ch is None or not hasattr(ch, "avar"):
            return None
        return _alpha_from_avar_slope(ch.avar, tau_s, estimator), "model"
    if isinstance(noise_model, Mapping):
        if name not in noise_model:
            return None
        a = np.broadcast_to(np.asarray(noise_model[name]), tau_s.shape)
        if not np.all(np.isfinite(a.astype(np.float64))):
            raise UsageError(f"noise_model[{name!r}]: alphas must be finite integers")
        return np.clip(np.round(a).astype(np.int64), lo, hi), "given"
    raise UsageError(
        "noise_model: expected a NoiseModel (channels with .avar(tau_s)) or a mapping "
        f"channel -> alpha(s), got {type(noise_model).__name__}"
    )


def _identify_alphas(
    x: NDArray[np.float64], c: int, m: NDArray[np.int64], tau0_s: float, estimator: str
) -> tuple[NDArray[np.int64], tuple[str, ...]]:
    """Data-driven alpha at each m for channel ``c`` of phase ``x`` (lag-1, B1, neighbour)."""
    n = x.shape[1] - 1
    dmax = 3 if estimator in ("ohdev", "hdev") else 2
    alphas = np.zeros(m.size, dtype=np.int64)
    sources: list[str] = []
    prev: int | None = None
    for k, mk in enumerate(int(v) for v in m):
        n_avg = min(n // mk, _ID_MAX_AVERAGES)
        xs = x[c, : (n_avg + 1) * mk : mk]
        ybar = np.diff(xs) / (mk * tau0_s)
        if n_avg >= _edf.LAG1_MIN_AVERAGES:
            a, src = _edf.lag1_alpha_from_averages(ybar, dmax=dmax)[0], "lag1"
        elif n_avg >= _edf.B1_MIN_AVERAGES:
            # the dominant exponent of a sum of power laws can only fall with tau, so a
            # noisy B1 from few averages is not allowed above the shorter tau's alpha
            a, src = _edf.b1_alpha_from_averages(ybar), "b1"
            if prev is not None:
                a = min(a, prev)
        else:
            a, src = (prev if prev is not None else 0), "neighbour"
        a = _edf.clamp_alpha(a, estimator)
        alphas[k] = a
        sources.append(src)
        prev = a
    return alphas, tuple(sources)


# =========================================================================================
# the recording-level entry point
# =========================================================================================


def compute_allan(
    recording: Recording,
    *,
    taus: str | Sequence[float] = "octave",
    estimator: str = "oadev",
    ci_level: float = 0.683,
    channels: Sequence[str] | None = None,
    noise_model: Any = None,
    backend: Backend = "auto",
) -> AllanResult:
    """Deviation with confidence intervals of every (selected) channel of a recording.

    Parameters
    ----------
    recording : Recording
        Rate channels in SI units.
    taus : str or sequence of float [s]
        Grid: ``"octave"`` (default), ``"decade"``, ``"log:N"``, ``"all"`` (warns, O(N^2)),
        or explicit averaging times in seconds (see :func:`~inertia_cli.noise.taus.tau_grid`).
    estimator : str
        ``"oadev"`` (default), ``"ohdev"``, ``"mdev"``, ``"adev"`` or ``"hdev"``.
    ci_level : float
        Two-sided coverage of the confidence interval (default 0.683, Stable32's).
    channels : sequence of str, optional
        Channels to analyse (default: all, canonical order).
    noise_model : optional
        Source of the dominant-noise exponent alpha used for the EDF, instead of identifying
        it from the data:

        * a :class:`~inertia_cli.noise.model.NoiseModel` (anything with ``.channels[name]``
          having ``.avar(tau_s)``): alpha from the local slope of the model's AVAR at each
          tau (``alpha_source == "model"``);
        * a mapping ``channel -> int or (k,) ints`` of alphas (``"given"``).

        Channels it does not cover fall back to identification from the data.
    backend : {"auto", "numba", "numpy"}
        Deviation kernel.

    Returns
    -------
    AllanResult

    Notes
    -----
    Without a model, alpha at each tau comes from the lag-1 autocorrelation of the m-averaged
    rate (>= 30 averages, Riley & Greenhall 2004), else from Barnes' B1 ratio (8-29 averages,
    capped at the shorter tau's alpha: the dominant exponent of a sum of power-law noises
    never increases with tau), else from the next shorter tau; it is then clipped into the
    estimator's valid EDF range.
    """
    if estimator not in ESTIMATORS:
        raise UsageError(f"estimator={estimator!r}: expected one of {', '.join(ESTIMATORS)}")
    if not 0.0 < float(ci_level) < 1.0:
        raise UsageError(f"ci_level={ci_level!r}: expected a probability in (0, 1)")
    names = list(recording.channel_names) if channels is None else list(channels)
    missing = [nm for nm in names if nm not in recording.channels]
    if missing or not names:
        raise UsageError(
            f"channels={names!r}: not in the recording (it has {', '.join(recording.channel_names)})"
        )
    names = [nm for nm in recording.channel_names if nm in names]  # canonical order, unique
    fs = recording.sample_rate_hz
    tau0 = 1.0 / fs
    n = recording.n_samples
    if recording.gaps:
        warnings.warn(
            f"the recording has {len(recording.gaps)} sampling gap(s); the deviations treat the "
            "samples as contiguous, which biases taus spanning a gap",
            InertiaWarning,
            stacklevel=2,
        )
    m = tau_grid(taus, n, fs, estimator)
    check_tau_count(m, n, len(names), estimator)
    x = phase_from_rates([recording.channels[nm] for nm in names], tau0, backend=backend)
    tau_s = m.astype(np.float64) * tau0
    given = {nm: _model_alphas(noise_model, nm, tau_s, estimator) for nm in names}
    if _use_numba(backend, x.shape[1] * len(names) * m.size):
        from .allan_engine import AllanEngine

        id_rows = [c for c, nm in enumerate(names) if given[nm] is None]
        eng = AllanEngine(m, estimator, n + 1, len(names), history_points=n + 1, id_rows=id_rows, tau0_s=tau0)
        eng.update(x, 0, n + 1)
        sums, ids = eng.finish()
        terms = _n_terms(n + 1, m, estimator)
        dev = dev_from_sums(sums, m, terms, tau0, estimator)
    else:
        dev, terms = deviations_from_phase(x, tau0, m, estimator, backend=backend)
        ids = {c: _identify_alphas(x, c, m, tau0, estimator) for c, nm in enumerate(names) if given[nm] is None}
    del x
    units = {nm: recording.unit_of(nm) for nm in names}
    return assemble_result(names, units, m, fs, n, estimator, ci_level, dev, terms, ids, given)


def assemble_result(
    names: Sequence[str],
    units: Mapping[str, str],
    m: NDArray[np.int64],
    sample_rate_hz: float,
    n: int,
    estimator: str,
    ci_level: float,
    dev: NDArray[np.float64],
    terms: NDArray[np.int64],
    ids: Mapping[int, tuple[NDArray[np.int64], tuple[str, ...]]],
    given: Mapping[str, tuple[NDArray[np.int64], str] | None],
) -> AllanResult:
    """The :class:`AllanResult` of deviations ``dev`` (K, C): alphas (identified per channel row
    in ``ids``, or ``given``), Greenhall EDFs and chi-square intervals."""
    fs = float(sample_rate_hz)
    tau_s = m.astype(np.float64) / fs
    out: dict[str, ChannelAllan] = {}
    for c, nm in enumerate(names):
        g = given.get(nm)
        if g is None:
            alpha, sources = ids[c]
        else:
            alpha, sources = g[0], (g[1],) * m.size
        edf = np.array([_edf.equivalent_dof(int(a), int(mk), n, estimator) for a, mk in zip(alpha, m)])
        lo, hi = _edf.chi2_interval(dev[:, c], edf, ci_level)
        out[nm] = ChannelAllan(
            unit=units[nm],
            tau_s=_ro(tau_s),
            dev=_ro(dev[:, c]),
            dev_lo=_ro(lo),
            dev_hi=_ro(hi),
            n_terms=_ro(terms, np.int64),
            alpha=_ro(alpha, np.int64),
            edf=_ro(edf),
            alpha_source=sources,
        )
    return AllanResult(estimator=estimator, ci_level=float(ci_level), sample_rate_hz=fs, n_samples=n, channels=out)


# =========================================================================================
# the streamed entry point: bounded memory over a ChunkStream
# =========================================================================================

#: Memory budget of a streamed record [bytes]: 3/4 of it hold the phase history (taus whose span,
#: d m points, fits half the history are summed in the pass, longer ones afterwards from
#: random-access windows, :mod:`.allan_engine`), and each far pass then uses all of it. A record
#: whose phase fits the history whole is done in the pass.
STREAM_MEMORY_BYTES = 128 * 2**20


class AllanAccumulator:
    """:func:`compute_allan` over one pass of a :class:`~inertia_cli.io.stream.ChunkStream`.

    Memory is ``memory_bytes`` (plus a chunk and the noise-identification decimations, at most
    2^15 values per tau and channel), whatever the length of the record. The stream must know
    its length (HDF5 or in-memory) and, for taus longer than the history, allow random access.
    Parameters are those of :func:`compute_allan`; :meth:`finish` returns the same
    :class:`AllanResult` (numbers equal to the in-memory path to rounding, ~1e-12).
    """

    def __init__(self, stream: Any, *, taus: str | Sequence[float] = "octave", estimator: str = "oadev",
                 ci_level: float = 0.683, channels: Sequence[str] | None = None, noise_model: Any = None,
                 memory_bytes: int = STREAM_MEMORY_BYTES) -> None:
        from .allan_engine import AllanEngine

        if estimator not in ESTIMATORS:
            raise UsageError(f"estimator={estimator!r}: expected one of {', '.join(ESTIMATORS)}")
        if not 0.0 < float(ci_level) < 1.0:
            raise UsageError(f"ci_level={ci_level!r}: expected a probability in (0, 1)")
        if stream.n_samples is None:
            raise UsageError("AllanAccumulator needs a stream of known length (HDF5 or in-memory)")
        names = list(stream.channels) if channels is None else list(channels)
        missing = [nm for nm in names if nm not in stream.channels]
        if missing or not names:
            raise UsageError(f"channels={names!r}: not in the recording (it has {', '.join(stream.channels)})")
        self.names = [nm for nm in stream.channels if nm in names]
        self.stream = stream
        self.estimator = estimator
        self.ci_level = float(ci_level)
        self.fs = float(stream.sample_rate_hz)
        self.tau0 = 1.0 / self.fs
        n = int(stream.n_samples)
        if n < 2:
            raise InsufficientDataError(f"{n} samples: the Allan deviation needs at least 2")
        self.n = n
        self.m = tau_grid(taus, n, self.fs, estimator)
        c_count = len(self.names)
        check_tau_count(self.m, n, c_count, estimator)
        tau_s = self.m.astype(np.float64) * self.tau0
        self.given = {nm: _model_alphas(noise_model, nm, tau_s, estimator) for nm in self.names}
        id_rows = [c for c, nm in enumerate(self.names) if self.given[nm] is None]
        n_phase = n + 1
        self.memory_bytes = int(memory_bytes)
        # the history gets 3/4 of the budget (the chunk in flight needs the rest); the far
        # passes, after it is freed, all of it
        cap = max(4 * stream.chunk_rows, 3 * self.memory_bytes // (4 * 8 * c_count))
        if n_phase <= cap:  # the whole phase fits: every tau is summed in the pass
            cap, history = n_phase, n_phase
        else:
            history = cap // 2
        self.cap = cap
        self.engine = AllanEngine(self.m, estimator, n_phase, c_count, history_points=history, id_rows=id_rows,
                                  tau0_s=self.tau0)
        self.buf: NDArray[np.float64] | None = None
        self.p0 = 0
        self.fill = 0
        self.integ: Any = None

    def update(self, chunk: Any) -> None:
        from .allan_engine import PhaseIntegrator

        y = np.ascontiguousarray(chunk.rates(self.names))
        if y.shape[1] == 0:
            return
        if self.integ is None:
            mean0 = np.mean(y, axis=1)
            if not np.all(np.isfinite(mean0)):
                raise InputDataError("rate channel contains NaN or Inf values")
            self.integ = PhaseIntegrator(len(self.names), self.tau0, mean0, self.n + 1,
                                         read_rates=self._read_rates)
            self.buf = np.empty((len(self.names), self.cap))
            self.buf[:, 0] = 0.0
            self.fill = 1
        buf = self.buf
        assert buf is not None
        keep = self.engine.history + 1  # the next modified window slides from x[j - 1]
        pos = 0
        while pos < y.shape[1]:
            if self.fill == self.cap:  # keep the history the near taus still need
                k = min(keep, self.fill)
                # row by row: numpy copies a 2-D source whose memory extent overlaps the
                # destination's (here always, the rows interleave) to a temporary of the whole
                # history first; a row's source and destination overlap only when k > fill / 2
                for row in buf:
                    row[:k] = row[self.fill - k : self.fill]
                self.p0 += self.fill - k
                self.fill = k
            step = min(y.shape[1] - pos, self.cap - self.fill)
            self.integ.push(y[:, pos : pos + step], buf[:, self.fill : self.fill + step])
            self.fill += step
            pos += step
            self.engine.update(buf, self.p0, self.p0 + self.fill)

    def _read_rates(self, s: int, e: int, rows: Sequence[int] | None = None) -> NDArray[np.float64]:
        names = self.names if rows is None else [self.names[r] for r in rows]
        return self.stream.read_rates(s, e, names)  # type: ignore[no-any-return]

    def finish(self, stream: Any = None) -> AllanResult:
        """Far passes (random access to the stream), EDFs and intervals: the :class:`AllanResult`."""
        return self.assemble(*self.finish_sums())

    def finish_sums(self) -> tuple[NDArray[np.float64], dict[int, tuple[NDArray[np.int64], tuple[str, ...]]]]:
        """The far passes: the sums of squares (K, C) and the identified noise exponents
        (what :meth:`assemble` turns into the result; :mod:`inertia_cli.pass_worker` computes
        them in its worker process)."""
        if self.integ is None or self.p0 + self.fill != self.n + 1:
            raise InsufficientDataError(f"the stream ended after {self.p0 + max(self.fill - 1, 0)} of {self.n} samples")
        gaps = self.stream.gaps
        if gaps:
            warnings.warn(
                f"the recording has {len(gaps)} sampling gap(s); the deviations treat the "
                "samples as contiguous, which biases taus spanning a gap",
                InertiaWarning,
                stacklevel=2,
            )
        self.buf = None  # the history is not needed by the far passes
        self.engine.far_pass(self.integ.window, self.memory_bytes // 8, self.integ.channel_window)
        return self.engine.finish()

    def assemble(self, sums: NDArray[np.float64],
                 ids: dict[int, tuple[NDArray[np.int64], tuple[str, ...]]]) -> AllanResult:
        """Deviations, EDFs and intervals of the sums of :meth:`finish_sums`."""
        terms = _n_terms(self.n + 1, self.m, self.estimator)
        dev = dev_from_sums(sums, self.m, terms, self.tau0, self.estimator)
        units = {nm: SI_UNIT[channel_kind(nm)] for nm in self.names}
        return assemble_result(self.names, units, self.m, self.fs, self.n, self.estimator, self.ci_level, dev,
                               terms, ids, self.given)


def compute_allan_streamed(stream: Any, **kw: Any) -> AllanResult:
    """:class:`AllanAccumulator` alone over one pass of ``stream`` (see :func:`compute_allan`)."""
    from ..io.stream import run_pass

    acc = AllanAccumulator(stream, **kw)
    run_pass(stream, [acc])
    return acc.finish(stream)
