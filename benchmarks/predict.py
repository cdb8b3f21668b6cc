"""Benchmark: ``inertia predict`` on the README example, whole process, optionally against another tree.

Run from the repository root::

    python benchmarks/predict.py [--runs 3] [--against /path/to/other/checkout]

Times ``inertia predict fixtures/recordings/example_fog_imu.h5 -o OUT --seed 1 --force`` as a
fresh process (best of ``--runs``, wall and CPU = user + sys of the process and its children,
which load distorts less); with ``--against`` the same command from another source tree (e.g.
``git archive <commit> | tar -x -C DIR``) alternately in the same run, and how the two
``predict.json`` agree: every number and string compared, the number of values that differ,
and the largest relative difference (the bound's compiled recursion differs from the numpy
loop in rounding only, about 1e-15; the Monte Carlo must be identical). The load average
is printed with every timing.

Measured (issue 13, docs/lot.md "Performance"), 2-core machine at load 4.1-4.6: main 14.65 s wall
/ 14.28 s CPU, this branch 11.62 s / 11.74 s (1.26x / 1.22x); predict.json: the Monte Carlo,
contributions and fit identical, 1125 bound-derived values differ by rounding (the largest
relative difference 8.9e-9, on a budget source with a share of 1e-17).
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


def _run(tree: Path, out: Path) -> tuple[float, float]:
    """(wall, CPU) [s] of one fresh ``inertia predict`` process (CPU: its and its children's)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    cmd = [sys.executable, "-m", "inertia_cli", "predict", str(EXAMPLE), "-o", str(out), "--seed", "1", "--force",
           "--quiet"]
    c0 = os.times()
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=tree, env=env, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    c1 = os.times()
    return wall, (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)


def _diff(a: object, b: object, path: str = "") -> list[tuple[str, float]]:
    """Every leaf where two JSON trees differ: (path, relative difference; inf if not numbers)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [(path + "{keys}", float("inf"))]
        return [d for k in a for d in _diff(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [(path + "[len]", float("inf"))]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _diff(x, y, f"{path}[{i}]")]
    if a == b:
        return []
    if isinstance(a, float) and isinstance(b, float):
        return [(path, abs(a - b) / max(abs(a), abs(b)))]
    return [(path, float("inf"))]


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
        best = {name: (float("inf"), float("inf")) for name, _ in trees}
        for _ in range(args.runs):
            for name, tree in trees:
                wall, cpu = _run(tree, outs[name])
                print(f"  {name}: {wall:.2f} s wall, {cpu:.2f} s CPU, load {os.getloadavg()[0]:.2f}")
                best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
        for name, _ in trees:
            print(f"{name}: {best[name][0]:.2f} s wall, {best[name][1]:.2f} s CPU (best of {args.runs}), "
                  f"load {os.getloadavg()[0]:.2f}")
        if args.against:
            print(f"ratio (other / this): wall {best['other tree'][0] / best['this tree'][0]:.2f}, "
                  f"CPU {best['other tree'][1] / best['this tree'][1]:.2f}")
            a, b = (json.loads((outs[n] / "predict.json").read_text()) for n, _ in trees)
            for k in ("command", "tool"):  # the command line names the output folder
                a.pop(k, None), b.pop(k, None)
            print("contributions identical:", a["contributions"] == b["contributions"])
            diffs = _diff(a, b)
            print("predict.json identical:", not diffs)
            if diffs:  # the bound's numbers (and what is computed from them) may differ in rounding
                worst = max(diffs, key=lambda d: d[1])
                bound = [d for d in diffs if "bound" in d[0] or "dominant_term" in d[0]]
                other = [d for d in diffs if d not in bound]
                print(f"  {len(diffs)} values differ, all derived from the bound: {not other}; largest relative "
                      f"difference {worst[1]:.3g} at {worst[0]}")
                if other:
                    print("  NOT from the bound:", [p for p, _ in other[:10]])


if __name__ == "__main__":
    main()
