"""Verdict words, reasons and the range the data allow (review findings 3, 4, 5, 9, 11).

* Sensor-limited (``not achievable``: the bound itself is outside the tube) and aligner-limited
  (``not aligned``: the bound is inside, the aligner is not) are distinct verdicts.
* A bound reason names the budget's real contributors with their shares, the prior
  separately and the north-finding screen as a sentence of its own; a "dominant" term never has
  a share that rounds to 0 %.
* A term the record could not see (``upper-bound``) that drives a verdict is named, and the
  verdict with it at zero is given beside it.
* A numerically zero bound (no sensor noise) has no ratio.

The bound and the budget are deterministic (covariance recursions); the few Monte Carlo runs
here test wiring, not statistics.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from inertia_cli.ins.bound import scenario_bound, share_text
from inertia_cli.ins.metrics import summarize_times
from inertia_cli.ins.scenario import NoiseSpec, Scenario
from inertia_cli.ins.simulate import simulate_alignment
from inertia_cli.ins.unseen import drop_unseen, simulate_with_range
from inertia_cli.ins.verdict import aligner_verdict, ratio_text
from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term
from inertia_cli.report.align_report import alignment_text, verdict_rows, verdict_summary
from inertia_cli.report.json import dumps_json
from inertia_cli.units import DEG_RTH_TO_RAD_RTS, DEG_TO_RAD, DPH_TO_RAD_S, MG_TO_M_S2, M_S_RTH_TO_M_S_RTS

MEMS = NoiseModel.merge(NoiseModel.from_coefficients("gyro", N=2.0 * DEG_RTH_TO_RAD_RTS, B=25.0 * DPH_TO_RAD_S),
                        NoiseModel.from_coefficients("accel", N=0.2 * M_S_RTH_TO_M_S_RTS, B=0.2 * MG_TO_M_S2))
N_NAV = 0.001 * DEG_RTH_TO_RAD_RTS
#: 0.05 deg/h/sqrt(h) of rate random walk, as a record too short to see it would bound it: over
#: 300 s its heading error (K sqrt(t) / (Omega cos L) ~ 0.08 deg) is outside the tube, while
#: the fitted white noise alone (N / (Omega cos L sqrt(t)) ~ 0.019 deg) is inside.
K_UNSEEN = 0.05 * DPH_TO_RAD_S / 60.0


def _fog_with_unseen_k() -> NoiseModel:
    def g() -> ChannelNoise:
        return ChannelNoise("gyro", {"N": Term(N_NAV, (0.9 * N_NAV, 1.1 * N_NAV), "fitted"),
                                     "K": Term(K_UNSEEN, None, "upper-bound", "not seen by the record")})

    chans = {f"gyro_{a}": g() for a in "xyz"}
    chans.update(NoiseModel.from_coefficients("accel", N=1e-5).channels)
    return NoiseModel(chans)


def _sc(model: NoiseModel, **kw) -> Scenario:
    return Scenario(noise=NoiseSpec(kind="model", model=model), **kw)


def test_a_prior_limited_bound_names_the_initial_error_not_a_noise_term_of_zero_share() -> None:
    """MEMS on the geo-held platform: its heading stays at the 4-deg prior (review finding 3)."""
    b = scenario_bound(_sc(MEMS, t_max_s=300.0), "geo-held")[2]
    h = 2
    src, share, prior = b.dominant(h)
    assert src is not None and src.term == "prior" and share == prior > 0.9
    reason = b.reason(h)
    assert "initial error (prior 4 deg)" in reason and "barely improves on its initial error" in reason
    # the north-finding argument is a sentence of its own, naming the east gyro's drift
    assert ". North cannot be found with this gyro: east gyro bias instability 25 deg/h" in reason
    assert " 0 %" not in reason  # shares are never printed as a bare 0 %
    # every named noise contributor holds at least 5 % (or is the single largest)
    for s, v in b.contributors(h)[1:]:
        assert v >= 0.05
    d = b.to_dict()["channels"]["heading"]
    assert d["dominant_term"]["source"] == "initial attitude" and d["prior_share"] == pytest.approx(prior)
    assert d["verdict"] == "not achievable" and d["limited_by"] == "sensor"


def test_the_torqued_reason_lists_the_budget_contributors_with_their_shares() -> None:
    b = scenario_bound(_sc(MEMS, t_max_s=300.0))[2]
    reason = b.reason(2)
    named = b.contributors(2)
    assert named and all(s.description in reason for s, _ in named)
    assert all(share_text(v) in reason for _, v in named)
    shares = dict((s.label, v) for s, v in b.shares(2))
    assert sum(shares.values()) == pytest.approx(1.0)
    # the dominant term is the budget's largest (not the east gyro's B because north is not found)
    assert b.dominant(2)[0].label == max((k for k in shares if k != "numerical floor"), key=shares.get)


def test_share_text_never_rounds_a_real_share_to_zero() -> None:
    assert share_text(0.74) == "74 %" and share_text(0.026) == "2.6 %" and share_text(0.00024) == "0.024 %"
    assert share_text(1e-7) == "< 0.01 %"


def test_sensor_limited_and_aligner_limited_are_distinct_verdicts() -> None:
    b = scenario_bound(_sc(_fog_with_unseen_k(), t_max_s=300.0))[2]  # heading not achievable, tilts achievable
    assert not b.achievable()[2] and b.achievable()[0]
    times = summarize_times(np.full(20, 300.0), np.ones(20, bool))  # no run aligned
    tol = 0.05 * DEG_TO_RAD
    v_head = aligner_verdict("heading", times, 0, 0.2 * DEG_TO_RAD, b, tol, 0.95)
    v_tilt = aligner_verdict("pitch", times, 0, 0.2 * DEG_TO_RAD, b, tol, 0.95)
    assert (v_head["verdict"], v_head["limited_by"]) == ("not achievable", "sensor")
    assert "The sensor is the limit" in v_head["reason"]
    assert (v_tilt["verdict"], v_tilt["limited_by"]) == ("not aligned", "aligner")
    assert "The aligner is the limit, not the sensor" in v_tilt["reason"]
    ok = aligner_verdict("pitch", summarize_times(np.full(20, 10.0), np.zeros(20, bool)), 0, 1e-6, b, tol, 0.95)
    assert ok["verdict"] == "aligned" and ok["limited_by"] is None


def test_without_sensor_noise_the_bound_is_degenerate_and_no_ratio_is_printed() -> None:
    """The lead's note: noise off printed "x bound" ratios like 1071500.92."""
    res = simulate_alignment(Scenario(runs=1, t_max_s=120.0, aligner="both"), seed=1)
    d = res.to_dict()
    for name in ("bound", "bound_geo_held"):
        for ch in ("roll", "pitch", "heading"):
            assert d[name]["channels"][ch]["degenerate"] and d[name]["channels"][ch]["dominant_term"] is None
    for a in d["aligners"].values():
        for c in a["channels"].values():
            assert c["bound_ratio"] is None and "numerically zero" in c["reason"]
    table = alignment_text(d).split("alignment simulation:")[0]
    assert all(r["x_bound"] is None for r in verdict_rows(d))

    def number(tok: str) -> float | None:
        try:
            return float(tok)
        except ValueError:
            return None

    values = [v for tok in table.split() if (v := number(tok)) is not None]
    assert values and max(values) < 1000  # times <= 120 s, errors, tube ratios: no ratio to a zero bound
    assert ratio_text(None) == "-" and ratio_text(4334.5) == "> 100" and ratio_text(2.345) == "2.35"


def test_rms_in_the_text_tables_has_at_least_three_significant_figures() -> None:
    from inertia_cli.report.align_report import angle_text

    assert angle_text(0.0001864) == "0.0001864" and angle_text(0.00082) == "0.0008200" and angle_text(20.4721) == "20.47"
    assert angle_text(2074.67) == "2075" and angle_text(9.58e-5) == "9.580e-05"


def test_the_optimistic_monte_carlo_costs_at_most_a_fifth_of_the_main_one() -> None:
    from inertia_cli.ins.unseen import unseen_zero_runs

    assert [unseen_zero_runs(n) for n in (1, 2, 9, 10, 50, 100, 200, 1000)] == [1, 2, 9, 10, 10, 20, 20, 20]


def test_an_unseen_term_that_drives_a_verdict_is_named_with_the_verdict_at_zero() -> None:
    """Review finding 4: the bound's heading fails only because of K at its 95 % bound."""
    sc = _sc(_fog_with_unseen_k(), t_max_s=300.0, runs=2, aligner="all")
    res = simulate_with_range(sc, seed=5)
    rng = res.unseen
    assert rng is not None and rng.codes == ("gyro K",) and rng.runs == 2
    # the main runs are those of the plain simulation, and the optimistic runs those of a plain
    # simulation of the model without the unseen term (the --unseen zero result), bit for bit
    plain = simulate_alignment(sc, seed=5)
    zero = simulate_alignment(replace(sc, noise=replace(sc.noise, model=drop_unseen(sc.noise.model)[0])), seed=5)
    for name in ("two-stage", "optimization", "kalman"):
        assert np.array_equal(res.aligners[name].final_error_rad, plain.aligners[name].final_error_rad), name
        assert np.array_equal(res.aligners[name].history_rad, plain.aligners[name].history_rad), name
        assert np.array_equal(rng.result.aligners[name].final_error_rad, zero.aligners[name].final_error_rad), name
    opt = rng.bounds["torqued"]
    assert opt.achievable()[2]  # with K at zero the white noise alone is inside the tube
    # the optimistic bound is exactly the bound of the model without the unseen term
    alone = scenario_bound(_sc(drop_unseen(sc.noise.model)[0], t_max_s=300.0))[2]
    assert opt.final_std_rad == pytest.approx(alone.final_std_rad, rel=1e-12)
    d = res.to_dict()
    assert d["unseen"]["policy"] == "bound" and d["unseen"]["terms"] == ["gyro K"]
    bh = d["bound"]["channels"]["heading"]
    assert bh["verdict"] == "not achievable" and bh["unseen_zero"]["verdict"] == "achievable"
    assert bh["driven_by_unseen"] == "driven by unseen east gyro rate random walk (gyro_x K) at its joint 95 % bound"
    assert "(unseen: at its joint 95 % upper bound)" in bh["reason"] and "--unseen zero" in bh["reason"]
    kh = d["aligners"]["kalman"]["channels"]["heading"]
    assert kh["unseen_zero"]["runs"] == 2 and kh["unseen_zero"]["final_rms_deg"] > 0
    # the text's first lines say it, and mark the row
    text = alignment_text(d)
    head = text.splitlines()[:8]
    assert any(line.startswith("NOTE: terms the record could not see (gyro K)") for line in head)
    assert any(line.split()[:5] == ["bound", "(torqued)", "heading", "NOT", "ACHIEVABLE"] and " * " in line
               for line in head)
    assert "* driven by terms the record could not see:" in text
    json.loads(dumps_json(d))  # JSON-serialisable (numpy scalars included)


def test_lot_summaries_split_sensor_limited_from_aligner_limited() -> None:
    a = {"aligners": {"two-stage": {"channels": {
        "roll": {"verdict": "aligned"}, "pitch": {"verdict": "not aligned"}, "heading": {"verdict": "not achievable"}}},
        "kalman": {"channels": {ch: {"verdict": "aligned"} for ch in ("roll", "pitch", "heading")}}}}
    s = verdict_summary(a)
    assert s == ("two-stage: heading not achievable (sensor-limited); pitch not aligned (aligner-limited) | "
                 "kalman: aligned")


def test_the_spec_check_says_who_is_the_limit() -> None:
    from inertia_cli.lot.spec import AlignmentLimit, judge_alignment

    ch = {"alignment_time_s": {"median": 1.0}, "final_error_deg": {"mean": 0, "std": 0.1, "rms": 0.1},
          "verdict": "not aligned", "limited_by": "aligner", "reason": "r",
          "driven_by_unseen": "driven by unseen east gyro rate random walk (gyro_x K) at its joint 95 % bound"}
    res = {"runs": 5, "aligners": {"two-stage": {"runs": 5, "channels": {"heading": ch}}}}
    c = judge_alignment(res, AlignmentLimit("two-stage", "heading", "aligned", 1.0, "heading_aligned"))
    assert c.status == "fail"
    assert "not aligned (aligner-limited); driven by unseen east gyro rate random walk" in c.message
