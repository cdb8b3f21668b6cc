"""Linear error model of the torqued stationary platform, augmented with one shaping filter per
noise term (``docs/alignment.md``, "Bound"; research note ``optimal-alignment-and-bound.md``
sections 1, 3.2-3.5).

The state is the attitude error delta = (pitch, roll, heading) [rad] of the platform relative to
the computer's reference attitude (left error ``C C_hat^T = exp([delta x])``), followed by the
error states of the sensors. On a fixed pad, with the platform torqued by the commands the
computer knows::

    d(delta)/dt = -omega_ie x delta - e_g                (e_g: gyro rate error, platform ~ nav axes)
    z = (C_hat f~)_(E,N) / g = (-delta_N, delta_E) + e_a / g      (e_a: horizontal accelerometer error)

Every term of the noise model is one independent **source** with its own states, continuous
process-noise intensity, measurement noise and initial covariance:

| term | states | model |
|---|---|---|
| white N | - | gyro: process noise N^2 on delta; accelerometer: measurement variance N^2 / dt |
| flicker B | Gauss-Markov sum | poles m per decade over the band the synthesizer generates (:func:`flicker_poles`), stationary start |
| random walk K | r | dr/dt = w, intensity K^2, r(0) = 0 (the synthesizer starts at 0) |
| ramp R | s, rho | ds/dt = rho, rho ~ N(0, R^2), s(0) = 0 |
| Gauss-Markov (sigma, T_c) | m | dm/dt = -m / T_c + w, intensity 2 sigma^2 / T_c, stationary start |
| quantization Q | shift register | the sample is (theta_k - theta_(k-1)) f_s with white theta ~ N(0, Q^2) (exact, discrete) |
| constant bias b | c | dc/dt = 0, c ~ N(0, b^2) (an unknown constant of known size) |
| initial attitude | - | delta(0) ~ N(0, diag(prior^2)) |

Only the horizontal accelerometers enter (the vertical one carries no first-order attitude
information). States are scaled to angles (gyro states as the heading error they cause,
``e / (Omega cos L)``, accelerometer states as the tilt, ``e / g``), so that the covariance
stays well conditioned. Discretization: Van Loan's matrix exponential at the simulation step
(exact for the continuous states), the quantization registers as exact discrete states.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from ..units import to_display
from .earth import Site
from .rotation import skew

__all__ = ["ErrorSource", "LinearErrorModel", "build_error_model", "flicker_poles", "SENSOR_WORDS",
           "NUMERICAL_FLOOR"]

Array = NDArray[np.float64]

#: Plain words for the sensor channels (platform axes x = East, y = North, z = Up).
SENSOR_WORDS: dict[str, str] = {
    "gyro_x": "east gyro", "gyro_y": "north gyro", "gyro_z": "vertical gyro",
    "accel_x": "east accelerometer", "accel_y": "north accelerometer", "accel_z": "vertical accelerometer",
}
_TERM_WORDS = {
    ("gyro", "N"): "angle random walk", ("accel", "N"): "velocity random walk",
    ("gyro", "B"): "bias instability", ("accel", "B"): "bias instability",
    ("gyro", "K"): "rate random walk", ("accel", "K"): "acceleration random walk",
    ("gyro", "R"): "rate ramp", ("accel", "R"): "acceleration ramp",
    ("gyro", "Q"): "angle quantization", ("accel", "Q"): "velocity quantization",
    ("gyro", "GM"): "Gauss-Markov drift", ("accel", "GM"): "Gauss-Markov bias",
    ("gyro", "bias"): "constant bias", ("accel", "bias"): "constant bias",
}
#: Numerical white-noise floors [SI] added so that the covariance stays regular when a scenario
#: has no white noise at all (e.g. noise off): gyro ARW 1e-12 rad/sqrt(s), accelerometer VRW
#: 1e-9 m/s^1.5. Both are many orders below any real sensor; they are a source of their own.
NUMERICAL_FLOOR: dict[str, float] = {"gyro_N": 1e-12, "accel_N": 1e-9}


@dataclass(frozen=True)
class ErrorSource:
    """One independent noise source of the error model.

    ``label`` is ``"<channel> <term>"`` (e.g. ``"gyro_x B"``), ``"initial attitude"`` or
    ``"numerical floor"``; ``description`` says it in plain words with the value in display
    units (``"east gyro bias instability 25 deg/h"``), ``name`` without the value.
    """

    label: str
    channel: str | None
    term: str
    value_si: float
    description: str
    name: str = ""  # the description without the value ("east gyro bias instability")


@dataclass(frozen=True)
class LinearErrorModel:
    """Discrete linear error model at the simulation step, per noise source (scaled states).

    Attributes
    ----------
    state_names : tuple of str
    scale : (n,)  state in SI = ``scale * state`` (the first three, the attitude, are 1: rad)
    dt_s : float [s]
    phi : (n, n) transition over one step
    qd : (S, n, n) discrete process noise of each source
    h : (M, n) measurement matrix, rows scaled to angles: East, North accelerometer (z / g), and
        for the geo-held information set the x, y, z gyros (z / (Omega cos L))
    r : (S, M) measurement-noise variance of each source (per sample; the rows are independent)
    p0 : (S, n, n) initial covariance of each source
    sources : tuple of ErrorSource (length S)
    flicker : list of dicts, the Gauss-Markov band of every flicker term (for the JSON)
    """

    state_names: tuple[str, ...]
    scale: Array
    dt_s: float
    phi: Array
    qd: Array
    h: Array
    r: Array
    p0: Array
    sources: tuple[ErrorSource, ...]
    flicker: list[dict[str, Any]] = field(default_factory=list)

    @property
    def n_states(self) -> int:
        return int(self.phi.shape[0])


def flicker_poles(b: float, n_white: float, dt_s: float, n_steps: int,
                  poles_per_decade: float = 1.0) -> tuple[Array, Array, dict[str, Any]]:
    """Gauss-Markov sum approximating flicker noise of coefficient ``b`` (research note 3.3).

    Poles are placed geometrically, ``poles_per_decade`` per decade, over ``[f_lo, f_hi]`` and
    each gets the variance of the two-sided PSD ``b^2 / (2 pi |f|)`` over its share of the band,
    ``sigma_k^2 = b^2 ln(10) r / pi`` (r decades per pole).

    * ``f_lo`` matches the synthesizer (:func:`inertia_cli.noise.synth.synthesize_channel`): it
      draws stationary flicker on an FFT grid of M >= 2 n points, whose lines ``j / (M dt)``
      carry ``(b^2 / pi) sum 1/j`` = ``(b^2 / pi) (ln J + gamma)``: the same variance as the
      continuous band from ``f_lo = exp(-gamma) / (M dt)`` (about 0.28 / t_max).
    * ``f_hi = min(f_s / 2, 10 f_c)``, ``f_c = b^2 / (2 pi N^2)`` the crossover with the white
      noise N of the same channel: above it flicker is buried in white noise.
    * The components start stationary (P0 = sigma_k^2), as the synthesizer's flicker does.

    Parameters
    ----------
    b : float [rad/s or m/s^2]
    n_white : float [rad/s^0.5 or m/s^1.5]  white coefficient N of the same channel (0: none)
    dt_s : float [s]
    n_steps : int  samples of the simulated record
    poles_per_decade : float

    Returns
    -------
    sigma : (K,) [unit of b], tau_c_s : (K,) [s], band : dict (f_lo_hz, f_hi_hz, poles)
    """
    from ..noise.synth import flicker_grid_length

    fs = 1.0 / dt_s
    f_lo = math.exp(-np.euler_gamma) / (flicker_grid_length(n_steps) * dt_s)
    f_c = b * b / (2.0 * math.pi * n_white * n_white) if n_white > 0 else math.inf
    f_hi = min(0.5 * fs, 10.0 * f_c)
    decades = max(math.log10(f_hi / f_lo), 1.0 / poles_per_decade)
    k = max(1, math.ceil(poles_per_decade * decades - 1e-9))
    r = decades / k
    f_k = f_lo * 10.0 ** ((np.arange(k) + 0.5) * r)
    sigma = np.full(k, b * math.sqrt(math.log(10.0) * r / math.pi))
    band = {"f_lo_hz": f_lo, "f_hi_hz": f_lo * 10.0**decades, "poles": int(k), "poles_per_decade": poles_per_decade,
            "start": "stationary"}
    return sigma, 1.0 / (2.0 * math.pi * f_k), band


def _words(channel: str, term: str) -> str:
    kind = "gyro" if channel.startswith("gyro") else "accel"
    return f"{SENSOR_WORDS[channel]} {_TERM_WORDS[(kind, term)]}"


def _describe(channel: str, term: str, value_si: float, extra: str = "") -> str:
    kind = "gyro" if channel.startswith("gyro") else "accel"
    quantity = {"GM": "gm_sigma"}.get(term, term)
    v, unit = to_display(kind, quantity, value_si)
    return f"{_words(channel, term)} {v:.3g} {unit}{extra}"


def _source(label: str, channel: str, term: str, value_si: float, extra: str = "") -> ErrorSource:
    return ErrorSource(label, channel, term, value_si, _describe(channel, term, value_si, extra), _words(channel, term))


class _Builder:
    """Accumulates states and sources in SI, then scales and discretizes."""

    def __init__(self, site: Site, dt_s: float, geo_held: bool) -> None:
        self.site = site
        self.dt = dt_s
        self.geo_held = geo_held
        self.rows = 5 if geo_held else 2  # measurement rows: accel E, N (+ gyro x, y, z)
        self.names: list[str] = ["delta_E", "delta_N", "delta_U"]
        self.scale: list[float] = [1.0, 1.0, 1.0]
        # sparse descriptions, filled into matrices at the end
        self.f_entries: list[tuple[int, int, float]] = []  # continuous F
        self.h_entries: list[tuple[int, int, float]] = []  # measurement (SI, z in m/s^2)
        self.disc: list[tuple[int, int, float]] = []  # discrete Phi overrides (registers)
        self.reg: set[int] = set()  # register states (their Phi diagonal is 0)
        self.sources: list[ErrorSource] = []
        self.qc: list[list[tuple[int, int, float]]] = []  # per source: continuous intensity entries
        self.qd_disc: list[list[tuple[int, int, float]]] = []  # per source: discrete noise entries
        self.r: list[list[float]] = []  # per source: per-sample measurement variance (SI) per row
        self.p0: list[list[tuple[int, int, float]]] = []

    def state(self, name: str, scale: float) -> int:
        self.names.append(name)
        self.scale.append(scale)
        return len(self.names) - 1

    def source(self, src: ErrorSource) -> int:
        self.sources.append(src)
        self.qc.append([])
        self.qd_disc.append([])
        self.r.append([0.0] * self.rows)
        self.p0.append([])
        return len(self.sources) - 1

    def couple(self, channel: str, axis: int, i: int) -> None:
        """Rate-error state i of sensor ``channel`` (axis 0..2) enters the model."""
        if channel.startswith("gyro"):
            if self.geo_held:
                self.h_entries.append((2 + axis, i, 1.0))  # the gyro is read: z_g = ... + e_g
            else:
                self.f_entries.append((axis, i, -1.0))  # torqued: d(delta)/dt = -e_g
        else:
            self.h_entries.append((axis, i, 1.0))  # z_axis = ... + e_a

    def white(self, channel: str, axis: int, s: int, n_white: float) -> None:
        """White noise N of ``channel``: process noise of the torqued attitude, or the variance
        of a read sensor's sample."""
        if channel.startswith("gyro") and not self.geo_held:
            self.qc[s].append((axis, axis, n_white**2))
        else:
            self.r[s][axis + (2 if channel.startswith("gyro") else 0)] = n_white**2 / self.dt


def build_error_model(
    site: Site,
    *,
    dt_s: float,
    n_steps: int,
    gyro: Sequence[Any | None],
    accel: Sequence[Any | None],
    gyro_bias_sigma_rad_s: Sequence[float] = (0.0, 0.0, 0.0),
    accel_bias_sigma_m_s2: Sequence[float] = (0.0, 0.0, 0.0),
    prior_rad: Sequence[float] = (0.0, 0.0, 0.0),
    poles_per_decade: float = 1.0,
    t_ref_s: float | None = None,
    information: str = "torqued",
) -> LinearErrorModel:
    """Build the discrete error model of the torqued platform (module docstring).

    Parameters
    ----------
    site : Site
    dt_s : float [s]  simulation (and filter) step
    n_steps : int  steps of the run (sets the flicker band, see :func:`flicker_poles`)
    gyro, accel : three ChannelNoise or None each (platform axes x = E, y = N, z = U)
    gyro_bias_sigma_rad_s, accel_bias_sigma_m_s2 : (3,) [SI]
        Size of an unknown constant bias per axis (0: none); modelled as a random constant.
    prior_rad : (3,) [rad]  initial attitude std (pitch, roll, heading)
    poles_per_decade : float  flicker approximation
    t_ref_s : float, optional  time scale of the ramp states' scaling (default n_steps dt)
    information : "torqued" or "geo-held"
        The information set. ``torqued`` (two-stage, Kalman): the platform is stabilised on its
        gyros, gyro errors drive the attitude, the horizontal accelerometers are read (2
        measurement rows). ``geo-held`` (optimization aligner): the platform is held fixed to
        the base, so the attitude error is constant, and the gyros are read too: rows 3..5 are
        ``(w~ - C^T w_ie) / (Omega cos L) = (omega_ie x delta + e_g) / (Omega cos L)`` (research
        note 4.2): white gyro noise moves from the process to the measurement noise, the gyro
        states from F to H.
    """
    if information not in ("torqued", "geo-held"):
        raise ValueError(f"information must be 'torqued' or 'geo-held', got {information!r}")
    b = _Builder(site, dt_s, information == "geo-held")
    om_n = site.omega_n
    g = site.g
    t_ref = float(t_ref_s or n_steps * dt_s)
    flicker: list[dict[str, Any]] = []
    channels = [(f"gyro_{a}", i, ch) for i, (a, ch) in enumerate(zip("xyz", gyro))]
    channels += [(f"accel_{a}", i, ch) for i, (a, ch) in enumerate(zip("xy", accel[:2]))]
    biases = list(gyro_bias_sigma_rad_s) + list(accel_bias_sigma_m_s2[:2])
    for (name, axis, ch), bias_sigma in zip(channels, biases):
        is_gyro = name.startswith("gyro")
        unit = om_n if is_gyro else g  # scaled state = SI / unit (an equivalent angle)
        value = (lambda t: ch.value(t)) if ch is not None else (lambda t: 0.0)
        n_white = value("N")
        if n_white > 0:
            s = b.source(_source(f"{name} N", name, "N", n_white))
            b.white(name, axis, s, n_white)
        bb = value("B")
        if bb > 0:
            sig, tau, band = flicker_poles(bb, n_white, dt_s, n_steps, poles_per_decade)
            s = b.source(_source(f"{name} B", name, "B", bb))
            flicker.append({"channel": name, **band})
            for k, (sk, tk) in enumerate(zip(sig, tau)):
                i = b.state(f"{name}_flicker{k}", unit)
                b.f_entries.append((i, i, -1.0 / tk))
                b.couple(name, axis, i)
                b.qc[s].append((i, i, 2.0 * sk * sk / tk))
                b.p0[s].append((i, i, sk * sk))
        kk = value("K")
        if kk > 0:
            s = b.source(_source(f"{name} K", name, "K", kk))
            i = b.state(f"{name}_rw", unit)
            b.couple(name, axis, i)
            b.qc[s].append((i, i, kk * kk))
        rr = value("R")
        if rr > 0:
            s = b.source(_source(f"{name} R", name, "R", rr))
            i = b.state(f"{name}_ramp", unit)
            j = b.state(f"{name}_ramp_slope", unit / t_ref)
            b.couple(name, axis, i)
            b.f_entries.append((i, j, 1.0))
            b.p0[s].append((j, j, rr * rr))
        if ch is not None:
            for gi, gm in enumerate(ch.gauss_markov):
                sg = gm.effective_sigma
                if sg <= 0:
                    continue
                s = b.source(_source(f"{name} GM{gi}", name, "GM", sg, f", tau_c {gm.tau_c_s:.3g} s"))
                i = b.state(f"{name}_gm{gi}", unit)
                b.f_entries.append((i, i, -1.0 / gm.tau_c_s))
                b.couple(name, axis, i)
                b.qc[s].append((i, i, 2.0 * sg * sg / gm.tau_c_s))
                b.p0[s].append((i, i, sg * sg))
        qq = value("Q")
        if qq > 0:
            s = b.source(_source(f"{name} Q", name, "Q", qq))
            if is_gyro and not b.geo_held:
                # platform jitter: delta_(k+1) = ... - theta_k + theta_(k-1); register a = theta_(k-1)
                i = b.state(f"{name}_q_prev", 1.0)
                b.reg.add(i)
                b.disc.append((axis, i, 1.0))
                b.qd_disc[s] += [(axis, axis, qq * qq), (i, i, qq * qq), (axis, i, -qq * qq), (i, axis, -qq * qq)]
                b.p0[s].append((i, i, qq * qq))
            else:
                # a read sensor: z_k = ... + (theta_k - theta_(k-1)) f_s; registers c = theta_k, c' = theta_(k-1)
                fs = 1.0 / dt_s
                i = b.state(f"{name}_q", unit * dt_s)
                j = b.state(f"{name}_q_prev", unit * dt_s)
                b.reg.update((i, j))
                b.disc.append((j, i, 1.0))
                row = axis + (2 if is_gyro else 0)
                b.h_entries += [(row, i, fs), (row, j, -fs)]
                b.qd_disc[s].append((i, i, qq * qq))
                b.p0[s] += [(i, i, qq * qq), (j, j, qq * qq)]
        if bias_sigma > 0:
            s = b.source(_source(f"{name} bias", name, "bias", float(bias_sigma)))
            i = b.state(f"{name}_bias", unit)
            b.couple(name, axis, i)
            b.p0[s].append((i, i, float(bias_sigma) ** 2))
    # numerical floors and the prior
    s = b.source(ErrorSource("numerical floor", None, "floor", 0.0,
                             "numerical white-noise floor (regularisation, negligible)", "numerical floor"))
    for axis in range(3):
        b.qc[s].append((axis, axis, NUMERICAL_FLOOR["gyro_N"] ** 2))
    b.r[s] = [NUMERICAL_FLOOR["accel_N"] ** 2 / dt_s] * 2 + [NUMERICAL_FLOOR["gyro_N"] ** 2 / dt_s] * (b.rows - 2)
    s = b.source(ErrorSource("initial attitude", None, "prior", float(max(prior_rad)),
                             "initial attitude error (the aligner's prior)", "initial attitude error"))
    for axis in range(3):
        b.p0[s].append((axis, axis, float(prior_rad[axis]) ** 2))
    return _assemble(b, site, flicker)


def _assemble(b: _Builder, site: Site, flicker: list[dict[str, Any]]) -> LinearErrorModel:
    n = len(b.names)
    n_src = len(b.sources)
    scale = np.asarray(b.scale)
    inv = 1.0 / scale
    f = np.zeros((n, n))
    if not b.geo_held:  # held fixed to the base, the attitude error is constant
        f[:3, :3] = -skew(site.omega_ie_n)
    for i, j, v in b.f_entries:
        f[i, j] += v
    f = f * inv[:, None] * scale[None, :]  # scaled: x_si = S x  ->  F_s = S^-1 F S
    h = np.zeros((b.rows, n))
    h[0, 1] = -site.g  # z_E = -g delta_N
    h[1, 0] = site.g  # z_N = +g delta_E
    row_unit = np.array([site.g, site.g] + [site.omega_n] * (b.rows - 2))  # rows scaled to angles
    if b.geo_held:
        h[2:5, :3] = skew(site.omega_ie_n)  # w~ - C^T w_ie = omega_ie x delta + e_g
    for i, j, v in b.h_entries:
        h[i, j] += v
    h = h * scale[None, :] / row_unit[:, None]
    dt = b.dt

    def mat(entries: list[tuple[int, int, float]]) -> Array:
        m = np.zeros((n, n))
        for i, j, v in entries:
            m[i, j] += v
        return m * inv[:, None] * inv[None, :]

    qc = np.stack([mat(e) for e in b.qc])
    phi, qd = _van_loan(f, qc, dt)
    for i in b.reg:
        phi[i, i] = 0.0
    for i, j, v in b.disc:
        phi[i, j] = v * scale[j] / scale[i]
    qd = qd + np.stack([mat(e) for e in b.qd_disc])
    r = np.asarray(b.r) / row_unit[None, :] ** 2
    p0 = np.stack([mat(e) for e in b.p0])
    return LinearErrorModel(state_names=tuple(b.names), scale=scale, dt_s=dt, phi=phi, qd=qd, h=h, r=r, p0=p0,
                            sources=tuple(b.sources), flicker=flicker)


def _van_loan(f: Array, qc: Array, dt: float) -> tuple[Array, Array]:
    """Phi = expm(F dt) and Q_d = int_0^dt e^(F s) Qc e^(F^T s) ds for each Qc (Van Loan 1978).

    ``M = [[-F, Qc], [0, F^T]] dt``, ``E = expm(M)``: ``Phi = E22^T``, ``Q_d = Phi E12``.
    Q_d is linear in Qc, so one exponential of the stacked block serves every source: the
    upper-right block of ``[[-F, Qc_1 ... Qc_S], [0, F^T ... ]]`` would not be a valid
    exponent, hence one exponential per source with a nonzero Qc.
    """
    n = f.shape[0]
    phi = expm(f * dt)
    qd = np.zeros_like(qc)
    for s in range(qc.shape[0]):
        if not np.any(qc[s]):
            continue
        m = np.zeros((2 * n, 2 * n))
        m[:n, :n] = -f
        m[:n, n:] = qc[s]
        m[n:, n:] = f.T
        e = expm(m * dt)
        q = phi @ e[:n, n:]
        qd[s] = 0.5 * (q + q.T)
    return phi, qd


def scenario_channels(sc: Any) -> tuple[list[Any], list[Any], Array, Array, list[str]]:
    """The noise channels and constant-bias sizes of a scenario, in platform axes.

    Returns ``(gyro, accel, gyro_bias_sigma_rad_s, accel_bias_sigma_m_s2, notes)``: three
    ChannelNoise or None per sensor kind (``noise.kind = "color"`` is mapped to its IEEE
    coefficients by :func:`inertia_cli.noise.synth.color_coefficients`), the magnitudes of the
    scenario's constant biases (plus the model's biases when ``include_model_bias``), and notes
    on what the bound cannot model (blue noise has no IEEE Std 952 term).
    """
    from ..noise.model import NoiseModel

    nz = sc.noise
    notes: list[str] = []
    gyro: list[Any] = [None, None, None]
    accel: list[Any] = [None, None, None]
    gb = np.abs(np.asarray(sc.sensors.gyro_bias_rad_s, dtype=float).reshape(-1, 3)).max(axis=0)
    ab = np.abs(np.asarray(sc.sensors.accel_bias_m_s2, dtype=float).reshape(-1, 3)).max(axis=0)
    if nz.kind == "color":
        from ..noise.synth import color_coefficients

        fs = sc.sample_rate_hz
        for kind, level, out in (("gyro", nz.gyro_level_rad_s, gyro), ("accel", nz.accel_level_m_s2, accel)):
            coef = color_coefficients(nz.color, nz.level * level, fs)
            if not coef:
                notes.append(f"{nz.color} noise has no IEEE Std 952 term and is not in the bound")
                continue
            model = NoiseModel.from_coefficients(kind, **coef)
            for i, a in enumerate("xyz"):
                out[i] = model.channels[f"{kind}_{a}"]
    elif nz.kind == "model":
        chans = nz.model.channels
        for i, a in enumerate("xyz"):
            gyro[i] = chans.get(f"gyro_{a}")
            accel[i] = chans.get(f"accel_{a}")
        if nz.include_model_bias:
            gs = np.asarray(sc.sensors.gyro_bias_rad_s, dtype=float).reshape(-1, 3)
            as_ = np.asarray(sc.sensors.accel_bias_m_s2, dtype=float).reshape(-1, 3)
            gm = np.array([c.bias if c is not None else 0.0 for c in gyro])
            am = np.array([c.bias if c is not None else 0.0 for c in accel])
            gb = np.abs(gs + gm).max(axis=0)
            ab = np.abs(as_ + am).max(axis=0)
    return gyro, accel, gb, ab, notes
