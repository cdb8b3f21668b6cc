"""Paper reproduction without noise (Table 2): times within 20 % of the paper's, the
optimization aligner faster than the two-stage one in every channel, for every optimizer.

Two-stage heading times are counted from the start of gyrocompassing (docs/alignment.md);
the paper's 266 s fits that reading, the time from t = 0 is about 518 s.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from inertia_cli.ins.optimization import OPTIMIZERS
from inertia_cli.ins.reproduce import PAPER_TABLE2_S, paper_scenario, reproduce_paper
from inertia_cli.ins.simulate import CHANNELS, simulate_alignment


def _times(res, name):
    ar = res.aligners[name]
    out = [ar.time_summary(ch).median_s for ch in CHANNELS]
    if name == "two-stage":
        out[2] = ar.heading_time_from_stage2().median_s
    return out


def test_no_noise_times_match_the_paper_and_optimization_is_faster() -> None:
    res = simulate_alignment(paper_scenario("none", runs=3, seed=1))
    ts, op = _times(res, "two-stage"), _times(res, "optimization")
    for i in range(3):
        assert ts[i] == pytest.approx(PAPER_TABLE2_S["none"]["two-stage"][i], rel=0.2), CHANNELS[i]
        assert op[i] == pytest.approx(PAPER_TABLE2_S["none"]["optimization"][i], rel=0.2), CHANNELS[i]
        assert op[i] < ts[i]
    # also against the two-stage heading counted from t = 0
    assert op[2] < res.aligners["two-stage"].time_summary("heading").median_s
    for name in ("two-stage", "optimization"):
        assert all(res.aligners[name].time_summary(ch).censored == 0 for ch in CHANNELS)


@pytest.mark.parametrize("optimizer", OPTIMIZERS)
def test_every_optimizer_reproduces_the_paper(optimizer: str) -> None:
    sc = paper_scenario("none", runs=2, seed=2)
    sc = replace(sc, aligner="optimization", t_max_s=400.0, steady_window_s=(300.0, 400.0),
                 optimization=replace(sc.optimization, optimizer=optimizer))
    op = _times(simulate_alignment(sc), "optimization")
    for i in range(3):
        assert op[i] == pytest.approx(PAPER_TABLE2_S["none"]["optimization"][i], rel=0.2), CHANNELS[i]


def test_priority_presets_order_speed_and_accuracy() -> None:
    base = paper_scenario("none", runs=1, seed=3)
    t = {}
    for prio in ("speed", "balance", "accuracy"):
        sc = replace(base, aligner="optimization", t_max_s=600.0, steady_window_s=(400.0, 600.0),
                     optimization=replace(base.optimization, priority=prio))
        t[prio] = simulate_alignment(sc).aligners["optimization"].time_summary("heading").median_s
    assert t["speed"] < t["balance"] < t["accuracy"]


def test_reproduction_tables_and_files(tmp_path) -> None:
    from inertia_cli.ins.reproduce import write_reproduction

    rep = reproduce_paper(runs=2, seed=4, cases=("none", "white"))
    rows = rep.table2()
    assert {(r["noise"], r["aligner"]) for r in rows} == {(c, a) for c in ("none", "white") for a in ("two-stage", "optimization")}
    assert rep.checks()["no-noise times within 20 % of the paper"]
    files = write_reproduction(rep, tmp_path / "out")
    names = {f.name for f in files}
    assert {"tables.md", "table2.csv", "table3.csv", "reproduction.json", "transients_none.png"} <= names
    md = (tmp_path / "out" / "tables.md").read_text()
    assert "| none | two-stage |" in md and "/ 238" in md
    from inertia_cli.errors import OutputError

    before = (tmp_path / "out" / "tables.md").read_bytes()
    with pytest.raises(OutputError):
        write_reproduction(rep, tmp_path / "out")
    assert (tmp_path / "out" / "tables.md").read_bytes() == before
