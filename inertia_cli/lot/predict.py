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
   lo) / 2``, folded at 0). ``upper-bound`` terms are kept at their joint 95 % bound (conservative);
   ``given`` terms and terms without a CI are fixed. Coefficients of different channels and
   terms are drawn independently (the fit's covariance between terms is not used).
3. **Attribution** (:func:`heading_contributions`): which noise term dominates the heading
   error is found by re-running the Monte Carlo with the fitted model reduced to one term
   (all channels, that term only, same seed); the noise-driven errors of a linear(ised) loop
   add in variance, so each term's share is ``std_T^2 / sum std^2`` of the final heading error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import units as u
from ..errors import UsageError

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

from ..ins.unseen import drop_unseen  # noqa: E402  (re-exported: the optimistic model of --unseen zero)


def analyse_recording(recording: Any, *, method: str = "weighted", rng: np.random.Generator) -> tuple[Any, Any]:
    """Allan deviation (octave taus, overlapping) and the fitted noise model of a recording.

    The model is fitted from the recording itself, so that it carries the spectral lines and
    the Allan/PSD cross-check (``docs/psd-fit.md``) into the results and the report.
    Returns ``(AllanResult, NoiseModel)``.
    """
    from ..noise.allan import compute_allan
    from ..noise.fit import fit_noise_model

    allan = compute_allan(recording)
    model = fit_noise_model(recording, method=method, rng=rng)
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


def _silent_model(model: Any) -> Any:
    """``model`` with every term absent and no Gauss-Markov terms: it synthesizes zero noise."""
    from ..noise.model import ChannelNoise, NoiseModel, Term

    chans = {name: ChannelNoise(ch.kind, {t: Term(0.0, None, "absent", None) for t in ch.terms}, (), ch.bias, ch.fit)
             for name, ch in model.channels.items()}
    return NoiseModel(chans, model.sample_rate_hz, model.duration_s, model.source)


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
    transients: dict[str, Any] | None = None


#: Default number of coefficient draws when propagating the fit's uncertainty: ``None`` = one
#: drawn model per Monte Carlo run (``simulate_alignment(noise_models=...)``). An integer K
#: draws K models and gives each to a contiguous group of about runs / K runs (``--draws K``),
#: still in one simulation.
UNCERTAINTY_DRAWS: int | None = None
#: Monte Carlo runs of each single-term re-run of the heading attribution (at most ``runs``).
ATTRIBUTION_RUNS = 20


#: Memory of one drawn six-channel model [bytes] (measured with tracemalloc: about 11 kB).
DRAWN_MODEL_BYTES = 12_000


def check_prediction_size(scenario: str | Path | Any | None, runs: int, draws: int | None = None) -> None:
    """Refuse, before any work, a prediction that cannot fit in memory (the Monte Carlo and the
    drawn models; :class:`~inertia_cli.errors.ResourceError`, exit 4)."""
    from ..ins.simulate import check_alignment_size

    runs = max(1, int(runs))
    n_draws = runs if draws is None else max(1, min(int(draws), runs))
    check_alignment_size(replace(_scenario(scenario), runs=runs),
                         extra_per_run_bytes=DRAWN_MODEL_BYTES * n_draws / runs)


def _scenario(scenario: str | Path | Any | None) -> Any:
    from ..ins.scenario import Scenario

    if scenario is None:
        return Scenario.paper()
    if isinstance(scenario, Scenario):
        return scenario
    return Scenario.from_toml(scenario)


def _with_model(sc: Any, model: Any, runs: int) -> Any:
    from dataclasses import replace

    from ..ins.scenario import NoiseSpec

    noise = NoiseSpec(kind="model", model=model, model_path=None,
                      include_model_bias=False)  # a fitted bias contains Earth rate and gravity
    return replace(sc, noise=noise, runs=int(runs))


def transients_summary(result: Any, step_s: float = 5.0) -> dict[str, Any]:
    """Median and 5 / 95 % envelopes of the error transients [deg], every ``step_s`` seconds."""
    from ..ins.simulate import CHANNELS

    t = np.asarray(result.history_time_s)
    k = max(1, int(round(step_s / (t[1] - t[0])))) if t.size > 1 else 1
    out: dict[str, Any] = {"time_s": t[::k].tolist(),
                           "tolerance_deg": float(result.scenario.tolerance_rad) * u.RAD_TO_DEG, "aligners": {}}
    for name, res in result.aligners.items():
        h = np.asarray(res.history_rad[:, ::k, :], dtype=np.float64) * u.RAD_TO_DEG
        q = np.percentile(h, [5.0, 50.0, 95.0], axis=0)  # (3, m, 3)
        out["aligners"][name] = {ch: {"p05": q[0, :, i].tolist(), "p50": q[1, :, i].tolist(), "p95": q[2, :, i].tolist()}
                                 for i, ch in enumerate(CHANNELS)}
    bounds = [("bound", getattr(result, "bound", None))]
    if "optimization" in result.aligners and hasattr(result, "bound_for"):
        bounds.append(("bound_geo_held", result.bound_for("optimization")))
    for key, bound in bounds:  # +/- k sigma of the optimal estimator, drawn on the transients
        if bound is None:
            continue
        tb = np.asarray(bound.time_s)
        sel = slice(0, None, max(1, int(round(step_s / (tb[1] - tb[0])))) if tb.size > 1 else 1)
        out[key] = {"k": bound.k, "information": bound.information, "time_s": tb[sel].tolist(),
                    **{ch: (bound.std_rad[sel, i] * u.RAD_TO_DEG).tolist() for i, ch in enumerate(CHANNELS)}}
    return out


def predict_alignment(model: Any, *, scenario: str | Path | Any | None = None, runs: int = 100, seed: int,
                      propagate_uncertainty: bool = True, attribute: bool = False,
                      draws: int | None = UNCERTAINTY_DRAWS, unseen: str = "bound", progress: Any = None,
                      aligner: str | None = None, helper: Any = None) -> Prediction:
    """Monte Carlo prediction of both aligners driven by noise from a fitted ``model``.

    Parameters
    ----------
    model : NoiseModel
        The fitted model (any subset of channels; completed by :func:`complete_model`).
    scenario : path, Scenario or None
        The alignment scenario (``docs/alignment.md``); default the paper's set-up. Its noise is
        replaced by the model's; a noise model in the scenario serves only to fill a sensor kind
        the recording lacks.
    runs : int
        Monte Carlo runs (overrides the scenario's).
    seed : int
        Root seed; the simulation seed and coefficient draws are spawned from it.
    propagate_uncertainty : bool
        Draw each run's coefficients from their CIs (module notes); else use the fit as is.
    attribute : bool
        Also attribute the heading error to the noise terms (:func:`heading_contributions`).
    draws : int or None
        ``None`` (default): one drawn model per run. An integer K (at most ``runs``): K drawn
        models, each shared by a contiguous group of runs (sizes differ by at most one); one
        simulation either way.
    unseen : "bound" or "zero"
        Terms the record cannot see (``upper-bound``): kept at their joint 95 % upper bound
        (conservative, default) or ignored (optimistic). Either way a note says which.
    progress : object with ``advance(k)``, optional
        Advanced by the number of simulated runs (attribution re-runs included).
    aligner : str, optional
        Replaces the scenario's ``run.aligner`` (e.g. ``"all"`` when a spec judges the Kalman
        aligner).
    helper : inertia_cli.helper.Helper, optional
        Computes the bounds (both information sets, the model and its unseen terms at zero)
        in a helper process during the Monte Carlo (the same numbers; not with the Kalman
        aligner, which needs its bound before the walk).
    """
    from ..ins.simulate import simulate_alignment
    from ..ins.unseen import simulate_with_range

    sc0 = _scenario(scenario)
    if aligner is not None:
        from dataclasses import replace

        sc0 = replace(sc0, aligner=aligner)
    fallback = sc0.noise.model if sc0.noise.kind == "model" else None
    if unseen not in ("bound", "zero"):
        raise UsageError(f"unseen must be 'bound' or 'zero', got {unseen!r}")
    full, notes = complete_model(model, fallback=fallback)
    poor = [n for n, c in model.channels.items() if getattr(c, "verdict", None) == "poor"]
    if poor:
        notes.insert(0, f"the noise model is a POOR fit of the measured Allan deviation on {', '.join(poor)} "
                        "(model.json channels.<ch>.adequacy gives why): the prediction inherits that misfit")
    dropped: list[str] = []
    if unseen == "zero":
        from ..ins.unseen import unseen_codes

        dropped = unseen_codes(full)
        full, more = drop_unseen(full)
        notes += more
    else:
        bounded = sorted({f"{c.kind} {t}" for c in full.channels.values() for t, x in c.terms.items()
                          if x.status == "upper-bound" and x.value > 0})
        if bounded:
            notes.append(f"terms the record cannot see ({', '.join(bounded)}) are taken at their joint 95 % upper "
                         "bounds (unseen = bound, conservative); record longer to resolve them, or use "
                         "--unseen zero for the optimistic case")
    draw_ss, sim_ss, attr_ss = np.random.SeedSequence(int(seed)).spawn(3)
    runs = int(runs)
    sim_seed = int(sim_ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
    sc = _with_model(sc0, full, runs)
    if helper is not None and "kalman" not in sc.aligners:  # the bounds are computed beside the walk
        from ..ins import bound as bound_mod
        from ..ins.bound import ALIGNER_INFORMATION
        from ..ins.unseen import _optimistic_scenario, unseen_codes

        infos = sorted({ALIGNER_INFORMATION.get(a, "torqued") for a in sc.aligners} | {"torqued"})
        requests = [(sc, i) for i in infos]
        if unseen == "bound" and unseen_codes(full):
            requests += [(_optimistic_scenario(sc), i) for i in infos]
        ticket = helper.submit(bound_mod.bound_entries, requests)
        bound_mod.prefetch(lambda: helper.result(ticket))
    ride: dict[str, Any] = {}
    if attribute:  # the attribution re-runs ride in the main Monte Carlo's walk (same numbers, one walk)
        attr_seed = int(attr_ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
        attr_runs = min(int(runs), ATTRIBUTION_RUNS)
        attr_labels, attr_set = attribution_runs(full, runs=attr_runs, seed=attr_seed)
        ride["ride_along"] = attr_set
    # unseen = "bound": the optimistic runs (unseen terms at zero) ride in the same walk (ins.unseen)
    simulate = simulate_with_range if unseen == "bound" else simulate_alignment
    if helper is not None and "kalman" not in sc.aligners:  # the optimization aligner walks on the helper
        simulate = _walking_beside(simulate, helper)
    if propagate_uncertainty:
        n_draws = runs if draws is None else max(1, min(int(draws), runs))
        check_prediction_size(sc, runs, draws)  # before drawing the models
        models = draw_models(full, n_draws, rng=np.random.default_rng(draw_ss))
        sizes = [runs // n_draws + (1 if i < runs % n_draws else 0) for i in range(n_draws)]
        per_run = [m for m, k in zip(models, sizes) for _ in range(k)]
        notes.append(f"coefficient uncertainty propagated: {n_draws} models drawn from the 68 % CIs"
                     + (", one per run" if n_draws == runs else f", each shared by about {runs // n_draws} runs")
                     + " (docs/lot.md)")

        def zero_models(n: int) -> list[Any]:
            """The first n runs' models with the unseen terms at zero: the same draws of the fitted
            terms (the draws consume no randomness for unseen terms), so the runs are paired."""
            k = int(np.searchsorted(np.cumsum(sizes), n, side="left")) + 1  # draws the first n runs use
            zero = draw_models(drop_unseen(full)[0], min(k, n_draws), rng=np.random.default_rng(draw_ss))
            return [m for m, c in zip(zero, sizes) for _ in range(c)][:n]

        kw: dict[str, Any] = {"noise_models": per_run}
        if unseen == "bound":
            kw["zero_models"] = zero_models
        result = simulate(sc, seed=sim_seed, progress=progress, **kw, **ride)
    else:
        n_draws, sizes = 1, [runs]
        result = simulate(sc, seed=sim_seed, progress=progress, **ride)
    contributions = None
    if attribute:
        contributions = attribution_from(full, attr_labels, result.ride_along, runs=attr_runs, seed=attr_seed)
    alignment = result.annotated(contributions=contributions).to_dict()
    if unseen == "zero" and dropped:
        alignment["unseen"] = {"policy": "zero", "terms": dropped,
                               "zero": {"bound": "the unseen terms are ignored everywhere (optimistic)",
                                        "aligners": "the unseen terms are ignored everywhere (optimistic)", "runs": 0}}
    alignment["scenario"]["seed"] = int(seed)
    per_run_draws = bool(propagate_uncertainty and n_draws == runs)
    alignment["uncertainty"] = {"propagated": bool(propagate_uncertainty), "draws": n_draws, "per_run": per_run_draws,
                                "batch_runs": None if per_run_draws else sizes, "simulation_seed": sim_seed}
    pred = Prediction(alignment=alignment, model=full, notes=notes)
    pred.transients = transients_summary(result)
    pred.contributions = contributions
    return pred


def _walking_beside(simulate: Any, helper: Any) -> Any:
    """``simulate`` with :func:`~inertia_cli.ins.simulate.side_walks` active (same numbers)."""
    from ..ins.simulate import side_walks

    def run(*args: Any, **kwargs: Any) -> Any:
        with side_walks(helper):
            return simulate(*args, **kwargs)

    return run


def apply_attribution(alignment: dict[str, Any], contributions: Mapping[str, Any]) -> None:
    """Add each aligner's dominant heading noise term from the Monte Carlo attribution (in place)
    as ``dominant_term_mc``, beside the bound budget's ``dominant_term``
    (:func:`inertia_cli.ins.verdict.attach_mc_attribution`)."""
    from ..ins.verdict import attach_mc_attribution

    attach_mc_attribution(alignment, dict(contributions))


def _term_name(model: Any, label: str) -> tuple[str, str | None]:
    """Plain words (:func:`~inertia_cli.ins.error_model.noise_term_name`, all axes of the kind)
    and fit status of an attribution row ``"gyro K"``: ``upper-bound`` when any channel of that
    kind has the term only as an upper bound."""
    from ..ins.error_model import noise_term_name

    if label == "no sensor noise":
        return "no sensor noise (gimbal execution error)", None
    kind, term = label.split()
    statuses = {c.terms[term].status for c in model.channels.values() if c.kind == kind and term in c.terms
                and c.terms[term].effective > 0}
    status = "upper-bound" if "upper-bound" in statuses else ("fitted" if "fitted" in statuses else "given")
    return noise_term_name(kind, term), status


def attribution_runs(model: Any, *, runs: int, seed: int) -> tuple[list[str], Any]:
    """The heading attribution's re-runs (:func:`heading_contributions`) as one
    :class:`~inertia_cli.ins.simulate.RunSet`: a group of ``runs`` runs per noise term of the
    model (that term only, all channels of its kind), then the noiseless group; group g's run
    r gets the model of row g and the stream ``SeedSequence(seed).spawn(runs)[r]``, exactly what
    a separate simulation of that row with this seed would give it (the noiseless row gets a
    model whose every term is absent: zero noise, the same numbers as no noise). Returns the
    row labels and the set; :func:`attribution_from` reads the simulated set."""
    from ..ins.simulate import RunSet

    rows: list[tuple[str, Any]] = []
    for kind in ("gyro", "accel"):
        for term in ("Q", "N", "B", "K", "R"):
            chans = [c for c in model.channels.values() if c.kind == kind]
            if any(c.terms.get(term) is not None and c.terms[term].effective > 0 for c in chans):
                rows.append((f"{kind} {term}", single_term_model(model, kind, term)))
    runs = int(runs)
    groups = [m for _, m in rows] + [_silent_model(model)]
    per_run = [m for m in groups for _ in range(runs)]
    # fresh SeedSequences per group: spawning from one is stateful
    seeds = [s for _ in groups for s in np.random.SeedSequence(int(seed)).spawn(runs)]
    return [label for label, _ in rows] + ["no sensor noise"], RunSet(int(seed), per_run, seeds)


def attribution_from(model: Any, labels: list[str], result: Any, *, runs: int, seed: int) -> dict[str, Any]:
    """The attribution dict of :func:`heading_contributions` from the simulated
    :func:`attribution_runs` set (``result``: its AlignmentResult, groups in label order)."""
    from ..ins.simulate import CHANNELS

    i_head = CHANNELS.index("heading")
    runs = int(runs)
    std: dict[str, dict[str, float]] = {}
    for g, label in enumerate(labels):
        std[label] = {a: float(np.std(r.final_error_rad[g * runs : (g + 1) * runs, i_head], ddof=1)) * u.RAD_TO_DEG
                      if runs > 1 else 0.0 for a, r in result.aligners.items()}
    out: dict[str, Any] = {
        "method": "final heading error std of the Monte Carlo re-run with the fitted model reduced to one noise "
                  "term (all channels of that sensor kind), same seeds; share = variance / sum of variances; "
                  "'no sensor noise' is the randomness left without sensor noise (gimbal execution error)",
        "runs": int(runs), "seed": int(seed), "aligners": {},
    }
    names = {label: _term_name(model, label) for label in std}
    for aligner in result.aligners:
        var = {label: std[label][aligner] ** 2 for label in std}
        total = sum(var.values())
        terms = [{"term": label, "name": names[label][0], "status": names[label][1], "heading_std_deg": std[label][aligner],
                  "share": (var[label] / total) if total > 0 else None} for label in std]
        dominant = max(var, key=lambda k: var[k]) if total > 0 else None
        out["aligners"][aligner] = {"dominant": dominant, "terms": terms}
    return out


def heading_contributions(model: Any, scenario: Any, *, runs: int, seed: int, progress: Any = None) -> dict[str, Any]:
    """Final heading error std with the model reduced to each noise term in turn (module notes).

    Also a run with no sensor noise at all (the remaining randomness is the gimbal execution
    error of the optimization aligner). ``share`` is each row's variance over the sum of all
    rows' variances. All the re-runs are one vectorised simulation (:func:`attribution_runs`);
    :func:`predict_alignment` lets them ride in the main Monte Carlo's walk instead, with the
    same numbers.
    """
    from ..ins.simulate import simulate_alignment

    labels, rs = attribution_runs(model, runs=runs, seed=seed)
    res = simulate_alignment(_with_model(scenario, model, rs.runs), seed=seed, progress=progress,
                             noise_models=rs.noise_models, run_seeds=rs.run_seeds)
    return attribution_from(model, labels, res, runs=runs, seed=seed)
