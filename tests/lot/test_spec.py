"""The qualification spec: parsing, unit conversion by hand, unknown keys, judging rules."""

from __future__ import annotations

import math

import pytest

from inertia_cli.errors import InputDataError
from inertia_cli.lot.spec import (
    AlignmentLimit,
    judge_alignment,
    judge_coefficient,
    load_spec,
    parse_spec,
)


def _lim(spec, channel, term):
    (lim,) = [x for x in spec.limits_for(channel) if x.term == term]
    return lim


def test_display_units_convert_to_si_by_hand() -> None:
    spec = parse_spec({
        "gyro": {"N_max_deg_rt_h": 0.002, "B_max_deg_h": 0.005, "K_max_deg_h_rt_h": 0.01,
                 "R_max_deg_h2": 1.0, "Q_max_arcsec": 0.5},
        "accel": {"B_max_ug": 20, "N_max_ug_rt_hz": 30, "K_max_ug_rt_s": 5},
    })
    deg = math.pi / 180
    assert _lim(spec, "gyro_x", "N").max_si == pytest.approx(0.002 * deg / 60, rel=1e-12)
    assert _lim(spec, "gyro_y", "B").max_si == pytest.approx(0.005 * deg / 3600, rel=1e-12)
    assert _lim(spec, "gyro_z", "K").max_si == pytest.approx(0.01 * deg / 3600 / 60, rel=1e-12)
    assert _lim(spec, "gyro_z", "R").max_si == pytest.approx(deg / 3600**2, rel=1e-12)
    assert _lim(spec, "gyro_z", "Q").max_si == pytest.approx(0.5 * deg / 3600, rel=1e-12)
    assert _lim(spec, "accel_x", "B").max_si == pytest.approx(20e-6 * 9.80665, rel=1e-12)
    # ug/sqrt(Hz) is ug * sqrt(s): 30 ug/sqrt(Hz) = 30e-6 * g0 m/s^1.5
    assert _lim(spec, "accel_x", "N").max_si == pytest.approx(30e-6 * 9.80665, rel=1e-12)
    assert _lim(spec, "accel_z", "K").max_si == pytest.approx(5e-6 * 9.80665, rel=1e-12)  # ug/sqrt(s)
    assert _lim(spec, "accel_z", "B").display_unit == "ug"
    vrw = parse_spec({"accel": {"N_max_m_s_rt_h": 0.06}})
    assert _lim(vrw, "accel_y", "N").max_si == pytest.approx(0.06 / 60, rel=1e-12)  # m/s/sqrt(h)


def test_per_axis_override_and_kinds() -> None:
    spec = parse_spec({"gyro": {"N_max_deg_rt_h": 0.002, "z": {"N_max_deg_rt_h": 0.004, "B_max_deg_h": 0.01}}})
    assert _lim(spec, "gyro_x", "N").display_value == 0.002
    assert _lim(spec, "gyro_z", "N").display_value == 0.004
    assert _lim(spec, "gyro_z", "N").key == "gyro.z.N_max_deg_rt_h"
    assert [x.term for x in spec.limits_for("gyro_x")] == ["N"]
    assert [x.term for x in spec.limits_for("gyro_z")] == ["N", "B"]
    assert spec.limited_channels == ("gyro_x", "gyro_y", "gyro_z")
    assert spec.limits_for("accel_x") == ()


@pytest.mark.parametrize(
    "data, match",
    [
        ({"gyro": {"N_max_deg_per_h": 1}}, r"gyro\.'N_max_deg_per_h'.*N_max_deg_rt_h"),
        ({"gyro": {"z": {"B_max_ug": 1}}}, r"gyro\.z\.'B_max_ug'.*B_max_deg_h"),
        ({"acel": {}}, r"'acel'.*accel"),
        ({"quality": {"min_duration": 1}}, r"'min_duration'.*min_duration_s"),
        ({"alignment": {"two-stage": {"heading_p90_s_max": 1}}}, r"heading_p90_s_max.*heading_p95_s_max"),
        ({"alignment": {"ekf": {}}}, r"'ekf'.*two-stage"),
        ({"judge": "upper"}, r"judge"),
        ({"gyro": {"N_max_deg_rt_h": -1}}, r"positive"),
        ({"gyro": {"N_max_deg_rt_h": 1, "N_max_rad_s_rt_hz": 1}}, r"one unit only"),
        ({"quality": {"required_channels": ["gyro_w"]}}, r"required_channels"),
    ],
)
def test_bad_specs_name_the_key_and_the_allowed_ones(data, match) -> None:
    with pytest.raises(InputDataError, match=match):
        parse_spec(data)


def test_alignment_limits_for_both_aligners_with_per_aligner_overrides() -> None:
    spec = parse_spec({"alignment": {"heading_p95_s_max": 600, "heading_std_deg_max": 0.02,
                                     "optimization": {"heading_p95_s_max": 200}}})
    got = {(lim.aligner, lim.channel, lim.metric): (lim.maximum, lim.key) for lim in spec.alignment_limits}
    assert got == {
        ("two-stage", "heading", "p95_s"): (600.0, "alignment.heading_p95_s_max"),
        ("two-stage", "heading", "std_deg"): (0.02, "alignment.heading_std_deg_max"),
        ("optimization", "heading", "p95_s"): (200.0, "alignment.optimization.heading_p95_s_max"),
        ("optimization", "heading", "std_deg"): (0.02, "alignment.heading_std_deg_max"),
    }
    with pytest.raises(InputDataError, match=r"'heading_p99_s_max'.*heading_p95_s_max"):
        parse_spec({"alignment": {"heading_p99_s_max": 1}})


def test_load_spec_resolves_scenario_relative_to_the_file(tmp_path) -> None:
    (tmp_path / "s.toml").write_text(
        'name = "lot A"\njudge = "ci"\n[quality]\nmin_duration_s = 600\nallow_gaps = false\n'
        '[alignment]\nruns = 20\ndraws = 4\nscenario = "pad.toml"\n[alignment.two-stage]\nheading_p95_s_max = 600\n'
    )
    spec = load_spec(tmp_path / "s.toml")
    assert spec.judge == "ci" and spec.quality.min_duration_s == 600 and spec.quality.allow_gaps is False
    assert spec.alignment_scenario == tmp_path / "pad.toml" and spec.alignment_runs == 20
    assert spec.alignment_draws == 4 and spec.alignment_unseen == "bound"
    assert spec.alignment_limits == (AlignmentLimit("two-stage", "heading", "p95_s", 600.0,
                                                    "alignment.two-stage.heading_p95_s_max"),)
    (tmp_path / "bad.toml").write_text("judge = \n")
    with pytest.raises(InputDataError, match="not valid TOML"):
        load_spec(tmp_path / "bad.toml")


def _term(value_dph, lo=None, hi=None, status="fitted"):
    k = math.pi / 180 / 3600
    ci = None if lo is None else [lo * k, hi * k]
    return {"value": value_dph * k, "ci68": ci, "status": status}


def test_judging_value_ci_marginal_and_upper_bounds() -> None:
    spec = parse_spec({"gyro": {"B_max_deg_h": 0.005}})
    lim = _lim(spec, "gyro_x", "B")
    assert judge_coefficient(_term(0.004, 0.0035, 0.0045), lim, "value").status == "pass"
    assert judge_coefficient(_term(0.004, 0.0035, 0.0055), lim, "value").status == "pass"
    marginal = judge_coefficient(_term(0.004, 0.0035, 0.0055), lim, "ci")
    assert marginal.status == "marginal" and marginal.bound == pytest.approx(0.0055)
    assert judge_coefficient(_term(0.004, 0.0035, 0.0045), lim, "ci").status == "pass"
    assert judge_coefficient(_term(0.006, 0.0045, 0.007), lim, "ci").status == "fail"
    assert judge_coefficient(_term(0.006, 0.0055, 0.007), lim, "value").status == "fail"
    r = judge_coefficient(_term(0.006, 0.0055, 0.007), lim, "value")
    assert r.measured == pytest.approx(0.006) and r.unit == "deg/h"
    assert judge_coefficient(_term(0.004, status="upper-bound"), lim, "value").status == "pass"
    assert judge_coefficient(_term(0.009, status="upper-bound"), lim, "value").status == "marginal"
    assert judge_coefficient({"value": 0.0, "status": "absent"}, lim, "value").status == "error"
    assert judge_coefficient(None, lim, "value").status == "error"


def test_alignment_judging() -> None:
    res = {"aligners": {"two-stage": {"runs": 10, "channels": {"heading": {
        "alignment_time_s": {"median": 270.0, "p95": 320.0, "censored": 1},
        "final_error_deg": {"mean": -0.002, "std": 0.01}}}}}}
    ok = judge_alignment(res, AlignmentLimit("two-stage", "heading", "p95_s", 400.0, "k"))
    assert ok.status == "pass" and ok.measured == 320.0
    assert judge_alignment(res, AlignmentLimit("two-stage", "heading", "median_s", 200.0, "k")).status == "fail"
    assert judge_alignment(res, AlignmentLimit("two-stage", "heading", "std_deg", 0.005, "k")).status == "fail"
    assert judge_alignment(res, AlignmentLimit("two-stage", "heading", "mean_abs_deg", 0.005, "k")).status == "pass"
    assert judge_alignment(res, AlignmentLimit("two-stage", "heading", "censored_fraction", 0.05, "k")).status == "fail"
    assert judge_alignment(res, AlignmentLimit("optimization", "heading", "p95_s", 1.0, "k")).status == "error"
    # a censored percentile (the runs did not stay in the tube) fails whatever the limit
    res["aligners"]["two-stage"]["channels"]["heading"]["alignment_time_s"]["p95_censored"] = True
    cens = judge_alignment(res, AlignmentLimit("two-stage", "heading", "p95_s", 1e6, "k"))
    assert cens.status == "fail" and "censored" in cens.message


def test_a_spec_can_require_verdicts_and_judge_the_kalman_aligner() -> None:
    spec = parse_spec({"alignment": {"heading_aligned": True, "roll_aligned": False, "heading_rms_deg_max": 0.03,
                                     "kalman": {"heading_aligned": True}}})
    got = {(lim.aligner, lim.channel, lim.metric) for lim in spec.alignment_limits}
    # [alignment] applies to the paper's two aligners; false requires nothing; kalman only by its table
    assert got == {("two-stage", "heading", "aligned"), ("optimization", "heading", "aligned"),
                   ("two-stage", "heading", "rms_deg"), ("optimization", "heading", "rms_deg"),
                   ("kalman", "heading", "aligned")}
    with pytest.raises(InputDataError, match=r"alignment.heading_aligned must be true or false"):
        parse_spec({"alignment": {"heading_aligned": 1}})
    res = {"aligners": {"kalman": {"runs": 10, "channels": {"heading": {
        "alignment_time_s": {"median": 270.0, "p95": 320.0, "censored": 0},
        "final_error_deg": {"mean": 0.0, "std": 0.01, "rms": 0.011}, "verdict": "aligned", "reason": "r1"}}},
        "two-stage": {"runs": 10, "channels": {"heading": {
            "alignment_time_s": {"median": 900.0, "p95": 900.0, "censored": 6},
            "final_error_deg": {"mean": 0.0, "std": 0.1, "rms": 0.1}, "verdict": "not achievable",
            "reason": "north cannot be found"}}}}}
    ok = judge_alignment(res, AlignmentLimit("kalman", "heading", "aligned", 1.0, "k"))
    assert ok.status == "pass" and ok.check == "alignment.kalman.heading_aligned"
    bad = judge_alignment(res, AlignmentLimit("two-stage", "heading", "aligned", 1.0, "k"))
    assert bad.status == "fail" and "north cannot be found" in bad.message
    assert judge_alignment(res, AlignmentLimit("kalman", "heading", "rms_deg", 0.01, "k")).status == "fail"
    assert judge_alignment(res, AlignmentLimit("kalman", "heading", "rms_deg", 0.02, "k")).status == "pass"
