"""Orchestration of the fit: which method, which channels, intervals; the team API
(:func:`fit_noise_model`, :func:`fit_recording`)."""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import InertiaWarning, UsageError
from ...model import Recording, channel_kind
from ..model import TERM_NAMES, ChannelNoise, NoiseModel
from . import readoffs
from . import allan_gls
from . import psd as psd_fit
from .adequacy import assess
from .bootstrap import bootstrap_intervals
from .common import FIT_TERMS, check_gauss_markov
from .cross_check import cross_check as compare
from .cross_check import disagreements
from ..lines import LINE_ALPHA
from ..spectral_pass import spectra_of_recording
from .result import ChannelData, ChannelFit

__all__ = ["METHODS", "CI_METHODS", "check_fit_options", "fit_noise_model", "FitRun", "fit_recording"]

#: Fit methods of :func:`fit_noise_model`.
METHODS: tuple[str, ...] = ("weighted", "ieee-points", "psd")


def _one_per_octave(m: NDArray[np.int64]) -> NDArray[np.intp]:
    """Indices of the averaging factors nearest (in log) to 1, 2, 4, ... (each used once).

    Denser grids add almost no information (research note s. 2.2: the participation ratio of
    the correlation matrix barely grows) and, when the model cannot follow the curve's shape,
    let the strongly correlated points shift the fitted level off the data (checked on the
    imu_utils curves: the fitted model's worst ratio to the curve up to T/30 is 1.16-1.33 from
    octave points against 1.24-1.73 from half-octave points)."""
    m = np.asarray(m)
    if m.size == 0:
        return np.arange(0)
    logm = np.log2(m.astype(np.float64))
    picks: list[int] = []
    for k in range(int(math.floor(logm.max())) + 1):
        i = int(np.argmin(np.abs(logm - k)))
        if abs(logm[i] - k) <= 0.5 and i not in picks:
            picks.append(i)
    return np.array(sorted(picks), dtype=np.intp)


#: Interval methods of :func:`fit_noise_model` (``ci=`` / ``--ci``).
CI_METHODS: tuple[str, ...] = ("covariance", "bootstrap")


#: Most bootstrap replicates (issue 14, defect 11): the relative standard error of their standard
#: deviation, 1/sqrt(2 (n - 1)), is then 0.07 %, far below what the model itself is known to.
N_BOOT_MAX = 1_000_000


def check_fit_options(
    *,
    method: str = "weighted",
    gauss_markov: Any = 0,
    terms: Sequence[str] = TERM_NAMES,
    ci: str = "covariance",
    n_boot: Any = 100,
    have_rng: bool = True,
) -> int:
    """Validate the options of :func:`fit_noise_model` before any data are read or fitted.

    Returns ``gauss_markov`` as an int. Raises :class:`~inertia_cli.errors.UsageError` (exit 2)
    naming the option and its allowed values. ``have_rng=False`` refuses ``ci="bootstrap"``
    (the library call needs an ``rng``; ``api.fit`` makes one from the seed).
    """
    if method not in METHODS:
        raise UsageError(f"--method / method: {method!r} is not one of {', '.join(METHODS)}")
    gm = check_gauss_markov(gauss_markov)
    bad = [t for t in terms if t not in FIT_TERMS]
    if bad:
        raise UsageError(f"--terms / terms: unknown {', '.join(bad)}; expected a subset of Q, N, B, K, R")
    if not list(terms) and not gm:
        raise UsageError("--terms / terms: no term to fit; expected a non-empty subset of Q, N, B, K, R (e.g. N,B,K)")
    if ci not in CI_METHODS:
        raise UsageError(f"--ci / ci: {ci!r} is not one of {', '.join(CI_METHODS)}")
    if ci == "bootstrap" and (method != "weighted" or gm or not have_rng):
        raise UsageError("--ci bootstrap needs --method weighted, --gauss-markov 0 and an rng (seed)")
    if ci == "bootstrap" and (isinstance(n_boot, bool) or int(n_boot) != n_boot or n_boot < 10):
        raise UsageError(f"--n-boot / n_boot: {n_boot!r}; expected an integer >= 10 (replicates for a standard deviation)")
    if ci == "bootstrap" and n_boot > N_BOOT_MAX:
        raise UsageError(
            f"--n-boot / n_boot: {n_boot:,} replicates; expected at most {N_BOOT_MAX:,}: their standard deviation "
            f"is then known to {100 / math.sqrt(2 * (N_BOOT_MAX - 1)):.2f} %, and each replicate synthesizes and "
            "refits the whole record on every channel (about 3 ms per channel for 12,000 samples: "
            f"{n_boot:,} would take {n_boot * 6 * 3e-3 / 86400:,.0f} days for six channels)")
    if method != "weighted" and gm:
        raise UsageError("--gauss-markov: only --method weighted fits Gauss-Markov terms")
    return gm



def fit_noise_model(
    recording_or_allan: Any,
    *,
    method: str = "weighted",
    gauss_markov: int = 0,
    terms: Sequence[str] = TERM_NAMES,
    rng: np.random.Generator | None = None,
    channels: Sequence[str] | None = None,
    correlated: bool = True,
    source: str | None = None,
    ci: str = "covariance",
    n_boot: int = 100,
    lines: Mapping[str, Sequence[Any]] | None = None,
    line_alpha: float | None = LINE_ALPHA,
    cross_check: bool = True,
    spectra: Mapping[str, Any] | None = None,
) -> NoiseModel:
    """Fit the IEEE Std 952 noise model of every channel.

    Parameters
    ----------
    recording_or_allan : Recording, AllanResult or AllanTable
        A static recording (rate in SI units), an overlapping Allan result
        (``estimator="oadev"``) computed from one, or an Allan table read by
        :func:`inertia_cli.io.allan_table.read_allan_table` (published curves). From a
        recording, the weighted fit uses the octave grid and the ieee-points read-offs a
        10-per-decade grid; denser Allan grids are thinned to one tau per octave.
    method : {"weighted", "ieee-points", "psd"}
        ``weighted``: the EDF-weighted, correlated, non-negative, iterated least-squares fit
        (module docstring). ``ieee-points``: the classic single-point read-offs. ``psd``: the
        log-PSD regression (:mod:`.psd`, ``docs/psd-fit.md``; from a recording only).
    gauss_markov : 0, 1 or 2
        First-order Gauss-Markov terms to add (weighted method only).
    terms : sequence of str
        The IEEE terms to fit; the others are ``absent``.
    rng : numpy.random.Generator, optional
        Random source of the parametric bootstrap (``ci="bootstrap"``); required then.
    channels : sequence of str, optional
        Channels to fit (default all).
    correlated : bool
        Weighted method: use the correlation between AVAR points (default True).
    source : str, optional
        Written to the model's ``source``; default: the recording's ``meta.source`` (None for an
        AllanResult, which does not carry one).
    ci : {"covariance", "bootstrap"}
        68 % intervals of the fitted terms from the GLS covariance (default) or from a
        parametric bootstrap of ``n_boot`` records through the team synthesizer
        (:func:`bootstrap_intervals`; weighted method, no Gauss-Markov terms).
    lines : mapping channel -> sequence, optional
        Spectral lines of each channel (objects with ``frequency_hz`` [Hz] and ``amplitude``
        [SI rate unit, peak], e.g. :class:`inertia_cli.noise.lines.SpectralLine` from the PSD
        line detector). The Allan fit models each by a sinusoid AVAR column with a free
        amplitude (reported in ``fit["lines"]``); the read-offs ignore them. Lines given here replace
        the detector's for that channel.
    line_alpha : float or None
        From a recording: family-wise false-alarm probability of the spectral line detector
        (:mod:`~inertia_cli.noise.lines`); the lines are reported as ``ChannelNoise.lines``,
        passed to the Allan fit and left out of the PSD fit. None: no line search.
    cross_check : bool
        From a recording with ``method="weighted"``: also fit the PSD and store both
        estimates side by side as ``ChannelNoise.cross_check`` (:mod:`.cross_check`).
    spectra : mapping channel -> ChannelSpectrum, optional
        The channels' :class:`~inertia_cli.noise.spectral_pass.ChannelSpectrum`, when the caller
        computed them in its own pass over the samples (the streamed fit of a long record,
        ``noise/fit_stream.py``); they stand in for the recording's (also for an Allan result).

    Returns
    -------
    NoiseModel
        One :class:`ChannelNoise` per channel with ``fit`` info (method, reduced chi^2,
        taus used, ...). ``bias`` is 0: a static record's mean mixes bias with Earth rate
        and gravity; the mean is reported as ``fit["mean"]`` instead.
    """
    gauss_markov = check_fit_options(method=method, gauss_markov=gauss_markov, terms=terms, ci=ci,
                                     n_boot=n_boot, have_rng=rng is not None)
    terms = tuple(terms)

    out: dict[str, ChannelNoise] = {}
    data, means, thinned, fs, dur = _channel_data(recording_or_allan, method, channels)
    given_spectra = spectra
    spectra = {}
    if given_spectra is not None:  # computed by the caller's pass over the samples (noise/fit_stream.py)
        spectra = {d.name: given_spectra[d.name] for d in data if d.name in given_spectra}
    elif isinstance(recording_or_allan, Recording):
        # one chunked pass for the PSD, the lines, the mean and the slope of every channel
        need = method == "psd" or line_alpha is not None or (method == "weighted" and cross_check)
        if need:
            spectra = spectra_of_recording(recording_or_allan, [d.name for d in data], line_alpha=line_alpha)
    elif method == "psd":
        raise UsageError("--method psd needs the recording (the rate samples), not an Allan result")
    if source is None and isinstance(recording_or_allan, Recording) and recording_or_allan.meta is not None:
        source = recording_or_allan.meta.source
    table_notes = _table_notes(recording_or_allan)
    if table_notes and source is None:
        source = recording_or_allan.path
    for d in data:
        if lines and lines.get(d.name):
            d = dataclasses.replace(d, lines=tuple(lines[d.name]))
        extra: dict[str, Any] = {}
        psd_result = psd_fit.estimate(d, terms=terms, spectrum=spectra[d.name]) if d.name in spectra else None
        if psd_result is not None and method == "weighted" and not (lines and lines.get(d.name)):
            # the lines whose Allan-variance bump is material go to the Allan fit as sinusoid columns
            d = dataclasses.replace(d, lines=psd_fit.material_lines(psd_result))
        if method == "psd":
            fit = psd_result  # type: ignore[assignment]
        elif method == "weighted":
            fit: ChannelFit = allan_gls.estimate(d, terms=terms, gauss_markov=gauss_markov, correlated=correlated)
            if ci == "covariance":
                extra["ci_method"] = "covariance"
            else:
                intervals, _ = bootstrap_intervals(fit, d.m, d.n_samples, d.sample_rate_hz, rng=rng,  # type: ignore[arg-type]
                                                   n_boot=n_boot, kind=d.kind, correlated=correlated)
                new_ci = dict(fit.ci68)
                new_ci.update(intervals)
                fit = dataclasses.replace(fit, ci68=new_ci)
                extra.update({"ci_method": "bootstrap", "n_boot": n_boot})
        else:
            fit = readoffs.estimate(d, terms=terms)
        notes = list(fit.notes)
        if d.name in thinned:
            notes.append(f"used {d.m.size} of the {thinned[d.name]} taus of the Allan result, one per octave "
                         "(denser points are nearly collinear and add no information to the fit)")
        notes += table_notes
        if table_notes or d.name in thinned:
            extra["notes"] = notes
        if d.name in means:
            extra["mean"] = means[d.name]
        if d.name in spectra and line_alpha is not None:
            extra["line_alpha"] = line_alpha
        if d.excluded:  # taus the orchestration left out, before the estimator's own
            extra["taus_excluded"] = [dict(e) for e in d.excluded] + fit.fit_info().get("taus_excluded", [])
        channel = fit.to_channel(d.kind, extra)
        adequacy = assess(fit, channel, d)
        if adequacy["verdict"] == "poor":
            warnings.warn(f"{d.name}: the noise model is a poor fit of the measured Allan deviation: "
                          f"{adequacy['reason']}", InertiaWarning, stacklevel=2)
        more: dict[str, Any] = {"adequacy": adequacy}
        if d.name in spectra and line_alpha is not None:
            more["lines"] = tuple(spectra[d.name].lines)
        if method == "weighted" and cross_check and psd_result is not None:
            more["cross_check"] = compare(channel, psd_result.to_channel(d.kind))
            bad = disagreements(dataclasses.replace(channel, cross_check=more["cross_check"]))
            if bad:
                warnings.warn(f"{d.name}: the Allan and PSD fits disagree on {', '.join(bad)} "
                              "(a misfit or a non-stationary record; see cross_check)", InertiaWarning, stacklevel=2)
        out[d.name] = dataclasses.replace(channel, **more)
    if not out:
        raise UsageError("fit_noise_model: no channel selected")
    return NoiseModel(out, fs, dur, source)


def _channel_data(
    recording_or_allan: Any, method: str, channels: Sequence[str] | None
) -> tuple[list[ChannelData], dict[str, float], dict[str, int], float, float]:
    """The estimators' inputs for the selected channels of a recording or an Allan result.

    Returns (data, record mean by channel, original tau count of thinned channels, sample
    rate, duration). The weighted fit uses octave taus; from a recording the read-offs use a
    10-per-decade grid with 68 % intervals.
    """
    from ..allan import AllanResult, compute_allan, deviations_from_phase, phase_from_rates
    from ..taus import tau_grid

    data: list[ChannelData] = []
    means: dict[str, float] = {}
    thinned: dict[str, int] = {}
    if isinstance(recording_or_allan, Recording):
        rec = recording_or_allan
        names = [c for c in rec.channel_names if channels is None or c in channels]
        if channels is not None and set(channels) - set(names):
            raise UsageError(f"channels: {sorted(set(channels) - set(names))} not in the recording")
        fs, n, dur = rec.sample_rate_hz, rec.n_samples, rec.duration_s
        if rec.gaps:
            lost = sum(g.duration_s for g in rec.gaps)
            warnings.warn(
                f"the recording has {len(rec.gaps)} sampling gap(s) ({lost:.3g} s in all); the Allan "
                "variance treats the samples as contiguous, which biases the long-tau points",
                InertiaWarning, stacklevel=3,
            )
        if method in ("weighted", "psd"):
            m = tau_grid("octave", n, fs, "oadev")
            x = phase_from_rates([rec.channels[c] for c in names], 1.0 / fs)
            dev, _ = deviations_from_phase(x, 1.0 / fs, m, "oadev")
            del x
            for c, name in enumerate(names):
                data.append(ChannelData(name=name, kind=channel_kind(name), sample_rate_hz=fs, n_samples=n,
                                        tau_s=m / fs, avar=dev[:, c] ** 2, m=m, samples=rec.channels[name]))
        else:
            allan = compute_allan(rec, taus="log:10", channels=names)
            for name, ch in allan.channels.items():
                data.append(_allan_channel_data(name, ch, fs, n, samples=rec.channels[name]))
        for name in names:
            means[name] = float(np.mean(rec.channels[name]))
        return data, means, thinned, fs, dur
    if isinstance(recording_or_allan, AllanResult):
        al = recording_or_allan
        fs, n = al.sample_rate_hz, al.n_samples
        names = [c for c in al.channels if channels is None or c in channels]
        if channels is not None and set(channels) - set(names):
            raise UsageError(f"channels: {sorted(set(channels) - set(names))} not in the Allan result")
        for name in names:
            ch = al.channels[name]
            if method == "weighted":
                if al.estimator != "oadev":
                    raise UsageError(f"the weighted fit needs the overlapping Allan deviation (oadev), got {al.estimator}")
                m_all = np.rint(np.asarray(ch.tau_s) * fs).astype(np.int64)
                sel = _one_per_octave(m_all)
                m = m_all[sel]
                data.append(ChannelData(name=name, kind=channel_kind(name), sample_rate_hz=fs, n_samples=n,
                                        tau_s=m / fs, avar=np.asarray(ch.dev)[sel] ** 2, m=m))
                if m.size < m_all.size:
                    thinned[name] = int(m_all.size)
            else:
                data.append(_allan_channel_data(name, ch, fs, n))
        return data, means, thinned, fs, n / fs
    from ...io.allan_table import AllanTable

    if isinstance(recording_or_allan, AllanTable):
        tab = recording_or_allan
        fs = tab.sample_rate_hz
        names = [c for c in tab.channels if channels is None or c in channels]
        if channels is not None and set(channels) - set(names):
            raise UsageError(f"channels: {sorted(set(channels) - set(names))} not in the Allan table")
        for name in names:
            tc = tab.channels[name]
            sel = _one_per_octave(tc.m) if method == "weighted" else np.arange(tc.m.size)
            m = tc.m[sel]
            data.append(ChannelData(name=name, kind=channel_kind(name), sample_rate_hz=fs, n_samples=tc.n_samples,
                                    tau_s=m / fs, avar=tc.adev[sel] ** 2, m=m))
            if m.size < tc.m.size:
                thinned[name] = int(tc.m.size)
        return data, means, thinned, fs, tab.n_samples / fs
    raise UsageError(
        "fit_noise_model: expected a Recording, an AllanResult or an AllanTable, got "
        f"{type(recording_or_allan).__name__}"
    )


def _table_notes(src: Any) -> list[str]:
    """Notes for a fit from an Allan table: its corrections, and that the intervals rest on
    the record length given (the table does not hold the data's scatter)."""
    from ...io.allan_table import AllanTable

    if not isinstance(src, AllanTable):
        return []
    ns = sorted({ch.n_samples for ch in src.channels.values()})
    return list(src.notes) + [
        f"fitted from an Allan table ({src.form}): the covariance of the points is model-based and the "
        f"intervals are conditional on the record length n = {', '.join(str(n) for n in ns)} samples at "
        f"{src.sample_rate_hz:g} Hz"
    ]


def _allan_channel_data(name: str, ch: Any, fs: float, n: int, samples: Any = None) -> ChannelData:
    tau = np.asarray(ch.tau_s, dtype=np.float64)
    dev = np.asarray(ch.dev, dtype=np.float64)
    return ChannelData(name=name, kind=channel_kind(name), sample_rate_hz=fs, n_samples=n, tau_s=tau,
                       avar=dev**2, m=np.rint(tau * fs).astype(np.int64), dev_lo=ch.dev_lo, dev_hi=ch.dev_hi,
                       samples=samples)


@dataclass(frozen=True)
class FitRun:
    """Result of ``inertia fit``: the model, plus (when asked) what the plot shows.

    ``allan`` is the overlapping ADEV at the fit's octave taus with CIs whose EDF uses the
    fitted model's dominant noise; ``psd`` maps channel -> (f_hz, two-sided PSD) of the data
    (:func:`inertia_cli.noise.psd.welch_psd`: Hann window, segments of 2^k ~ n/64 samples, 50 %
    overlap; the f = 0 and Nyquist bins left out).
    :meth:`to_dict` is the model's JSON (``inertia.noise-model/1``).
    """

    model: NoiseModel
    allan: Any = None
    psd: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] | None = None

    def to_dict(self) -> dict[str, Any]:
        return self.model.to_dict()


def fit_recording(
    recording: Any,
    *,
    method: str = "weighted",
    gauss_markov: int = 0,
    terms: Sequence[str] = TERM_NAMES,
    channels: Sequence[str] | None = None,
    diagnostics: bool = False,
    source: str | None = None,
    ci: str = "covariance",
    n_boot: int = 100,
    rng: np.random.Generator | None = None,
    lines: Mapping[str, Sequence[Any]] | None = None,
) -> FitRun:
    """:func:`fit_noise_model` of a recording; with ``diagnostics`` also ADEV CIs and PSD."""
    model = fit_noise_model(recording, method=method, gauss_markov=gauss_markov, terms=terms,
                            channels=channels, source=source, ci=ci, n_boot=n_boot, rng=rng, lines=lines)
    if not diagnostics:
        return FitRun(model)
    from ..allan import compute_allan

    from ..psd import welch_psd

    names = list(model.channels)
    allan = compute_allan(recording, taus="octave", channels=names, noise_model=model)
    # ~64 half-overlapping segments (a smoother curve than the psd command's default); the DC
    # and Nyquist bins are left out of the plot
    seg = int(2 ** max(4, math.floor(math.log2(max(recording.n_samples // 64, 16)))))
    psd = {}
    for n in names:
        f, s = welch_psd(recording.channels[n], recording.sample_rate_hz, segment_samples=seg)
        psd[n] = (f[1:-1], s[1:-1])
    return FitRun(model, allan, psd)
