"""Exporters of a fitted :class:`~inertia_cli.noise.model.NoiseModel` for other tools.

Each format writes SI numbers with full precision (``repr``), states its convention in the
file itself, and has a round-trip test (write, parse back, same numbers). The conventions are
documented in ``docs/exports.md``.

Formats
-------
``kalibr``
    Kalibr ``imu.yaml`` (ethz-asl/kalibr wiki "IMU Noise Model"): ``*_noise_density`` is the
    IEEE N (continuous white-noise density, two-sided: rad/s/sqrt(Hz), m/s^2/sqrt(Hz)) and
    ``*_random_walk`` is K (rad/s^2/sqrt(Hz), m/s^3/sqrt(Hz)). Kalibr takes one isotropic value
    per sensor: we write the **worst (largest) axis** by default, so that a filter tuned with it
    is not over-confident on any axis (the choice of ori-drs/allan_variance_ros); ``axis="rms"``
    writes the root-mean-square over the axes instead. Bias instability B has no place in the
    Kalibr model and is **not** folded into the random walk (listed in a comment only).
``openvins``
    The same numbers in OpenVINS' ``kalibr_imu_chain.yaml`` layout (``imu0:`` block with
    ``T_i_b`` identity, ``model: calibrated``, ``time_offset: 0.0``).
``matlab``
    MATLAB ``gyroparams`` / ``accelparams`` (Navigation / Sensor Fusion Toolbox) as a ``.m``
    script, or as JSON when the file name ends in ``.json``: ``NoiseDensity`` = N
    ((rad/s)/sqrt(Hz), (m/s^2)/sqrt(Hz)), ``BiasInstability`` = B (rad/s, m/s^2, the IEEE
    coefficient, plateau / 0.664, as MATLAB's Allan-variance example computes it),
    ``RandomWalk`` = K ((rad/s)*sqrt(Hz), (m/s^2)*sqrt(Hz)), each a 1x3 [x y z] vector.
``csv``
    A flat table, one row per channel and coefficient, with value, 68 % interval, status,
    SI unit and message.

Terms reported as ``upper-bound`` are exported at the bound the model uses (conservative for
a filter: ``Term.joint_bound`` when the fit gives one, else the term's own 95 % bound; the
``csv`` table lists the own bound, as the model JSON's ``value``); ``absent`` terms as 0.
Both are named in the file's comments.
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import Any, Literal

from ..errors import UsageError
from .model import TERM_NAMES, NoiseModel

__all__ = [
    "EXPORT_FORMATS",
    "kalibr_yaml",
    "openvins_yaml",
    "matlab_script",
    "matlab_json",
    "model_csv",
    "check_export_format",
    "render_export",
    "export_model",
]

#: Formats accepted by :func:`export_model`.
EXPORT_FORMATS: tuple[str, ...] = ("kalibr", "openvins", "matlab", "csv")

_AXES = ("x", "y", "z")


def _num(v: float) -> str:
    """A float with round-trip precision, in a form YAML, MATLAB and CSV all read."""
    return repr(float(v))


def _kind_channels(model: NoiseModel, kind: str) -> list[str]:
    return [n for n, ch in model.channels.items() if ch.kind == kind]


def _pick(model: NoiseModel, kind: str, term: str, axis: str) -> tuple[float, str, list[str]]:
    """One isotropic value of ``term`` for ``kind``: (value, how chosen, notes)."""
    names = _kind_channels(model, kind)
    vals = {n: model.channels[n].value(term) for n in names}
    notes = []
    for n in names:
        st = model.channels[n].terms[term].status
        if st == "upper-bound":
            notes.append(f"{n} {term} is a 95 % upper bound (the data cannot see it)")
        elif st == "absent":
            notes.append(f"{n} {term} is absent (written as 0)")
    if axis == "worst":
        n = max(vals, key=lambda k: vals[k])
        return vals[n], f"worst axis, {n}", notes
    if axis == "rms":
        return math.sqrt(sum(v * v for v in vals.values()) / len(vals)), "rms over " + ", ".join(names), notes
    raise UsageError(f"axis={axis!r}: expected 'worst' or 'rms'")


def _update_rate(model: NoiseModel, update_rate_hz: float | None) -> float:
    rate = update_rate_hz if update_rate_hz is not None else model.sample_rate_hz
    if rate is None or not (math.isfinite(float(rate)) and float(rate) > 0):
        raise UsageError(
            "update_rate: the model has no sample_rate_hz; give the IMU rate explicitly (update_rate_hz)"
        )
    return float(rate)


def _kalibr_lines(model: NoiseModel, axis: str, indent: str) -> tuple[list[str], list[str]]:
    body: list[str] = []
    notes: list[str] = []
    for kind, prefix, units in (
        ("accel", "accelerometer", ("m/s^2/sqrt(Hz)", "m/s^3/sqrt(Hz)")),
        ("gyro", "gyroscope", ("rad/s/sqrt(Hz)", "rad/s^2/sqrt(Hz)")),
    ):
        if not _kind_channels(model, kind):
            notes.append(f"no {kind} channels in the model: {prefix}_* not written")
            continue
        for term, field, unit in (("N", "noise_density", units[0]), ("K", "random_walk", units[1])):
            v, how, n = _pick(model, kind, term, axis)
            notes += n
            body.append(f"{indent}{prefix}_{field}: {_num(v)}  # [{unit}] IEEE {term}, {how}")
        bs = [f"{c} {model.channels[c].value('B'):.6g}" for c in _kind_channels(model, kind)]
        notes.append(f"{kind} bias instability B (not part of the Kalibr model, not folded in): " + ", ".join(bs))
    return body, notes


def _header(model: NoiseModel, title: str) -> list[str]:
    from .. import __version__

    return [
        f"# {title} written by inertia {__version__} from an inertia.noise-model/1 fit",
        f"# source: {model.source or 'unknown'}",
        "# Densities are continuous-time and two-sided (docs/conventions.md): N [unit/sqrt(Hz)] is",
        "# the ADEV at tau = 1 s of the white term, K [unit/s/sqrt(Hz)] the +1/2 line at tau = 3 s.",
        "# Discrete per-sample values: sigma_d = N * sqrt(update_rate), sigma_bd = K / sqrt(update_rate).",
    ]


def kalibr_yaml(model: NoiseModel, *, axis: str = "worst", update_rate_hz: float | None = None,
                rostopic: str = "/imu0") -> str:
    """Kalibr ``imu.yaml`` text (see the module docstring for the convention)."""
    rate = _update_rate(model, update_rate_hz)
    body, notes = _kalibr_lines(model, axis, "")
    lines = _header(model, "Kalibr imu.yaml") + [f"# note: {n}" for n in notes] + body
    lines += [f"rostopic: {rostopic}", f"update_rate: {_num(rate)}  # [Hz]"]
    return "\n".join(lines) + "\n"


def openvins_yaml(model: NoiseModel, *, axis: str = "worst", update_rate_hz: float | None = None,
                  rostopic: str = "/imu0") -> str:
    """OpenVINS ``kalibr_imu_chain.yaml`` text: the Kalibr numbers in an ``imu0:`` block."""
    rate = _update_rate(model, update_rate_hz)
    body, notes = _kalibr_lines(model, axis, "  ")
    lines = ["%YAML:1.0", ""] + _header(model, "OpenVINS kalibr_imu_chain.yaml")
    lines += [f"# note: {n}" for n in notes] + ["imu0:"]
    lines += [
        "  T_i_b:",
        "    - [1.0, 0.0, 0.0, 0.0]",
        "    - [0.0, 1.0, 0.0, 0.0]",
        "    - [0.0, 0.0, 1.0, 0.0]",
        "    - [0.0, 0.0, 0.0, 1.0]",
    ]
    lines += body
    lines += ["  model: calibrated", f"  rostopic: {rostopic}", "  time_offset: 0.0",
              f"  update_rate: {_num(rate)}  # [Hz]"]
    return "\n".join(lines) + "\n"


_MATLAB_FIELDS = (
    ("NoiseDensity", "N", {"gyro": "(rad/s)/sqrt(Hz)", "accel": "(m/s^2)/sqrt(Hz)"}),
    ("BiasInstability", "B", {"gyro": "rad/s", "accel": "m/s^2"}),
    ("RandomWalk", "K", {"gyro": "(rad/s)*sqrt(Hz)", "accel": "(m/s^2)*sqrt(Hz)"}),
)


def _matlab_vectors(model: NoiseModel) -> dict[str, dict[str, list[float]]]:
    """{"gyroparams"|"accelparams": {field: [x, y, z]}}; a missing axis repeats the worst one."""
    out: dict[str, dict[str, list[float]]] = {}
    for kind, obj in (("gyro", "gyroparams"), ("accel", "accelparams")):
        names = _kind_channels(model, kind)
        if not names:
            continue
        fields = {}
        for field, term, _ in _MATLAB_FIELDS:
            by_axis = {n[-1]: model.channels[n].value(term) for n in names}
            worst = max(by_axis.values())
            fields[field] = [by_axis.get(a, worst) for a in _AXES]
        out[obj] = fields
    return out


def matlab_script(model: NoiseModel) -> str:
    """A MATLAB ``.m`` script defining ``gyroParams`` / ``accelParams`` objects."""
    lines = [f"%{line[1:]}" for line in _header(model, "MATLAB gyroparams/accelparams")]
    lines.append("% Vectors are [x y z]; a missing axis repeats the worst present one. NoiseType is not set")
    lines.append("% (MATLAB's default); how imuSensor scales N per NoiseType was not verified against MATLAB.")
    for obj, fields in _matlab_vectors(model).items():
        kind = "gyro" if obj == "gyroparams" else "accel"
        var = "gyroParams" if kind == "gyro" else "accelParams"
        lines.append(f"{var} = {obj}( ...")
        for i, (field, term, units) in enumerate(_MATLAB_FIELDS):
            vec = " ".join(_num(v) for v in fields[field])
            sep = ", ..." if i < len(_MATLAB_FIELDS) - 1 else ");"
            lines.append(f"    '{field}', [{vec}]{sep}  % [{units[kind]}] IEEE {term}")
    return "\n".join(lines) + "\n"


def matlab_json(model: NoiseModel) -> str:
    """The same fields as :func:`matlab_script`, as JSON (``{"gyroparams": {...}, ...}``)."""
    doc: dict[str, Any] = {"schema": "inertia.matlab-imuparams/1"}
    vecs = _matlab_vectors(model)
    for obj, fields in vecs.items():
        kind = "gyro" if obj == "gyroparams" else "accel"
        doc[obj] = dict(fields)
        doc[obj]["units"] = {f: u[kind] for f, _, u in _MATLAB_FIELDS}
    from ..report.json import dumps_json

    return dumps_json(doc)


#: Columns of :func:`model_csv`.
CSV_COLUMNS = ("channel", "kind", "term", "value", "ci68_lo", "ci68_hi", "status", "unit", "message")


def model_csv(model: NoiseModel) -> str:
    """Flat CSV table: one row per channel and IEEE term, plus ``GMk_sigma`` / ``GMk_tau_c``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for name, ch in model.channels.items():
        units = ch.units()
        for term in TERM_NAMES:
            t = ch.terms[term]
            lo, hi = t.ci68 if t.ci68 is not None else ("", "")
            w.writerow([name, ch.kind, term, _num(t.value), lo if lo == "" else _num(lo),
                        hi if hi == "" else _num(hi), t.status, units[term], t.message or ""])
        rate_unit = "rad/s" if ch.kind == "gyro" else "m/s^2"
        for k, g in enumerate(ch.gauss_markov, start=1):
            for q, v, ci, unit in (("sigma", g.sigma, g.sigma_ci68, rate_unit), ("tau_c", g.tau_c_s, g.tau_c_ci68, "s")):
                lo, hi = ci if ci is not None else ("", "")
                w.writerow([name, ch.kind, f"GM{k}_{q}", _num(v), lo if lo == "" else _num(lo),
                            hi if hi == "" else _num(hi), g.status, unit, g.message or ""])
    return buf.getvalue()


def check_export_format(fmt: str) -> str:
    """``fmt`` if it is one of :data:`EXPORT_FORMATS`, else UsageError (exit 2) naming them."""
    if fmt not in EXPORT_FORMATS:
        raise UsageError(f"--export / export format {fmt!r}: expected one of {', '.join(EXPORT_FORMATS)}")
    return fmt


def render_export(model: NoiseModel, fmt: str, *, path: str | os.PathLike[str] | None = None,
                  axis: str = "worst", update_rate_hz: float | None = None) -> str:
    """Text of ``model`` in format ``fmt`` (``kalibr``, ``openvins``, ``matlab``, ``csv``).

    For ``matlab`` the format follows ``path``'s suffix: ``.json`` gives JSON, else a script.
    """
    check_export_format(fmt)
    if fmt == "kalibr":
        return kalibr_yaml(model, axis=axis, update_rate_hz=update_rate_hz)
    if fmt == "openvins":
        return openvins_yaml(model, axis=axis, update_rate_hz=update_rate_hz)
    if fmt == "matlab":
        if path is not None and str(path).lower().endswith(".json"):
            return matlab_json(model)
        return matlab_script(model)
    if fmt == "csv":
        return model_csv(model)
    raise AssertionError(fmt)  # unreachable: check_export_format


def export_model(model: NoiseModel, fmt: Literal["kalibr", "openvins", "matlab", "csv"] | str,
                 path: str | os.PathLike[str], *, force: bool = False, axis: str = "worst",
                 update_rate_hz: float | None = None) -> Path:
    """Write ``model`` to ``path`` in ``fmt``, atomically (never overwrites without ``force``)."""
    from ..io.output import atomic_write_text

    text = render_export(model, fmt, path=path, axis=axis, update_rate_hz=update_rate_hz)
    return atomic_write_text(path, text, force=force)
