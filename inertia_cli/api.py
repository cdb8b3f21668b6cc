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


__all__ += ["qualify", "load_results", "render_report"]
