"""The ``inertia`` command line: parse options, call :mod:`inertia_cli.api`, render, exit.

This module holds no science and imports no numpy at start-up (``inertia --help`` stays
fast): each command imports the API and renderers it needs inside its body. Commands are
thin (about 15 lines): convert display-unit options to SI, call one API function, hand the
result to :mod:`inertia_cli.report`, return an exit code. Errors are mapped to the exit codes
of :class:`inertia_cli.errors.ExitCode` by :func:`main`.
"""

from __future__ import annotations

import functools
import inspect
import math
import signal
import os
import sys
import threading
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

try:  # typer >= 0.22 vendors its own copy of click
    from typer._click import exceptions as _click_exc
except ImportError:  # pragma: no cover - older typer uses click itself
    from click import exceptions as _click_exc  # type: ignore[no-redef]

from . import __version__
from .errors import ExitCode, InertiaError, InertiaWarning

app = typer.Typer(
    name="inertia",
    help=(
        "Inertial-sensor test bench tool: ingest static recordings, Allan deviation and PSD, "
        "IEEE 952 noise-model fit and synthesis, platform-INS alignment prediction and "
        "sensor-lot qualification."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)

# Shared option types --------------------------------------------------------------------
JsonOpt = Annotated[bool, typer.Option("--json", help="Print the result as JSON on stdout.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar, no notes on stderr.")]
ForceOpt = Annotated[bool, typer.Option("--force", help="Overwrite existing output files.")]


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"inertia {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version_callback, is_eager=True, help="Show the version and exit.")
    ] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Show a traceback on internal errors.")] = False,
) -> None:
    """Inertial-sensor noise analysis and platform-INS alignment prediction."""


def _echo(text: str) -> None:
    """Write ``text`` to stdout (no extra newline if it ends with one).

    A closed stdout, or one that cannot take the text (``> /dev/full``, a closed pipe), is an
    :class:`~inertia_cli.errors.OutputError` (exit 5), not a traceback.
    """
    from .errors import OutputError
    from .io.textfile import utf8_safe

    text = utf8_safe(text)
    out = sys.stdout
    if out is None:  # fd 1 was closed when Python started
        raise OutputError("stdout is closed: cannot print the result (give it a file or a pipe, or use an output option)")
    try:
        out.write(text if text.endswith("\n") else text + "\n")
        out.flush()
    except ValueError as exc:  # "I/O operation on closed file"
        raise OutputError("stdout is closed: cannot print the result") from exc
    except OSError as exc:
        _discard_stdout()
        raise OutputError(f"stdout: cannot print the result: {exc.strerror or exc}") from exc


def _discard_stdout() -> None:
    """Point fd 1 at /dev/null, so that the interpreter's final flush of what stdout still
    buffers cannot fail again after we reported the error (Python would then exit 120)."""
    import os

    try:
        fd = sys.stdout.fileno()
    except (AttributeError, ValueError, OSError):  # not a real file (captured in tests)
        return
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, fd)
    os.close(null)


# =========================================================================================
# shared by the commands: reading options, output set, small parsers
# =========================================================================================

ColumnsOpt = Annotated[
    Optional[list[str]],
    typer.Option("--columns", help="CSV column names for channels, e.g. gyro_x=GyroX,time_s=Time (repeatable)."),
]
GyroUnitOpt = Annotated[
    Optional[str],
    typer.Option("--gyro-unit", help="Gyro unit if the header has none: rad/s deg/s deg/h, or increments rad deg arcsec."),
]
AccelUnitOpt = Annotated[
    Optional[str],
    typer.Option("--accel-unit", help="Accelerometer unit if the header has none: m/s^2 g mg ug, or increments m/s."),
]
RateOpt = Annotated[Optional[float], typer.Option("--rate", help="Sample rate [Hz]; required without a time column.")]
DatasetOpt = Annotated[
    Optional[list[str]],
    typer.Option("--dataset", help="HDF5 dataset for a channel, e.g. gyro_x=/data/gx (repeatable)."),
]
AllowGapsOpt = Annotated[bool, typer.Option("--allow-gaps", help="Keep sampling gaps (marked) instead of refusing.")]
OutliersOpt = Annotated[str, typer.Option("--outliers", help="Samples the health screen flags as outliers: keep (default, with a warning) or remove (linear interpolation) before the fit.")]


def _joined(values: Optional[list[str]]) -> Optional[str]:
    return ",".join(values) if values else None


@dataclass(frozen=True)
class ReadOptions:
    """The reading options of a command (``--columns --gyro-unit --accel-unit --rate --dataset
    --allow-gaps``, docs/data-format.md), as keyword arguments of :func:`inertia_cli.io.read_recording`."""

    columns: Optional[str] = None
    gyro_unit: Optional[str] = None
    accel_unit: Optional[str] = None
    rate_hz: Optional[float] = None
    datasets: Optional[str] = None
    allow_gaps: bool = False

    def kwargs(self) -> dict[str, Any]:
        """The options given (``None`` and a false ``allow_gaps`` left out: the readers' defaults)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) not in (None, False)}


# (parameter name, type with its typer option, default): the order they appear in --help
_READ_PARAMS: tuple[tuple[str, Any, Any], ...] = (
    ("columns", ColumnsOpt, None), ("gyro_unit", GyroUnitOpt, None), ("accel_unit", AccelUnitOpt, None),
    ("rate", RateOpt, None), ("dataset", DatasetOpt, None), ("allow_gaps", AllowGapsOpt, False),
)
_COMMON_TAIL = ("force", "json_", "json_out", "quiet")  # the reading options go just before these


def _reading(*, allow_gaps: bool = True) -> Callable[[Callable[..., int]], Callable[..., int]]:
    """Give a command the shared reading options; it receives them as ``read: ReadOptions``.

    ``allow_gaps=False`` leaves out ``--allow-gaps`` (``qualify`` keeps gaps for its checks).
    """

    def deco(func: Callable[..., int]) -> Callable[..., int]:
        sig = inspect.signature(func, eval_str=True)
        own = [p for p in sig.parameters.values() if p.name != "read"]
        at = next((i for i, p in enumerate(own) if p.name in _COMMON_TAIL), len(own))
        added = [inspect.Parameter(name, inspect.Parameter.POSITIONAL_OR_KEYWORD, default=default, annotation=ann)
                 for name, ann, default in _READ_PARAMS if allow_gaps or name != "allow_gaps"]

        @functools.wraps(func)
        def command(**kwargs: Any) -> int:
            read = ReadOptions(columns=_joined(kwargs.pop("columns")), gyro_unit=kwargs.pop("gyro_unit"),
                               accel_unit=kwargs.pop("accel_unit"), rate_hz=kwargs.pop("rate"),
                               datasets=_joined(kwargs.pop("dataset")), allow_gaps=kwargs.pop("allow_gaps", False))
            return func(read=read, **kwargs)

        command.__signature__ = sig.replace(parameters=own[:at] + added + own[at:])  # type: ignore[attr-defined]
        return command

    return deco


def _outputs(force: bool, *inputs: Any) -> Any:
    """The command's :class:`~inertia_cli.io.output.OutputSet` (declare outputs on it, then ``with``)."""
    from .io.output import OutputSet

    return OutputSet(force=force, inputs=[Path(p) for p in inputs if isinstance(p, (str, Path))])


def _names(text: Optional[str], *, drop_empty: bool = False) -> Optional[list[str]]:
    """``gyro_x,gyro_y`` -> ``["gyro_x", "gyro_y"]`` (``None`` passes through)."""
    if text is None:
        return None
    names = [c.strip() for c in text.split(",")]
    return [c for c in names if c] if drop_empty else names


_NO_READ = ReadOptions()


# =========================================================================================
# ingest / info (issue 2)
# =========================================================================================


@app.command("ingest")
@_reading()
def ingest_cmd(
    input: Annotated[Path, typer.Argument(help="Recording: .csv, .txt, .csv.gz, .h5 or .hdf5.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="Output file (.h5 canonical layout, or .csv).")],
    read: ReadOptions = _NO_READ,
    force: ForceOpt = False,
    json_: JsonOpt = False,
    quiet: QuietOpt = False,
) -> int:
    """Validate a recording and convert it to the canonical HDF5 layout (SI units); print a summary."""
    from .api import ingest
    from .io.writer import output_format
    from .report.json import dumps_json
    from .report.recording_text import render_ingest

    with _outputs(force, input).file("-o/--output", output, check=output_format):
        res = ingest(input, output, **read.kwargs(), force=force, quiet=quiet)
    _echo(dumps_json(res) if json_ else render_ingest(res))
    return 0


@app.command("info")
@_reading()
def info_cmd(
    input: Annotated[Path, typer.Argument(help="Recording: .csv, .txt, .csv.gz, .h5 or .hdf5.")],
    read: ReadOptions = _NO_READ,
    json_: JsonOpt = False,
    quiet: QuietOpt = False,
) -> int:
    """Validate a recording and print its summary (samples, rate, gaps, jitter, channel statistics)."""
    from .api import info
    from .report.json import dumps_json
    from .report.recording_text import render_summary

    res = info(input, **read.kwargs(), quiet=quiet)
    _echo(dumps_json(res) if json_ else render_summary(res))
    return 0


# =========================================================================================
# allan (issue 3)
# =========================================================================================


@app.command("allan")
@_reading()
def allan_cmd(
    input: Annotated[Path, typer.Argument(help="Recording: .csv, .txt, .csv.gz, .h5 or .hdf5.")],
    taus: Annotated[str, typer.Option("--taus", help="octave, decade, log:N (N per decade), all (O(N^2)), or taus in s: 0.1,1,10.")] = "octave",
    estimator: Annotated[str, typer.Option("--estimator", help="oadev (overlapping Allan), ohdev (overlapping Hadamard), mdev (modified), adev, hdev.")] = "oadev",
    ci: Annotated[float, typer.Option("--ci", help="Confidence level of the intervals (0.683 = 1 sigma).")] = 0.683,
    output: Annotated[Optional[Path], typer.Option("--output", "-o", help="CSV file: one row per channel and tau (SI).")] = None,
    plot: Annotated[Optional[Path], typer.Option("--plot", help="Plot file: .png, .svg or .pdf.")] = None,
    psd_out: Annotated[Optional[Path], typer.Option("--psd", help="Also write the two-sided Welch PSD as CSV.")] = None,
    channels: Annotated[Optional[str], typer.Option("--channels", help="Channels, e.g. gyro_x,gyro_y (default all).")] = None,
    noise_model: Annotated[Optional[Path], typer.Option("--noise-model", help="Noise-model JSON giving the noise type per tau for the CIs.")] = None,
    display_units: Annotated[bool, typer.Option("--display-units", help="Table and plot in deg/h, ug or mg (never JSON/CSV).")] = False,
    read: ReadOptions = _NO_READ,
    force: ForceOpt = False,
    json_: JsonOpt = False,
    quiet: QuietOpt = False,
) -> int:
    """Allan / Hadamard / modified deviation of every channel with confidence intervals."""
    from .api import allan, psd
    from .io import read_recording
    from .io.output import atomic_write_text
    from .io.reader import input_format
    from .noise.taus import parse_tau_spec
    from .report.allan_text import allan_csv, psd_csv, render_allan
    from .report.json import dumps_json

    chans = _names(channels, drop_empty=True)
    with _outputs(force, input, noise_model).file("-o/--output", output).file("--psd", psd_out).plot("--plot", plot):
        reading = {**read.kwargs(), "quiet": quiet}
        # an HDF5 file is streamed (bounded memory); CSV is read once into memory for both results
        src = input if input_format(input) == "hdf5" else read_recording(input, **reading)
        more = reading if src is input else {}
        res = allan(src, taus=parse_tau_spec(taus), estimator=estimator, ci_level=ci, channels=chans,
                    noise_model=noise_model, **more)
        if output is not None:
            atomic_write_text(output, allan_csv(res), force=force)
        if psd_out is not None:
            atomic_write_text(psd_out, psd_csv(psd(src, channels=chans, **more)), force=force)
        if plot is not None:
            from .report.allan_plot import plot_allan

            plot_allan(res, plot, display_units=display_units, force=force, title=str(input.name))
    _echo(dumps_json(res) if json_ else render_allan(res, display_units=display_units))
    return 0


# =========================================================================================
# fit / synth (issue 4)
# =========================================================================================


# ---- synth (issue 4, part A) --------------------------------------------------------------


def _parse_level(text: Optional[str]) -> "float | dict[str, float] | None":
    """``--level 1e-5`` or ``--level gyro=4.8e-9,accel=1e-5`` (SI units of the channels)."""
    if text is None:
        return None
    from .errors import UsageError

    try:
        if "=" not in text:
            return float(text)
        return {k.strip(): float(v) for k, v in (item.split("=", 1) for item in text.split(","))}
    except ValueError:
        raise UsageError(f"--level {text!r}: expected a number or kind=number pairs, e.g. gyro=4.8e-9,accel=1e-5") from None


@app.command("synth")
def synth_cmd(
    model: Annotated[Optional[Path], typer.Argument(help="Noise-model JSON (inertia.noise-model/1); omit with --color.")] = None,
    duration: Annotated[float, typer.Option("--duration", help="Duration in seconds.")] = ...,  # type: ignore[assignment]
    rate: Annotated[Optional[float], typer.Option("--rate", help="Sample rate [Hz] (default: the model's).")] = None,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Random seed (default: a fresh one, printed).")] = None,
    output: Annotated[Path, typer.Option("--output", "-o", help="Output recording: .h5, .hdf5, .csv or .csv.gz.")] = ...,  # type: ignore[assignment]
    lat_deg: Annotated[float, typer.Option("--lat-deg", help="Latitude of the static signal, degrees.")] = 45.0,
    noise_only: Annotated[bool, typer.Option("--noise-only", help="No gravity / Earth rate, noise only.")] = False,
    color: Annotated[Optional[str], typer.Option("--color", help="Paper colour noise: violet, blue, white, pink or red.")] = None,
    level: Annotated[Optional[str], typer.Option("--level", help="Colour level [SI]: per-sample driving std; X or gyro=X,accel=Y.")] = None,
    channels: Annotated[Optional[str], typer.Option("--channels", help="Channels to generate, e.g. gyro_x,gyro_y.")] = None,
    force: ForceOpt = False,
    json_: JsonOpt = False,
    quiet: QuietOpt = False,
) -> int:
    """Synthesize a static recording whose noise has a model's exact Allan variance (or a paper colour)."""
    from .api import synth
    from .io.writer import output_format
    from .report.json import dumps_json
    from .report.synth_text import render_synth
    from .units import DEG_TO_RAD

    with _outputs(force, model).file("-o/--output", output, check=output_format):
        res = synth(model, duration_s=duration, sample_rate_hz=rate, output=output, seed=seed,
                    lat_rad=lat_deg * DEG_TO_RAD, noise_only=noise_only, color=color, level=_parse_level(level),
                    channels=_names(channels), force=force, quiet=quiet)
    _echo(dumps_json(res) if json_ else render_synth(res))
    return 0


# ---- fit (issue 4, part B) ----------------------------------------------------------------


@app.command("fit")
@_reading()
def fit_cmd(
    input: Annotated[Path, typer.Argument(help="Static recording (.csv, .txt, .csv.gz, .h5, .hdf5) or an Allan table (inertia allan -o/--json output, or a CSV with tau_s and adev/avar columns).")],
    output: Annotated[Optional[Path], typer.Option("--output", "-o", help="Write the model JSON (inertia.noise-model/1).")] = None,
    method: Annotated[str, typer.Option("--method", help="weighted (log-AVAR GLS Allan fit, cross-checked with the PSD fit), psd (PSD slopes) or ieee-points (classic read-offs).")] = "weighted",
    gauss_markov: Annotated[int, typer.Option("--gauss-markov", help="Add 0, 1 or 2 first-order Gauss-Markov terms.")] = 0,
    terms: Annotated[str, typer.Option("--terms", help="IEEE terms to fit, e.g. N,B,K (the others are absent).")] = "Q,N,B,K,R",
    channels: Annotated[Optional[str], typer.Option("--channels", help="Channels to fit, e.g. gyro_x,gyro_y.")] = None,
    plot: Annotated[Optional[Path], typer.Option("--plot", help="Write a plot: ADEV with CIs, fitted terms, PSD vs model.")] = None,
    export: Annotated[Optional[str], typer.Option("--export", help="Also export: kalibr, openvins, matlab or csv.")] = None,
    export_file: Annotated[Optional[Path], typer.Option("--export-file", help="File for --export.")] = None,
    ci: Annotated[str, typer.Option("--ci", help="68 % intervals from the fit covariance, or a parametric bootstrap.")] = "covariance",
    n_boot: Annotated[int, typer.Option("--n-boot", help="Bootstrap replicates (--ci bootstrap).")] = 100,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Bootstrap seed (default: fresh, recorded in the JSON).")] = None,
    samples: Annotated[Optional[int], typer.Option("--samples", help="Allan table: rate samples of the record it came from (where the table has no n column).")] = None,
    read: ReadOptions = _NO_READ,
    outliers: OutliersOpt = "keep",
    force: ForceOpt = False,
    json_: JsonOpt = False,
    quiet: QuietOpt = False,
) -> int:
    """Fit the IEEE 952 noise model (Q N B K R, with 68 % CIs, statuses and adequacy) of a static recording or an Allan table."""
    from .api import export as export_model, fit
    from .errors import UsageError
    from .noise.export import check_export_format
    from .noise.model import save_noise_model
    from .report.json import dumps_json
    from .report.text import render_fit

    from .health import check_outlier_policy

    check_outlier_policy(outliers)
    if (export is None) != (export_file is None):
        raise UsageError("--export and --export-file go together (e.g. --export kalibr --export-file imu.yaml)")
    outs = (_outputs(force, input).file("-o/--output", output).plot("--plot", plot)
            .file("--export-file", export_file, check=lambda _: check_export_format(export)))  # type: ignore[arg-type]
    with outs:
        run = fit(input, method=method, gauss_markov=gauss_markov, terms=_names(terms, drop_empty=True),
                  channels=_names(channels), diagnostics=plot is not None, ci=ci, n_boot=n_boot, seed=seed,
                  **read.kwargs(), quiet=quiet, outliers=outliers, samples=samples)
        if output is not None:
            save_noise_model(run.model, output, force=force)
        if plot is not None:
            from .report.fit_plot import plot_fit

            plot_fit(run, plot, force=force)
        if export is not None and export_file is not None:
            export_model(run.model, export, export_file, force=force)
    _echo(dumps_json(run) if json_ else render_fit(run.model))
    return 0


# =========================================================================================
# align / reproduce (issue 5)
# =========================================================================================


def _triple(text: Optional[str], what: str) -> Optional[tuple[float, float, float]]:
    """Parse "X,Y,Z" into three floats (None passes through)."""
    if text is None:
        return None
    from .errors import UsageError

    parts = [p.strip() for p in text.split(",")]
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise UsageError(f"{what}: expected three comma-separated numbers, got {text!r}") from None
    if len(vals) != 3:
        raise UsageError(f"{what}: expected three comma-separated numbers, got {text!r}")
    if not all(math.isfinite(v) for v in vals):
        raise UsageError(f"{what}: expected three finite numbers, got {text!r}")
    return vals  # type: ignore[return-value]


@app.command("align")
def align_cmd(
    scenario: Annotated[Optional[Path], typer.Option("--scenario", help="Scenario file (TOML, keys in docs/alignment.md).")] = None,
    aligner: Annotated[Optional[str], typer.Option("--aligner", help="two-stage | optimization | kalman | both (the paper's two) | all (the paper's two and kalman).")] = None,
    optimizer: Annotated[Optional[str], typer.Option("--optimizer", help="sd | fr | pr | hs | dfp | bfgs.")] = None,
    priority: Annotated[Optional[str], typer.Option("--priority", help="speed | accuracy | balance.")] = None,
    noise_model: Annotated[Optional[Path], typer.Option("--noise-model", help="NoiseModel JSON driving the sensor noise.")] = None,
    noise_color: Annotated[Optional[str], typer.Option("--noise-color", help="violet | blue | white | pink | red.")] = None,
    noise_level: Annotated[Optional[float], typer.Option("--noise-level", help="Multiplier of the paper levels (1e-3 deg/h, 1e-5 m/s^2).")] = None,
    lat_deg: Annotated[Optional[float], typer.Option("--lat-deg", help="Latitude [deg], negative south (default 45).")] = None,
    initial_deg: Annotated[Optional[str], typer.Option("--initial-deg", help="Initial errors ROLL,PITCH,HEADING [deg] (default 4,4,-4).")] = None,
    tolerance_deg: Annotated[Optional[float], typer.Option("--tolerance-deg", help="Half-width of the tube [deg] (0.05).")] = None,
    t_max_s: Annotated[Optional[float], typer.Option("--t-max-s", help="Simulated time [s] (900).")] = None,
    sample_rate_hz: Annotated[Optional[float], typer.Option("--sample-rate-hz", help="Simulation rate [Hz] (10).")] = None,
    runs: Annotated[Optional[int], typer.Option("--runs", help="Monte Carlo runs (1).")] = None,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Root seed (default: fresh, reported).")] = None,
    gyro_bias_deg_h: Annotated[Optional[str], typer.Option("--gyro-bias-deg-h", help="Gyro biases X,Y,Z [deg/h] (E, N, U).")] = None,
    accel_bias_m_s2: Annotated[Optional[str], typer.Option("--accel-bias-m-s2", help="Accelerometer biases X,Y,Z [m/s^2].")] = None,
    output: Annotated[Optional[Path], typer.Option("--output", "-o", help="Write the inertia.alignment/1 JSON here.")] = None,
    plot: Annotated[Optional[Path], typer.Option("--plot", help="Write the transients figure (PNG, PDF or SVG).")] = None,
    attribute: Annotated[bool, typer.Option("--attribute", help="Also attribute the heading error by Monte Carlo re-runs per noise term (as inertia predict; noise model only).")] = False,
    force: ForceOpt = False,
    json_: JsonOpt = False,
    quiet: QuietOpt = False,
) -> int:
    """Simulate platform-INS initial alignment on a static pad: verdicts, times, errors against the tube and the bound."""
    from .api import align
    from .ins.scenario import check_cli_values
    from .io.output import atomic_write_text
    from .report.align_report import alignment_text
    from .report.json import dumps_json
    from .report.progress import Progress
    from .units import DEG_TO_RAD, DPH_TO_RAD_S

    outs = _outputs(force, scenario, noise_model).file("-o/--output", output).plot("--plot", plot).check()
    ini = _triple(initial_deg, "--initial-deg")
    gb, ab = _triple(gyro_bias_deg_h, "--gyro-bias-deg-h"), _triple(accel_bias_m_s2, "--accel-bias-m-s2")
    si = dict(lat_rad=None if lat_deg is None else lat_deg * DEG_TO_RAD,
              initial_rad=None if ini is None else (ini[1] * DEG_TO_RAD, ini[0] * DEG_TO_RAD, ini[2] * DEG_TO_RAD),
              tolerance_rad=None if tolerance_deg is None else tolerance_deg * DEG_TO_RAD)
    check_cli_values({  # bad option values are usage errors (exit 2), before any work
        "--aligner": ("aligner", aligner), "--optimizer": ("optimizer", optimizer), "--priority": ("priority", priority),
        "--noise-color": ("noise_color", noise_color), "--noise-level": ("noise_level", noise_level),
        "--lat-deg": ("lat_rad", si["lat_rad"]), "--initial-deg": ("initial_rad", si["initial_rad"]),
        "--tolerance-deg": ("tolerance_rad", si["tolerance_rad"]), "--t-max-s": ("t_max_s", t_max_s),
        "--sample-rate-hz": ("sample_rate_hz", sample_rate_hz), "--runs": ("runs", runs), "--seed": ("seed", seed),
    })
    with outs, Progress(runs, "align", quiet=quiet) as prog:
        res = align(
            scenario, noise_model_path=noise_model, progress=prog, aligner=aligner, optimizer=optimizer,
            priority=priority, noise_color=noise_color, noise_level=noise_level, **si, t_max_s=t_max_s,
            sample_rate_hz=sample_rate_hz, runs=runs, seed=seed, attribute=attribute,
            gyro_bias_rad_s=None if gb is None else [v * DPH_TO_RAD_S for v in gb], accel_bias_m_s2=ab,
        )
        text = dumps_json(res.to_dict())
        if output is not None:
            atomic_write_text(output, text, force=force)
        if plot is not None:
            from .report.align_plot import plot_transients

            plot_transients(res, plot, force=force)
    _echo(text if json_ else alignment_text(res.to_dict()))
    return 0


reproduce_app = typer.Typer(help="Reproduce published results.", no_args_is_help=True)
app.add_typer(reproduce_app, name="reproduce")


@reproduce_app.command("paper")
def reproduce_paper_cmd(
    output: Annotated[Path, typer.Option("--output", "-o", help="Output folder (a non-empty one is replaced only with --force).")] = Path("paper-reproduction"),
    runs: Annotated[int, typer.Option("--runs", help="Monte Carlo runs per noise case.")] = 30,
    seed: Annotated[Optional[int], typer.Option("--seed", help="Root seed (default 20261212).")] = None,
    force: ForceOpt = False,
    json_: JsonOpt = False,
    quiet: QuietOpt = False,
) -> int:
    """The paper's set-up (no noise and five colours) through both aligners: Tables 2 and 3 beside the paper's."""
    from .api import reproduce_paper
    from .ins.reproduce import write_reproduction
    from .ins.scenario import check_cli_values
    from .report.json import dumps_json
    from .report.progress import Progress

    check_cli_values({"--runs": ("runs", runs), "--seed": ("seed", seed)})
    with _outputs(force).folder("-o/--output", output), Progress(6 * runs, "reproduce", quiet=quiet) as prog:
        rep = reproduce_paper(runs=runs, seed=seed, progress=prog)
        files = write_reproduction(rep, output, force=force)
    if json_:
        _echo(dumps_json({"schema": "inertia.paper-reproduction/1", "table2": rep.table2(), "table3": rep.table3(),
                          "checks": rep.checks(), "files": [str(f) for f in files]}))
    else:
        _echo((output / "tables.md").read_text(encoding="utf-8") + "\nwritten: " + ", ".join(str(f) for f in files))
    return 0


# =========================================================================================
# predict / qualify / report (issue 6)
# =========================================================================================


def _command_line() -> str:
    """The command line as typed, for reports (``inertia ...``); in-process calls say so."""
    import shlex

    if Path(sys.argv[0]).name not in ("inertia", "__main__.py"):
        return "inertia (called in-process)"
    return " ".join(["inertia"] + [shlex.quote(a) for a in sys.argv[1:]])


@app.command("predict")
@_reading()
def predict_cmd(
    recording: Annotated[Path, typer.Argument(help="A static recording (CSV, CSV.gz or HDF5).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Output folder (model.json, alignment.json, plots, report.html).")],
    scenario: Annotated[Optional[Path], typer.Option("--scenario", help="Alignment scenario (TOML, docs/alignment.md).")] = None,
    runs: Annotated[int, typer.Option("--runs", min=1, help="Monte Carlo runs.")] = 100,
    seed: Annotated[Optional[int], typer.Option("--seed", min=0, help="Seed (default: fresh, printed).")] = None,
    unseen: Annotated[str, typer.Option("--unseen", help="Terms the record cannot see: 'bound' (at their joint 95 % upper bound) or 'zero'.")] = "bound",
    draws: Annotated[Optional[int], typer.Option("--draws", min=1, help="Coefficient draws from the fit's CIs (default: one per run; K: K models, each shared by a group of runs).")] = None,
    read: ReadOptions = _NO_READ,
    outliers: OutliersOpt = "keep",
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    force: ForceOpt = False,
) -> int:
    """Predict the alignment budget of a sensor from its recording (fit + both aligners)."""
    from . import api
    from .errors import UsageError
    from .report.json import dumps_json
    from .report.lot_text import budget_text
    from .report.progress import Progress

    from .health import check_outlier_policy

    if unseen not in ("bound", "zero"):
        raise UsageError(f"--unseen must be 'bound' or 'zero', got {unseen!r}")
    check_outlier_policy(outliers)
    with _outputs(force, recording, scenario).folder("-o/--output", output), \
            Progress(None, "predict: Monte Carlo runs", quiet=quiet) as bar:
        doc = api.predict(recording, outdir=output, scenario=scenario, runs=runs, seed=seed, force=force, unseen=unseen,
                          draws=draws, outliers=outliers, read_options=read.kwargs(), command=_command_line(),
                          progress=bar)
    _echo(dumps_json(doc) if json_out else budget_text(doc["sensor"]["alignment"], doc["contributions"], doc["sensor"]["notes"])
          + f"wrote {output}/ (model.json, alignment.json, predict.json, report.html); seed {doc['seed']}")
    return 0


@app.command("qualify")
@_reading(allow_gaps=False)
def qualify_cmd(
    inputs: Annotated[list[str], typer.Argument(help="Recordings: files, folders (searched for readable recordings) or globs.")],
    spec: Annotated[Path, typer.Option("--spec", help="Qualification spec (TOML, docs/lot.md).")],
    junit: Annotated[Optional[Path], typer.Option("--junit", help="Write JUnit XML (one test case per sensor and check).")] = None,
    json_file: Annotated[Optional[str], typer.Option("--json", metavar="FILE", help="Write the full summary (inertia.qualify/1) to FILE; '-' for stdout (as --json of the other commands, instead of the text table).")] = None,
    report: Annotated[Optional[Path], typer.Option("--report", help="Write the self-contained HTML report.")] = None,
    workers: Annotated[Optional[int], typer.Option("--workers", min=1, help="Local worker processes (default: all cores).")] = None,
    scheduler: Annotated[Optional[str], typer.Option("--scheduler", help="Dask scheduler address (needs the dask extra).")] = None,
    seed: Annotated[Optional[int], typer.Option("--seed", min=0, help="Lot seed (default: fresh, printed).")] = None,
    read: ReadOptions = _NO_READ,
    outliers: OutliersOpt = "keep",
    quiet: QuietOpt = False,
    force: ForceOpt = False,
) -> int:
    """Qualify a lot of sensors against a spec: exit 0 all pass, 1 any fail or error, 3 all unreadable."""
    from . import api
    from .io.output import atomic_write_text
    from .report.json import dumps_json
    from .report.junit import junit_xml
    from .report.lot_text import qualify_text
    from .report.progress import Progress

    from .health import check_outlier_policy

    check_outlier_policy(outliers)
    json_path = None if json_file in (None, "-") else Path(json_file)
    outs = _outputs(force, spec, *inputs).file("--junit", junit).file("--json", json_path).report("--report", report)
    with outs, Progress(None, "qualify", quiet=quiet) as bar:
        summary = api.qualify(inputs, spec, seed=seed, workers=workers, scheduler=scheduler, command=_command_line(),
                              progress=bar, read_options=read.kwargs(), outliers=outliers)
        for path, render in ((junit, junit_xml), (json_path, dumps_json),
                             (report, lambda s: api.render_report([s], command=s["command"]))):
            if path is not None:
                atomic_write_text(path, render(summary), force=force)
    _echo(dumps_json(summary) if json_file == "-" else qualify_text(summary))
    return int(summary["exit_code"])


@app.command("report")
def report_cmd(
    results: Annotated[list[Path], typer.Argument(help="inertia.qualify/1 or inertia.predict/1 JSON files, or predict output folders.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The HTML file to write.")],
    quiet: QuietOpt = False,
    force: ForceOpt = False,
) -> int:
    """Render results as one self-contained HTML report (no network, images embedded)."""
    from . import api
    from .io.output import atomic_write_text

    with _outputs(force, *results).report("-o/--output", output):
        docs = api.load_results(results)
        atomic_write_text(output, api.render_report(docs, command=_command_line()), force=force)
    if not quiet:
        sys.stderr.write(f"inertia: wrote {output}\n")
    return 0


# =========================================================================================
# entry point
# =========================================================================================


def _show_warning(message, category, filename, lineno, file=None, line=None):  # type: ignore[no-untyped-def]
    if issubclass(category, InertiaWarning):
        sys.stderr.write(f"inertia: warning: {message}\n")
    else:  # pragma: no cover - third-party warnings keep their usual form
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def main(argv: Optional[list[str]] = None) -> int:
    """Run the ``inertia`` command with ``argv`` (default ``sys.argv[1:]``); return the exit code.

    Called without ``argv`` - the ``inertia`` program, ``python -m inertia_cli`` - the process
    ends here, with the exit code, without the interpreter's teardown (:func:`_end_process`).
    """
    rc = _main(argv)
    if argv is None:
        _end_process(rc)
    return rc


def _end_process(rc: int) -> None:
    """Flush stdout and stderr and end the process with ``rc`` at once (``os._exit``).

    When a command returns, its outputs are written and renamed into place, its files closed,
    its helper and worker processes ended: what is left is the interpreter's teardown (module
    clean-up, freeing every object, joining idle decoding threads), 0.1-0.2 s of nothing for
    ``inertia allan`` and ``inertia ingest`` (measured). Called only when ``main`` is the
    program, never from a library call or a test's ``main([...])``.
    """
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):  # a closed or full stdout: the command said so already
            pass
    os._exit(rc)


def _main(argv: Optional[list[str]]) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in args
    if argv is None and _wants_worker(args):  # a process of its own, not a call from a program
        # this command makes no BLAS call that threads would speed up, and OpenBLAS's thread
        # pool, started when numpy is imported, spins ~0.07 s of CPU on the core the worker needs
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        from . import pass_worker

        pass_worker.prefork()
    old_show = warnings.showwarning
    warnings.showwarning = _show_warning
    received: list[int] = []
    old_handlers = _catch_signals(received)
    old_unraisable = sys.unraisablehook
    if old_handlers:
        sys.unraisablehook = _redeliver_interrupts(received, old_unraisable)
    try:
        rv = app(args=args, prog_name="inertia", standalone_mode=False)
        if received:  # typer turns KeyboardInterrupt (and so Terminated) into Exit(130)
            return _interrupted(received[0])
        return int(rv) if isinstance(rv, int) else int(ExitCode.OK)
    except typer.Exit as exc:
        return _interrupted(received[0]) if received else int(exc.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        return _interrupted(received[0] if received else signal.SIGINT)
    except _click_exc.NoArgsIsHelpError as exc:
        exc.show()
        return int(ExitCode.OK)
    except _click_exc.ClickException as exc:
        exc.show()
        return int(exc.exit_code)
    except InertiaError as exc:
        if debug:
            traceback.print_exc()
        sys.stderr.write(f"inertia: error: {exc}\n")
        return int(exc.exit_code)
    except Exception:  # noqa: BLE001 - anything else is a bug: EX_SOFTWARE
        if debug:
            traceback.print_exc()
        else:
            exc_type, exc_val, _ = sys.exc_info()
            sys.stderr.write(
                f"inertia: internal error ({exc_type.__name__ if exc_type else '?'}: {exc_val}); "
                "rerun with --debug and report it\n"
            )
        return int(ExitCode.INTERNAL)
    finally:
        if "inertia_cli.pass_worker" in sys.modules:
            sys.modules["inertia_cli.pass_worker"].shutdown()
        warnings.showwarning = old_show
        sys.unraisablehook = old_unraisable
        for signum, handler in old_handlers.items():
            signal.signal(signum, handler)


def _wants_worker(args: list[str]) -> bool:
    """``inertia allan`` on an HDF5 file: numba's start-up can run in a worker process while the
    options are parsed and the file is read (:mod:`inertia_cli.pass_worker`)."""
    if not args or args[0] != "allan" or any(a in ("-h", "--help") for a in args):
        return False
    return any(a.lower().endswith((".h5", ".hdf5")) for a in args[1:])


def _catch_signals(received: list[int]) -> dict[int, Any]:
    """SIGINT raises ``KeyboardInterrupt`` and SIGTERM :class:`~inertia_cli.errors.Terminated`,
    recording which arrived, so that temporary outputs are removed on either (main thread only)."""
    from .errors import Terminated

    def on_signal(signum: int, frame: object) -> None:
        received.append(signum)
        if len(received) > 1:  # already unwinding: let the clean-up finish
            return
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    old: dict[int, Any] = {}
    if threading.current_thread() is not threading.main_thread():
        return old
    for signum in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(signum) in (signal.SIG_IGN, None):  # e.g. SIGINT of a background job (nohup, &)
            continue
        old[signum] = signal.signal(signum, on_signal)
    return old


def _redeliver_interrupts(received: list[int], previous: Any) -> Any:
    """A ``sys.unraisablehook`` for the signal handler's exception raised where Python cannot
    propagate it (a weakref callback, a finaliser, a thread pool's clean-up): Python would print
    "Exception ignored ... Traceback" and carry on with the work. The signal is sent again
    again instead (from a short-lived thread, 10 ms later), so that it is raised at a statement
    of the main thread; anything else goes to the previous hook."""
    from .errors import Terminated

    def hook(unraisable: Any) -> None:
        exc_type = getattr(unraisable, "exc_type", None)
        if (exc_type is not None and issubclass(exc_type, (KeyboardInterrupt, Terminated)) and received
                and threading.current_thread() is threading.main_thread()):
            signum = received.pop()  # not yet unwinding: the handler raises again
            # sent from another thread a moment later: a signal sent here would be handled at once,
            # inside this hook, where its exception is unraisable again
            timer = threading.Timer(0.01, os.kill, (os.getpid(), signum))
            timer.daemon = True
            timer.start()
            return
        previous(unraisable)

    return hook


def _interrupted(signum: int) -> int:
    if signum == signal.SIGTERM:
        sys.stderr.write("inertia: terminated (SIGTERM); no output was left half-written\n")
        return int(ExitCode.TERMINATED)
    sys.stderr.write("inertia: interrupted\n")
    return int(ExitCode.INTERRUPTED)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
