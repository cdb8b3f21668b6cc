"""Upper bounds used together (``Term.joint_bound``) and the adequacy of the model as synth and
predict use it (issue 9: "a model with the term at its bound must still pass through the
measured curve").

Independent truths: the measured overlapping AVAR (allantools) and its chi-square sampling law
with allantools' Greenhall EDF (not our edf.py), white noise and random walks drawn with numpy
whose coefficients are known by construction, and hand-built models.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.stats import chi2

from inertia_cli.errors import InputDataError
from inertia_cli.noise.fit import avar_basis, fit_avar
from inertia_cli.noise.fit.adequacy import assess
from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term

from test_fit import _white_plus_rw, edf_allantools, oavar, octave_m


def _outside_band(tau, avar, nu, model, level=0.95):  # type: ignore[no-untyped-def]
    """Does ``model`` leave the simultaneous ``level`` chi-square band of the measured AVAR
    (Bonferroni over the taus)?"""
    a = (1 - level) / (2 * tau.size)
    lo, hi = avar * nu / chi2.ppf(1 - a, nu), avar * nu / chi2.ppf(a, nu)
    return bool(np.any((model < lo) | (model > hi)))


def test_bounds_used_together_still_pass_through_the_measured_curve() -> None:
    """2-minute records of white noise + a random walk too weak to see (N = 2e-3, K = 3e-5
    SI, 20 records): K and the other undetected terms are upper bounds. With the fitted terms
    at their estimates (as synth and predict hold them):

    - every bound at its own 95 % bound at once leaves the measured curve's simultaneous 95 %
      band (allantools AVAR and EDF) in about half the records (21 of 40 in a 40-record run):
      the defect; here at least 6 of 20 (P(X <= 5 | n = 20, p = 0.5) = 2 %);
    - at their joint bounds the model stays inside in >= 95 % of records (1 of 40 outside in
      the 40-record run): at most 3 of 20 outside (P(X >= 4 | n = 20, p = 0.05) = 1.6 %);
    - the joint K is still a bound on the truth it cannot see in >= 95 % of records (40 of 40
      in the run): at least 17 of 20 (P(X <= 16 | n = 20, p = 0.95) = 1.6 %);
    - each term keeps its own bound in ``value`` (joint_bound <= value, ci68 unchanged).
    """
    fs, n, N, K = 100.0, 2 * 60 * 100, 2e-3, 3e-5
    m = octave_m(n)
    own_out = joint_out = k_above = 0
    for g in np.random.default_rng(5).spawn(20):
        tau, av = oavar(_white_plus_rw(g, n, fs, N, K), fs, m)
        fit = fit_avar(tau, av, m, n, edf_func=edf_allantools)
        bounded = [t for t in "QNBKR" if fit.status[t] == "upper-bound"]
        assert "K" in bounded and len(bounded) >= 2
        A = avar_basis(fit.tau_s, bounded)
        own = fit.model_avar + A @ np.array([fit.value[t] ** 2 for t in bounded])
        joint = fit.model_avar + A @ np.array([fit.joint_bound[t] ** 2 for t in bounded])
        nu = np.array([edf_allantools(int(a), int(mm), n) for a, mm in zip(fit.alpha, np.rint(fit.tau_s * fs))])
        own_out += _outside_band(fit.tau_s, fit.avar, nu, own)
        joint_out += _outside_band(fit.tau_s, fit.avar, nu, joint)
        k_above += fit.joint_bound["K"] >= K
        ch = fit.to_channel("gyro")
        for t in bounded:
            assert 0 < fit.joint_bound[t] <= fit.value[t]
            assert ch.terms[t].value == fit.value[t] and ch.terms[t].joint_bound == fit.joint_bound[t]
            assert ch.value(t) == fit.joint_bound[t]  # what synth, predict and the exports use
            assert fit.ci68[t][0] == 0.0 and fit.ci68[t][1] <= fit.value[t]
            assert fit.bounds[t]["alone"] == fit.value[t] and fit.bounds[t]["joint"] == fit.joint_bound[t]
    assert own_out >= 6, own_out
    assert joint_out <= 3, joint_out
    assert k_above >= 17, k_above


def test_joint_scale_is_the_largest_with_delta_chi2_2_71() -> None:
    """The construction (docs/fit.md step 7): with the fitted columns at their estimates, the
    bounded terms at s x their own bounds (theta) raise chi^2 (under the fit's frozen
    covariance plus the floor delta) by exactly 2.71 when s < 1, recomputed here from the
    fit's points, covariance and design."""
    fs, n = 100.0, 2 * 60 * 100
    m = octave_m(n)
    seen = 0
    for g in np.random.default_rng(11).spawn(6):
        tau, av = oavar(_white_plus_rw(g, n, fs, 2e-3, 3e-5), fs, m)
        fit = fit_avar(tau, av, m, n, edf_func=edf_allantools)
        bounded = [t for t in "QNBKR" if fit.status[t] == "upper-bound"]
        s = fit.bounds[bounded[0]]["scale_theta"]
        assert all(fit.bounds[t]["scale_theta"] == s for t in bounded)
        cov = fit.sigma + fit.delta**2 * np.eye(fit.tau_s.size)
        W = np.linalg.inv(np.linalg.cholesky(cov))

        def chi2_of(model):  # type: ignore[no-untyped-def]
            r = W @ (fit.y_log - np.log(model))
            return float(r @ r)

        base = fit.design @ fit.theta_all
        assert chi2_of(base) == pytest.approx(fit.chi2, rel=1e-9)
        A = avar_basis(fit.tau_s, bounded)
        th = np.array([fit.value[t] ** 2 for t in bounded])
        if s < 1:
            seen += 1
            assert chi2_of(base + s * (A @ th)) - fit.chi2 == pytest.approx(2.705543, abs=1e-3)
            assert chi2_of(base + A @ th) - fit.chi2 > 2.72
        for v in np.linspace(0, s, 7):
            assert chi2_of(base + v * (A @ th)) - fit.chi2 <= 2.7056
    assert seen >= 3


def test_joint_bound_in_json_is_optional_and_checked(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A model JSON without ``joint_bound`` (written before it) loads, and an upper bound is then
    used at its value; with it, the model uses the joint value and the file round-trips. A
    joint bound above the term's own bound, or on a term that is not an upper bound, is an
    input error naming the key."""
    from inertia_cli.noise.model import load_noise_model, save_noise_model

    doc = {"schema": "inertia.noise-model/1", "channels": {"gyro_x": {"kind": "gyro", "terms": {
        "N": {"value": 2e-3, "ci68": [1.9e-3, 2.1e-3], "status": "fitted", "message": None},
        "K": {"value": 4e-5, "ci68": [0.0, 2e-5], "status": "upper-bound", "message": "unseen"}}}}}
    old = NoiseModel.from_dict(doc)
    assert old.channels["gyro_x"].terms["K"].joint_bound is None
    assert old.channels["gyro_x"].value("K") == 4e-5
    doc["channels"]["gyro_x"]["terms"]["K"]["joint_bound"] = 3e-5
    new = NoiseModel.from_dict(doc)
    ch = new.channels["gyro_x"]
    assert ch.terms["K"].value == 4e-5 and ch.value("K") == 3e-5
    tau = np.array([1.0, 100.0])
    np.testing.assert_allclose(ch.avar(tau), 2e-3**2 / tau + 3e-5**2 * tau / 3, rtol=1e-12)
    path = tmp_path / "m.json"
    save_noise_model(new, path)
    back = load_noise_model(path)
    assert back.channels["gyro_x"].terms["K"] == ch.terms["K"]
    assert "joint_bound" not in json.loads(path.read_text())["channels"]["gyro_x"]["terms"]["N"]
    bad = json.loads(json.dumps(doc))
    bad["channels"]["gyro_x"]["terms"]["K"]["joint_bound"] = 5e-5
    with pytest.raises(InputDataError, match=r"terms\.K\.joint_bound"):
        NoiseModel.from_dict(bad)
    bad = json.loads(json.dumps(doc))
    bad["channels"]["gyro_x"]["terms"]["N"]["joint_bound"] = 1e-3
    with pytest.raises(InputDataError, match=r"terms\.N\.joint_bound: only an upper-bound"):
        NoiseModel.from_dict(bad)


def test_synthesis_uses_the_joint_bound() -> None:
    """The synthesizer's exact expected AVAR (docs/noise-model.md s. 4.1) follows the joint
    value, not the term's own bound."""
    from inertia_cli.noise.synth import expected_avar

    n, fs = 4096, 10.0
    m = np.array([1, 64, 1024])
    kw = dict(status="upper-bound", message="unseen")
    joint = ChannelNoise("gyro", {"N": Term(2e-3, None, "given"), "K": Term(4e-4, joint_bound=1e-4, **kw)})
    plain = ChannelNoise("gyro", {"N": Term(2e-3, None, "given"), "K": Term(1e-4, None, "given")})
    np.testing.assert_allclose(expected_avar(joint, m, n, fs), expected_avar(plain, m, n, fs), rtol=1e-12)


def _nk_fit():  # type: ignore[no-untyped-def]
    """An exact-model record (white noise + random walk, 1 h at 20 Hz) and its fit."""
    fs, n = 20.0, 3600 * 20
    m = octave_m(n)
    tau, av = oavar(_white_plus_rw(np.random.default_rng(21), n, fs, 2e-3, 3e-4), fs, m)
    return fit_avar(tau, av, m, n, edf_func=edf_allantools)


def test_adequacy_flags_a_used_model_that_leaves_the_curve_at_the_long_taus() -> None:
    """Synthetic case of the rule (docs/fit.md, "Adequacy"): the fit of an exact-model record is
    adequate; the same channel with a rate-ramp bound whose joint value puts the model at 3x
    the measured ADEV at the last tau with >= 20 EDF (about T/30; the simultaneous 99 % band
    ends near 2.3x there) is ``poor``, and the reason names that tau and the factor; the
    smallest ramp that lifts a tau past its own 95 % interval (inside the band) gives a
    caution naming it and keeps ``adequate``. Each excursion is checked against the
    chi-square interval computed here from the EDF."""
    fit = _nk_fit()
    ch = fit.to_channel("gyro")
    base = assess(fit, ch, None)
    assert base["verdict"] == "adequate" and not base["used_model"]["outside_band"]
    tau, meas, nu = fit.tau_s, fit.avar, fit.edf
    k = tau.size

    def with_ramp(theta: float) -> ChannelNoise:
        terms = dict(ch.terms)
        r = math.sqrt(theta)
        terms["R"] = Term(2 * r, (0.0, r), "upper-bound", "unseen", r)
        return ChannelNoise("gyro", terms, ch.gauss_markov, 0.0, ch.fit)

    j = int(np.flatnonzero(nu >= 20)[-1])
    theta = (9 * meas[j] - fit.model_avar[j]) / (tau[j] ** 2 / 2)
    a = assess(fit, with_ramp(theta), None)
    used = fit.model_avar + theta * tau**2 / 2
    hi_band = nu / chi2.ppf(0.01 / (2 * k), nu) * 1.1
    assert used[j] / meas[j] > hi_band[j]
    assert a["verdict"] == "poor"
    assert "long taus" in a["reason"] and f"{tau[j]:.4g} s (3x the measured ADEV" in a["reason"]
    assert a["used_model"]["taus_outside_band"] == [float(t) for t in tau[used / meas > hi_band]]
    # the smallest ramp (1 % steps in theta) that lifts some tau past its own 95 % interval
    # (widened by the 10 % tolerance): inside the band, so a caution
    hi95 = nu / chi2.ppf(0.025, nu) * 1.1
    theta = 1e-3 * theta
    while not np.any((fit.model_avar + theta * tau**2 / 2) / meas > hi95):
        theta *= 1.01
    used = fit.model_avar + theta * tau**2 / 2
    assert np.all(used / meas <= hi_band)
    c = assess(fit, with_ramp(theta), None)
    assert c["verdict"] == "adequate" and c["used_model"]["taus_outside_band"] == []
    assert c["used_model"]["taus_outside_ci95"] == [float(t) for t in tau[used / meas > hi95]]
    assert c["caution"] is not None and "long taus" in c["caution"]
    assert f"{c['used_model']['taus_outside_ci95'][0]:.4g} s" in c["caution"]


def test_exact_model_fits_rarely_fail_the_used_model_band() -> None:
    """False alarms of the used-model band (family-wise 1 % by construction) on exact-model data:
    white noise + random walk, 1 h at 20 Hz, 20 records, fitted with their bounds at their joint
    values: at most 1 of 20 outside (P(X >= 2 | n = 20, p = 0.01) = 1.7 %)."""
    fs, n = 20.0, 3600 * 20
    m = octave_m(n)
    out = 0
    for g in np.random.default_rng(31).spawn(20):
        tau, av = oavar(_white_plus_rw(g, n, fs, 2e-3, 3e-4), fs, m)
        fit = fit_avar(tau, av, m, n, edf_func=edf_allantools)
        out += bool(assess(fit, fit.to_channel("gyro"), None)["used_model"]["outside_band"])
    assert out <= 1, out


def test_text_table_prints_the_caution_after_the_verdict() -> None:
    """The first screen leads with the verdict; an adequate channel's caution follows it."""
    from inertia_cli.report.text import adequacy_line

    a = {"verdict": "adequate", "ratio": {"min": 0.9, "max": 1.9, "median": 1.0}, "share_in_ci95": 0.9,
         "n_taus": 10, "caution": "at the long taus ... 655 s (1.91x the measured ADEV, the interval ends at 1.66x)"}
    line = adequacy_line("gyro_x", a)
    assert line.startswith("gyro_x: model adequate (") and line.endswith("; caution: " + a["caution"])
    assert adequacy_line("gyro_x", {**a, "caution": None}).endswith("of 10 taus)")
