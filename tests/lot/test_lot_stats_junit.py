"""Lot statistics (median, MAD sigma, outliers) by hand, and the JUnit XML layout."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from inertia_cli.lot.qualify import lot_exit_code, sensor_status
from inertia_cli.lot.stats import MAD_TO_SIGMA, lot_statistics, robust_summary
from inertia_cli.report.junit import junit_xml


def test_mad_sigma_constant_is_the_normal_quantile() -> None:
    from scipy.stats import norm

    assert MAD_TO_SIGMA == pytest.approx(1 / norm.ppf(0.75), rel=1e-12)


def test_robust_summary_by_hand() -> None:
    vals = {"a": 1.0, "b": 2.0, "c": 3.0, "d": 4.0, "e": 100.0}
    s = robust_summary(vals, 3.5)
    # median 3; |x - 3| = 2, 1, 0, 1, 97 -> MAD 1
    assert s["median"] == 3.0 and s["sigma_mad"] == pytest.approx(MAD_TO_SIGMA)
    assert [o["sensor"] for o in s["outliers"]] == ["e"]
    assert s["outliers"][0]["z"] == pytest.approx(97 / MAD_TO_SIGMA)
    # a value 3 robust sigma away is not an outlier at 3.5, it is at 2.5
    vals2 = {"a": 1.0, "b": 2.0, "c": 3.0, "d": 4.0, "e": 3 + 3.0 * MAD_TO_SIGMA}
    assert robust_summary(vals2, 3.5)["outliers"] == []
    assert [o["sensor"] for o in robust_summary(vals2, 2.5)["outliers"]] == ["e"]
    assert robust_summary({"a": 1.0, "b": 1.0, "c": 1.0})["outliers"] == []  # MAD 0: nothing flagged
    assert robust_summary({})["n"] == 0


def test_robust_sigma_estimates_the_gaussian_sigma(rng) -> None:
    # for normal data sigma_MAD is consistent: over 4000 draws within ~3 standard errors
    # (SE of sigma_MAD ~ 1.17 sigma / sqrt(n) = 1.85 %)
    x = rng.normal(5.0, 2.0, 4000)
    s = robust_summary({f"s{i:04d}": v for i, v in enumerate(x)})
    assert s["sigma_mad"] == pytest.approx(2.0, rel=0.056)
    assert s["median"] == pytest.approx(5.0, abs=0.15)


def _model(n, status="fitted"):
    return {"channels": {"gyro_x": {"kind": "gyro", "units": {"N": "rad/s^0.5"},
                                    "terms": {"N": {"value": n, "ci68": None, "status": status}}}}}


def test_lot_statistics_uses_fitted_values_only() -> None:
    sensors = [{"id": f"s{i}", "model": _model(v)} for i, v in enumerate([1.0, 1.1, 0.9, 1.05, 5.0])]
    sensors.append({"id": "ub", "model": _model(9.0, "upper-bound")})
    sensors.append({"id": "broken", "model": None})
    st = lot_statistics(sensors)["gyro_x"]["N"]
    assert st["n"] == 5 and st["n_upper_bound"] == 1 and st["unit"] == "rad/s^0.5"
    assert st["median"] == 1.05
    assert [o["sensor"] for o in st["outliers"]] == ["s4"]
    assert "ub" not in st["values"]


def _summary(marginal_is_failure=False):
    def chk(name, status):
        return {"check": name, "status": status, "message": f"{name} <msg> & \x01 detail"}

    return {
        "schema": "inertia.qualify/1", "spec": {"name": "lot <A>", "marginal_is_failure": marginal_is_failure},
        "sensors": [
            {"id": "s1", "file": "a/s1.csv", "sha256": "0" * 64, "seed": 1, "status": "fail",
             "checks": [chk("read", "pass"), chk("gyro_x.N", "fail"), chk("gyro_x.B", "marginal")]},
            {"id": "bad", "file": "a/bad.csv", "sha256": "1" * 64, "seed": 2, "status": "error",
             "checks": [chk("read", "error")]},
        ],
    }


@pytest.mark.parametrize("marginal_is_failure", [False, True])
def test_junit_parses_back_with_one_case_per_sensor_and_check(marginal_is_failure) -> None:
    root = ET.fromstring(junit_xml(_summary(marginal_is_failure)).encode())
    assert root.tag == "testsuites" and root.get("name") == "lot <A>"
    suites = root.findall("testsuite")
    assert [s.get("name") for s in suites] == ["s1", "bad"]
    cases = root.findall(".//testcase")
    assert [(c.get("classname"), c.get("name")) for c in cases] == [
        ("s1", "read"), ("s1", "gyro_x.N"), ("s1", "gyro_x.B"), ("bad", "read")]
    fails = 2 if marginal_is_failure else 1
    assert root.get("tests") == "4" and root.get("failures") == str(fails) and root.get("errors") == "1"
    assert suites[0].get("failures") == str(fails) and suites[1].get("errors") == "1"
    assert cases[1].find("failure").get("type") == "fail"
    assert cases[3].find("error") is not None
    marginal = cases[2]
    if marginal_is_failure:
        assert marginal.find("failure").get("type") == "marginal"
    else:
        assert marginal.find("failure") is None and marginal.find("system-out").text.startswith("MARGINAL:")
    assert "\x01" not in cases[1].find("failure").get("message")


def test_sensor_status_and_exit_code_rules() -> None:
    assert sensor_status([{"status": "pass"}, {"status": "marginal"}]) == "marginal"
    assert sensor_status([{"status": "pass"}, {"status": "marginal"}], marginal_is_failure=True) == "fail"
    assert sensor_status([{"status": "fail"}, {"status": "error"}]) == "error"
    assert sensor_status([{"status": "pass"}]) == "pass"
    assert lot_exit_code([{"status": "pass"}, {"status": "marginal"}]) == 0
    assert lot_exit_code([{"status": "pass"}, {"status": "fail"}]) == 1
    assert lot_exit_code([{"status": "pass"}, {"status": "error"}]) == 1
    assert lot_exit_code([{"status": "error"}, {"status": "error"}]) == 3


def _rendered_summary() -> dict:
    d = _summary()
    d["sensors"][0]["checks"].insert(1, {"check": "health.gyro_x.stationary", "status": "marginal", "message": "m"})
    d.update({"counts": {"sensors": 2, "pass": 0, "marginal": 0, "fail": 1, "error": 1}, "status": "fail",
              "exit_code": 1, "seed": 1, "lot": {"outlier_threshold": 3.5, "coefficients": lot_statistics(
                  [{"id": f"s{i}", "model": _model(1.0 + 0.01 * i)} for i in range(4)])}})
    return d


def test_report_marks_which_checks_failed_and_which_are_marginal() -> None:
    """The lot table's "checks not passed" column groups the checks by status, worst first, each
    group labelled (review: it mixed MARGINAL and FAIL without saying which)."""
    from inertia_cli.report.html import render_html

    html = render_html([_rendered_summary()])
    row = html[html.index('<a href="#lot0-s0">s1</a>'):]
    row = row[:row.index("</tr>")]
    assert ('<span class="status fail">fail (1)</span>: gyro_x.N; <span class="status marginal">marginal (2)</span>: '
            "health.gyro_x.stationary, gyro_x.B") in row
    bad = html[html.index('<a href="#lot0-s1">bad</a>'):]
    assert '<span class="status error">error (1)</span>: read' in bad[:bad.index("</tr>")]
    # four sensors: the lot statistics say the outliers were not tested
    assert "not tested (n = 4 &lt; 5)" in html


def test_text_lists_checks_worst_first_with_their_status() -> None:
    from inertia_cli.report.lot_text import qualify_text

    out = qualify_text(_rendered_summary())
    lines = out[out.index("checks not passed"):].splitlines()[1:4]
    assert [ln.split()[:3] for ln in lines] == [["s1", "gyro_x.N", "FAIL:"],
                                                ["s1", "health.gyro_x.stationary", "MARGINAL:"],
                                                ["s1", "gyro_x.B", "MARGINAL:"]]
    assert "untested (n < 5)" in out
