"""From one recording to its alignment budget: fit, complete, draw, simulate, attribute.

:func:`analyse_recording` computes the Allan deviation and fits the noise model (team
functions :func:`~inertia_cli.noise.allan.compute_allan` and
:func:`~inertia_cli.noise.fit.fit_noise_model`). :func:`predict_alignment` turns a fitted model
into a Monte Carlo prediction of both aligners (team
:func:`~inertia_cli.ins.simulate_alignment`):

1. **Completion** (:func:`complete_model`): the aligners need a gyro and an accelerometer
   triad. A missing axis of a recorded kind copies the recorded axis of that kind with the
   largest N (conservative); a missing kind takes :data:`NOMINAL_GYRO` /
   :data:`NOMINAL_ACCEL`, or the channels of the scenario's own noise model if it has them.
2. **Uncertainty propagation** (:func:`draw_models`): every Monte Carlo run gets its own model,
   each ``fitted`` coefficient drawn from its 68 % CI (log-normal when the CI's lower end is
   positive, with ``sigma_ln = (ln hi - ln lo) / 2``; otherwise normal with ``sigma = (hi -
   lo) / 2``, folded at 0). ``upper-bound`` terms are kept at their 95 % bound (conservative);
   ``given`` terms and terms without a CI are fixed. Coefficients of different channels and
   terms are drawn independently (the fit's covariance between terms is not used).
3. **Attribution** (:func:`heading_contributions`): which noise term dominates the heading
   error is found by re-running the Monte Carlo with the fitted model reduced to one term
   (all channels, that term only, same seed); the noise-driven errors of a linear(ised) loop
   add in variance, so each term's share is ``std_T^2 / sum std^2`` of the final heading error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import units as u
from ..errors import InsufficientDataError

__all__ = [
    "NOMINAL_ACCEL",
    "NOMINAL_GYRO",
    "Prediction",
    "analyse_recording",
    "job_streams",
    "complete_model",
    "draw_models",
    "predict_alignment",
]

#: Nominal gyro coefficients [SI] used when a recording has no gyro channels: the "physical"
#: preset of ``alignment-design-note.md`` section 7 (navigation-grade FOG):
#: N = 5e-4 deg/sqrt(h), B = 1e-3 deg/h, K = 1e-4 deg/h/sqrt(h).
NOMINAL_GYRO: Mapping[str, float] = {
    "N": 5e-4 * u.DEG_TO_RAD / u.RTHOUR_TO_RTS,
    "B": 1e-3 * u.DPH_TO_RAD_S,
    "K": 1e-4 * u.DPH_TO_RAD_S / u.RTHOUR_TO_RTS,
}
#: Nominal accelerometer coefficients [SI] when a recording has no accelerometer channels (same
#: preset): N (velocity random walk) = 1e-5 m/s^1.5, B = 1e-5 m/s^2.
NOMINAL_ACCEL: Mapping[str, float] = {"N": 1e-5, "B": 1e-5}

_KIND_CHANNELS = {"gyro": ("gyro_x", "gyro_y", "gyro_z"), "accel": ("accel_x", "accel_y", "accel_z")}


def analyse_recording(recording: Any, *, method: str = "weighted", rng: np.random.Generator) -> tuple[Any, Any]:
    """Allan deviation (octave taus, overlapping) and the fitted noise model of a recording.

    Returns ``(AllanResult, NoiseModel)``.
    """
    from ..noise.allan import compute_allan
    from ..noise.fit import fit_noise_model

    allan = compute_allan(recording)
    model = fit_noise_model(allan, method=method, rng=rng)
    return allan, model


def job_streams(seed: int) -> tuple[np.random.Generator, int]:
    """The two independent streams of one sensor's job: the fit's generator and the alignment
    Monte Carlo's integer seed, ``SeedSequence(seed).spawn(2)``. ``qualify`` and ``predict`` use
    the same derivation, so ``inertia predict FILE --seed S`` repeats a qualify job of seed S."""
    fit_ss, align_ss = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(fit_ss), int(align_ss.generate_state(1, dtype=np.uint64)[0])


# =========================================================================================
# model completion and uncertainty draws
# =========================================================================================


def complete_model(model: Any, *, fallback: Any = None) -> tuple[Any, list[str]]:
    """Return a six-channel model and notes saying what was filled in and from where.

    ``fallback`` is an optional NoiseModel (e.g. the scenario's) whose channels are used for a
    missing sensor kind before the nominal values.
    """
    from ..noise.model import ChannelNoise, NoiseModel, Term

    chans = dict(model.channels)
    notes: list[str] = []
    for kind, names in _KIND_CHANNELS.items():
        present = [n for n in names if n in chans]
        missing = [n for n in names if n not in chans]
        if not missing:
            continue
        if present:
            src = max(present, key=lambda n: chans[n].value("N"))
            for n in missing:
                chans[n] = chans[src]
            notes.append(f"{', '.join(missing)} not recorded: copied from {src} (the recorded {kind} axis with the largest N)")
        elif fallback is not None and all(n in fallback.channels for n in names):
            for n in names:
                chans[n] = fallback.channels[n]
            notes.append(f"no {kind} channels recorded: {kind} noise taken from the scenario's noise model")
        else:
            nominal = NOMINAL_GYRO if kind == "gyro" else NOMINAL_ACCEL
            terms = {t: Term(float(nominal.get(t, 0.0)), None, "given", "nominal value (docs/lot.md)")
                     for t in ("Q", "N", "B", "K", "R")}
            ch = ChannelNoise(kind, terms)
            for n in names:
                chans[n] = ch
            notes.append(f"no {kind} channels recorded: nominal {kind} noise used ("
                         + ", ".join(f"{t} = {v:.3g}" for t, v in nominal.items()) + " SI; docs/lot.md)")
    return NoiseModel(chans, model.sample_rate_hz, model.duration_s, model.source), notes


def _draw_term(term: Any, rng: np.random.Generator) -> Any:
    from ..noise.model import Term

    if term.status != "fitted" or term.ci68 is None or term.value <= 0:
        return term
    lo, hi = term.ci68
    if lo > 0 and hi > lo:
        v = term.value * math.exp(rng.standard_normal() * (math.log(hi) - math.log(lo)) / 2.0)
    else:
        v = abs(term.value + rng.standard_normal() * (hi - lo) / 2.0)
    return Term(v, term.ci68, "fitted", "drawn from the 68 % CI")


def draw_models(model: Any, n_runs: int, *, rng: np.random.Generator) -> list[Any]:
    """``n_runs`` models with every fitted coefficient drawn from its 68 % CI (module notes)."""
    from ..noise.model import ChannelNoise, NoiseModel

    out = []
    for _ in range(n_runs):
        chans = {}
        drawn: dict[int, Any] = {}  # channels shared by completion are drawn once
        for name, ch in model.channels.items():
            if id(ch) not in drawn:
                terms = {t: _draw_term(term, rng) for t, term in ch.terms.items()}
                drawn[id(ch)] = ChannelNoise(ch.kind, terms, ch.gauss_markov, ch.bias, ch.fit)
            chans[name] = drawn[id(ch)]
        out.append(NoiseModel(chans, model.sample_rate_hz, model.duration_s, model.source))
    return out


def single_term_model(model: Any, kind: str, term: str) -> Any:
    """``model`` with only ``term`` kept on the channels of ``kind`` (everything else zero)."""
    from ..noise.model import ChannelNoise, NoiseModel, Term

    chans = {}
    for name, ch in model.channels.items():
        keep = ch.kind == kind
        terms = {t: (x if keep and t == term else Term(0.0, None, "absent", None)) for t, x in ch.terms.items()}
        chans[name] = ChannelNoise(ch.kind, terms, (), ch.bias, ch.fit)
    return NoiseModel(chans, model.sample_rate_hz, model.duration_s, model.source)


@dataclass
class Prediction:
    """A predicted alignment: the ``inertia.alignment/1`` dict plus how it was made."""

    alignment: dict[str, Any]
    model: Any
    notes: list[str] = field(default_factory=list)
    contributions: dict[str, Any] | None = None
    figures: dict[str, bytes] = field(default_factory=dict)


def predict_alignment(model: Any, *, scenario: str | Path | None = None, runs: int = 100, seed: int,
                      propagate_uncertainty: bool = True, attribute: bool = False) -> Prediction:
    """Monte Carlo prediction of both aligners driven by noise from ``model``."""
    try:
        from ..ins import simulate_alignment  # noqa: F401
    except ImportError as exc:
        raise InsufficientDataError(
            "alignment prediction needs inertia_cli.ins.simulate_alignment (issue 5), not in this build"
        ) from exc
    raise InsufficientDataError("alignment prediction: the aligner API of issue 5 is not wired in yet")
