"""Monte Carlo driver: scenario -> noise -> aligners -> metrics, bound, verdicts -> :class:`AlignmentResult`.

Runs are vectorised in batches (loop over time, vectorise over runs). Every run r has its own
stream ``SeedSequence(seed).spawn(runs)[r]``, split into a sensor-noise stream and an
actuator stream; the same noise realisation drives both aligners of a run (common random
numbers), so the paired comparison has low variance and results do not depend on the batch
size.

Per-run noise models (``noise_models=``, one NoiseModel per run) replace the scenario's noise:
run r's sensor noise is :func:`~inertia_cli.noise.synth.synthesize_channel` of run r's model
on run r's own noise stream, exactly as the single-model path synthesizes it (which already
synthesizes run by run), so run r of a per-run call equals run r of a single-model call with
model r and the same seed, bit for bit, and the aligners stay one vectorised walk over all runs.

Other Monte Carlo sets of the same scenario can ride in the same walk (``ride_along``, a
:class:`RunSet`: ``lot.predict``'s attribution re-runs): every set is cut into the batches a
simulation of its own would use, and consecutive batches share one vectorised walk up to
:data:`_WALK_BYTES` (the walk's cost is mostly per time step), so no set's numbers change.

The bound (:func:`inertia_cli.ins.bound.scenario_bound`) is computed from the scenario's own
noise model (with per-run models: the nominal model of the scenario, which is also the one the
Kalman aligner is designed with); every aligner's channels get a verdict against it
(:mod:`inertia_cli.ins.verdict`).
"""

from __future__ import annotations

import copy
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from collections.abc import Iterator, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import UsageError
from ..units import RAD_TO_DEG
from .earth import Site
from .bound import ALIGNER_INFORMATION, AlignmentBound, scenario_bound
from .kalman import run_kalman
from .metrics import TimeSummary, alignment_times, heading_information_limit_rad, summarize_times, total_std, window_stats
from .optimization import max_cycles, run_optimization
from .rotation import dcm_from_angles
from .scenario import Scenario
from .two_stage import run_two_stage
from .verdict import aligner_verdict, stuck_runs

__all__ = ["simulate_alignment", "check_alignment_size", "AlignmentResult", "AlignerResult", "CHANNELS", "SCHEMA",
           "resolve_seed", "white_gyro_n", "RunSet", "ride_along_result"]

Array = NDArray[np.float64]
SCHEMA = "inertia.alignment/1"
#: Channel names in array order (index 0 = pitch about East, 1 = roll about North, 2 = heading).
CHANNELS: tuple[str, str, str] = ("pitch", "roll", "heading")
_JSON_ORDER = ("roll", "pitch", "heading")
_SENSOR_CHANNELS = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")
#: Decimation of the stored transients (for plots) [s].
HISTORY_STEP_S = 1.0
#: Target memory per batch [bytes] (noise + histories).
_BATCH_BYTES = 4.0e8
#: Target memory of one walk when other run sets ride along (``ride_along``) [bytes]: their
#: batches join a walk up to this size (the per-step cost of a walk is mostly fixed).
_WALK_BYTES = 8.0e8


class _Advance(Protocol):
    def advance(self, k: int = 1) -> None: ...


@dataclass(frozen=True)
class AlignerResult:
    """Per-run outcomes of one aligner (arrays over runs; channel axis = :data:`CHANNELS`)."""

    name: str
    t_align_s: Array  # (runs, 3), censored runs at T_end
    censored: NDArray[np.bool_]  # (runs, 3), stuck runs included
    final_error_rad: Array  # (runs, 3)
    window_mean_rad: Array  # (runs, 3)
    window_std_rad: Array  # (runs, 3)
    history_rad: NDArray[np.float32]  # (runs, m, 3) decimated transients
    extra: dict[str, Array] = field(default_factory=dict)  # e.g. stage2_start_s (runs,)
    stuck: NDArray[np.bool_] | None = None  # (runs, 3) never left the initial error (counted as censored)

    @property
    def runs(self) -> int:
        return int(self.t_align_s.shape[0])

    def time_summary(self, channel: str) -> TimeSummary:
        i = CHANNELS.index(channel)
        return summarize_times(self.t_align_s[:, i], self.censored[:, i])

    def heading_time_from_stage2(self) -> TimeSummary | None:
        """Two-stage heading time counted from the start of gyrocompassing."""
        start = self.extra.get("stage2_start_s")
        if start is None:
            return None
        t = np.where(np.isfinite(start), np.maximum(self.t_align_s[:, 2] - start, 0.0), self.t_align_s[:, 2])
        return summarize_times(t, self.censored[:, 2])

    def subset(self, runs: slice) -> "AlignerResult":
        """The same aligner's outcomes for a slice of the runs (every per-run array sliced)."""
        return AlignerResult(name=self.name, t_align_s=self.t_align_s[runs], censored=self.censored[runs],
                             final_error_rad=self.final_error_rad[runs], window_mean_rad=self.window_mean_rad[runs],
                             window_std_rad=self.window_std_rad[runs], history_rad=self.history_rad[runs],
                             extra={k: v[runs] for k, v in self.extra.items()},
                             stuck=None if self.stuck is None else self.stuck[runs])

    def steady_std_rad(self) -> Array:
        return total_std(self.window_mean_rad, self.window_std_rad)

    def ensemble_std_rad(self, history_time_s: Array, t_s: Array) -> Array:
        """Ensemble std over runs (ddof 1) of the error at the times ``t_s`` (nearest stored
        sample of the 1-s history); shape (len(t_s), 3). NaN for a single run."""
        idx = np.clip(np.searchsorted(history_time_s, t_s), 0, history_time_s.size - 1)
        h = self.history_rad[:, idx, :].astype(float)
        if h.shape[0] < 2:
            return np.full((len(idx), 3), np.nan)
        return h.std(axis=0, ddof=1)

    def final_rms_rad(self) -> Array:
        """RMS over runs of the final error against the truth, per channel (3,) [rad]."""
        return np.sqrt(np.mean(self.final_error_rad**2, axis=0))

    def verdicts(self, bound: AlignmentBound | None, tolerance_rad: float, confidence: float) -> dict[str, dict[str, Any]]:
        """Per channel the verdict dict of :func:`inertia_cli.ins.verdict.aligner_verdict`."""
        rms = self.final_rms_rad()
        stuck = self.stuck if self.stuck is not None else np.zeros_like(self.censored)
        return {ch: aligner_verdict(ch, self.time_summary(ch), int(stuck[:, i].sum()), float(rms[i]), bound,
                                    tolerance_rad, confidence) for i, ch in enumerate(CHANNELS)}

    def to_dict(self, window_s: tuple[float, float], history_time_s: Array | None = None,
                verdicts: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
        chans: dict[str, Any] = {}
        t_star = None
        if history_time_s is not None:
            t_end = float(history_time_s[-1])
            t_star = np.array([t for t in (300.0, 600.0) if t < t_end] + [t_end])
            ens = self.ensemble_std_rad(history_time_s, t_star)
        sstd = self.steady_std_rad()
        n = self.runs
        for name in _JSON_ORDER:
            i = CHANNELS.index(name)
            ts = self.time_summary(name)
            fe = self.final_error_rad[:, i]
            entry: dict[str, Any] = {
                "alignment_time_s": _time_dict(ts),
                "final_error_deg": {
                    "mean": float(fe.mean()) * RAD_TO_DEG,
                    "std": float(fe.std(ddof=1)) * RAD_TO_DEG if n > 1 else None,
                    "rms": float(np.sqrt(np.mean(fe**2))) * RAD_TO_DEG,
                },
                "steady_state_deg": {
                    "window_s": list(window_s),
                    "mean": float(self.window_mean_rad[:, i].mean()) * RAD_TO_DEG,
                    "std": float(sstd[i]) * RAD_TO_DEG,
                },
            }
            if t_star is not None:
                entry["ensemble_std_deg"] = {"t_s": t_star.tolist(),
                                             "std": [None if not np.isfinite(v) else float(v) * RAD_TO_DEG for v in ens[:, i]]}
            if name == "heading" and "stage2_start_s" in self.extra:
                entry["alignment_time_from_stage2_s"] = _time_dict(self.heading_time_from_stage2())  # type: ignore[arg-type]
            if self.stuck is not None:
                entry["stuck"] = int(self.stuck[:, i].sum())
            if verdicts is not None:
                entry.update(verdicts[name])
            chans[name] = entry
        out: dict[str, Any] = {"channels": chans, "runs": n}
        for key, arr in self.extra.items():
            if key == "nees":  # Kalman consistency at t_max: mean over runs, 95 % band of the mean for 3 dof
                half = 1.96 * float(np.sqrt(6.0 / n))
                out["nees_t_max"] = {"mean": float(arr.mean()), "band95": [3.0 - half, 3.0 + half], "dof": 3}
                continue
            finite = arr[np.isfinite(arr)]
            out[key] = {"median": float(np.median(finite)) if finite.size else None, "never": int(arr.size - finite.size)}
        return out


def _time_dict(ts: TimeSummary) -> dict[str, Any]:
    return {
        "median": ts.median_s,
        "p95": ts.p95_s,
        "ci95_median": list(ts.ci95_median_s),
        "ci95_p95": list(ts.ci95_p95_s),
        "censored": ts.censored,
        "median_censored": ts.median_censored,
        "p95_censored": ts.p95_censored,
    }


@dataclass(frozen=True)
class AlignmentResult:
    """Outcome of :func:`simulate_alignment`; :meth:`to_dict` gives ``inertia.alignment/1``."""

    scenario: Scenario
    seed: int
    aligners: dict[str, AlignerResult]
    history_time_s: Array
    white_gyro_n_rad_rt_s: float
    _bound: AlignmentBound | None = field(default=None, repr=False, compare=False)
    #: The optimistic end of the range (:func:`inertia_cli.ins.unseen.unseen_range`), if computed.
    unseen: Any = field(default=None, repr=False, compare=False)
    #: The Monte Carlo attribution of the heading error (``inertia_cli.lot.predict.heading_contributions``).
    contributions: dict[str, Any] | None = field(default=None, repr=False, compare=False)
    #: The result of a :class:`RunSet` that rode in this simulation's walk (``ride_along``).
    ride_along: Any = field(default=None, repr=False, compare=False)

    def annotated(self, *, unseen: Any = None, contributions: dict[str, Any] | None = None) -> "AlignmentResult":
        """A copy carrying the optimistic range and / or the Monte Carlo attribution, which
        :meth:`to_dict` then adds (the bound is shared, not recomputed)."""
        from dataclasses import replace

        out = replace(self, unseen=unseen if unseen is not None else self.unseen,
                      contributions=contributions if contributions is not None else self.contributions)
        object.__setattr__(out, "_bound", self._bound)
        return out

    @property
    def bound(self) -> AlignmentBound:
        """The bound of the torqued platform (two-stage and Kalman aligners;
        :func:`inertia_cli.ins.bound.scenario_bound`), computed on first use (a simulation that
        only reads final errors never pays for it)."""
        if self._bound is None:
            object.__setattr__(self, "_bound", scenario_bound(self.scenario)[2])
        return self._bound  # type: ignore[return-value]

    def bound_for(self, aligner: str) -> AlignmentBound:
        """The bound of the aligner's information set: geo-held (gyros read) for the
        optimization aligner, torqued for the others."""
        info = ALIGNER_INFORMATION.get(aligner, "torqued")
        return self.bound if info == "torqued" else scenario_bound(self.scenario, info)[2]

    def information_limit(self) -> dict[str, Any]:
        """Heading information limit N / (Omega cos L sqrt(t)) against each aligner's steady std."""
        sc = self.scenario
        n = self.white_gyro_n_rad_rt_s
        w0, w1 = sc.window_s
        t_mid = 0.5 * (w0 + w1)
        out: dict[str, Any] = {
            "formula": "sigma_psi(t) = N / (Omega cos L sqrt(t)), N the white (ARW) coefficient of the east gyro",
            "special_case": "white gyro noise only: not a bound once the noise is coloured (see 'bound')",
            "gyro_white_n_rad_rt_s": n,
            "heading_std_deg_at_t_max": float(heading_information_limit_rad(n, sc.lat_rad, sc.t_max_s)) * RAD_TO_DEG if n > 0 else None,
            "aligners": {},
        }
        for name, res in self.aligners.items():
            start = res.extra.get("stage2_start_s")
            t0 = float(np.median(start[np.isfinite(start)])) if start is not None and np.isfinite(start).any() else 0.0
            t_eff = max(t_mid - t0, sc.dt_s)
            achieved = float(res.steady_std_rad()[2])
            rms = float(res.final_rms_rad()[2])
            limit = float(heading_information_limit_rad(n, sc.lat_rad, t_eff)) if n > 0 else None
            eq_t = (n / (achieved * sc.site.omega_n)) ** 2 if (n > 0 and achieved > 0) else None
            out["aligners"][name] = {
                "gyrocompassing_time_s": t_eff,
                "limit_deg": None if limit is None else limit * RAD_TO_DEG,
                "achieved_std_deg": achieved * RAD_TO_DEG,
                "achieved_rms_deg": rms * RAD_TO_DEG,
                "ratio": None if not limit else achieved / limit,
                "ratio_rms": None if not limit else rms / limit,
                "equivalent_averaging_time_s": eq_t,
            }
        return out

    def to_dict(self) -> dict[str, Any]:
        sc = self.scenario
        out: dict[str, Any] = {
            "schema": SCHEMA,
            "scenario": {**sc.to_dict(), "seed": self.seed},
            "aligners": {name: res.to_dict(sc.window_s, self.history_time_s,
                                           res.verdicts(self.bound_for(name), sc.tolerance_rad, sc.confidence))
                         for name, res in self.aligners.items()},
            "information_limit": self.information_limit(),
        }
        out["bound"] = self.bound.to_dict()
        if "optimization" in self.aligners:  # the optimization aligner reads its gyros: its own bound
            out["bound_geo_held"] = self.bound_for("optimization").to_dict()
        warnings = model_warnings(sc)
        if warnings:
            out["warnings"] = warnings
        if self.contributions is not None:
            from .verdict import attach_mc_attribution

            attach_mc_attribution(out, self.contributions)
        if self.unseen is not None:
            from .unseen import apply_unseen

            apply_unseen(out, self.unseen)
        return out


def model_warnings(sc: Scenario) -> list[str]:
    """What the first screen must say about the noise model itself: a POOR fit of the measured
    Allan deviation (``docs/fit.md``, adequacy) on any channel."""
    nz = sc.noise
    if nz.kind != "model" or nz.model is None:
        return []
    poor = [n for n, c in nz.model.channels.items() if getattr(c, "verdict", None) == "poor"]
    if not poor:
        return []
    return [f"the noise model is a POOR fit of the measured Allan deviation on {', '.join(sorted(set(poor)))} "
            "(model.json channels.<ch>.adequacy says why): every verdict below inherits that misfit"]


# ----------------------------------------------------------------------------------------
def white_gyro_n(sc: Scenario, noise_models: Sequence[Any] | None = None) -> float:
    """The east gyro's white coefficient N of the information limit [rad/sqrt(s)] (RMS over per-run models)."""
    if noise_models is not None:
        # RMS over runs: the pooled white-noise heading variance is linear in N^2
        n_r = [float(m.channels["gyro_x"].value("N")) if "gyro_x" in m.channels else 0.0 for m in noise_models]
        return float(np.sqrt(np.mean(np.square(n_r))))
    nz = sc.noise
    if nz.kind == "color" and nz.color == "white":
        from ..noise.synth import color_coefficients  # the synthesizer's own level -> N relation

        return color_coefficients("white", nz.level * nz.gyro_level_rad_s, sc.sample_rate_hz)["N"]
    if nz.kind == "model":
        ch = nz.model.channels.get("gyro_x")
        return float(ch.value("N")) if ch is not None else 0.0
    return 0.0


def _run_noise(sc: Scenario, rng: np.random.Generator, n: int, model: Any = None) -> tuple[Array, Array]:
    """Noise of one run: gyro (n, 3) [rad/s], accel (n, 3) [m/s^2] (six independent series).

    ``model`` (a NoiseModel) replaces the scenario's noise for this run (per-run models)."""
    nz = sc.noise
    if model is not None:
        from dataclasses import replace

        nz = replace(nz, kind="model", model=model)
    fs = sc.sample_rate_hz
    gyro = np.zeros((n, 3))
    accel = np.zeros((n, 3))
    if nz.kind == "color":
        from ..noise.synth import color_noise

        for i in range(3):
            gyro[:, i] = color_noise(nz.color, n, fs, nz.level * nz.gyro_level_rad_s, rng=rng)
        for i in range(3):
            accel[:, i] = color_noise(nz.color, n, fs, nz.level * nz.accel_level_m_s2, rng=rng)
    elif nz.kind == "model":
        from ..noise.synth import synthesize_channel

        for j, name in enumerate(_SENSOR_CHANNELS):
            ch = nz.model.channels.get(name)
            if ch is None:
                continue
            series = synthesize_channel(ch, n, fs, rng=rng, include_bias=nz.include_model_bias)
            (gyro if j < 3 else accel)[:, j % 3] = series
    return gyro, accel


def _metrics(time_s: Array, ang: Array, sc: Scenario, stride: int) -> tuple[Array, ...]:
    t_a, cens = alignment_times(time_s, ang, sc.tolerance_rad)
    stuck = stuck_runs(ang[:, 0, :], ang[:, -1, :], sc.tolerance_rad)
    cens = cens | stuck  # a run that never left its initial error is not aligned
    t_a = np.where(stuck, time_s[-1], t_a)
    m, s = window_stats(time_s, ang, sc.window_s)
    return t_a, cens, ang[:, -1, :].copy(), m, s, ang[:, ::stride, :].astype(np.float32), stuck


#: Memory held per run until the end besides the transients [bytes]: the run's SeedSequence
#: (about 380 B) and per aligner its times, flags, final / window errors and extras.
_RUN_BYTES = 400 + 2 * 150


def check_alignment_size(sc: Scenario, *, extra_per_run_bytes: float = 0.0, ride_along_runs: int = 0) -> None:
    """Refuse (:class:`~inertia_cli.errors.ResourceError`, exit 4), before any work, a simulation
    that cannot fit in memory: the time axis and one batch of working arrays (one walk of
    :data:`_WALK_BYTES` when ``ride_along_runs`` more runs ride along), plus per run its
    decimated transients (float32, every :data:`HISTORY_STEP_S`) and results, held to the end.
    ``extra_per_run_bytes`` adds what a caller holds per run (a drawn noise model)."""
    from ..resources import check_memory

    n = sc.n_steps
    m = n // max(1, int(round(HISTORY_STEP_S / sc.dt_s))) + 1
    bytes_per_run = _bytes_per_run(sc, True)  # the batch's worst case (noisy), as simulate_alignment sizes it
    runs = sc.runs + int(ride_along_runs)
    walk = _BATCH_BYTES if not ride_along_runs else _WALK_BYTES
    fixed = 8.0 * (n + 1) + min(runs, max(1, int(walk // bytes_per_run))) * bytes_per_run
    per_run = _RUN_BYTES + len(sc.aligners) * 12.0 * m + extra_per_run_bytes
    check_memory(f"alignment simulation of {runs:,} run{'' if runs == 1 else 's'} of {n + 1:,} steps ({sc.t_max_s:g} s at "
                 f"{sc.sample_rate_hz:g} Hz)", per_item_bytes=per_run, items=runs, item="run",
                 fixed_bytes=fixed, remedy="lower the simulation rate or the simulated time")


def resolve_seed(sc: Scenario, seed: int | None, rng: np.random.Generator | None) -> int:
    """The root seed of a simulation: ``seed``, else the scenario's, else drawn (from ``rng`` if
    given, else from OS entropy)."""
    if seed is None:
        seed = sc.seed
    if seed is None:
        seed = int(rng.integers(0, 2**63)) if rng is not None else int(np.random.SeedSequence().entropy % (2**63))
    return int(seed)


@dataclass(frozen=True)
class RunSet:
    """A Monte Carlo set of the same scenario that rides in another simulation's vectorised walk
    (``simulate_alignment(ride_along=...)``): its root seed, one noise model per run and one
    stream per run. Its runs are batched as a simulation of their own, so each has the numbers
    of ``simulate_alignment(replace(scenario, runs=len(run_seeds)), seed=seed,
    noise_models=noise_models, run_seeds=run_seeds)``, bit for bit (``lot.predict``'s heading
    attribution)."""

    seed: int
    noise_models: Sequence[Any]
    run_seeds: Sequence[np.random.SeedSequence]

    @property
    def runs(self) -> int:
        return len(self.run_seeds)


@dataclass
class _Set:
    """One simulation of a walk: its streams, per-run models (None entries: the scenario's
    noise) and the weight of its runs in the progress count."""

    run_ss: list[np.random.SeedSequence]
    models: list[Any] | None
    weight: float = 1.0


def _check_models(noise_models: Sequence[Any] | None, runs: int) -> list[Any] | None:
    if noise_models is None:
        return None
    models = list(noise_models)
    if len(models) != runs:
        raise UsageError(f"noise_models: expected one model per run ({runs}), got {len(models)}")
    if not all(hasattr(m, "channels") for m in models):
        raise UsageError("noise_models: expected a sequence of NoiseModel")
    return models


def _bytes_per_run(sc: Scenario, noisy: bool) -> int:
    return (sc.n_steps + 1) * (48 + 48 + (48 + 48 if noisy else 0))


def _walk_runs(sc: Scenario, noisy: bool) -> int:
    """Most runs walked together when run sets ride along (:data:`_WALK_BYTES`)."""
    return max(1, int(_WALK_BYTES // _bytes_per_run(sc, noisy)))


def simulate_alignment(
    scenario: Scenario,
    *,
    seed: int | None = None,
    rng: np.random.Generator | None = None,
    progress: _Advance | None = None,
    noise_models: Sequence[Any] | None = None,
    run_seeds: Sequence[np.random.SeedSequence] | None = None,
    ride_along: RunSet | None = None,
    progress_runs: int | None = None,
) -> AlignmentResult:
    """Simulate the scenario's aligners over ``scenario.runs`` Monte Carlo runs.

    Parameters
    ----------
    scenario : Scenario
    seed : int, optional
        Root seed (overrides ``scenario.seed``). Without any seed a fresh one is drawn (from
        ``rng`` if given, else from OS entropy) and reported in the result.
    rng : numpy.random.Generator, optional
        Used only to draw the root seed when no seed is given.
    progress : object with ``advance(k)``, optional
        Advanced by the number of runs finished (the riding set's included).
    noise_models : sequence of NoiseModel, optional
        One model per run (length ``scenario.runs``): run r's sensor noise is synthesized from
        ``noise_models[r]`` instead of the scenario's noise (``scenario.noise.include_model_bias``
        still applies). Run r equals run r of a single-model call with ``noise_models[r]`` and
        the same seed. The information limit then uses the RMS over runs of the east gyro N.
    run_seeds : sequence of numpy.random.SeedSequence, optional
        Run r's stream (instead of ``SeedSequence(seed).spawn(runs)[r]``): several Monte Carlo
        sets that share seeds run as one vectorised simulation (``lot.predict``'s attribution).
    ride_along : RunSet, optional
        Another Monte Carlo set of the same scenario walked with these runs (the walk's cost is
        mostly per time step); its result is the returned result's ``ride_along``, and neither
        set's numbers change (:class:`RunSet`).
    progress_runs : int, optional
        Count the scenario's runs as this many in ``progress`` (the optimistic runs of
        :func:`~inertia_cli.ins.unseen.simulate_with_range` ride uncounted); default all.

    Returns
    -------
    AlignmentResult
    """
    sc = scenario
    seed = resolve_seed(sc, seed, rng)
    check_alignment_size(sc, ride_along_runs=0 if ride_along is None else ride_along.runs)
    if run_seeds is not None:
        run_ss = list(run_seeds)
        if len(run_ss) != sc.runs:
            raise UsageError(f"run_seeds: expected one SeedSequence per run ({sc.runs}), got {len(run_ss)}")
    else:
        run_ss = np.random.SeedSequence(seed).spawn(sc.runs)
    models = _check_models(noise_models, sc.runs)
    sets = [_Set(run_ss, models, 1.0 if progress_runs is None else progress_runs / max(sc.runs, 1))]
    if ride_along is not None:
        sets.append(_Set(list(ride_along.run_seeds), _check_models(ride_along.noise_models, ride_along.runs)))
    out, history_time_s, bound = _walk(sc, sets, progress)
    result = AlignmentResult(scenario=sc, seed=int(seed), aligners=out[0], history_time_s=history_time_s,
                             white_gyro_n_rad_rt_s=white_gyro_n(sc, models), _bound=bound)
    if ride_along is not None:
        object.__setattr__(result, "ride_along", ride_along_result(sc, ride_along, out[1], history_time_s))
    return result


def ride_along_result(sc: Scenario, ride: RunSet, aligners: dict[str, AlignerResult],
                      history_time_s: Array) -> AlignmentResult:
    """The :class:`AlignmentResult` of a riding set (its bound computed on first use)."""
    from dataclasses import replace

    sc_r = replace(sc, runs=ride.runs)
    return AlignmentResult(scenario=sc_r, seed=int(ride.seed), aligners=aligners, history_time_s=history_time_s,
                           white_gyro_n_rad_rt_s=white_gyro_n(sc_r, list(ride.noise_models)))


#: A :class:`~inertia_cli.helper.Helper` while :func:`side_walks` is active (``predict``).
_SIDE: Any = None


@contextmanager
def side_walks(helper: Any) -> Iterator[None]:
    """While active, a walk of the paper's two aligners (``aligner = "both"``) hands the
    optimization aligner's walk to ``helper`` (a second core) and walks the two-stage aligner
    itself. Both aligners read the same per-run streams (noise from the first child of each run's
    stream, the optimization actuator errors from the second) and the same batches, so every
    number is the one of the joint walk, bit for bit (``tests/lot/test_predict_pin.py``); the
    helper regenerates the noise from the streams instead of receiving it."""
    global _SIDE
    prev, _SIDE = _SIDE, helper
    try:
        yield
    finally:
        _SIDE = prev


def _walk_side(sc: Scenario, sets: Sequence[_Set]) -> list[dict[str, AlignerResult]]:
    """The aligner results of :func:`_walk` (no progress): the helper's half of a split walk."""
    return _walk(sc, sets, None)[0]


def _walk(sc: Scenario, sets: Sequence[_Set], progress: _Advance | None
          ) -> tuple[list[dict[str, AlignerResult]], Array, AlignmentBound | None]:
    """Walk the aligners over the runs of every set: each set is cut into the batches a
    simulation of its own would use (:data:`_BATCH_BYTES`), and consecutive batches share one
    vectorised walk while it stays within :data:`_WALK_BYTES` (one set: its batches, as
    always). Returns per set its aligners' results, the history time axis and the bound (when
    the Kalman aligner needed it)."""
    side, order = None, sc.aligners
    if _SIDE is not None and sc.aligner == "both":  # the optimization aligner walks on the helper
        # the runs' streams as they are now: spawning their children below advances them, and the
        # helper's half (or its in-process fallback, run after this walk) must spawn the same ones
        pristine = [replace(st, run_ss=copy.deepcopy(st.run_ss)) for st in sets]
        side = _SIDE.submit(_walk_side, replace(sc, aligner="optimization"), pristine)
        sc = replace(sc, aligner="two-stage")
    site = sc.site
    n = sc.n_steps
    dt = sc.dt_s
    time_s = np.arange(n + 1) * dt
    stride = max(1, int(round(HISTORY_STEP_S / dt)))
    noisy = [sc.noise.kind != "none" or st.models is not None for st in sets]
    # (set, first run, runs) of every batch, in order: a set's batches are those of its own call
    batches = []
    for j, st in enumerate(sets):
        size = max(1, min(len(st.run_ss), int(_BATCH_BYTES // _bytes_per_run(sc, noisy[j]))))
        batches += [(j, b0, min(size, len(st.run_ss) - b0)) for b0 in range(0, len(st.run_ss), size)]
    walks: list[list[tuple[int, int, int]]] = []
    cap = _walk_runs(sc, noisy[0]) if len(sets) > 1 and len(set(noisy)) == 1 else 0  # noisy and noiseless never share
    for b in batches:
        if walks and sum(x[2] for x in walks[-1]) + b[2] <= cap:
            walks[-1].append(b)
        else:
            walks.append([b])
    n_cyc = max_cycles(sc.optimization, sc.t_max_s)
    err_model, cov, bound = scenario_bound(sc) if "kalman" in sc.aligners else (None, None, None)
    parts: list[dict[str, list[tuple[Array, ...]]]] = [{a: [] for a in sc.aligners} for _ in sets]
    extras: list[dict[str, dict[str, list[Array]]]] = [
        {"two-stage": {"stage2_start_s": []}, "optimization": {"declared_s": [], "heading_phase_s": []},
         "kalman": {"nees": []}} for _ in sets]
    for walk in walks:
        ss: list[np.random.SeedSequence] = []
        mods: list[Any] = []
        for j, b0, rb in walk:
            ss += sets[j].run_ss[b0 : b0 + rb]
            models = sets[j].models
            mods += models[b0 : b0 + rb] if models is not None else [None] * rb
        # each batch is a group of the two-stage aligner's stage test (as in a walk of its own)
        groups = np.repeat(np.arange(len(walk)), [rb for _, _, rb in walk]) if len(walk) > 1 else None
        r = len(ss)
        streams = [s.spawn(2) for s in ss]
        gyro_n = accel_n = None
        if noisy[walk[0][0]]:
            gyro_n = np.empty((n, r, 3))
            accel_n = np.empty((n, r, 3))
            for i, (noise_ss, _) in enumerate(streams):
                gyro_n[:, i], accel_n[:, i] = _run_noise(sc, np.random.default_rng(noise_ss), n, mods[i])
        c0 = np.broadcast_to(dcm_from_angles(np.asarray(sc.initial_rad)), (r, 3, 3)).copy()
        got: dict[str, tuple[tuple[Array, ...], dict[str, Array]]] = {}
        if "two-stage" in sc.aligners:
            tr = run_two_stage(c0, site, sc.sensors, sc.two_stage, dt_s=dt, n_steps=n,
                               gyro_noise_rad_s=gyro_n, accel_noise_m_s2=accel_n, groups=groups)
            got["two-stage"] = (_metrics(time_s, tr.angles_rad, sc, stride), {"stage2_start_s": tr.handover_s})
            del tr
        if "optimization" in sc.aligners:
            ue = np.stack([np.random.default_rng(a_ss).standard_normal((n_cyc, 3)) for _, a_ss in streams])
            to = run_optimization(c0, site, sc.sensors, sc.optimization, dt_s=dt, n_steps=n,
                                  gyro_noise_rad_s=gyro_n, accel_noise_m_s2=accel_n, actuator_unit_errors=ue)
            got["optimization"] = (_metrics(time_s, to.angles_rad, sc, stride),
                                   {"declared_s": to.declared_s, "heading_phase_s": to.heading_phase_s})
            del to
        if "kalman" in sc.aligners:
            assert err_model is not None and cov is not None
            tk = run_kalman(c0, site, sc.sensors, sc.kalman, err_model, cov, dt_s=dt, n_steps=n,
                            gyro_noise_rad_s=gyro_n, accel_noise_m_s2=accel_n)
            got["kalman"] = (_metrics(time_s, tk.angles_rad, sc, stride), {"nees": tk.nees})
            del tk
        at = 0
        for j, _, rb in walk:  # hand every batch's rows back to its set
            sl = slice(at, at + rb)
            at += rb
            for name, (cols, ext) in got.items():
                parts[j][name].append(tuple(c[sl] for c in cols))
                for key, arr in ext.items():
                    extras[j][name][key].append(arr[sl])
            if progress is not None:
                progress.advance(rb * sets[j].weight)
    results = []
    for j in range(len(sets)):
        aligners: dict[str, AlignerResult] = {}
        for name, lst in parts[j].items():
            cols = [np.concatenate([p[k] for p in lst]) for k in range(7)]
            aligners[name] = AlignerResult(
                name=name, t_align_s=cols[0], censored=cols[1], final_error_rad=cols[2], window_mean_rad=cols[3],
                window_std_rad=cols[4], history_rad=cols[5],
                extra={k: np.concatenate(v) for k, v in extras[j][name].items()}, stuck=cols[6],
            )
        results.append(aligners)
    if side is not None:  # the helper's half (or, where it failed, the same call in-process)
        other = _SIDE.result(side)
        results = [{a: (mine[a] if a in mine else theirs[a]) for a in order} for mine, theirs in zip(results, other)]
    return results, time_s[::stride], bound
