"""Lot outlier rule (:mod:`inertia_cli.lot.stats`): the robust spread floored by the sensors' own
68 % CI half-widths, flags from MIN_LOT_SENSORS fitted values on.

Against truth: a lot synthesized from one true noise model (nothing may be flagged) plus one
sensor with a planted true difference (it must be), fitted by the team fitter; a Monte Carlo
of the rule's false-alarm rate under the measurement model; the review's four-FOG lot by hand.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from inertia_cli.lot.stats import MIN_LOT_SENSORS, ci_half_width, lot_statistics, robust_summary
from inertia_cli.units import DEG_TO_RAD

from lot_helpers import ACCEL_B, GYRO_N, nb_model

@pytest.fixture(scope="module")
def lot() -> list[dict]:
    """Five sensors from one true model, 30 min at 10 Hz each, plus s05 with a planted true
    difference: gyro_x N x 1.25 and accel_y B x 2.5. At 18,000 samples N is measured to about
    0.5 % (its 68 % CI half-width), so 25 % is ~50 of its standard errors; B to about 12 %, so
    x 2.5 is ~10 of them (measured z 6-11 over six seeds; the threshold is 3.5)."""
    from inertia_cli.lot.qualify import analyse_recording
    from inertia_cli.noise.synth import synthesize_recording

    sensors = []
    for i, ss in enumerate(np.random.SeedSequence(2).spawn(6)):
        planted = i == 5
        model = nb_model({"gyro_x": 1.25 * GYRO_N} if planted else {}, {"accel_y": 2.5 * ACCEL_B} if planted else {})
        rec = synthesize_recording(model, 1800.0, 10.0, rng=np.random.default_rng(ss), lat_rad=45 * DEG_TO_RAD)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the fit's notes (Allan / PSD cross-check) do not matter here
            _, fitted = analyse_recording(rec, method="weighted", rng=np.random.default_rng(ss.spawn(1)[0]))
        sensors.append({"id": f"s{i:02d}", "model": fitted.to_dict()})
    return sensors


def test_one_true_model_lot_flags_only_the_planted_sensor(lot) -> None:  # type: ignore[no-untyped-def]
    st = lot_statistics(lot)
    flagged = {(ch, term, o["sensor"]) for ch, terms in st.items() for term, e in terms.items() for o in e["outliers"]}
    # (the MAD alone, the previous rule, also flags s01 on accel_y B and s05 on accel_z N here;
    # over six seeds it flagged a clean coefficient in five, this rule in none)
    assert flagged == {("gyro_x", "N", "s05"), ("accel_y", "B", "s05")}
    assert st["gyro_x"]["N"]["outliers_tested"] and st["gyro_x"]["N"]["n"] == 6
    z = {(ch, term): o["z"] for ch, terms in st.items() for term, e in terms.items() for o in e["outliers"]}
    assert z[("gyro_x", "N")] > 20 and z[("accel_y", "B")] > 3.5
    # every flagged sensor was judged against at least its own CI half-width
    for ch, term, sid in flagged:
        e = st[ch][term]
        o = next(o for o in e["outliers"] if o["sensor"] == sid)
        assert o["sigma"] >= ci_half_width(e["ci68"][sid]) and o["sigma"] >= e["sigma_mad"]


def test_false_alarm_rate_of_one_true_model_lots(rng) -> None:
    """Monte Carlo of the rule on lots of 5 with one true value: x_i = mu + s e_i, each reporting
    a CI half-width s exp(0.1 g_i). The rule holds sigma_i >= s, so a sensor is flagged only when
    |x_i - median| > 3.5 s: per sensor about 2 Phi(-3.5 / 0.96) = 0.03 % (x_i - median has sd
    0.96 s at n = 5), measured 0.07 % (benchmarks/lot_outliers.py). Over 4,000 lots (20,000
    sensors) the count is Poisson with mean <= 14: 60 (0.3 %) is > 10 sd above it, and the
    previous rule (MAD alone, 5.4 % per sensor) would give ~1,000."""
    ids = [f"s{i}" for i in range(5)]
    flags = 0
    for _ in range(4000):
        x = 1.0 + 1e-3 * rng.standard_normal(5)
        h = 1e-3 * np.exp(0.1 * rng.standard_normal(5))
        flags += len(robust_summary(dict(zip(ids, x)), 3.5, dict(zip(ids, h)))["outliers"])
    assert flags <= 60


def test_review_lot_of_four_fogs_by_hand() -> None:
    """The review's lot (/tmp/review/lot, four FOGs with one true model): accel_y N of
    FOG-IMU-0007 was flagged at z = -3.6 with the lot median inside its own 68 % CI."""
    values = {"FOG-IMU-0007": 4.9110732858065455e-05, "fog1": 4.924601434422946e-05,
              "fog2": 4.926894982196325e-05, "fog3": 4.9300870940478874e-05}
    ci = {"FOG-IMU-0007": (4.8927548541354755e-05, 4.9294059021600805e-05),
          "fog1": (4.906209536195605e-05, 4.9430063701176976e-05),
          "fog2": (4.9085462730101376e-05, 4.9452583839771234e-05),
          "fog3": (4.911724992206767e-05, 4.948466128843516e-05)}
    hw = {k: ci_half_width(v) for k, v in ci.items()}
    four = robust_summary(values, 3.5, hw)
    assert MIN_LOT_SENSORS == 5
    assert not four["outliers_tested"] and four["outliers"] == [] and "from 5 on" in four["note"]
    # a fifth sensor at the median: now tested, and the floor (CI half-width 1.8e-7, against a
    # MAD sigma of 4e-8) says the 0.27 % difference is not resolved: z = -0.8
    five = dict(values, fog4=float(np.median(list(values.values()))))
    s = robust_summary(five, 3.5, dict(hw, fog4=hw["fog1"]))
    assert s["outliers_tested"] and s["outliers"] == []
    assert s["ci_half_width"] == pytest.approx(1.836e-7, rel=1e-3) and s["sigma_mad"] < 0.3 * s["ci_half_width"]
    # without the CIs (the previous rule) the same five values flag FOG-IMU-0007
    assert [o["sensor"] for o in robust_summary(five, 3.5)["outliers"]] == ["FOG-IMU-0007"]


def test_floor_combines_lot_spread_and_own_error_in_quadrature() -> None:
    # sigma_mad 2, median half-width 1: the lot's true spread sqrt(4 - 1) = sqrt(3); a sensor with
    # half-width 3 is judged against sqrt(3 + 9) = sqrt(12); one without a CI against sqrt(3 + 1)
    from inertia_cli.lot.stats import MAD_TO_SIGMA

    mad = 2.0 / MAD_TO_SIGMA
    # |x - median| sorted: 0, 0.5, 0.5, mad, mad, 30, 30 -> MAD = mad, sigma_mad = 2
    values = {"a": -0.5, "b": 0.0, "c": 0.5, "d": -mad, "e": mad, "f": -30.0, "g": 30.0}
    half = {"a": 1.0, "b": 1.0, "c": 1.0, "d": 1.0, "e": 1.0, "f": 3.0}
    s = robust_summary(values, 3.5, half)
    assert s["median"] == 0.0 and s["sigma_mad"] == pytest.approx(2.0) and s["ci_half_width"] == 1.0
    z = {o["sensor"]: o["z"] for o in s["outliers"]}
    assert set(z) == {"f", "g"}
    assert z["f"] == pytest.approx(-30 / np.sqrt(12.0)) and z["g"] == pytest.approx(30 / np.sqrt(4.0))
