"""The helper process of ``inertia predict`` (inertia_cli.helper): a call there returns what the
same call returns in-process; a failing or dead helper falls back to the in-process call; a
script that uses it at module level is not run again in the helper (no ``__main__`` import)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from inertia_cli.helper import Helper


def test_calls_return_the_in_process_values_bit_for_bit() -> None:
    from inertia_cli.ins.bound import bound_entries
    from inertia_cli.ins.scenario import Scenario
    from inertia_cli.lot.predict import _with_model, complete_model
    from inertia_cli.noise.model import NoiseModel

    model = complete_model(NoiseModel.from_coefficients("gyro", N=3e-6, B=1e-7))[0]
    sc = _with_model(Scenario(t_max_s=30.0), model, 2)
    with Helper() as helper:
        t_sqrt = helper.submit(math.sqrt, 2.0)
        t_bound = helper.submit(bound_entries, [(sc, "torqued"), (sc, "geo-held")])
        assert helper.result(t_sqrt) == math.sqrt(2.0)
        there = helper.result(t_bound)
    here = bound_entries([(sc, "torqued"), (sc, "geo-held")])
    assert [k for k, _ in there] == [k for k, _ in here]  # the cache keys match across processes
    for (_, (m1, c1, b1)), (_, (m2, c2, b2)) in zip(there, here):
        assert np.array_equal(c1.std_rad, c2.std_rad) and np.array_equal(c1.gains, c2.gains)
        assert np.array_equal(b1, b2) and np.array_equal(m1.phi, m2.phi)


def test_a_failing_call_or_a_dead_helper_falls_back_to_the_plain_call() -> None:
    with Helper() as helper:
        bad = helper.submit(math.sqrt, -1.0)  # fails there: the plain call raises its own error here
        with pytest.raises(ValueError, match="math domain"):
            helper.result(bad)
        assert helper._proc is not None
        helper._proc.kill()
        helper._proc.wait()
        late = helper.submit(math.factorial, 5)
        assert helper.result(late) == 120  # computed here
    with Helper(enabled=False) as off:
        assert off.result(off.submit(math.factorial, 4)) == 24


def test_a_script_without_a_main_guard_is_not_run_again(tmp_path: Path) -> None:
    marks = tmp_path / "runs.txt"
    script = tmp_path / "script.py"
    script.write_text(
        "import math\n"
        f"open({str(marks)!r}, 'a').write('run\\n')\n"
        "from inertia_cli.helper import Helper\n"
        "with Helper() as h:\n"
        "    assert h.result(h.submit(math.sqrt, 9.0)) == 3.0\n", encoding="utf-8")
    subprocess.run([sys.executable, str(script)], check=True, timeout=120,
                   cwd=Path(__file__).resolve().parents[1])
    assert marks.read_text(encoding="utf-8") == "run\n"


def test_a_walk_split_with_the_helper_equals_the_joint_walk_bit_for_bit() -> None:
    """side_walks: the optimization aligner walks in the helper, the two-stage aligner here; every
    array of both aligners equals the joint walk's (same streams, batches and per-run models),
    including a riding set and per-run models, and the aligners keep their order."""
    from inertia_cli.ins.scenario import Scenario
    from inertia_cli.ins.simulate import RunSet, side_walks, simulate_alignment
    from inertia_cli.lot.predict import _with_model, complete_model
    from inertia_cli.noise.model import NoiseModel

    model = complete_model(NoiseModel.from_coefficients("gyro", N=3e-5, B=1e-6))[0]
    other = complete_model(NoiseModel.from_coefficients("gyro", N=6e-5, B=2e-6))[0]
    sc = _with_model(Scenario(t_max_s=120.0), model, 6)

    def kw() -> dict:  # a fresh RunSet each time: spawning a run's streams advances its SeedSequence
        ride = RunSet(seed=5, noise_models=[other] * 4, run_seeds=np.random.SeedSequence(5).spawn(4))
        return dict(seed=11, noise_models=[model, other] * 3, ride_along=ride)

    joint = simulate_alignment(sc, **kw())
    with Helper() as helper, side_walks(helper):
        split = simulate_alignment(sc, **kw())
        assert helper._proc is not None  # the walk really went to the helper process
    with Helper(enabled=False) as off, side_walks(off):  # no helper: the same call in-process, after the walk
        fallback = simulate_alignment(sc, **kw())
    pairs = [(joint, split), (joint.ride_along, split.ride_along), (joint, fallback), (joint.ride_along, fallback.ride_along)]
    for a_res, b_res in pairs:
        assert list(a_res.aligners) == list(b_res.aligners) == ["two-stage", "optimization"]
        for name in a_res.aligners:
            x, y = a_res.aligners[name], b_res.aligners[name]
            for f in ("t_align_s", "censored", "final_error_rad", "window_mean_rad", "window_std_rad",
                      "history_rad", "stuck"):
                assert np.array_equal(getattr(x, f), getattr(y, f), equal_nan=True), (name, f)
            for k in x.extra:
                assert np.array_equal(x.extra[k], y.extra[k], equal_nan=True), (name, k)
