"""Terms the record could not see: the range of verdicts the data allow (``docs/alignment.md``,
"Terms the record could not see").

A fitted noise model marks a term the record is too short (or too quiet) to see as
``upper-bound``: its value is the 95 % upper bound, and by default (``unseen = "bound"``) the
simulation and the bound use it there: conservative. When such a term drives a verdict, the
engineer must see the other end of the range too: the same prediction with the unseen terms set
to zero (``unseen = "zero"``, optimistic).

* **Bound rows**: the bound with the unseen terms at zero is one more covariance recursion per
  information set (a fraction of a second), so it is always computed.
* **Aligner rows**: an aligner's result with the unseen terms at zero needs a Monte Carlo:
  :func:`unseen_zero_runs` runs (a fifth of the main runs, 10 to 20) with the unseen terms at
  zero, which ride in the main Monte Carlo's vectorised walk (:func:`simulate_with_range`) on
  the main runs' first seeds (common random numbers) and, in ``predict``, the same coefficient
  draws of the fitted terms. The walk's cost is mostly per time step, so they add little. It is
  an estimate, labelled with its number of runs; its verdict uses the same rule.

A failing verdict is **driven by unseen terms** when it changes with them at zero (also from
``not achievable`` to ``not aligned``: the sensor limit came from them); the text names the
unseen terms of the bound's budget in that channel ("driven by unseen east gyro rate random
walk (gyro_x K) at its joint 95 % bound"). A failing verdict that stays with them at zero says so.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..units import RAD_TO_DEG
from .bound import ALIGNER_INFORMATION, CHANNELS, AlignmentBound, scenario_bound
from .verdict import classify

__all__ = ["drop_unseen", "unseen_codes", "UnseenRange", "simulate_with_range", "apply_unseen",
           "UNSEEN_ZERO_RUNS", "unseen_zero_runs"]

#: Monte Carlo runs of the aligners with the unseen terms at zero: a fifth of the main runs, at
#: least 10 and at most 20 (and never more than the main runs), so the optimistic end costs at
#: most about a fifth of the main Monte Carlo. The RMS of 20 runs has a relative standard error
#: of about 1 / sqrt(2 x 20) = 16 % (22 % for 10 runs): an estimate, and labelled as one.
UNSEEN_ZERO_RUNS = 20
UNSEEN_ZERO_MIN_RUNS = 10


def unseen_zero_runs(main_runs: int) -> int:
    """Runs of the optimistic Monte Carlo for a main Monte Carlo of ``main_runs`` runs."""
    return max(1, min(int(main_runs), UNSEEN_ZERO_RUNS, max(UNSEEN_ZERO_MIN_RUNS, int(main_runs) // 5)))


def drop_unseen(model: Any) -> tuple[Any, list[str]]:
    """``model`` with every ``upper-bound`` term set to zero (``unseen = "zero"``), and a note."""
    from ..noise.model import ChannelNoise, NoiseModel, Term

    chans, dropped = {}, set()
    for name, ch in model.channels.items():
        terms = {}
        for t, x in ch.terms.items():
            if x.status == "upper-bound":
                dropped.add(f"{ch.kind} {t}")
                x = Term(0.0, None, "absent", "not seen by the record; ignored (unseen = zero)")
            terms[t] = x
        chans[name] = ChannelNoise(ch.kind, terms, ch.gauss_markov, ch.bias, ch.fit)
    notes = [f"terms the record cannot see ({', '.join(sorted(dropped))}) are ignored (unseen = zero): "
             "the prediction is optimistic about them"] if dropped else []
    return NoiseModel(chans, model.sample_rate_hz, model.duration_s, model.source), notes


def unseen_codes(model: Any) -> list[str]:
    """The ``"<kind> <term>"`` codes of the model's upper-bound terms with a non-zero bound."""
    return sorted({f"{c.kind} {t}" for c in model.channels.values() for t, x in c.terms.items()
                   if x.status == "upper-bound" and x.value > 0})


@dataclass(frozen=True)
class UnseenRange:
    """The optimistic end of the range: bounds (per information set) and, when run, the
    aligners' Monte Carlo with the unseen terms at zero."""

    codes: tuple[str, ...]
    bounds: dict[str, AlignmentBound]
    result: Any = None  # AlignmentResult of the optimistic Monte Carlo, or None
    runs: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {"policy": "bound", "terms": list(self.codes),
                "zero": {"bound": "the bound recomputed with the unseen terms at zero (every channel)",
                         "aligners": (f"Monte Carlo of {self.runs} run(s) with the unseen terms at zero, in the "
                                      "same vectorised walk as the main runs (the Kalman aligner, designed from the "
                                      "optimistic model, apart), on their first seeds and, in predict, their "
                                      "coefficient draws: an estimate"
                                      if self.result is not None else "not simulated"),
                         "runs": self.runs if self.result is not None else 0}}


def _optimistic_scenario(sc: Any) -> Any:
    return replace(sc, noise=replace(sc.noise, model=drop_unseen(sc.noise.model)[0]))


def simulate_with_range(sc: Any, *, seed: int | None = None, rng: Any = None, progress: Any = None,
                        noise_models: Sequence[Any] | None = None,
                        zero_models: Callable[[int], Sequence[Any]] | None = None, ride_along: Any = None) -> Any:
    """:func:`~inertia_cli.ins.simulate.simulate_alignment` of ``sc`` and, when its noise model
    has terms the record could not see, the optimistic end of the range (module docstring), as
    the result's ``unseen`` (:meth:`~inertia_cli.ins.simulate.AlignmentResult.annotated`).

    The optimistic Monte Carlo (:func:`unseen_zero_runs` runs, the unseen terms at zero) rides
    in the same vectorised walk as the main one: its run r gets the main run r's stream and,
    with ``zero_models`` (``n -> the first n runs' models``, ``predict``'s paired draws), its
    model. Each run depends only on its own stream and model, so the main result is the one a
    call of ``simulate_alignment(sc, seed=seed, noise_models=noise_models)`` gives, bit for
    bit; the walk costs little more (it is vectorised over runs). The Kalman aligner is designed
    from its noise model, so its optimistic runs are a Kalman-only simulation of the optimistic
    model (its filter designed without the unseen terms, as ``--unseen zero`` would); every
    optimistic run is then run r of a plain simulation of the optimistic model (tested).
    ``ride_along`` (a :class:`~inertia_cli.ins.simulate.RunSet`, ``predict``'s attribution)
    joins the same walk as a simulation of its own; its result is the result's ``ride_along``.
    """
    from .simulate import AlignmentResult, resolve_seed, simulate_alignment, white_gyro_n

    model = sc.noise.model if sc.noise.kind == "model" else None
    codes = unseen_codes(model) if model is not None else []
    if not codes:
        return simulate_alignment(sc, seed=seed, rng=rng, progress=progress, noise_models=noise_models,
                                  ride_along=ride_along)
    seed = resolve_seed(sc, seed, rng)
    runs = sc.runs
    n = unseen_zero_runs(runs)
    opt_sc = replace(_optimistic_scenario(sc), runs=n)
    main_models = list(noise_models) if noise_models is not None else [model] * runs
    zero = list(zero_models(n)) if zero_models is not None else [opt_sc.noise.model] * n
    seeds = list(np.random.SeedSequence(seed).spawn(runs)) + list(np.random.SeedSequence(seed).spawn(n))
    both = simulate_alignment(replace(sc, runs=runs + n), seed=seed, noise_models=main_models + zero[:n],
                              run_seeds=seeds, progress=progress, progress_runs=runs, ride_along=ride_along)
    main_sl, opt_sl = slice(0, runs), slice(runs, runs + n)
    main = AlignmentResult(scenario=sc, seed=seed, aligners={k: a.subset(main_sl) for k, a in both.aligners.items()},
                           history_time_s=both.history_time_s, white_gyro_n_rad_rt_s=white_gyro_n(sc, noise_models),
                           _bound=both._bound, ride_along=both.ride_along)
    opt_aligners = {k: a.subset(opt_sl) for k, a in both.aligners.items()}
    if "kalman" in opt_aligners:  # the optimal aligner is designed from its model: the optimistic one, as --unseen zero
        kal = simulate_alignment(replace(opt_sc, aligner="kalman"), seed=seed, noise_models=zero[:n])
        opt_aligners["kalman"] = kal.aligners["kalman"]
    opt = AlignmentResult(scenario=opt_sc, seed=seed, aligners=opt_aligners, history_time_s=both.history_time_s,
                          white_gyro_n_rad_rt_s=white_gyro_n(opt_sc, zero[:n]))
    infos = sorted({ALIGNER_INFORMATION.get(a, "torqued") for a in main.aligners} | {"torqued"})
    bounds = {info: scenario_bound(opt_sc, info)[2] for info in infos}
    return main.annotated(unseen=UnseenRange(tuple(codes), bounds, opt, n))


def _names(bound_ch: dict[str, Any]) -> list[str]:
    """Names of the unseen terms that matter in one channel of a bound (share >= 5 %, at most 2)."""
    terms = [t for t in bound_ch.get("unseen_terms") or [] if (t.get("share") or 0) >= 0.05]
    return [f"{t['name']} ({t['source']})" for t in terms[:2]]


def _driven_text(names: list[str], codes: tuple[str, ...]) -> str:
    if names:
        return "driven by unseen " + " and ".join(names) + (" at its joint 95 % bound" if len(names) == 1
                                                           else " at their joint 95 % bounds")
    return f"driven by unseen terms ({', '.join(codes)}) at their joint 95 % bounds"


def apply_unseen(alignment: dict[str, Any], rng: UnseenRange) -> None:
    """Annotate an ``inertia.alignment/1`` dict in place with the optimistic end of the range.

    Adds the top-level ``unseen`` block; to every bound channel ``unseen_zero`` (``std_deg``,
    ``k_std_deg``, ``verdict``) and to every aligner channel ``unseen_zero`` (``verdict``,
    ``final_rms_deg``, ``aligned_fraction``, ``runs``; None where not simulated, with the
    optimistic bound of its information set); and ``driven_by_unseen`` (the words, or None) to
    every failing channel, also appended to its reason.
    """
    alignment["unseen"] = rng.to_dict()
    bound_dicts = {"torqued": alignment.get("bound"), "geo-held": alignment.get("bound_geo_held")}
    for info, bd in bound_dicts.items():
        if not bd or info not in rng.bounds:
            continue
        ob = rng.bounds[info]
        ok = ob.achievable()
        for i, ch in enumerate(CHANNELS):
            c = bd["channels"][ch]
            zero = {"std_deg": float(ob.final_std_rad[i]) * RAD_TO_DEG,
                    "k_std_deg": ob.k * float(ob.final_std_rad[i]) * RAD_TO_DEG,
                    "verdict": "achievable" if ok[i] else "not achievable"}
            c["unseen_zero"] = zero
            driven = None
            pct = f"{100 * ob.confidence:.0f} %"
            if c["verdict"] != "achievable" and zero["verdict"] != c["verdict"]:
                driven = _driven_text(_names(c), rng.codes)
                c["reason"] += (f". This verdict is {driven}: with them at zero (--unseen zero) an optimal aligner "
                                f"reaches {zero['k_std_deg']:.3g} deg at {pct} ({zero['verdict']})")
            elif c["verdict"] != "achievable" and _names(c):
                c["reason"] += (f". Also not achievable with the unseen terms at zero ({zero['k_std_deg']:.3g} deg at "
                                f"{pct})")
            c["driven_by_unseen"] = driven
    opt = rng.result
    opt_dict = None
    if opt is not None:  # the verdict words only: no budget of the optimistic bounds is needed
        conf = opt.scenario.confidence
        opt_dict = {}
        for name, a in opt.aligners.items():
            ok = rng.bounds[ALIGNER_INFORMATION.get(name, "torqued")].achievable()
            opt_dict[name] = {ch: dict(zip(("verdict", "limited_by", "aligned_fraction"),
                                           classify(a.time_summary(ch), conf, bool(ok[i]))))
                              for i, ch in enumerate(CHANNELS)}
    for name, a in alignment.get("aligners", {}).items():
        info = ALIGNER_INFORMATION.get(name, "torqued")
        bd = bound_dicts.get(info) or {}
        ob = rng.bounds.get(info)
        for i, ch in enumerate(CHANNELS):
            c = a["channels"][ch]
            zero: dict[str, Any] = {"verdict": None, "final_rms_deg": None, "aligned_fraction": None, "runs": 0,
                                    "bound_std_deg": None if ob is None else float(ob.final_std_rad[i]) * RAD_TO_DEG}
            if opt_dict is not None and name in opt_dict:
                v = opt_dict[name][ch]
                zero.update(verdict=v["verdict"], aligned_fraction=v["aligned_fraction"], runs=opt.aligners[name].runs,
                            final_rms_deg=float(opt.aligners[name].final_rms_rad()[i]) * RAD_TO_DEG)
            c["unseen_zero"] = zero
            driven = None
            bch = (bd.get("channels") or {}).get(ch) or {}
            if c.get("verdict") != "aligned" and zero["verdict"] is not None:
                with_zero = (f"with them at zero (--unseen zero) {zero['verdict']}, final RMS "
                             f"{zero['final_rms_deg']:.3g} deg ({zero['runs']}-run estimate)")
                if zero["verdict"] != c["verdict"]:
                    driven = _driven_text(_names(bch), rng.codes)
                    c["reason"] += f". This verdict is {driven}: {with_zero}"
                elif _names(bch):
                    c["reason"] += f". The same verdict {with_zero.replace('with them at zero', 'with the unseen terms at zero')}"
            c["driven_by_unseen"] = driven
