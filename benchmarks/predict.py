"""Benchmark: ``inertia predict`` on the README example, whole process, optionally against another tree.

Run from the repository root::

    python benchmarks/predict.py [--runs 3] [--against /path/to/other/checkout]

Times ``inertia predict fixtures/recordings/example_fog_imu.h5 -o OUT --seed 1 --force`` as a
fresh process (best of ``--runs``); with ``--against`` the same command from another source tree
(e.g. ``git archive <commit> | tar -x -C DIR``) alternately in the same run, and whether the two
``predict.json`` agree (contributions and alignment). The load average is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "fixtures" / "recordings" / "example_fog_imu.h5"


def _run(tree: Path, out: Path) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    cmd = [sys.executable, "-m", "inertia_cli", "predict", str(EXAMPLE), "-o", str(out), "--seed", "1", "--force",
           "--quiet"]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=tree, env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--against", type=Path, default=None)
    args = ap.parse_args()
    trees = [("this tree", ROOT)] + ([("other tree", args.against.resolve())] if args.against else [])
    with tempfile.TemporaryDirectory(prefix="inertia-bench-") as tmp:
        outs = {name: Path(tmp) / name.replace(" ", "_") for name, _ in trees}
        for name, tree in trees:  # warm the numba caches and the page cache
            _run(tree, outs[name])
        best = {name: float("inf") for name, _ in trees}
        for _ in range(args.runs):
            for name, tree in trees:
                best[name] = min(best[name], _run(tree, outs[name]))
        for name, _ in trees:
            print(f"{name}: {best[name]:.2f} s (best of {args.runs}), load {os.getloadavg()[0]:.2f}")
        if args.against:
            a, b = (json.loads((outs[n] / "predict.json").read_text()) for n, _ in trees)
            print("contributions identical:", a["contributions"] == b["contributions"])
            print("alignment identical:", a["sensor"]["alignment"] == b["sensor"]["alignment"])


if __name__ == "__main__":
    main()
