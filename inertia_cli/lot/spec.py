"""The qualification spec (TOML) and the judging of one sensor's results against it.

A spec sets limits on noise-model coefficients (per sensor kind, with per-axis overrides), on
data quality and on the predicted alignment. Limits are written in display units, with the unit
in the key name (``N_max_deg_rt_h``); they are converted to SI once, here, and judged on SI
values. The format is documented in ``docs/lot.md``; unknown keys are an
:class:`~inertia_cli.errors.InputDataError` naming the key and the allowed ones.

Judging (``judge = "value"`` or ``"ci"``) is defined in :func:`judge_coefficient`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from .. import units as u
from ..errors import InputDataError

__all__ = [
    "AlignmentLimit",
    "CheckResult",
    "CoefficientLimit",
    "QualificationSpec",
    "QualitySpec",
    "Status",
    "COEFFICIENT_UNITS",
    "display_unit",
    "judge_alignment",
    "judge_coefficient",
    "load_spec",
    "parse_spec",
]

Status = Literal["pass", "fail", "marginal", "error"]
Judge = Literal["value", "ci"]

TERM_NAMES: tuple[str, ...] = ("Q", "N", "B", "K", "R")
AXES: tuple[str, ...] = ("x", "y", "z")
KINDS: tuple[str, ...] = ("gyro", "accel")
ALIGNERS: tuple[str, ...] = ("two-stage", "optimization", "kalman")
#: The aligners that statistics given directly in [alignment] apply to (the paper's two).
PAPER_ALIGNERS: tuple[str, ...] = ("two-stage", "optimization")
ALIGN_CHANNELS: tuple[str, ...] = ("roll", "pitch", "heading")



def key_token(unit: str) -> str:
    """The spec-key spelling of a display unit: ``"deg/h/sqrt(Hz)"`` -> ``"deg_h_rt_hz"``."""
    t = unit.lower().replace("sqrt(", "rt_").replace(")", "").replace("^", "").replace(".", "_").replace("/", "_")
    return t


#: Display units allowed in coefficient keys: kind -> term -> key token -> (unit, factor to SI),
#: derived from :data:`inertia_cli.units.NOISE_DISPLAY_UNITS` (the one table of display units).
COEFFICIENT_UNITS: Mapping[str, Mapping[str, Mapping[str, tuple[str, float]]]] = {
    kind: {term: {key_token(unit): (unit, factor) for unit, factor in u.NOISE_DISPLAY_UNITS[(kind, term)]}
           for term in TERM_NAMES}
    for kind in KINDS
}


def display_unit(kind: str, term: str) -> tuple[str, float]:
    """``(unit, factor)`` of the default display unit of a term (display value = SI / factor)."""
    return u.NOISE_DISPLAY_UNITS[(kind, term)][0]


_COEF_KEY = re.compile(r"^([QNBKR])_max_([a-z0-9_]+)$")
_ALIGN_KEY = re.compile(r"^(roll|pitch|heading)_(?:(median_s|p95_s|std_deg|rms_deg|mean_abs_deg|censored_fraction)_max"
                        r"|(aligned))$")

_TOP_KEYS = ("name", "judge", "marginal_is_failure", "gyro", "accel", "quality", "alignment", "lot", "fit", "health")
_HEALTH_KEYS = ("max_outlier_rate", "max_steps", "require_stationary")
_QUALITY_KEYS = ("min_duration_s", "allow_gaps", "min_sample_rate_hz", "required_channels", "max_reduced_chi2",
                 "require_adequate_fit")
_ALIGNMENT_KEYS = ("runs", "draws", "scenario", "unseen") + ALIGNERS
_LOT_KEYS = ("outlier_threshold",)
_FIT_KEYS = ("method",)
_FIT_METHODS = ("weighted", "ieee-points", "psd")


# =========================================================================================
# spec dataclasses
# =========================================================================================


@dataclass(frozen=True)
class CoefficientLimit:
    """An upper limit on one noise term of one channel.

    ``max_si`` is in the term's SI unit (``docs/conventions.md``); ``display_value`` and
    ``display_unit`` are the limit as written in the spec, ``key`` the dotted spec key.
    """

    channel: str
    term: str
    max_si: float
    display_value: float
    display_unit: str
    factor_to_si: float
    key: str

    @property
    def check_id(self) -> str:
        return f"{self.channel}.{self.term}"


@dataclass(frozen=True)
class AlignmentLimit:
    """An upper limit on a predicted-alignment statistic (seconds, degrees or a fraction)."""

    aligner: str
    channel: str
    metric: str  # median_s | p95_s | std_deg | rms_deg | mean_abs_deg | censored_fraction | aligned
    maximum: float
    key: str

    @property
    def check_id(self) -> str:
        return f"alignment.{self.aligner}.{self.channel}_{self.metric}"

    @property
    def unit(self) -> str:
        return {"median_s": "s", "p95_s": "s", "std_deg": "deg", "rms_deg": "deg", "mean_abs_deg": "deg"}.get(self.metric, "")


@dataclass(frozen=True)
class QualitySpec:
    """Data-quality requirements (all optional)."""

    min_duration_s: float | None = None
    allow_gaps: bool = True
    min_sample_rate_hz: float | None = None
    required_channels: tuple[str, ...] = ()
    max_reduced_chi2: float | None = None
    require_adequate_fit: bool = False


@dataclass(frozen=True)
class HealthSpec:
    """Limits on the recording health screen (``docs/health.md``), per channel; all optional.

    ``max_outlier_rate``: flagged samples / samples at most this (0 ... 1); ``max_steps``: at
    most this many bias steps; ``require_stationary``: no segment test flagged.
    """

    max_outlier_rate: float | None = None
    max_steps: int | None = None
    require_stationary: bool = False

    @property
    def any(self) -> bool:
        return self.max_outlier_rate is not None or self.max_steps is not None or self.require_stationary


@dataclass(frozen=True)
class QualificationSpec:
    """A parsed qualification spec. Build it with :func:`load_spec` or :func:`parse_spec`."""

    name: str | None = None
    judge: Judge = "value"
    marginal_is_failure: bool = False
    coefficient_limits: tuple[CoefficientLimit, ...] = ()
    quality: QualitySpec = field(default_factory=QualitySpec)
    alignment_limits: tuple[AlignmentLimit, ...] = ()
    alignment_runs: int = 100
    alignment_scenario: Path | None = None
    alignment_unseen: str = "bound"
    alignment_draws: int | None = None  # None: one drawn model per run
    outlier_threshold: float = 3.5
    fit_method: str = "weighted"
    source: str | None = None
    health: HealthSpec = field(default_factory=HealthSpec)

    @property
    def needs_alignment(self) -> bool:
        """True when the spec has limits on the predicted alignment."""
        return bool(self.alignment_limits)

    def limits_for(self, channel: str) -> tuple[CoefficientLimit, ...]:
        """Coefficient limits that apply to ``channel`` (e.g. ``"gyro_z"``), in term order."""
        return tuple(lim for lim in self.coefficient_limits if lim.channel == channel)

    @property
    def limited_channels(self) -> tuple[str, ...]:
        """Channels with at least one coefficient limit, in canonical order."""
        seen = {lim.channel for lim in self.coefficient_limits}
        return tuple(f"{k}_{a}" for k in KINDS for a in AXES if f"{k}_{a}" in seen)

    def to_dict(self) -> dict[str, Any]:
        """The spec as it was understood (limits in SI and as written), for the summary JSON."""
        return {
            "name": self.name,
            "source": self.source,
            "judge": self.judge,
            "marginal_is_failure": self.marginal_is_failure,
            "coefficient_limits": [
                {"key": lim.key, "channel": lim.channel, "term": lim.term, "max_si": lim.max_si,
                 "max": lim.display_value, "unit": lim.display_unit}
                for lim in self.coefficient_limits
            ],
            "quality": {
                "min_duration_s": self.quality.min_duration_s,
                "allow_gaps": self.quality.allow_gaps,
                "min_sample_rate_hz": self.quality.min_sample_rate_hz,
                "required_channels": list(self.quality.required_channels),
                "max_reduced_chi2": self.quality.max_reduced_chi2,
                "require_adequate_fit": self.quality.require_adequate_fit,
            },
            "alignment": {
                "runs": self.alignment_runs,
                "scenario": str(self.alignment_scenario) if self.alignment_scenario else None,
                "unseen": self.alignment_unseen,
                "draws": self.alignment_draws,
                "limits": [
                    {"key": lim.key, "aligner": lim.aligner, "channel": lim.channel,
                     "metric": lim.metric, "max": lim.maximum}
                    for lim in self.alignment_limits
                ],
            },
            "lot": {"outlier_threshold": self.outlier_threshold},
            "fit": {"method": self.fit_method},
            "health": {"max_outlier_rate": self.health.max_outlier_rate, "max_steps": self.health.max_steps,
                       "require_stationary": self.health.require_stationary},
        }


# =========================================================================================
# parsing
# =========================================================================================


def load_spec(path: str | Path) -> QualificationSpec:
    """Read and validate a qualification spec from a TOML file.

    Raises
    ------
    InputDataError
        If the file cannot be read, is not valid TOML, or has unknown keys or bad values.
    """
    from ..io.textfile import load_toml

    p = Path(path)
    data = load_toml(p, "spec")
    return parse_spec(data, source=str(p), base_dir=p.parent)


def _unknown(where: str, key: str, allowed: tuple[str, ...] | list[str], src: str) -> InputDataError:
    return InputDataError(
        f"{src}: unknown key {where}{key!r} in the spec; allowed here: {', '.join(allowed)}"
    )


def _number(value: Any, key: str, src: str, *, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputDataError(f"{src}: {key} must be a number, got {value!r}")
    v = float(value)
    if positive and not v > 0:
        raise InputDataError(f"{src}: {key} must be positive, got {value!r}")
    if v != v or v in (float("inf"), float("-inf")):
        raise InputDataError(f"{src}: {key} must be finite, got {value!r}")
    return v


def _bool(value: Any, key: str, src: str) -> bool:
    if not isinstance(value, bool):
        raise InputDataError(f"{src}: {key} must be true or false, got {value!r}")
    return value


def _table(value: Any, key: str, src: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise InputDataError(f"{src}: {key} must be a table ([{key}]), got {value!r}")
    return value


def _keyed_table(data: Mapping[str, Any], name: str, allowed: tuple[str, ...], src: str) -> Mapping[str, Any]:
    """The top-level table ``name``, refusing keys other than ``allowed``."""
    table = _table(data[name], name, src)
    for key in table:
        if key not in allowed:
            raise _unknown(f"{name}.", key, allowed, src)
    return table


def _align_stat_keys() -> list[str]:
    return [f"{c}_{st}_max" for c in ALIGN_CHANNELS
            for st in ("median_s", "p95_s", "std_deg", "rms_deg", "mean_abs_deg", "censored_fraction")] + [
        f"{c}_aligned" for c in ALIGN_CHANNELS]


def _coefficient_keys(kind: str) -> list[str]:
    return [f"{t}_max_{s}" for t in TERM_NAMES for s in COEFFICIENT_UNITS[kind][t]]


def _parse_coefficients(kind: str, table: Mapping[str, Any], prefix: str, src: str) -> dict[str, CoefficientLimit]:
    """Parse ``TERM_max_UNIT = value`` keys of one table; return term -> limit (channel left blank)."""
    out: dict[str, CoefficientLimit] = {}
    for key, value in table.items():
        m = _COEF_KEY.match(key)
        units = COEFFICIENT_UNITS[kind].get(m.group(1), {}) if m else {}
        if not m or m.group(2) not in units:
            allowed = _coefficient_keys(kind) + ([] if "." in prefix else [f"[{kind}.{a}]" for a in AXES])
            raise _unknown(f"{prefix}.", key, allowed, src)
        term = m.group(1)
        label, factor = units[m.group(2)]
        if term in out:
            raise InputDataError(
                f"{src}: {prefix}.{key} and {out[term].key} both limit {kind} {term}: give one unit only"
            )
        v = _number(value, f"{prefix}.{key}", src)
        out[term] = CoefficientLimit("", term, v * factor, v, label, factor, f"{prefix}.{key}")
    return out


def parse_spec(data: Mapping[str, Any], *, source: str = "spec", base_dir: Path | None = None) -> QualificationSpec:
    """Validate a spec given as a (TOML-decoded) mapping; see ``docs/lot.md`` for the keys."""
    src = source
    for key in data:
        if key not in _TOP_KEYS:
            raise _unknown("", key, _TOP_KEYS, src)

    name = data.get("name")
    if name is not None and not isinstance(name, str):
        raise InputDataError(f"{src}: name must be a string, got {name!r}")
    judge = data.get("judge", "value")
    if judge not in ("value", "ci"):
        raise InputDataError(f"{src}: judge must be \"value\" or \"ci\", got {judge!r}")
    marginal_is_failure = _bool(data.get("marginal_is_failure", False), "marginal_is_failure", src)

    limits: list[CoefficientLimit] = []
    for kind in KINDS:
        if kind not in data:
            continue
        table = _table(data[kind], kind, src)
        common = _parse_coefficients(kind, {k: v for k, v in table.items() if k not in AXES}, kind, src)
        for axis in AXES:
            per_axis = dict(common)
            if axis in table:
                over = _parse_coefficients(kind, _table(table[axis], f"{kind}.{axis}", src), f"{kind}.{axis}", src)
                per_axis.update(over)
            channel = f"{kind}_{axis}"
            for term in TERM_NAMES:
                if term in per_axis:
                    lim = per_axis[term]
                    limits.append(CoefficientLimit(channel, term, lim.max_si, lim.display_value,
                                                   lim.display_unit, lim.factor_to_si, lim.key))

    quality = QualitySpec()
    if "quality" in data:
        q = _keyed_table(data, "quality", _QUALITY_KEYS, src)
        required = q.get("required_channels", [])
        all_channels = [f"{k}_{a}" for k in KINDS for a in AXES]
        if not isinstance(required, list) or any(c not in all_channels for c in required):
            raise InputDataError(
                f"{src}: quality.required_channels must be a list of {', '.join(all_channels)}, got {required!r}"
            )
        quality = QualitySpec(
            min_duration_s=_number(q["min_duration_s"], "quality.min_duration_s", src) if "min_duration_s" in q else None,
            allow_gaps=_bool(q.get("allow_gaps", True), "quality.allow_gaps", src),
            min_sample_rate_hz=(
                _number(q["min_sample_rate_hz"], "quality.min_sample_rate_hz", src) if "min_sample_rate_hz" in q else None
            ),
            required_channels=tuple(c for c in all_channels if c in required),
            max_reduced_chi2=(
                _number(q["max_reduced_chi2"], "quality.max_reduced_chi2", src) if "max_reduced_chi2" in q else None
            ),
            require_adequate_fit=_bool(q.get("require_adequate_fit", False), "quality.require_adequate_fit", src),
        )

    align_limits: list[AlignmentLimit] = []
    runs = 100
    scenario: Path | None = None
    unseen = "bound"
    draws: int | None = None
    if "alignment" in data:
        a = _table(data["alignment"], "alignment", src)
        for key in a:
            if key not in _ALIGNMENT_KEYS and not _ALIGN_KEY.match(key):
                raise _unknown("alignment.", key, list(_ALIGNMENT_KEYS) + _align_stat_keys(), src)
        for key in ("runs", "draws"):
            if key in a:
                r = a[key]
                if isinstance(r, bool) or not isinstance(r, int) or r < 1:
                    raise InputDataError(f"{src}: alignment.{key} must be a positive integer, got {r!r}")
        runs = a.get("runs", runs)
        draws = a.get("draws", draws)
        if "scenario" in a:
            if not isinstance(a["scenario"], str):
                raise InputDataError(f"{src}: alignment.scenario must be a file path, got {a['scenario']!r}")
            scenario = Path(a["scenario"])
            if not scenario.is_absolute() and base_dir is not None:
                scenario = base_dir / scenario
        unseen = a.get("unseen", "bound")
        if unseen not in ("bound", "zero"):
            raise InputDataError(f"{src}: alignment.unseen must be \"bound\" or \"zero\", got {unseen!r}")
        def limit(aligner: str, key: str, value: Any, full: str) -> AlignmentLimit | None:
            m = _ALIGN_KEY.match(key)
            if not m:
                raise _unknown(f"alignment.{aligner}.", key, _align_stat_keys(), src)
            if m.group(3):  # <channel>_aligned = true: the verdict must be "aligned"
                if not _bool(value, full, src):
                    return None
                return AlignmentLimit(aligner, m.group(1), "aligned", 1.0, full)
            v = _number(value, full, src, positive=m.group(2) != "censored_fraction")
            if m.group(2) == "censored_fraction" and not 0.0 <= v <= 1.0:
                raise InputDataError(f"{src}: {full} must be a fraction in [0, 1], got {value!r}")
            return AlignmentLimit(aligner, m.group(1), m.group(2), v, full)

        for aligner in ALIGNERS:
            # [alignment] statistics apply to the paper's two aligners; [alignment.<aligner>] overrides them
            merged = ({k: (v, f"alignment.{k}") for k, v in a.items() if _ALIGN_KEY.match(k)}
                      if aligner in PAPER_ALIGNERS else {})
            if aligner in a:
                t = _table(a[aligner], f"alignment.{aligner}", src)
                merged.update({k: (v, f"alignment.{aligner}.{k}") for k, v in t.items()})
            align_limits += [lim for k, (v, full) in merged.items() if (lim := limit(aligner, k, v, full)) is not None]

    outlier = 3.5
    if "lot" in data:
        lot = _keyed_table(data, "lot", _LOT_KEYS, src)
        if "outlier_threshold" in lot:
            outlier = _number(lot["outlier_threshold"], "lot.outlier_threshold", src)

    fit_method = "weighted"
    if "fit" in data:
        f = _keyed_table(data, "fit", _FIT_KEYS, src)
        fit_method = f.get("method", "weighted")
        if fit_method not in _FIT_METHODS:
            raise InputDataError(f"{src}: fit.method must be one of {', '.join(_FIT_METHODS)}, got {fit_method!r}")

    health = HealthSpec()
    if "health" in data:
        h = _keyed_table(data, "health", _HEALTH_KEYS, src)
        rate = None
        if "max_outlier_rate" in h:
            rate = _number(h["max_outlier_rate"], "health.max_outlier_rate", src, positive=False)
            if not 0 <= rate <= 1:
                raise InputDataError(f"{src}: health.max_outlier_rate must be a fraction 0 ... 1, got {rate!r}")
        steps = h.get("max_steps")
        if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 0):
            raise InputDataError(f"{src}: health.max_steps must be a non-negative integer, got {steps!r}")
        health = HealthSpec(rate, steps, _bool(h.get("require_stationary", False), "health.require_stationary", src))

    return QualificationSpec(
        name=name,
        judge=judge,
        marginal_is_failure=marginal_is_failure,
        coefficient_limits=tuple(limits),
        quality=quality,
        alignment_limits=tuple(align_limits),
        alignment_runs=runs,
        alignment_scenario=scenario,
        alignment_unseen=unseen,
        alignment_draws=draws,
        outlier_threshold=outlier,
        fit_method=fit_method,
        source=source,
        health=health,
    )


# =========================================================================================
# judging
# =========================================================================================


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one check on one sensor.

    ``measured`` and ``limit`` are in ``unit`` (the display unit of the spec key, or SI/seconds
    for quality checks); ``measured_si``/``limit_si`` repeat them in SI where that differs.
    """

    check: str
    status: Status
    message: str
    measured: float | None = None
    limit: float | None = None
    unit: str = ""
    bound: float | None = None  # the CI bound used when judge = "ci"

    def to_dict(self) -> dict[str, Any]:
        return {"check": self.check, "status": self.status, "message": self.message,
                "measured": self.measured, "limit": self.limit, "unit": self.unit, "bound": self.bound}


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def judge_coefficient(term: Mapping[str, Any] | None, limit: CoefficientLimit, judge: Judge) -> CheckResult:
    """Judge one fitted term (a ``terms`` entry of ``inertia.noise-model/1``) against a limit.

    Rules (``docs/lot.md``):

    - status ``fitted``: ``judge="value"``: pass when value <= limit, else fail.
      ``judge="ci"``: fail when value > limit; marginal when value <= limit but the upper end of
      the 68 % CI exceeds it; pass when the upper CI bound is within the limit too.
    - status ``upper-bound`` (the record cannot see the term; value is its 95 % upper bound):
      pass when the bound is within the limit; otherwise marginal (the data can neither accept
      nor reject the sensor on this term), in both judging modes.
    - status ``absent`` or no such term: error (the spec asks for a term the fit did not
      estimate). (Limits of channels the recording does not have are not applied at all.)
    """
    cid, unit, f = limit.check_id, limit.display_unit, limit.factor_to_si
    lim_txt = f"{limit.term} <= {_fmt(limit.display_value)} {unit}"
    if term is None or term.get("status") == "absent" or term.get("value") is None:
        return CheckResult(cid, "error", f"{lim_txt}: the fit did not estimate {limit.term} for {limit.channel}",
                           None, limit.display_value, unit)
    value = float(term["value"]) / f
    status = term.get("status", "fitted")
    if status == "upper-bound":
        if value <= limit.display_value:
            return CheckResult(cid, "pass", f"{lim_txt}: upper bound {_fmt(value)} is within the limit",
                               value, limit.display_value, unit, value)
        why = term.get("message") or "the record cannot resolve this term"
        return CheckResult(cid, "marginal",
                           f"{lim_txt}: only an upper bound {_fmt(value)} is known ({why})",
                           value, limit.display_value, unit, value)
    if value > limit.display_value:
        return CheckResult(cid, "fail", f"{lim_txt}: measured {_fmt(value)} exceeds the limit",
                           value, limit.display_value, unit)
    if judge == "ci":
        ci = term.get("ci68")
        if ci is None or ci[1] is None:
            return CheckResult(cid, "marginal", f"{lim_txt}: measured {_fmt(value)} but no confidence interval "
                               "is available for judge = \"ci\"", value, limit.display_value, unit)
        hi = float(ci[1]) / f
        if hi > limit.display_value:
            return CheckResult(cid, "marginal",
                               f"{lim_txt}: measured {_fmt(value)} passes but its 68 % CI upper bound "
                               f"{_fmt(hi)} exceeds the limit", value, limit.display_value, unit, hi)
        return CheckResult(cid, "pass", f"{lim_txt}: measured {_fmt(value)}, CI upper bound {_fmt(hi)}",
                           value, limit.display_value, unit, hi)
    return CheckResult(cid, "pass", f"{lim_txt}: measured {_fmt(value)}", value, limit.display_value, unit)


def judge_alignment(alignment: Mapping[str, Any], limit: AlignmentLimit) -> CheckResult:
    """Judge a predicted-alignment statistic (from ``inertia.alignment/1``) against a limit.

    Times are the Monte Carlo median / 95th percentile of the enter-and-stay alignment time;
    ``std_deg``, ``rms_deg`` and ``mean_abs_deg`` are the ensemble std, the RMS against the
    truth and |mean| of the final error; ``censored_fraction`` the fraction of runs that never
    stayed in the tolerance tube. A censored time statistic (the percentile falls on censored
    runs) fails. ``aligned`` passes when the channel's verdict is ``aligned`` and fails with the
    verdict's reason otherwise (``docs/alignment.md``, "Verdicts").
    """
    cid = limit.check_id
    txt = f"{limit.aligner} {limit.channel} {limit.metric.replace('_', ' ')} <= {_fmt(limit.maximum)}"
    try:
        ali = alignment["aligners"][limit.aligner]
        ch = ali["channels"][limit.channel]
        runs = int(ali.get("runs") or alignment.get("runs") or 0)
        t = ch["alignment_time_s"]
        if limit.metric == "aligned":
            verdict = ch["verdict"]
            ok = verdict == "aligned"
            return CheckResult(cid, "pass" if ok else "fail",
                               f"{limit.aligner} {limit.channel} must be aligned: {verdict}: {ch.get('reason', '')}",
                               None, None, "")
        if limit.metric in ("median_s", "p95_s"):
            value = t[limit.metric[:-2]]
        elif limit.metric == "std_deg":
            value = ch["final_error_deg"]["std"]
        elif limit.metric == "rms_deg":
            value = ch["final_error_deg"]["rms"]
        elif limit.metric == "mean_abs_deg":
            value = abs(ch["final_error_deg"]["mean"])
        else:
            value = float(t.get("censored", 0)) / runs if runs else None
    except (KeyError, TypeError) as exc:
        return CheckResult(cid, "error", f"{txt}: the alignment result has no {exc}", None, limit.maximum, limit.unit)
    censored = limit.metric in ("median_s", "p95_s") and bool(t.get(f"{limit.metric[:-2]}_censored"))
    if value is None or censored:
        shown = "" if value is None else f" (> {_fmt(float(value))} s, the end of the run)"
        return CheckResult(cid, "fail", f"{txt}: not reached within the run: censored{shown}", None,
                           limit.maximum, limit.unit)
    value = float(value)
    status: Status = "pass" if value <= limit.maximum else "fail"
    verb = "within" if status == "pass" else "exceeds"
    return CheckResult(cid, status, f"{txt}: predicted {_fmt(value)} {verb} the limit", value, limit.maximum, limit.unit)
