"""The library API: one function per CLI verb, taking paths or dataclasses and returning
dataclasses. It never prints, exits or reads ``sys.argv``; randomness comes only through an
explicit ``numpy.random.Generator`` (keyword ``rng``) or an integer ``seed``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

__all__: list[str] = []

# =========================================================================================
# ingest / info (issue 2)
# =========================================================================================


# =========================================================================================
# allan (issue 3)
# =========================================================================================


# =========================================================================================
# fit / synth (issue 4)
# =========================================================================================


# =========================================================================================
# align / reproduce (issue 5)
# =========================================================================================


# =========================================================================================
# predict / qualify / report (issue 6)
# =========================================================================================


def qualify(
    inputs: Sequence[str | os.PathLike[str]],
    spec: str | os.PathLike[str] | Any,
    *,
    seed: int | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    keep_curves: bool = True,
    command: str | None = None,
    progress: Any = None,
) -> dict[str, Any]:
    """Qualify a lot of recordings against a spec; return the ``inertia.qualify/1`` summary.

    ``spec`` is a TOML path or a parsed :class:`~inertia_cli.lot.spec.QualificationSpec`;
    ``seed`` defaults to fresh entropy (recorded in the summary). See
    :func:`inertia_cli.lot.qualify.qualify_lot` for the other parameters and ``docs/lot.md``.
    """
    import numpy as np

    from .lot.qualify import qualify_lot
    from .lot.spec import QualificationSpec, load_spec

    spec_obj = spec if isinstance(spec, QualificationSpec) else load_spec(spec)
    lot_seed = int(np.random.SeedSequence().entropy) if seed is None else int(seed)
    return qualify_lot(inputs, spec_obj, seed=lot_seed, workers=workers, scheduler=scheduler,
                       keep_curves=keep_curves, command=command, progress=progress)


def load_results(paths: Sequence[str | os.PathLike[str]]) -> list[dict[str, Any]]:
    """Read the RESULTS of ``inertia report``: ``inertia.qualify/1`` or ``inertia.predict/1`` JSON
    files, or ``inertia predict`` output folders (their ``predict.json``)."""
    import json
    from pathlib import Path

    from .errors import InputDataError

    docs = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            p = p / "predict.json"
        try:
            doc = json.loads(p.read_text(encoding="utf-8"))
        except OSError as exc:
            raise InputDataError(f"{p}: cannot read: {exc.strerror or exc}") from exc
        except json.JSONDecodeError as exc:
            raise InputDataError(f"{p}: not valid JSON: {exc}") from exc
        schema = doc.get("schema") if isinstance(doc, dict) else None
        if schema not in ("inertia.qualify/1", "inertia.predict/1"):
            raise InputDataError(
                f"{p}: schema {schema!r} is not a result inertia report renders "
                "(expected inertia.qualify/1 or inertia.predict/1)"
            )
        docs.append(doc)
    return docs


def render_report(documents: Sequence[dict[str, Any]], *, command: str | None = None) -> str:
    """One self-contained HTML page for the given result documents."""
    from .report.html import render_html

    return render_html(documents, command=command)


def predict(
    recording: str | os.PathLike[str],
    *,
    outdir: str | os.PathLike[str],
    scenario: str | os.PathLike[str] | None = None,
    runs: int = 100,
    seed: int | None = None,
    force: bool = False,
    attribute: bool = True,
    command: str | None = None,
) -> dict[str, Any]:
    """Predict the alignment budget of the sensor recorded in ``recording``; write ``outdir``.

    Reads and checks the recording, fits its noise model, runs both aligners in a Monte Carlo
    whose runs each draw their coefficients from the fit's confidence intervals, attributes
    the heading error to the noise terms, and writes ``model.json``, ``alignment.json``,
    ``predict.json`` (schema ``inertia.predict/1``), the plots and ``report.html`` into
    ``outdir`` atomically (``docs/lot.md``). Returns the ``inertia.predict/1`` document.
    """
    import numpy as np

    from .io import read_recording
    from .lot.outdir import atomic_output_dir, check_output_dir
    from .lot.predict import analyse_recording, job_streams, predict_alignment
    from .lot.qualify import file_sha256, recording_summary
    from .report.html import allan_figures, render_html, transients_figure
    from .report.json import dumps_json

    check_output_dir(outdir, force=force)
    seed = int(np.random.SeedSequence().entropy) if seed is None else int(seed)
    rec = read_recording(recording, quiet=True)
    fit_rng, align_seed = job_streams(seed)
    allan, model = analyse_recording(rec, rng=fit_rng)
    pred = predict_alignment(model, scenario=scenario, runs=runs, seed=align_seed, attribute=attribute)
    from pathlib import Path

    sensor = {"id": rec.meta.sensor_id or Path(recording).name, "file": os.fspath(recording),
              "sha256": file_sha256(recording), "seed": seed, "status": None, "checks": [],
              "recording": recording_summary(rec), "model": model.to_dict(), "allan": allan.to_dict(),
              "alignment": pred.alignment, "transients": pred.transients, "notes": pred.notes}
    doc = {"schema": "inertia.predict/1", "tool": {"name": "inertia", "version": _version()},
           "command": command, "seed": seed, "runs": runs,
           "scenario": os.fspath(scenario) if scenario is not None else None,
           "sensor": sensor, "contributions": pred.contributions}
    with atomic_output_dir(outdir, force=force) as tmp:
        (tmp / "model.json").write_text(dumps_json(sensor["model"]), encoding="utf-8")
        (tmp / "alignment.json").write_text(dumps_json(pred.alignment), encoding="utf-8")
        (tmp / "predict.json").write_text(dumps_json(doc), encoding="utf-8")
        for kind, png in allan_figures(sensor["allan"], sensor["model"]).items():
            (tmp / f"allan_{kind}.png").write_bytes(png)
        png = transients_figure(sensor["transients"])
        if png is not None:
            (tmp / "transients.png").write_bytes(png)
        (tmp / "report.html").write_text(render_html([doc], title=f"inertia predict: {sensor['id']}",
                                                     command=command), encoding="utf-8")
    return doc


def _version() -> str:
    from . import __version__

    return __version__


__all__ += ["qualify", "load_results", "render_report", "predict"]
