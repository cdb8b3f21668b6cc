"""Synthesis of sensor noise with exactly the Allan variance of a :class:`NoiseModel`.

Every sample is the *average* of a continuous-time rate process over its sample interval
(what an integrating, delta-theta / delta-v sensor outputs). With that discretization the
expected overlapping Allan variance of the synthesized series at tau = m / fs equals the
closed form :meth:`ChannelNoise.avar` for every m >= 1 (up to the long-tau limit of flicker
noise, below). Methods per term (``docs/noise-model.md`` has the derivations):

* Q: white *angle* noise theta_k ~ N(0, Q^2), rate (theta_k - theta_{k-1}) fs; 3 Q^2/tau^2 exactly.
* N: white rate noise, per-sample std N sqrt(fs).
* B: flicker (1/f) noise by circulant embedding of the exact spectrum of the sample-averaged
  continuous flicker process (aliased, a Hurwitz-zeta sum) on a 2n-point FFT grid. The missing
  power below 1/(2 n dt) makes the plateau low at the longest taus: the deficit of the expected
  Allan deviation is 0.04 % at tau = T/20, 0.15 % at T/10 and 0.9 % at T/4 (T the record
  length); :func:`expected_avar` computes it exactly.
* K: rate random walk, the sample average of a Brownian path: (W_k + W_{k+1})/2 plus an
  independent bridge term of variance dt/12; increments K sqrt(dt).
* R: the ramp R (t_k + dt/2).
* Gauss-Markov: exact joint discretization of the state and its interval average, started from
  the stationary distribution.

The white, quantization, flicker and bridge parts are summed in the frequency domain (one FFT
per series); random draws and that FFT run in single precision (relative rounding about 1e-7
of the noise rms, far below any statistical effect), accumulation in double precision.

Flicker noise has unbounded memory, so a series is generated whole: a channel at a time
(memory about 50 bytes per sample while one channel is built, 8 bytes per sample kept).
:func:`write_synthesized` then streams the channels to a file in chunks.

Paper colours (:func:`color_noise`, the design note's normalisation (B), "Kasdin with Q_d =
level^2"): ``level`` is the standard deviation of the per-sample white driving noise, filtered
by Kasdin's (1 - z^-1)^(-alpha/2) with alpha = -2, -1, 0, 1, 2 for violet, blue, white, pink
and red. Red is therefore a random walk with per-sample step ``level``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache, wraps
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from ..constants import G0_M_S2, OMEGA_IE_RAD_S
from ..errors import UsageError
from ..model import ALL_CHANNELS, Recording, RecordingMeta, channel_kind
from ..units import DEG_TO_RAD
from .model import ChannelNoise, NoiseModel
from .spectra import allan_difference_gain, averaged_flicker_discrete_psd, quantization_discrete_psd

__all__ = [
    "COLORS",
    "COLOR_ALPHA",
    "DEFAULT_LAT_RAD",
    "synthesize_channel",
    "color_noise",
    "color_coefficients",
    "synthesize_recording",
    "static_signal",
    "write_synthesized",
    "check_synth_output",
    "n_samples_from_duration",
    "expected_avar",
    "expected_color_avar",
    "SynthResult",
    "flicker_grid_length",
]

Color = Literal["violet", "blue", "white", "pink", "red"]
#: The paper's noise colours.
COLORS: tuple[str, ...] = ("violet", "blue", "white", "pink", "red")
#: Kasdin's alpha (PSD of the rate ~ f^-alpha) of each colour.
COLOR_ALPHA: Mapping[str, int] = {"violet": -2, "blue": -1, "white": 0, "pink": 1, "red": 2}

#: Latitude of the static signal when none is given [rad] (the project's default site, 45 deg).
DEFAULT_LAT_RAD: float = 45.0 * DEG_TO_RAD

_F32 = np.float32


# =========================================================================================
# argument checks
# =========================================================================================


def _check_n(n_samples: int, sample_rate_hz: float, n_series: int | None) -> tuple[int, float, int]:
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 2:
        raise UsageError(f"n_samples: expected an integer >= 2, got {n_samples!r}")
    fs = float(sample_rate_hz)
    if not (math.isfinite(fs) and fs > 0):
        raise UsageError(f"sample_rate_hz: expected a positive finite rate, got {sample_rate_hz!r}")
    ns = 1 if n_series is None else n_series
    if isinstance(ns, bool) or int(ns) != ns or ns < 1:
        raise UsageError(f"n_series: expected an integer >= 1 or None, got {n_series!r}")
    return int(n_samples), fs, int(ns)


def _check_rng(rng: Any) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise UsageError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    return rng


# =========================================================================================
# spectral (circulant-embedding) core
# =========================================================================================


#: FFT grids up to this length (series up to 2**20 samples) keep their spectra cached for reuse
#: (Monte Carlo); longer, one-off grids are recomputed so that they do not hold memory.
_CACHE_MAX_LEN = 1 << 21


def _size_cached(fn: Any) -> Any:
    """lru_cache for grid-length-keyed tables, bypassed for grids longer than _CACHE_MAX_LEN."""
    cached = lru_cache(maxsize=4)(fn)

    @wraps(fn)
    def wrapper(m_len: int, *args: Any) -> Any:
        return cached(m_len, *args) if m_len <= _CACHE_MAX_LEN else fn(m_len, *args)

    return wrapper


def _grid_len(n: int) -> int:
    """Even FFT length >= 2 n that is fast for scipy.fft."""
    return 2 * scipy.fft.next_fast_len(n, real=True)


def flicker_grid_length(n_samples: int) -> int:
    """Length M of the FFT grid on which an ``n_samples`` series of flicker (B, pink) is drawn.

    The series is stationary with spectral lines at ``j / (M dt)``, j >= 1 (no power below
    ``1 / (M dt)``); the alignment bound matches its Gauss-Markov flicker states to this band
    (:func:`inertia_cli.ins.error_model.flicker_poles`).
    """
    return _grid_len(int(n_samples))


@_size_cached
def _u_grid(m_len: int) -> NDArray[np.float64]:
    """Normalized frequencies u = f dt of the rfft bins of length m_len (0 ... 1/2)."""
    return np.arange(m_len // 2 + 1, dtype=np.float64) / m_len


def _flicker_gain2_block(j0: int, j1: int, m_len: int) -> NDArray[np.float64]:
    """|H|^2 per unit B^2 at bins j0 <= j < j1 (j0 >= 1): see :func:`_flicker_gain2`."""
    return averaged_flicker_discrete_psd(np.arange(j0, j1, dtype=np.float64) / m_len)


@_size_cached
def _flicker_gain2(m_len: int) -> NDArray[np.float64]:
    """|H|^2 per unit B^2 on the grid: per-sample spectrum of the sample-averaged flicker.

    :func:`inertia_cli.noise.spectra.averaged_flicker_discrete_psd` (the continuous two-sided
    B^2/(2 pi |f|) averaged over dt and sampled) on the rfft bins u = j / m_len. DC is set to 0.
    """
    g = np.zeros(m_len // 2 + 1)
    g[1:] = _flicker_gain2_block(1, m_len // 2 + 1, m_len)
    g.flags.writeable = False
    return g


@_size_cached
def _diff_gain2(m_len: int, alpha: int) -> NDArray[np.float64]:
    """|2 sin(pi u)|^(-alpha): Kasdin's (1 - z^-1)^(-alpha/2) filter, squared; DC = 0 if alpha > 0."""
    u = _u_grid(m_len)
    two_sin = 2.0 * np.sin(np.pi * u)
    g = np.zeros_like(u)
    if alpha > 0:
        g[1:] = two_sin[1:] ** (-float(alpha))
    else:
        g[:] = two_sin ** (-float(alpha))
    g.flags.writeable = False
    return g


def _amplitude(gain2: NDArray[np.floating[Any]]) -> NDArray[np.float32]:
    """Per-bin amplitude sqrt(gain2 * M/2) in single precision (M = 2 (len - 1))."""
    m_len = 2 * (gain2.size - 1)
    h = np.multiply(gain2, _F32(m_len / 2.0), dtype=_F32)
    return np.sqrt(h, out=h)


def _spectral(h: NDArray[np.float32], n: int, n_series: int, rng: np.random.Generator) -> NDArray[np.float32]:
    """(n_series, n) stationary Gaussian series with per-bin amplitude ``h`` (see _amplitude).

    ``h[j]^2 / (M/2)`` is |H(u_j)|^2, the two-sided PSD times fs on the grid u_j = j/M (a
    constant c^2 gives white noise of variance c^2). The rfft of M iid N(0, 1) samples has
    independent bins of variance M (real DC and Nyquist bins) and M/2 per component
    elsewhere: they are drawn directly, filtered and inverted; the first n of the M samples
    are kept (circulant embedding).
    """
    m_len = 2 * (h.size - 1)
    spec = np.empty((n_series, h.size), dtype=np.complex64)
    rng.standard_normal(dtype=_F32, out=spec.view(_F32))  # real and imaginary parts, in place
    spec *= h
    root2 = _F32(math.sqrt(2.0))
    spec[:, 0] = spec[:, 0].real * root2
    spec[:, -1] = spec[:, -1].real * root2
    y = scipy.fft.irfft(spec, n=m_len, axis=-1, overwrite_x=True)
    return y[:, :n]


@lru_cache(maxsize=2)
def _flicker_gain2_f32(m_len: int) -> NDArray[np.float32]:
    """Single-precision :func:`_flicker_gain2`, built in blocks and cached for any length.

    Long records reuse it for every channel (24 h at 100 Hz: 69 MB); the two most recent
    lengths are kept.
    """
    nb = m_len // 2 + 1
    g = np.zeros(nb, dtype=_F32)
    step = 1 << 20
    for j0 in range(1, nb, step):
        j1 = min(j0 + step, nb)
        g[j0:j1] = _flicker_gain2_block(j0, j1, m_len)
    g.flags.writeable = False
    return g


# =========================================================================================
# model terms
# =========================================================================================


def _gm_bracket(r: float) -> float:
    """g(r) = r - 2(1 - e^-r) + (1 - e^-2r)/2, with its series for small r (no cancellation)."""
    if r < 0.1:
        return sum((-1.0) ** k * r**k * (2.0 - 2.0 ** (k - 1)) / math.factorial(k) for k in range(3, 14))
    return r + 2.0 * math.expm1(-r) - 0.5 * math.expm1(-2.0 * r)


def _gauss_markov_averaged(
    sigma: float, tau_c_s: float, n: int, dt: float, n_series: int, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Interval averages of a stationary first-order Gauss-Markov process (exact, x_0 ~ N(0, s^2)).

    State x_{k+1} = phi x_k + e1_k; average a_k = (T (1 - phi) x_k + e2_k)/dt, with (e1, e2)
    jointly Gaussian: Var e1 = s^2 (1 - phi^2), Var e2 = q^2 T^3 g(dt/T),
    Cov = q^2 T^2 (1 - phi)^2 / 2, q^2 = 2 s^2 / T.
    """
    T = tau_c_s
    r = dt / T
    phi = math.exp(-r)
    one_m_phi = -math.expm1(-r)
    q2 = 2.0 * sigma**2 / T
    v1 = sigma**2 * (-math.expm1(-2.0 * r))
    v2 = q2 * T**3 * _gm_bracket(r)
    c12 = q2 * T**2 * one_m_phi**2 / 2.0
    s1 = math.sqrt(v1)
    a21 = c12 / s1
    s2 = math.sqrt(max(v2 - a21**2, 0.0))
    z = rng.standard_normal((n_series, 2, n), dtype=_F32)
    drive = np.empty((n_series, n))
    drive[:, 0] = sigma * z[:, 0, 0]  # x_0 from the stationary distribution
    drive[:, 1:] = s1 * z[:, 0, :-1]  # e1_{k-1} drives x_k
    from scipy.signal import lfilter  # here: importing scipy.signal costs ~0.8 s (it loads scipy.stats)

    x = lfilter([1.0], [1.0, -phi], drive, axis=-1)
    # e2_k is correlated with e1_k, which drives x_{k+1}: e1_k = s1 z[0, k]
    e2 = a21 * z[:, 0, :] + s2 * z[:, 1, :]
    return (T * one_m_phi * x + e2) / dt


def synthesize_channel(
    noise: ChannelNoise,
    n_samples: int,
    sample_rate_hz: float,
    *,
    rng: np.random.Generator,
    n_series: int | None = None,
    include_bias: bool = True,
) -> NDArray[np.float64]:
    """Rate noise [rad/s or m/s^2] whose expected Allan variance is ``noise.avar``.

    Parameters
    ----------
    noise : ChannelNoise
        The model of the channel (``absent`` terms are not generated; ``upper-bound`` terms are
        generated at their bound).
    n_samples : int
        Samples per series (>= 2).
    sample_rate_hz : float [Hz]
    rng : numpy.random.Generator
    n_series : int, optional
        Number of independent series generated in one vectorized call; ``None`` returns a 1-D
        array.
    include_bias : bool
        Add the constant ``noise.bias``.

    Returns
    -------
    ndarray, (n_samples,) or (n_series, n_samples), float64

    Examples
    --------
    >>> import numpy as np
    >>> from inertia_cli.noise.model import NoiseModel
    >>> ch = NoiseModel.from_coefficients("gyro", N=1e-5, B=1e-6)["gyro_x"]
    >>> synthesize_channel(ch, 1000, 100.0, rng=np.random.default_rng(1)).shape
    (1000,)
    """
    if not isinstance(noise, ChannelNoise):
        raise UsageError(f"noise: expected a ChannelNoise, got {type(noise).__name__}")
    n, fs, ns = _check_n(n_samples, sample_rate_hz, n_series)
    rng = _check_rng(rng)
    dt = 1.0 / fs
    Q, N, B, K, R = (noise.value(t) for t in ("Q", "N", "B", "K", "R"))
    white_var = N**2 * fs + K**2 * dt / 12.0  # N plus the random-walk bridge term
    if B > 0:
        m_len = _grid_len(n)
        gain2 = _F32(B**2) * _flicker_gain2_f32(m_len) + _F32(white_var)
        if Q > 0:
            gain2 = gain2 + quantization_discrete_psd(_u_grid(m_len), fs, Q).astype(_F32)
        out = _spectral(_amplitude(gain2), n, ns, rng).astype(np.float64)
    else:
        out = np.zeros((ns, n), dtype=np.float64)
        if white_var > 0:
            out += math.sqrt(white_var) * rng.standard_normal((ns, n), dtype=_F32)
        if Q > 0:
            theta = (Q * fs) * rng.standard_normal((ns, n + 1), dtype=_F32).astype(np.float64)
            out += np.diff(theta, axis=-1)
    if K > 0:
        steps = rng.standard_normal((ns, n), dtype=_F32)
        # (W_k + W_{k+1}) / 2 = W_{k+1} - step_k / 2, W in units of sqrt(dt), W_0 = 0
        w = np.cumsum(steps, axis=-1, dtype=np.float64)
        w -= 0.5 * steps
        w *= K * math.sqrt(dt)
        out += w
    if R > 0:
        out += R * dt * (np.arange(n, dtype=np.float64) + 0.5)
    for gm in noise.gauss_markov:
        if gm.effective_sigma > 0:
            out += _gauss_markov_averaged(gm.effective_sigma, gm.tau_c_s, n, dt, ns, rng)
    if include_bias and noise.bias != 0.0:
        out += noise.bias
    return out[0] if n_series is None else out


# =========================================================================================
# colours
# =========================================================================================


def _check_color(color: str) -> int:
    if color not in COLOR_ALPHA:
        raise UsageError(f"color {color!r}: expected one of {', '.join(COLORS)}")
    return COLOR_ALPHA[color]


def color_noise(
    color: Color,
    n_samples: int,
    sample_rate_hz: float,
    level: float,
    *,
    rng: np.random.Generator,
    n_series: int | None = None,
    normalization: Literal["paper", "variance"] = "paper",
) -> NDArray[np.float64]:
    """The paper's coloured noise [unit of ``level``].

    Parameters
    ----------
    color : {"violet", "blue", "white", "pink", "red"}
        Rate PSD ~ f^+2, f^+1, f^0, f^-1, f^-2.
    n_samples : int
    sample_rate_hz : float [Hz]
        Sample rate; with ``normalization="paper"`` the series depends on it only through the
        time axis (the normalisation is per sample). See :func:`color_coefficients` for the
        equivalent IEEE coefficients, which do depend on it.
    level : float [rad/s or m/s^2]
        ``"paper"`` (design note normalisation (B), Kasdin with Q_d = level^2): the standard
        deviation of the per-sample white driving noise, filtered by (1 - z^-1)^(-alpha/2).
        White: per-sample std = level; red: random walk with per-sample step = level; pink:
        flicker with bias instability B = level (plateau 0.664 level); violet: first
        difference of white noise of std level; blue: half-order difference.
        ``"variance"`` (normalisation (A)): each series is scaled so that its standard deviation
        over the record equals ``level``.
    rng : numpy.random.Generator
    n_series : int, optional
    normalization : {"paper", "variance"}

    Returns
    -------
    ndarray, (n_samples,) or (n_series, n_samples), float64
    """
    alpha = _check_color(color)
    n, fs, ns = _check_n(n_samples, sample_rate_hz, n_series)
    rng = _check_rng(rng)
    lv = float(level)
    if not (math.isfinite(lv) and lv >= 0):
        raise UsageError(f"level: expected a finite value >= 0, got {level!r}")
    if normalization not in ("paper", "variance"):
        raise UsageError(f"normalization {normalization!r}: expected 'paper' or 'variance'")
    if alpha == 0:
        y = rng.standard_normal((ns, n), dtype=_F32).astype(np.float64)
    elif alpha == 2:
        y = np.cumsum(rng.standard_normal((ns, n), dtype=_F32), axis=-1, dtype=np.float64)
    elif alpha == -2:
        y = np.diff(rng.standard_normal((ns, n + 1), dtype=_F32).astype(np.float64), axis=-1)
    else:  # blue, pink: fractional order
        y = _spectral(_amplitude(_diff_gain2(_grid_len(n), alpha)), n, ns, rng).astype(np.float64)
    if normalization == "variance":
        sd = y.std(axis=-1, keepdims=True)
        y = y / np.where(sd > 0, sd, 1.0)
    y *= lv
    return y[0] if n_series is None else y


def color_coefficients(color: Color, level: float, sample_rate_hz: float) -> dict[str, float]:
    """IEEE Std 952 coefficients [SI] equivalent to a ``"paper"``-normalised colour.

    violet: Q = level/fs; white: N = level/sqrt(fs); pink: B = level; red: K = level sqrt(fs).
    Blue (flicker angle noise) has no IEEE Std 952 term: an empty dict is returned.

    Violet and white are exact at every tau. Pink -> B and red -> K hold only for
    tau >> 1/fs (averaging factor m = tau fs >> 1), because the colours are discrete (Kasdin)
    processes: at m = 1 the exact ADEV (:func:`expected_color_avar`) is 1.20 x the B plateau
    (pink) and sqrt(3/2) = 1.22 x K sqrt(tau/3) (red; the ratio is sqrt(1 + 1/(2 m^2))); both
    are within 1 % for m >= 10 (pink 1.005, red 1.0025). Fit or compare such series with the
    IEEE terms at m >= 10 only. See ``docs/noise-model.md`` section 5.
    """
    _check_color(color)
    fs = float(sample_rate_hz)
    return {
        "violet": {"Q": level / fs},
        "blue": {},
        "white": {"N": level / math.sqrt(fs)},
        "pink": {"B": level},
        "red": {"K": level * math.sqrt(fs)},
    }[color]


# =========================================================================================
# exact expected Allan variance of the synthesized series
# =========================================================================================


def _grid_avar(gain2: NDArray[np.float64], m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Expected AVAR at factors m of the circulant process with per-sample spectrum gain2."""
    m_len = 2 * (gain2.size - 1)
    w = np.full(gain2.size, 2.0)
    w[0] = w[-1] = 1.0  # rfft half-grid weights of the full circle
    ker = 0.5 * allan_difference_gain(m[:, None], _u_grid(m_len)[None, :])  # AVAR = E[d^2]/2
    return (ker * (w * gain2)[None, :]).sum(axis=1) / m_len


def expected_avar(noise: ChannelNoise, m: Sequence[int] | NDArray[np.int_], n_samples: int,
                  sample_rate_hz: float) -> NDArray[np.float64]:
    """Exact expected overlapping AVAR of :func:`synthesize_channel` output [unit^2].

    Equal to ``noise.avar(m / fs)`` for every term except flicker, for which it includes the
    low-frequency cutoff of the finite FFT grid (the plateau deficit at long tau).
    """
    n, fs, _ = _check_n(n_samples, sample_rate_hz, None)
    mm = np.asarray(m, dtype=np.float64)
    total = noise.avar(mm / fs, terms=("Q", "N", "K", "R"))
    B = noise.value("B")
    if B > 0:
        total = total + B**2 * _grid_avar(_flicker_gain2(_grid_len(n)), mm)
    return total


def expected_color_avar(color: Color, m: Sequence[int] | NDArray[np.int_], n_samples: int,
                        level: float = 1.0) -> NDArray[np.float64]:
    """Exact expected overlapping AVAR of ``"paper"`` :func:`color_noise` at factors m [unit^2]."""
    alpha = _check_color(color)
    mm = np.asarray(m, dtype=np.float64)
    if alpha == 2:  # discrete random walk, step s: s^2 (2 m^2 + 1) / (6 m)
        return level**2 * (2.0 * mm**2 + 1.0) / (6.0 * mm)
    if alpha == 0:
        return level**2 / mm
    if alpha == -2:
        return 3.0 * level**2 / mm**2
    return level**2 * _grid_avar(_diff_gain2(_grid_len(int(n_samples)), alpha), mm)


# =========================================================================================
# recordings
# =========================================================================================


def static_signal(name: str, lat_rad: float) -> float:
    """Reading of a level, north-pointing IMU at rest (ENU, ``docs/conventions.md``) [SI].

    gyro = [0, Omega cos L, Omega sin L] rad/s, accelerometer = [0, 0, g0] m/s^2 with standard
    gravity g0 = 9.80665 m/s^2.
    """
    values = {
        "gyro_x": 0.0,
        "gyro_y": OMEGA_IE_RAD_S * math.cos(lat_rad),
        "gyro_z": OMEGA_IE_RAD_S * math.sin(lat_rad),
        "accel_x": 0.0,
        "accel_y": 0.0,
        "accel_z": G0_M_S2,
    }
    if name not in values:
        channel_kind(name)
    return values[name]


def _channel_rngs(rng: np.random.Generator) -> dict[str, np.random.Generator]:
    """One independent child stream per canonical channel (same stream whatever the subset)."""
    return dict(zip(ALL_CHANNELS, rng.spawn(len(ALL_CHANNELS))))


def n_samples_from_duration(duration_s: float, sample_rate_hz: float) -> int:
    """Number of samples round(duration_s * sample_rate_hz) of a synthesis, >= 2 (else UsageError)."""
    d = float(duration_s)
    fs = float(sample_rate_hz)
    if not (math.isfinite(d) and d > 0):
        raise UsageError(f"duration_s: expected a positive duration, got {duration_s!r}")
    if not (math.isfinite(fs) and fs > 0):
        raise UsageError(f"sample_rate_hz: expected a positive finite rate, got {sample_rate_hz!r}")
    n = int(round(d * fs))
    if n < 2:
        raise UsageError(f"duration_s * sample_rate_hz = {d * fs:g}: need at least 2 samples")
    return n


def _level_of(level: float | Mapping[str, float], channel: str) -> float:
    """The colour level of ``channel``: one number, or a mapping by channel name or kind."""
    if isinstance(level, Mapping):
        for key in (channel, channel_kind(channel)):
            if key in level:
                return float(level[key])
        return 0.0
    return float(level)


def _generate_channels(
    model: NoiseModel | None,
    n: int,
    fs: float,
    rng: np.random.Generator,
    *,
    lat_rad: float | None,
    noise_only: bool,
    color: Color | None,
    level: float | Mapping[str, float] | None,
    channels: Sequence[str] | None,
    progress: Any = None,
) -> dict[str, NDArray[np.float64]]:
    rngs = _channel_rngs(_check_rng(rng))
    if lat_rad is not None and not (math.isfinite(lat_rad) and abs(lat_rad) <= math.pi / 2):
        raise UsageError(f"latitude {math.degrees(lat_rad):g} deg: expected a value within -90..90 deg")
    if color is not None:
        _check_color(color)
        for key, lv in (level.items() if isinstance(level, Mapping) else [(None, level)]):
            if lv is not None and not (math.isfinite(lv) and lv >= 0):
                shown = f"{lv!r}" if key is None else f"{key}={lv!r}"
                raise UsageError(f"level {shown}: expected a finite value >= 0 (SI units)")
    if model is not None:
        names = tuple(channels) if channels is not None else model.channel_names
        allowed = model.channel_names
    else:
        if color is None or level is None:
            raise UsageError("synthesis needs a noise model, or a colour and a level")
        names = tuple(channels) if channels is not None else ALL_CHANNELS
        allowed = ALL_CHANNELS
    bad = [c for c in names if c not in allowed]
    if bad:
        where = "the noise model" if model is not None else "the canonical channels"
        raise UsageError(f"channels: {', '.join(map(repr, bad))} not among {where}: expected some of {', '.join(allowed)}")
    from ..resources import check_memory

    # kept: 8 bytes per sample and channel, a second copy in a Recording, the time axis; about
    # 50 bytes per sample while one channel is built (write_synthesized's docstring)
    check_memory(f"synthesis of {n:,} samples x {len(names)} channels ({n / fs:g} s at {fs:g} Hz)",
                 per_item_bytes=16.0 * len(names) + 58.0, items=n, item="sample",
                 fewer="lower the duration or the sample rate")
    if color is not None:
        _check_color(color)
        if level is None:
            raise UsageError(f"color {color!r} needs a level")
        if isinstance(level, Mapping):
            keys = ALL_CHANNELS + ("gyro", "accel")
            bad = [k for k in level if k not in keys]
            if bad:
                raise UsageError(f"level: unknown key(s) {', '.join(map(repr, bad))}; expected "
                                 f"'gyro', 'accel' or channel names ({', '.join(ALL_CHANNELS)})")
    lat = DEFAULT_LAT_RAD if lat_rad is None else float(lat_rad)
    out: dict[str, NDArray[np.float64]] = {}
    for c in ALL_CHANNELS:
        if c not in names:
            continue
        y = synthesize_channel(model[c], n, fs, rng=rngs[c]) if model is not None else np.zeros(n)
        if color is not None:
            lv = _level_of(level, c)  # type: ignore[arg-type]
            if lv > 0:
                y += color_noise(color, n, fs, lv, rng=rngs[c])
        if not noise_only:
            y += static_signal(c, lat)
        out[c] = y
        if progress is not None:
            progress.advance(n)
    return out


def synthesize_recording(
    model: NoiseModel | None,
    duration_s: float,
    sample_rate_hz: float,
    *,
    rng: np.random.Generator,
    lat_rad: float | None = None,
    noise_only: bool = False,
    color: Color | None = None,
    level: float | Mapping[str, float] | None = None,
    channels: Sequence[str] | None = None,
) -> Recording:
    """An in-memory recording: model (and/or colour) noise plus the static signal.

    Parameters
    ----------
    model : NoiseModel or None
        Noise of each channel; ``None`` with ``color`` and ``level`` for colour-only noise.
    duration_s : float [s]
    sample_rate_hz : float [Hz]
    rng : numpy.random.Generator
        Each canonical channel gets its own child stream (``rng.spawn``), so a channel's noise
        does not depend on which other channels are generated.
    lat_rad : float, optional [rad]
        Latitude of the static signal (default :data:`DEFAULT_LAT_RAD`, 45 deg).
    noise_only : bool
        Omit the static signal (gravity and Earth rate).
    color, level : optional
        Add :func:`color_noise` (``"paper"`` normalisation) of this colour. ``level`` [SI of
        each channel] is one number, or a mapping by channel name or kind (``{"gyro": 4.8e-9,
        "accel": 1e-5}``); channels without a level get no colour noise.
    channels : sequence of str, optional
        Channels to generate (default: the model's, or all six for colour-only noise).
    """
    fs = float(sample_rate_hz)
    n = n_samples_from_duration(duration_s, fs)
    chans = _generate_channels(
        model, n, fs, rng, lat_rad=lat_rad, noise_only=noise_only, color=color, level=level, channels=channels
    )
    return Recording.from_uniform(chans, fs, meta=_meta(model, lat_rad, noise_only, color, level))


def _meta(model: NoiseModel | None, lat_rad: float | None, noise_only: bool,
          color: str | None, level: float | Mapping[str, float] | None) -> RecordingMeta:
    attrs: dict[str, str | int | float] = {"synthesized": 1, "noise_only": int(noise_only)}
    if not noise_only:
        attrs["lat_rad"] = DEFAULT_LAT_RAD if lat_rad is None else float(lat_rad)
    if color is not None:
        attrs["color"] = color
        if isinstance(level, Mapping):
            for key, v in level.items():
                attrs[f"color_level_{key}"] = float(v)
        elif level is not None:
            attrs["color_level"] = float(level)
    src = "synthesized" + (f" from {model.source}" if model is not None and model.source else "")
    return RecordingMeta(source=src, attributes=attrs)


def check_synth_output(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Pre-flight check of a synthesis output before anything is generated.

    The suffix must be a recording format (.h5, .hdf5, .csv, .csv.gz; else UsageError, exit 2)
    and the file writable (:func:`inertia_cli.io.output.check_writable`; else OutputError, exit 5).
    """
    from ..io.output import check_writable
    from ..io.writer import output_format

    output_format(path)
    return check_writable(path, force=force)


def write_synthesized(
    path: str | os.PathLike[str],
    model: NoiseModel | None,
    duration_s: float,
    sample_rate_hz: float,
    *,
    rng: np.random.Generator,
    lat_rad: float | None = None,
    noise_only: bool = False,
    color: Color | None = None,
    level: float | Mapping[str, float] | None = None,
    channels: Sequence[str] | None = None,
    force: bool = False,
    chunk_samples: int = 1 << 18,
    progress: Any = None,
) -> Path:
    """Synthesize like :func:`synthesize_recording` and stream it to ``path`` in chunks.

    The data are identical to :func:`synthesize_recording` with the same generator state. The
    file is written by :func:`inertia_cli.io.open_recording_writer` (format from the suffix,
    atomic, never overwritten without ``force``). ``progress`` (anything with ``advance(k)``)
    counts 2 x samples x channels: generation, then writing. Memory: 8 bytes per sample and
    channel kept,
    plus about 50 bytes per sample while one channel is built (24 h at 100 Hz, six channels:
    about 1 GB peak).
    """
    from ..io import open_recording_writer

    check_synth_output(path, force=force)
    fs = float(sample_rate_hz)
    n = n_samples_from_duration(duration_s, fs)
    chans = _generate_channels(
        model, n, fs, rng, lat_rad=lat_rad, noise_only=noise_only, color=color, level=level, channels=channels,
        progress=progress,
    )
    meta = _meta(model, lat_rad, noise_only, color, level)
    step = max(int(chunk_samples), 1)
    with open_recording_writer(path, tuple(chans), fs, meta=meta, force=force) as writer:
        for start in range(0, n, step):
            stop = min(start + step, n)
            t = np.arange(start, stop, dtype=np.float64) / fs
            writer.append(t, {c: a[start:stop] for c, a in chans.items()})
            if progress is not None:
                progress.advance((stop - start) * len(chans))
    return Path(path)


# =========================================================================================
# result of ``inertia synth``
# =========================================================================================


@dataclass(frozen=True)
class SynthResult:
    """What :func:`inertia_cli.api.synth` produced.

    Attributes
    ----------
    path : Path or None
        The file written (``None`` for an in-memory run, then ``recording`` is set).
    seed : int
        The seed of the run (drawn fresh when none was given): rerun with it to repeat.
    n_samples, sample_rate_hz, duration_s
        Size of the recording [-, Hz, s].
    channels : tuple of str
    lat_rad : float or None [rad]
        Latitude of the static signal (``None`` with ``noise_only``).
    noise_only : bool
    model_source : str or None
        The noise model's file or source (``None`` for colour-only noise).
    color : str or None
    level : float, mapping or None [SI]
    recording : Recording or None
    """

    path: Path | None
    seed: int
    n_samples: int
    sample_rate_hz: float
    duration_s: float
    channels: tuple[str, ...]
    lat_rad: float | None
    noise_only: bool
    model_source: str | None
    color: str | None
    level: float | Mapping[str, float] | None
    recording: Recording | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON object (schema ``inertia.synth/1``, SI units; the samples are not included)."""
        return {
            "schema": "inertia.synth/1",
            "path": str(self.path) if self.path is not None else None,
            "seed": self.seed,
            "n_samples": self.n_samples,
            "sample_rate_hz": self.sample_rate_hz,
            "duration_s": self.duration_s,
            "channels": list(self.channels),
            "lat_rad": self.lat_rad,
            "noise_only": self.noise_only,
            "model_source": self.model_source,
            "color": self.color,
            "level": dict(self.level) if isinstance(self.level, Mapping) else self.level,
        }
