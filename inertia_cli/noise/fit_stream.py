"""The noise-model fit of a record too long for memory: one streamed pass, then the fit.

:func:`fit_streamed` computes everything :func:`~inertia_cli.noise.fit.fit_recording` reads
from the raw samples - the overlapping Allan deviation (octave taus for the weighted fit,
10 per decade with intervals for the read-offs), the channel means, and with ``diagnostics``
the Welch PSD of the plot - with accumulators over one pass of a
:class:`~inertia_cli.io.stream.ChunkStream`, then fits from the Allan result
(:func:`~inertia_cli.noise.fit.fit_noise_model`). Memory is bounded by the accumulators'
budgets; the numbers equal the in-memory path to rounding (tested).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import UsageError
from ..model import SI_UNIT, channel_kind

__all__ = ["fit_streamed", "ScreenAccumulator", "SpectraAccumulator", "FIT_STREAM_MEMORY_BYTES"]


class SpectraAccumulator:
    """Feeds a :class:`~inertia_cli.noise.spectral_pass.SpectralAccumulator` (the PSD fit's
    multiscale PSD, lines, means and slopes) from a pass's chunks; :meth:`finish` returns
    ``{channel: ChannelSpectrum}``."""

    def __init__(self, names: Sequence[str], sample_rate_hz: float, n_samples: int, *, line_alpha: Any) -> None:
        from .spectral_pass import SpectralAccumulator

        from .spectral_pass import CHUNK_SAMPLES

        self.names = list(names)
        # one accumulator per channel (the spectral pass is row-wise: the same numbers, a sixth
        # of the temporaries), rows handed over in blocks of spectra_of_recording's chunk
        self.accs = [SpectralAccumulator(sample_rate_hz, n_samples, line_alpha=line_alpha) for _ in self.names]
        self.block = int(CHUNK_SAMPLES)
        self.buf = np.empty((len(self.names), self.block))
        self.fill = 0

    def update(self, chunk: Any) -> None:
        y = chunk.rates(self.names)
        pos = 0
        while pos < y.shape[1]:
            take = min(self.block - self.fill, y.shape[1] - pos)
            self.buf[:, self.fill : self.fill + take] = y[:, pos : pos + take]
            self.fill += take
            pos += take
            if self.fill == self.block:
                self._flush()

    def _flush(self) -> None:
        for i, acc in enumerate(self.accs):
            acc.update_rows(self.buf[i : i + 1, : self.fill])
        self.fill = 0

    def finish(self, stream: Any = None) -> dict[str, Any]:
        if self.fill:
            self._flush()
        return {nm: acc.finish()[0] for nm, acc in zip(self.names, self.accs)}


class ScreenAccumulator:
    """Feeds a :class:`~inertia_cli.health.HealthScreen` (``update(time_s, channels)``) from a
    pass's chunks; ``result`` is its :class:`~inertia_cli.health.RecordingHealth` after
    :meth:`finish`."""

    def __init__(self, screen: Any) -> None:
        self.screen = screen
        self.result: Any = None

    def update(self, chunk: Any) -> None:
        k = chunk.new
        self.screen.update(chunk.time_s[k:], {n: chunk.channels[n][k:] for n in self.screen.names})

    def finish(self, stream: Any = None) -> Any:
        if self.result is None:
            self.result = self.screen.finish()
        return self.result


#: The streamed fit's Allan budget [bytes]: half the ``inertia allan`` budget
#: (:data:`~inertia_cli.noise.allan.STREAM_MEMORY_BYTES`), since the same pass also carries the
#: spectral pass and the health screen. A smaller history only moves the longest in-pass tau
#: to the far pass, which reads the file once more for all far taus anyway (docs/streaming.md).
FIT_STREAM_MEMORY_BYTES = 64 * 2**20

#: Longest diagnostic PSD segment of a streamed fit (8 MB per channel): the in-memory rule's
#: segment for records up to 6.7e7 samples, capped beyond (bounded memory).
FIT_PSD_MAX_SEGMENT = 1 << 20


def fit_psd_segment(n_samples: int) -> int:
    """The diagnostic PSD's segment of :func:`~inertia_cli.noise.fit.fit_recording` (~64
    half-overlapping segments), at most :data:`FIT_PSD_MAX_SEGMENT`."""
    return min(FIT_PSD_MAX_SEGMENT, int(2 ** max(4, math.floor(math.log2(max(n_samples // 64, 16))))))


def fit_streamed(
    stream: Any,
    *,
    method: str = "weighted",
    gauss_markov: int = 0,
    terms: Sequence[str] = ("Q", "N", "B", "K", "R"),
    channels: Sequence[str] | None = None,
    diagnostics: bool = False,
    source: str | None = None,
    ci: str = "covariance",
    n_boot: int = 100,
    rng: np.random.Generator | None = None,
    memory_bytes: int | None = None,
    extra: Sequence[Any] = (),
) -> Any:
    """:func:`~inertia_cli.noise.fit.fit_recording` of a stream of known length (HDF5 or in memory).

    Parameters are those of ``fit_recording``; ``memory_bytes`` is the Allan accumulators'
    budget (default :data:`FIT_STREAM_MEMORY_BYTES`); ``extra`` are more
    accumulators fed by the same pass (e.g. :class:`ScreenAccumulator`), finished before the
    fit. Returns a ``FitRun``.
    """
    from ..io.stream import run_pass
    from .allan import AllanAccumulator, _model_alphas, assemble_result
    from .fit import FitRun, check_fit_options, fit_noise_model
    from .psd import WelchAccumulator

    check_fit_options(method=method, gauss_markov=gauss_markov, terms=terms, ci=ci, n_boot=n_boot,
                      have_rng=rng is not None)
    names = [c for c in stream.channels if channels is None or c in channels]
    if channels is not None and set(channels) - set(names):
        raise UsageError(f"channels: {sorted(set(channels) - set(names))} not in the recording")
    budget = FIT_STREAM_MEMORY_BYTES if memory_bytes is None else int(memory_bytes)
    main_taus = "octave" if method == "weighted" else "log:10"
    need_octave = diagnostics and method != "weighted"
    share = budget // 2 if need_octave else budget
    # the weighted fit reads the deviations only: no noise identification for its intervals
    no_id = {c: 0 for c in names} if method == "weighted" else None
    main = AllanAccumulator(stream, taus=main_taus, estimator="oadev", channels=names, memory_bytes=share,
                            noise_model=no_id)
    accs: list[Any] = [main]
    octave = AllanAccumulator(stream, taus="octave", estimator="oadev", channels=names, memory_bytes=share) if need_octave else None
    if octave is not None:
        accs.append(octave)
    welch = None
    if diagnostics:
        welch = WelchAccumulator(names, stream.sample_rate_hz, int(stream.n_samples),
                                 segment_samples=fit_psd_segment(int(stream.n_samples)))
        accs.append(welch)
    # the spectral pass of the PSD fit, the line search and the cross-check (as fit_noise_model
    # runs it on an in-memory recording: same accumulator, same chunks of rows)
    from .lines import LINE_ALPHA

    spectral = SpectraAccumulator(names, stream.sample_rate_hz, int(stream.n_samples), line_alpha=LINE_ALPHA)
    accs.append(spectral)
    accs.extend(extra)
    checks = run_pass(stream, accs)
    for acc in extra:
        acc.finish(stream)
    allan = main.finish(stream)
    model = fit_noise_model(allan, method=method, gauss_markov=gauss_markov, terms=terms, rng=rng,
                            source=source, ci=ci, n_boot=n_boot, spectra=spectral.finish(stream))
    for name, ch in model.channels.items():
        ch.fit["mean"] = float(checks.channels[name].mean)  # type: ignore[index]
    if not diagnostics:
        return FitRun(model)
    base = octave.finish(stream) if octave is not None else allan
    fitted = list(model.channels)
    first = base.channels[fitted[0]]
    m = np.rint(np.asarray(first.tau_s) * base.sample_rate_hz).astype(np.int64)
    dev = np.stack([np.asarray(base.channels[c].dev) for c in fitted], axis=1)
    tau_s = m.astype(np.float64) / base.sample_rate_hz
    given = {c: _model_alphas(model, c, tau_s, "oadev") for c in fitted}
    units = {c: SI_UNIT[channel_kind(c)] for c in fitted}
    diag = assemble_result(fitted, units, m, base.sample_rate_hz, base.n_samples, "oadev", 0.683, dev,
                           np.asarray(first.n_terms), {}, given)
    assert welch is not None
    f, spectra = welch.finish(stream)
    psd = {c: (f[1:-1], spectra[c][1:-1]) for c in fitted}
    return FitRun(model, diag, psd)
