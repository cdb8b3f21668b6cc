"""Generator of ``fixtures/golden/predict_example_seed1.json``: the README example's prediction
(``inertia predict fixtures/recordings/example_fog_imu.h5 --seed 1``, 100 runs, the paper's
scenario) reduced to its numbers, pinned by ``test_predict_pin.py``.

Regenerate (a reviewed diff) with ``python tests/lot/predict_pin.py``. The pin was written by the
code before issue 13's predict speed-up (commit 8ba3b11: main with the joint upper bounds, before the speed-up; first written at 765b0c6), so the test checks the faster code
against the slower one: the Monte Carlo numbers exactly, the bound's (a different summation
order of the covariance recursion) to a relative 1e-12.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "fixtures" / "recordings" / "example_fog_imu.h5"
PIN = ROOT / "fixtures" / "golden" / "predict_example_seed1.json"
#: Every TRANSIENT_STEP-th point of the transient envelopes is pinned (they are 5-s samples).
TRANSIENT_STEP = 6


def pinned_numbers(doc: dict[str, Any]) -> dict[str, Any]:
    """The parts of an ``inertia.predict/1`` document that the pin keeps: the model, the Allan
    deviation, the alignment (its scenario echo and the bound curves left out: the scenario is
    an input, the curves are the bound's std, pinned at t_max), the subsampled transients, the
    attribution and the notes."""
    s = doc["sensor"]
    al = {k: v for k, v in s["alignment"].items() if k != "scenario"}
    al = json.loads(json.dumps(al))
    for key in ("bound", "bound_geo_held"):
        if key in al:
            al[key].pop("curve", None)
    tr = json.loads(json.dumps(s["transients"]))

    def sub(x: Any) -> Any:
        if isinstance(x, list):
            return x[::TRANSIENT_STEP]
        if isinstance(x, dict):
            return {k: sub(v) for k, v in x.items()}
        return x

    return {"seed": doc["seed"], "runs": doc["runs"], "model": s["model"], "allan": s["allan"], "alignment": al,
            "transients": sub(tr), "contributions": doc["contributions"], "notes": s["notes"]}


def run_example() -> dict[str, Any]:
    from inertia_cli import api

    with tempfile.TemporaryDirectory(prefix="inertia-pin-") as tmp:
        return api.predict(EXAMPLE, outdir=Path(tmp) / "out", runs=100, seed=1, force=True)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    PIN.write_text(json.dumps(pinned_numbers(run_example()), indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {PIN}")
