"""Alignment scenario: every input of a simulation, from defaults, a TOML file and overrides.

Defaults are the paper's set-up with noise off (initial errors pitch 4, roll 4, heading -4 deg;
tube +/- 0.05 deg; latitude 45 deg). Every TOML key is documented in ``docs/alignment.md``;
unknown keys or sections raise :class:`~inertia_cli.errors.InputDataError` (exit 3). Display
units appear only in key names (``lat_deg``, ``gyro_bias_deg_h``); the dataclasses hold SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..errors import InputDataError
from ..units import ARCMIN_TO_RAD, ARCSEC_TO_RAD, DEG_TO_RAD, DPH_TO_RAD_S, PPM_TO_UNIT, RAD_TO_DEG
from .optimization import OPTIMIZERS, PRIORITY_PRESETS, OptimizationParams
from .platform import MOUNTING_ANGLE_NAMES, GimbalActuator, SensorErrors
from .earth import Site
from .kalman import KalmanParams
from .two_stage import TwoStageParams

__all__ = ["NoiseSpec", "Scenario", "ALIGNERS", "COLORS", "TOML_KEYS", "apply_overrides", "value_problem",
           "check_cli_values"]

ALIGNERS = ("two-stage", "optimization", "kalman", "both", "all")
#: What the aligner choices run: "both" stays the paper's two, "all" adds the Kalman aligner.
ALIGNER_SETS: dict[str, tuple[str, ...]] = {"both": ("two-stage", "optimization"),
                                             "all": ("two-stage", "optimization", "kalman")}
COLORS = ("violet", "blue", "white", "pink", "red")


#: Largest |latitude| the aligners accept [deg] (gyrocompassing degrades towards the poles).
LAT_LIMIT_DEG = 80.0
#: Largest |initial error| per channel [deg] (the aligners are small-angle).
INITIAL_LIMIT_DEG = 20.0
#: Gravity a site may give [m/s^2]: the Earth's surface (9.78..9.83) with room for altitude and anomalies.
G_RANGE_M_S2 = (9.0, 10.5)


def value_problem(name: str, value: Any) -> str | None:
    """Why ``value`` is not allowed for the scenario setting ``name``; None when it is fine.

    The one place the allowed values live: :class:`Scenario` and :class:`NoiseSpec` use it for
    values from a scenario file or the library (:class:`~inertia_cli.errors.InputDataError`
    naming the file and key), the CLI for option values (UsageError naming the flag, exit 2).

    Parameters
    ----------
    name : str
        A setting in SI units: ``lat_rad``, ``initial_rad`` (one angle), ``tolerance_rad``,
        ``t_max_s``, ``sample_rate_hz``, ``runs``, ``seed``, ``aligner``, ``optimizer``,
        ``priority``, ``noise_color``, ``noise_level``, ``confidence``, ``g_m_s2``,
        ``rate_max_rad_s``, ``accel_max_rad_s2`` (the gimbal actuator).
    value : the value (angles in rad; the message shows them in deg)

    Returns
    -------
    str or None
        "expected <allowed values>, got <value>" in display units.
    """
    choices = {"aligner": ALIGNERS, "optimizer": OPTIMIZERS, "priority": tuple(PRIORITY_PRESETS),
               "noise_color": COLORS}
    if name in choices:
        return None if value in choices[name] else f"expected one of {', '.join(choices[name])}, got {value!r}"
    if name in ("runs", "seed"):
        low = 1 if name == "runs" else 0
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= low
        return None if ok else f"expected an integer >= {low}, got {value!r}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"expected a number, got {value!r}"
    finite = math.isfinite(value)
    if name in ("lat_rad", "initial_rad"):
        limit = LAT_LIMIT_DEG if name == "lat_rad" else INITIAL_LIMIT_DEG
        ok = finite and abs(value) <= limit * DEG_TO_RAD
        return None if ok else f"expected a value within -{limit:g}..{limit:g} deg, got {value * RAD_TO_DEG:g} deg"
    if name == "tolerance_rad":
        return None if finite and value > 0 else f"expected a value > 0 deg, got {value * RAD_TO_DEG:g} deg"
    if name in ("t_max_s", "sample_rate_hz"):
        return None if finite and value > 0 else f"expected a finite value > 0, got {value!r}"
    if name == "noise_level":
        return None if finite and value >= 0 else f"expected a finite value >= 0, got {value!r}"
    if name == "confidence":
        return None if finite and 0.5 <= value < 1 else f"expected a fraction within 0.5..1 (exclusive), got {value!r}"
    if name == "g_m_s2":  # a site on the Earth (normal gravity 9.780..9.832 m/s^2, WGS84)
        ok = finite and G_RANGE_M_S2[0] <= value <= G_RANGE_M_S2[1]
        return None if ok else f"expected a value within {G_RANGE_M_S2[0]:g}..{G_RANGE_M_S2[1]:g} m/s^2, got {value!r}"
    if name in ("rate_max_rad_s", "accel_max_rad_s2"):
        unit = "deg/s" if name == "rate_max_rad_s" else "deg/s^2"
        return None if finite and value > 0 else f"expected a finite value > 0 {unit}, got {value * RAD_TO_DEG:g} {unit}"
    raise KeyError(f"value_problem: unknown setting {name!r}")  # a bug in the caller


def _check_value(name: str, value: Any, label: str) -> None:
    problem = value_problem(name, value)
    if problem is not None:
        raise InputDataError(f"{label}: {problem}")


def check_cli_values(values: dict[str, tuple[str, Any]]) -> None:
    """Check command-line values before any work: ``{flag: (setting, SI value or None)}``.

    Raises
    ------
    UsageError
        "<flag>: expected ..., got ..." for the first invalid value (exit 2).
    """
    from ..errors import UsageError

    for flag, (name, value) in values.items():
        items = value if name == "initial_rad" and value is not None else (value,)
        for v in items:
            problem = None if v is None else value_problem(name, v)
            if problem is not None:
                raise UsageError(f"{flag}: {problem}")


@dataclass(frozen=True)
class NoiseSpec:
    """Sensor noise of a scenario.

    Parameters
    ----------
    kind : "none" | "color" | "model"
    color : one of :data:`COLORS` (kind "color")
    level : float [-]
        Multiplier of the reference levels below (the paper's "normalised amplitude").
    gyro_level_rad_s, accel_level_m_s2 : float
        Reference per-sample driving-noise std at level 1 (the paper's FOG 1e-3 deg/h and
        accelerometer 1e-5 m/s^2) in the design note's normalisation (B): Kasdin filter of
        white noise with Q_d = level^2 at the simulation rate (red = random walk with per-sample
        step = level). Same colour and level on all six channels, independent series.
    model : NoiseModel or None (kind "model"); ``model_path`` records where it came from
    include_model_bias : bool
        Add the model's per-channel ``bias`` to the scenario biases (off: a bias fitted to a
        static recording contains Earth rate and gravity).
    """

    kind: Literal["none", "color", "model"] = "none"
    color: str = "white"
    level: float = 1.0
    gyro_level_rad_s: float = 1e-3 * DPH_TO_RAD_S
    accel_level_m_s2: float = 1e-5
    model: Any = None
    model_path: str | None = None
    include_model_bias: bool = False

    def __post_init__(self) -> None:
        if self.kind not in ("none", "color", "model"):
            raise InputDataError(f"noise kind must be none|color|model, got {self.kind!r}")
        _check_value("noise_color", self.color, "noise.color")
        _check_value("noise_level", self.level, "noise.level")
        if self.kind == "model" and self.model is None:
            raise InputDataError("noise kind 'model' needs a NoiseModel (noise.model = \"file.json\")")

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": self.kind}
        if self.kind == "color":
            d.update(color=self.color, level=self.level, gyro_level_rad_s=self.gyro_level_rad_s,
                     accel_level_m_s2=self.accel_level_m_s2, normalization="paper (Kasdin, Q_d = level^2 per sample)")
        if self.kind == "model":
            d.update(model_path=self.model_path, include_model_bias=self.include_model_bias,
                     model=self.model.to_dict() if hasattr(self.model, "to_dict") else None)
        return d


def _default_window() -> tuple[float, float] | None:
    return None


@dataclass(frozen=True)
class Scenario:
    """Everything a simulation needs (SI units). Build with :meth:`paper`, :meth:`from_toml`,
    :meth:`from_dict` and :meth:`with_overrides`."""

    lat_rad: float = 45.0 * DEG_TO_RAD
    g_m_s2: float | None = None
    initial_rad: tuple[float, float, float] = (4.0 * DEG_TO_RAD, 4.0 * DEG_TO_RAD, -4.0 * DEG_TO_RAD)
    tolerance_rad: float = 0.05 * DEG_TO_RAD
    t_max_s: float = 900.0
    sample_rate_hz: float = 10.0
    runs: int = 1
    seed: int | None = None
    aligner: Literal["two-stage", "optimization", "kalman", "both", "all"] = "both"
    steady_window_s: tuple[float, float] | None = field(default_factory=_default_window)
    confidence: float = 0.95
    sensors: SensorErrors = field(default_factory=SensorErrors)
    noise: NoiseSpec = field(default_factory=NoiseSpec)
    two_stage: TwoStageParams = field(default_factory=TwoStageParams)
    optimization: OptimizationParams = field(default_factory=OptimizationParams)
    kalman: KalmanParams = field(default_factory=KalmanParams)

    def __post_init__(self) -> None:
        # messages name the scenario-file key (from_toml adds the file name)
        _check_value("lat_rad", self.lat_rad, "site.lat_deg")
        if self.g_m_s2 is not None:
            _check_value("g_m_s2", self.g_m_s2, "site.g_m_s2")
        _check_value("tolerance_rad", self.tolerance_rad, "run.tolerance_deg")
        _check_value("sample_rate_hz", self.sample_rate_hz, "run.sample_rate_hz")
        _check_value("t_max_s", self.t_max_s, "run.t_max_s")
        if self.t_max_s * self.sample_rate_hz < 10:
            raise InputDataError(f"run.t_max_s must give at least 10 samples, got {self.t_max_s!r} s "
                                 f"at {self.sample_rate_hz!r} Hz")
        _check_value("runs", self.runs, "run.runs")
        _check_value("aligner", self.aligner, "run.aligner")
        _check_value("confidence", self.confidence, "run.confidence")
        if self.seed is not None:
            _check_value("seed", self.seed, "run.seed")
        for a, key in zip(self.initial_rad, ("initial.pitch_deg", "initial.roll_deg", "initial.heading_deg")):
            _check_value("initial_rad", a, f"{key} (small-angle aligners)")
        w = self.window_s
        if not (0 <= w[0] < w[1] <= self.t_max_s + 1e-9):
            raise InputDataError(f"steady_window_s {w} must lie inside [0, t_max_s = {self.t_max_s}]")

    # ------------------------------------------------------------------------------------
    @property
    def site(self) -> Site:
        return Site(self.lat_rad, self.g_m_s2)

    @property
    def dt_s(self) -> float:
        return 1.0 / self.sample_rate_hz

    @property
    def n_steps(self) -> int:
        return int(round(self.t_max_s * self.sample_rate_hz))

    @property
    def window_s(self) -> tuple[float, float]:
        """Steady-state window [s]: given, or the last 200 s (the last third for short runs)."""
        if self.steady_window_s is not None:
            return (float(self.steady_window_s[0]), float(self.steady_window_s[1]))
        span = min(200.0, self.t_max_s / 3.0)
        return (self.t_max_s - span, self.t_max_s)

    @property
    def aligners(self) -> tuple[str, ...]:
        return ALIGNER_SETS.get(self.aligner, (self.aligner,))

    @property
    def prior_rad(self) -> tuple[float, float, float]:
        """Initial attitude std (pitch, roll, heading) of the Kalman aligner and the bound:
        ``kalman.prior_deg``, else the size of the initial errors, at least the tube."""
        if self.kalman.prior_rad is not None:
            return tuple(float(p) for p in self.kalman.prior_rad)  # type: ignore[return-value]
        return tuple(max(abs(float(a)), self.tolerance_rad) for a in self.initial_rad)  # type: ignore[return-value]

    @classmethod
    def paper(cls, **overrides: Any) -> "Scenario":
        """The paper's set-up, noise off (latitude 45 deg, our documented choice)."""
        return cls(**overrides)

    def with_overrides(self, **kw: Any) -> "Scenario":
        """Copy with top-level fields replaced (``None`` values are ignored)."""
        kw = {k: v for k, v in kw.items() if v is not None}
        try:
            return replace(self, **kw)
        except (TypeError, ValueError) as exc:
            raise InputDataError(str(exc)) from exc

    # ------------------------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path: str | Path) -> "Scenario":
        """Read a scenario file (TOML); missing keys keep their defaults."""
        from ..io.textfile import load_toml

        p = Path(path)
        data = load_toml(p, "scenario")
        try:
            return cls.from_dict(data, base_dir=p.parent)
        except InputDataError as exc:  # name the file in every message about its content
            raise InputDataError(f"scenario file {p}: {str(exc).removeprefix('scenario: ')}") from exc

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, base_dir: Path | None = None) -> "Scenario":
        """Build from the TOML structure (sections as nested dicts, display units in key names)."""
        _check_keys(data, "", TOML_KEYS.keys())
        for sec, value in data.items():
            if not isinstance(value, dict):
                raise InputDataError(f"scenario: [{sec}] must be a table")
            _check_keys(value, sec, TOML_KEYS[sec])
        site, init, run = data.get("site", {}), data.get("initial", {}), data.get("run", {})
        sens, noise, ts = data.get("sensors", {}), data.get("noise", {}), data.get("two_stage", {})
        opt, act, kf = data.get("optimization", {}), data.get("actuator", {}), data.get("kalman", {})
        try:
            kw: dict[str, Any] = {}
            if "lat_deg" in site:
                kw["lat_rad"] = _num(site["lat_deg"], "site.lat_deg") * DEG_TO_RAD
            if "g_m_s2" in site:
                kw["g_m_s2"] = _num(site["g_m_s2"], "site.g_m_s2")
            base = cls()
            kw["initial_rad"] = (
                _num(init.get("pitch_deg", base.initial_rad[0] * RAD_TO_DEG), "initial.pitch_deg") * DEG_TO_RAD,
                _num(init.get("roll_deg", base.initial_rad[1] * RAD_TO_DEG), "initial.roll_deg") * DEG_TO_RAD,
                _num(init.get("heading_deg", base.initial_rad[2] * RAD_TO_DEG), "initial.heading_deg") * DEG_TO_RAD,
            )
            for key, name, conv in (("tolerance_deg", "tolerance_rad", DEG_TO_RAD), ("t_max_s", "t_max_s", 1.0),
                                    ("sample_rate_hz", "sample_rate_hz", 1.0)):
                if key in run:
                    kw[name] = _num(run[key], f"run.{key}") * conv
            for key in ("runs", "seed"):
                if key in run:
                    if not isinstance(run[key], int) or isinstance(run[key], bool):
                        raise InputDataError(f"run.{key} must be an integer, got {run[key]!r}")
                    kw[key] = run[key]
            if "aligner" in run:
                kw["aligner"] = run["aligner"]
            if "confidence" in run:
                kw["confidence"] = _num(run["confidence"], "run.confidence")
            if "steady_window_s" in run:
                w = _vec(run["steady_window_s"], 2, "run.steady_window_s")
                kw["steady_window_s"] = (float(w[0]), float(w[1]))
            kw["sensors"] = SensorErrors(
                gyro_bias_rad_s=_vec(sens.get("gyro_bias_deg_h", [0, 0, 0]), 3, "sensors.gyro_bias_deg_h") * DPH_TO_RAD_S,
                accel_bias_m_s2=_vec(sens.get("accel_bias_m_s2", [0, 0, 0]), 3, "sensors.accel_bias_m_s2"),
                gyro_scale=_vec(sens.get("gyro_scale_ppm", [0, 0, 0]), 3, "sensors.gyro_scale_ppm") * PPM_TO_UNIT,
                accel_scale=_vec(sens.get("accel_scale_ppm", [0, 0, 0]), 3, "sensors.accel_scale_ppm") * PPM_TO_UNIT,
                mounting_rad=_mounting(sens.get("mounting_arcsec", {})),
            )
            kw["noise"] = _noise(noise, base_dir)
            kw["two_stage"] = _two_stage(ts)
            kw["optimization"] = _optimization(opt, act)
            kw["kalman"] = _kalman(kf)
            return cls(**kw)
        except (TypeError, ValueError) as exc:
            if isinstance(exc, InputDataError):
                raise
            raise InputDataError(f"scenario: {exc}") from exc

    # ------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The scenario as written into ``inertia.alignment/1`` (SI units, names with units)."""
        s, ts, op = self.sensors, self.two_stage, self.optimization.resolved()
        return {
            "lat_rad": self.lat_rad,
            "g_m_s2": self.g_m_s2,
            "initial_rad": {"pitch": self.initial_rad[0], "roll": self.initial_rad[1], "heading": self.initial_rad[2]},
            "tolerance_rad": self.tolerance_rad,
            "t_max_s": self.t_max_s,
            "sample_rate_hz": self.sample_rate_hz,
            "runs": self.runs,
            "seed": self.seed,
            "aligner": self.aligner,
            "confidence": self.confidence,
            "steady_window_s": list(self.window_s),
            "sensors": {
                "gyro_bias_rad_s": s.gyro_bias_rad_s, "accel_bias_m_s2": s.accel_bias_m_s2,
                "gyro_scale": s.gyro_scale, "accel_scale": s.accel_scale,
                "mounting_rad": dict(zip(MOUNTING_ANGLE_NAMES, s.mounting_rad.tolist())),
            },
            "noise": self.noise.to_dict(),
            "two_stage": {f.name: getattr(ts, f.name) for f in fields(ts)},
            "optimization": {
                **{f.name: getattr(op, f.name) for f in fields(op) if f.name != "actuator"},
                "actuator": {f.name: getattr(op.actuator, f.name) for f in fields(op.actuator)},
            },
            "kalman": {**{f.name: getattr(self.kalman, f.name) for f in fields(self.kalman)},
                       "prior_rad": list(self.prior_rad)},
        }


# ----------------------------------------------------------------------------------------
#: Every accepted TOML section and key (documented in docs/alignment.md).
TOML_KEYS: dict[str, tuple[str, ...]] = {
    "site": ("lat_deg", "g_m_s2"),
    "initial": ("pitch_deg", "roll_deg", "heading_deg"),
    "run": ("aligner", "tolerance_deg", "t_max_s", "sample_rate_hz", "runs", "seed", "steady_window_s", "confidence"),
    "sensors": ("gyro_bias_deg_h", "accel_bias_m_s2", "gyro_scale_ppm", "accel_scale_ppm", "mounting_arcsec"),
    "noise": ("kind", "color", "level", "gyro_level_deg_h", "accel_level_m_s2", "model", "include_model_bias"),
    "two_stage": ("sigma_level_per_s", "sigma_gyrocompass_per_s", "damping", "handover", "handover_s",
                  "criterion_tilt_deg", "criterion_tau_s", "criterion_hold_s", "criterion_min_s", "psi0_estimate"),
    "optimization": ("optimizer", "priority", "settle_s", "avg_level_s", "avg_heading_s", "trust_radius_deg",
                     "tilt_gate_deg", "step_tol_arcmin", "line_search_deg", "heading_weight", "cg_restart",
                     "keep_cycling"),
    "actuator": ("rate_max_deg_s", "accel_max_deg_s2", "scale_error", "error_sigma_arcsec"),
    "kalman": ("tau_c_s", "rate_max_deg_s", "poles_per_decade", "prior_deg"),
}


def _check_keys(d: dict[str, Any], section: str, allowed: Any) -> None:
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        where = f"[{section}]" if section else "top level"
        raise InputDataError(
            f"scenario: unknown key(s) {', '.join(unknown)} in {where}; allowed: {', '.join(sorted(allowed))}"
        )


def _num(v: Any, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise InputDataError(f"scenario: {name} must be a finite number, got {v!r}")
    return float(v)


def _vec(v: Any, n: int, name: str) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise InputDataError(f"scenario: {name} must be a list of {n} numbers, got {v!r}")
    return np.array([_num(x, name) for x in v])


def _bool(v: Any, name: str) -> bool:
    if not isinstance(v, bool):
        raise InputDataError(f"scenario: {name} must be true or false, got {v!r}")
    return v


def _mounting(m: Any) -> np.ndarray:
    if not isinstance(m, dict):
        raise InputDataError("scenario: sensors.mounting_arcsec must be a table {xy = .., xz = .., yx = .., zy = .., zx = ..}")
    _check_keys(m, "sensors.mounting_arcsec", MOUNTING_ANGLE_NAMES)
    return np.array([_num(m.get(k, 0.0), f"sensors.mounting_arcsec.{k}") for k in MOUNTING_ANGLE_NAMES]) * ARCSEC_TO_RAD


def _noise(d: dict[str, Any], base_dir: Path | None) -> NoiseSpec:
    kw: dict[str, Any] = {}
    kind = d.get("kind")
    if "model" in d:
        from ..noise.model import load_noise_model

        path = Path(d["model"])
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        kw.update(model=load_noise_model(path), model_path=str(path))
        kind = kind or "model"
    elif "color" in d:
        kind = kind or "color"
    kw["kind"] = kind or "none"
    if "color" in d:
        kw["color"] = d["color"]
    if "level" in d:
        kw["level"] = _num(d["level"], "noise.level")
    if "gyro_level_deg_h" in d:
        kw["gyro_level_rad_s"] = _num(d["gyro_level_deg_h"], "noise.gyro_level_deg_h") * DPH_TO_RAD_S
    if "accel_level_m_s2" in d:
        kw["accel_level_m_s2"] = _num(d["accel_level_m_s2"], "noise.accel_level_m_s2")
    if "include_model_bias" in d:
        kw["include_model_bias"] = _bool(d["include_model_bias"], "noise.include_model_bias")
    return NoiseSpec(**kw)


def _two_stage(d: dict[str, Any]) -> TwoStageParams:
    kw: dict[str, Any] = {}
    for key in ("sigma_level_per_s", "sigma_gyrocompass_per_s", "damping", "handover_s", "criterion_tau_s",
                "criterion_hold_s", "criterion_min_s"):
        if key in d:
            kw[key] = _num(d[key], f"two_stage.{key}")
    if "criterion_tilt_deg" in d:
        kw["criterion_tilt_rad"] = _num(d["criterion_tilt_deg"], "two_stage.criterion_tilt_deg") * DEG_TO_RAD
    if "handover" in d:
        kw["handover"] = d["handover"]
    if "psi0_estimate" in d:
        kw["psi0_estimate"] = _bool(d["psi0_estimate"], "two_stage.psi0_estimate")
    return TwoStageParams(**kw)


def _optimization(d: dict[str, Any], a: dict[str, Any]) -> OptimizationParams:
    kw: dict[str, Any] = {}
    for key in ("optimizer", "priority"):
        if key in d:
            _check_value(key, d[key], f"scenario: optimization.{key}")
            kw[key] = d[key]
    for key in ("settle_s", "avg_level_s", "avg_heading_s", "heading_weight"):
        if key in d:
            kw[key] = _num(d[key], f"optimization.{key}")
    for key, name in (("trust_radius_deg", "trust_radius_rad"), ("tilt_gate_deg", "tilt_gate_rad"),
                      ("line_search_deg", "line_search_rad")):
        if key in d:
            kw[name] = _num(d[key], f"optimization.{key}") * DEG_TO_RAD
    if "step_tol_arcmin" in d:
        kw["step_tol_rad"] = tuple((_vec(d["step_tol_arcmin"], 3, "optimization.step_tol_arcmin") * ARCMIN_TO_RAD).tolist())
    if "cg_restart" in d:
        if not isinstance(d["cg_restart"], int) or d["cg_restart"] < 1:
            raise InputDataError(f"scenario: optimization.cg_restart must be an integer >= 1, got {d['cg_restart']!r}")
        kw["cg_restart"] = d["cg_restart"]
    if "keep_cycling" in d:
        kw["keep_cycling"] = _bool(d["keep_cycling"], "optimization.keep_cycling")
    akw: dict[str, Any] = {}
    for key, name, conv in (("rate_max_deg_s", "rate_max_rad_s", DEG_TO_RAD), ("accel_max_deg_s2", "accel_max_rad_s2", DEG_TO_RAD),
                            ("scale_error", "scale_error", 1.0), ("error_sigma_arcsec", "error_sigma_rad", ARCSEC_TO_RAD)):
        if key in a:
            akw[name] = _num(a[key], f"actuator.{key}") * conv
            if name in ("rate_max_rad_s", "accel_max_rad_s2"):
                _check_value(name, akw[name], f"actuator.{key}")
    kw["actuator"] = GimbalActuator(**akw)
    out = OptimizationParams(**kw)
    out.resolved()  # validate now (exit 3), not in the middle of a run
    return out


def _kalman(d: dict[str, Any]) -> KalmanParams:
    kw: dict[str, Any] = {}
    for key in ("tau_c_s", "poles_per_decade"):
        if key in d:
            kw[key] = _num(d[key], f"kalman.{key}")
    if "rate_max_deg_s" in d:
        kw["rate_max_rad_s"] = _num(d["rate_max_deg_s"], "kalman.rate_max_deg_s") * DEG_TO_RAD
    if "prior_deg" in d:
        kw["prior_rad"] = tuple((_vec(d["prior_deg"], 3, "kalman.prior_deg") * DEG_TO_RAD).tolist())
    return KalmanParams(**kw)


def apply_overrides(
    sc: Scenario,
    *,
    lat_rad: float | None = None,
    initial_rad: tuple[float, float, float] | None = None,
    tolerance_rad: float | None = None,
    t_max_s: float | None = None,
    sample_rate_hz: float | None = None,
    runs: int | None = None,
    seed: int | None = None,
    aligner: str | None = None,
    optimizer: str | None = None,
    priority: str | None = None,
    gyro_bias_rad_s: Any = None,
    accel_bias_m_s2: Any = None,
    noise_model: Any = None,
    noise_model_path: str | None = None,
    noise_color: str | None = None,
    noise_level: float | None = None,
) -> Scenario:
    """Scenario with CLI-style overrides applied (``None`` keeps the scenario's value).

    ``initial_rad`` is (pitch, roll, heading). ``noise_model`` (a NoiseModel) or
    ``noise_color`` switch the noise source; ``noise_level`` scales the colour levels.
    """
    if noise_model is not None and noise_color is not None:
        raise InputDataError("give either a noise model or a noise colour, not both")
    opt = sc.optimization
    if optimizer is not None:
        _check_value("optimizer", optimizer, "optimizer")
        opt = replace(opt, optimizer=optimizer)
    if priority is not None:
        _check_value("priority", priority, "priority")
        opt = replace(opt, priority=priority)
    sens = sc.sensors
    try:
        if gyro_bias_rad_s is not None:
            sens = replace(sens, gyro_bias_rad_s=np.asarray(gyro_bias_rad_s, dtype=float))
        if accel_bias_m_s2 is not None:
            sens = replace(sens, accel_bias_m_s2=np.asarray(accel_bias_m_s2, dtype=float))
    except ValueError as exc:
        raise InputDataError(str(exc)) from exc
    noise = sc.noise
    if noise_model is not None:
        noise = replace(noise, kind="model", model=noise_model, model_path=noise_model_path)
    if noise_color is not None:
        noise = replace(noise, kind="color", color=noise_color)
    if noise_level is not None:
        if noise.kind == "none":
            noise = replace(noise, kind="color")
        noise = replace(noise, level=float(noise_level))
    return sc.with_overrides(
        lat_rad=lat_rad, initial_rad=None if initial_rad is None else tuple(float(a) for a in initial_rad),
        tolerance_rad=tolerance_rad, t_max_s=t_max_s, sample_rate_hz=sample_rate_hz, runs=runs, seed=seed,
        aligner=aligner, optimization=opt, sensors=sens, noise=noise,
    )
