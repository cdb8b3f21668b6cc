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

The bound (:func:`inertia_cli.ins.bound.scenario_bound`) is computed from the scenario's own
noise model (with per-run models: the nominal model of the scenario, which is also the one the
Kalman aligner is designed with); every aligner's channels get a verdict against it
(:mod:`inertia_cli.ins.verdict`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from collections.abc import Sequence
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
           "resolve_seed", "white_gyro_n"]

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


def check_alignment_size(sc: Scenario, *, extra_per_run_bytes: float = 0.0) -> None:
    """Refuse (:class:`~inertia_cli.errors.ResourceError`, exit 4), before any work, a simulation
    that cannot fit in memory: the time axis and one batch of working arrays, plus per run its
    decimated transients (float32, every :data:`HISTORY_STEP_S`) and results, held to the end.
    ``extra_per_run_bytes`` adds what a caller holds per run (a drawn noise model)."""
    from ..resources import check_memory

    n = sc.n_steps
    m = n // max(1, int(round(HISTORY_STEP_S / sc.dt_s))) + 1
    bytes_per_run = (n + 1) * (48 + 48 + 96)  # the batch's worst case (noisy), as simulate_alignment sizes it
    fixed = 8.0 * (n + 1) + min(sc.runs, max(1, int(_BATCH_BYTES // bytes_per_run))) * bytes_per_run
    per_run = _RUN_BYTES + len(sc.aligners) * 12.0 * m + extra_per_run_bytes
    check_memory(f"alignment simulation of {sc.runs:,} run{'' if sc.runs == 1 else 's'} of {n + 1:,} steps ({sc.t_max_s:g} s at "
                 f"{sc.sample_rate_hz:g} Hz)", per_item_bytes=per_run, items=sc.runs, item="run",
                 fixed_bytes=fixed, remedy="lower the simulation rate or the simulated time")


def resolve_seed(sc: Scenario, seed: int | None, rng: np.random.Generator | None) -> int:
    """The root seed of a simulation: ``seed``, else the scenario's, else drawn (from ``rng`` if
    given, else from OS entropy)."""
    if seed is None:
        seed = sc.seed
    if seed is None:
        seed = int(rng.integers(0, 2**63)) if rng is not None else int(np.random.SeedSequence().entropy % (2**63))
    return int(seed)


def simulate_alignment(
    scenario: Scenario,
    *,
    seed: int | None = None,
    rng: np.random.Generator | None = None,
    progress: _Advance | None = None,
    noise_models: Sequence[Any] | None = None,
    run_seeds: Sequence[np.random.SeedSequence] | None = None,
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
        Advanced by the number of runs finished.
    noise_models : sequence of NoiseModel, optional
        One model per run (length ``scenario.runs``): run r's sensor noise is synthesized from
        ``noise_models[r]`` instead of the scenario's noise (``scenario.noise.include_model_bias``
        still applies). Run r equals run r of a single-model call with ``noise_models[r]`` and
        the same seed. The information limit then uses the RMS over runs of the east gyro N.
    run_seeds : sequence of numpy.random.SeedSequence, optional
        Run r's stream (instead of ``SeedSequence(seed).spawn(runs)[r]``): several Monte Carlo
        sets that share seeds run as one vectorised simulation (``lot.predict``'s attribution).

    Returns
    -------
    AlignmentResult
    """
    sc = scenario
    seed = resolve_seed(sc, seed, rng)
    check_alignment_size(sc)
    site = sc.site
    n = sc.n_steps
    dt = sc.dt_s
    time_s = np.arange(n + 1) * dt
    stride = max(1, int(round(HISTORY_STEP_S / dt)))
    if run_seeds is not None:
        run_ss = list(run_seeds)
        if len(run_ss) != sc.runs:
            raise UsageError(f"run_seeds: expected one SeedSequence per run ({sc.runs}), got {len(run_ss)}")
    else:
        run_ss = np.random.SeedSequence(seed).spawn(sc.runs)
    if noise_models is not None:
        noise_models = list(noise_models)
        if len(noise_models) != sc.runs:
            raise UsageError(f"noise_models: expected one model per run ({sc.runs}), got {len(noise_models)}")
        if not all(hasattr(m, "channels") for m in noise_models):
            raise UsageError("noise_models: expected a sequence of NoiseModel")
    noisy = sc.noise.kind != "none" or noise_models is not None
    bytes_per_run = (n + 1) * (48 + 48 + (48 + 48 if noisy else 0))
    batch = max(1, min(sc.runs, int(_BATCH_BYTES // bytes_per_run)))
    n_cyc = max_cycles(sc.optimization, sc.t_max_s)
    err_model, cov, bound = scenario_bound(sc) if "kalman" in sc.aligners else (None, None, None)
    parts: dict[str, list[tuple[Array, ...]]] = {a: [] for a in sc.aligners}
    extras: dict[str, dict[str, list[Array]]] = {"two-stage": {"stage2_start_s": []},
                                                 "optimization": {"declared_s": [], "heading_phase_s": []},
                                                 "kalman": {"nees": []}}
    for b0 in range(0, sc.runs, batch):
        ss = run_ss[b0 : b0 + batch]
        r = len(ss)
        streams = [s.spawn(2) for s in ss]
        gyro_n = accel_n = None
        if noisy:
            gyro_n = np.empty((n, r, 3))
            accel_n = np.empty((n, r, 3))
            for i, (noise_ss, _) in enumerate(streams):
                model = noise_models[b0 + i] if noise_models is not None else None
                gyro_n[:, i], accel_n[:, i] = _run_noise(sc, np.random.default_rng(noise_ss), n, model)
        c0 = np.broadcast_to(dcm_from_angles(np.asarray(sc.initial_rad)), (r, 3, 3)).copy()
        if "two-stage" in parts:
            tr = run_two_stage(c0, site, sc.sensors, sc.two_stage, dt_s=dt, n_steps=n,
                               gyro_noise_rad_s=gyro_n, accel_noise_m_s2=accel_n)
            parts["two-stage"].append(_metrics(time_s, tr.angles_rad, sc, stride))
            extras["two-stage"]["stage2_start_s"].append(tr.handover_s)
            del tr
        if "optimization" in parts:
            ue = np.stack([np.random.default_rng(a_ss).standard_normal((n_cyc, 3)) for _, a_ss in streams])
            to = run_optimization(c0, site, sc.sensors, sc.optimization, dt_s=dt, n_steps=n,
                                  gyro_noise_rad_s=gyro_n, accel_noise_m_s2=accel_n, actuator_unit_errors=ue)
            parts["optimization"].append(_metrics(time_s, to.angles_rad, sc, stride))
            extras["optimization"]["declared_s"].append(to.declared_s)
            extras["optimization"]["heading_phase_s"].append(to.heading_phase_s)
            del to
        if "kalman" in parts:
            assert err_model is not None and cov is not None
            tk = run_kalman(c0, site, sc.sensors, sc.kalman, err_model, cov, dt_s=dt, n_steps=n,
                            gyro_noise_rad_s=gyro_n, accel_noise_m_s2=accel_n)
            parts["kalman"].append(_metrics(time_s, tk.angles_rad, sc, stride))
            extras["kalman"]["nees"].append(tk.nees)
            del tk
        if progress is not None:
            progress.advance(r)
    aligners: dict[str, AlignerResult] = {}
    for name, lst in parts.items():
        cols = [np.concatenate([p[k] for p in lst]) for k in range(7)]
        aligners[name] = AlignerResult(
            name=name, t_align_s=cols[0], censored=cols[1], final_error_rad=cols[2], window_mean_rad=cols[3],
            window_std_rad=cols[4], history_rad=cols[5],
            extra={k: np.concatenate(v) for k, v in extras[name].items()}, stuck=cols[6],
        )
    return AlignmentResult(scenario=sc, seed=int(seed), aligners=aligners, history_time_s=time_s[::stride],
                           white_gyro_n_rad_rt_s=white_gyro_n(sc, noise_models), _bound=bound)
