"""NoiseModel: closed-form AVAR and PSD against independent truth, strict JSON, round trips."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from inertia_cli.errors import InputDataError, OutputError, UnitError
from inertia_cli.noise.model import (
    FLICKER_AVAR_FACTOR,
    SCHEMA,
    TERM_NAMES,
    ChannelNoise,
    GaussMarkov,
    NoiseModel,
    Term,
    load_noise_model,
    save_noise_model,
)
from inertia_cli.report.json import dumps_json


def _channel(**coef: float) -> ChannelNoise:
    return ChannelNoise("gyro", {n: Term(v) for n, v in coef.items()})


# --- closed-form AVAR -------------------------------------------------------------------


def test_avar_sum_against_hand_computed_value() -> None:
    ch = _channel(Q=1.0, N=2.0, B=3.0, K=4.0, R=5.0)
    # tau = 2: 3*1/4 + 4/2 + (2 ln2/pi)*9 + 16*2/3 + 25*4/2
    expected = 0.75 + 2.0 + 9.0 * 2.0 * math.log(2.0) / math.pi + 32.0 / 3.0 + 50.0
    assert ch.avar(2.0) == pytest.approx(expected, rel=1e-14)
    assert FLICKER_AVAR_FACTOR == pytest.approx(0.6643**2, rel=2e-4)


@pytest.mark.parametrize(
    ("name", "tau_s", "dev_over_coef"),
    [  # IEEE Std 952 Annex C read-off points (survey section 2.0)
        ("Q", math.sqrt(3.0), 1.0),
        ("N", 1.0, 1.0),
        ("B", 1e4, 0.66428),
        ("K", 3.0, 1.0),
        ("R", math.sqrt(2.0), 1.0),
    ],
)
def test_read_off_points(name: str, tau_s: float, dev_over_coef: float) -> None:
    ch = _channel(**{name: 2.5e-3})
    assert ch.adev(tau_s) / 2.5e-3 == pytest.approx(dev_over_coef, rel=1e-4)


def test_components_and_term_selection() -> None:
    gm = GaussMarkov(1e-3, 10.0)
    ch = ChannelNoise("accel", {"N": Term(1e-4), "K": Term(1e-6)}, (gm,))
    tau = np.array([0.1, 1.0, 100.0])
    comp = ch.avar_components(tau)
    assert list(comp) == [*TERM_NAMES, "GM1"]
    np.testing.assert_allclose(ch.avar(tau), sum(comp.values()), rtol=1e-14)
    np.testing.assert_allclose(ch.avar(tau, terms=("N",), gauss_markov=False), 1e-8 / tau, rtol=1e-14)
    assert ch.value("Q") == 0.0 and ch.terms["Q"].status == "absent"


def test_gauss_markov_peak_constants() -> None:
    """Peak of the first-order GM ADEV: 0.6174 sigma at tau = 1.893 T (survey section 2.0)."""
    gm = GaussMarkov(2.0, 5.0)
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(lambda lt: -gm.avar(math.exp(lt)), bounds=(0.0, 4.0), method="bounded")
    tau_peak = math.exp(res.x)
    assert tau_peak / 5.0 == pytest.approx(1.8926, rel=1e-3)
    assert math.sqrt(-res.fun) / 2.0 == pytest.approx(0.6174, rel=1e-3)
    # limits: white-FM asymptote 2 sigma^2 T / tau at long tau; (2/3) sigma^2 tau/T at short tau
    assert gm.avar(5e4) == pytest.approx(2 * 4.0 * 5.0 / 5e4, rel=2e-4)
    assert gm.avar(5e-6) == pytest.approx(2.0 / 3.0 * 4.0 * 1e-6, rel=1e-5)
    # no jump at the switch to the series
    below, above = gm.avar([0.0499999, 0.0500001])
    assert above / below == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("name", ["N", "B", "K", "GM"])
def test_avar_equals_psd_integral(name: str) -> None:
    """AVAR(tau) = int_-inf^inf S(f) * 2 sin^4(pi f tau) / (pi f tau)^2 df (NIST SP 1065 eq. 65)."""
    if name == "GM":
        ch = ChannelNoise("gyro", {}, (GaussMarkov(3e-4, 7.0),))
    else:
        ch = _channel(**{name: 3e-4})
    # Gauss-Legendre on each interval [k pi, (k+1) pi] of x = pi f tau, k < 20000, plus the
    # tail of the white part (mean of sin^4 is 3/8)
    t, w = np.polynomial.legendre.leggauss(24)
    k = np.arange(20000)[:, None]
    x = (k + (t[None, :] + 1.0) / 2.0) * math.pi
    wx = np.broadcast_to(w * math.pi / 2.0, x.shape)
    x_end = 20000 * math.pi
    for tau in (0.5, 7.0, 60.0):
        f = x / (math.pi * tau)
        integrand = 2.0 * ch.psd_two_sided(f) * 2.0 * np.sin(x) ** 4 / x**2 / (math.pi * tau)
        val = float(np.sum(integrand * wx))
        val += 2.0 * ch.value("N") ** 2 * 2.0 * (3.0 / 8.0) / x_end / (math.pi * tau)
        assert val == pytest.approx(float(ch.avar(tau)), rel=1e-4), tau


def test_psd_levels_and_quantization_needs_rate() -> None:
    ch = _channel(N=2e-3, B=1e-4)
    assert ch.psd_two_sided(1.0) == pytest.approx(4e-6 + 1e-8 / (2 * math.pi))
    q = _channel(Q=1e-5)
    assert q.psd_two_sided(2.0, sample_rate_hz=100.0) == pytest.approx((4 * math.pi) ** 2 * 1e-10 / 100.0)
    with pytest.raises(InputDataError, match="sample_rate_hz"):
        q.psd_two_sided(2.0)


def test_units() -> None:
    g = _channel(N=1.0).units()
    assert [g[n] for n in TERM_NAMES] == ["rad", "rad/s^0.5", "rad/s", "rad/s^1.5", "rad/s^2"]
    a = ChannelNoise("accel", {}).units()
    assert [a[n] for n in TERM_NAMES] == ["m/s", "m/s^1.5", "m/s^2", "m/s^2.5", "m/s^3"]


def test_absent_and_upper_bound_values() -> None:
    ch = ChannelNoise("gyro", {"N": Term(1e-3, (9e-4, 1.1e-3), "fitted"),
                               "K": Term(5e-6, None, "upper-bound", "record too short"),
                               "B": Term(7.0, None, "absent")})
    assert ch.value("B") == 0.0  # absent: excluded whatever the stored number
    assert ch.value("K") == 5e-6  # upper bound: the bound is the value
    with pytest.raises(InputDataError, match="unknown noise term"):
        ch.value("X")


# --- construction and validation --------------------------------------------------------


def test_from_coefficients() -> None:
    m = NoiseModel.from_coefficients("accel", N=1e-4, B=2e-5, bias=3e-3, gauss_markov=[(1e-4, 50.0)])
    assert m.channel_names == ("accel_x", "accel_y", "accel_z")
    ch = m["accel_y"]
    assert ch.value("N") == 1e-4 and ch.bias == 3e-3 and ch.gauss_markov[0].tau_c_s == 50.0
    assert all(t.status == "given" for t in ch.terms.values())
    with pytest.raises(InputDataError, match="not a gyro channel"):
        NoiseModel.from_coefficients("gyro", N=1.0, channels=["accel_x"])
    with pytest.raises(InputDataError, match="coefficient N"):
        NoiseModel.from_coefficients("gyro", N=-1.0)
    both = NoiseModel.merge(NoiseModel.from_coefficients("gyro", N=1.0), m)
    assert both.channel_names[0] == "gyro_x" and len(both.channels) == 6
    with pytest.raises(InputDataError, match="not in the noise model"):
        m["gyro_x"]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"value": -1.0}, "finite value >= 0"),
        ({"value": float("nan")}, "finite value >= 0"),
        ({"value": 1.0, "ci68": (2.0, 1.0)}, "above the upper end"),
        ({"value": 1.0, "status": "guessed"}, "term status"),
    ],
)
def test_term_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(InputDataError, match=match):
        Term(**kwargs)


def test_channel_kind_must_match_name() -> None:
    with pytest.raises(InputDataError, match="does not match"):
        NoiseModel({"gyro_x": ChannelNoise("accel", {})})
    with pytest.raises(InputDataError, match="unknown channel"):
        NoiseModel({"mag_x": ChannelNoise("gyro", {})})


# --- JSON ---------------------------------------------------------------------------------


def _full_model() -> NoiseModel:
    gyro = ChannelNoise(
        "gyro",
        {
            "Q": Term(1e-7, (0.5e-7, 1.5e-7), "fitted"),
            "N": Term(2e-5, (1.9e-5, 2.1e-5), "fitted"),
            "B": Term(3e-6, (2.5e-6, 3.5e-6), "fitted"),
            "K": Term(4e-8, None, "upper-bound", "record too short to reach the rate-random-walk region"),
            "R": Term(0.0, None, "absent"),
        },
        (GaussMarkov(1e-5, 30.0, (0.8e-5, 1.2e-5), (20.0, 40.0), "fitted"),),
        bias=-1.5e-5,
        fit={"reduced_chi2": 1.07, "taus_used": [0.01, 0.02, 0.04], "method": "weighted"},
    )
    accel = ChannelNoise("accel", {"N": Term(5e-4)}, bias=2e-3)
    return NoiseModel({"accel_z": accel, "gyro_x": gyro}, 100.0, 21600.0, "bench.h5")


def test_json_round_trip(tmp_path) -> None:
    m = _full_model()
    d = json.loads(dumps_json(m.to_dict()))
    assert d["schema"] == SCHEMA and list(d["channels"]) == ["gyro_x", "accel_z"]
    gx = d["channels"]["gyro_x"]
    assert gx["terms"]["Q"] == {"value": 1e-7, "ci68": [0.5e-7, 1.5e-7], "status": "fitted", "message": None}
    assert gx["units"]["K"] == "rad/s^1.5" and gx["fit"]["reduced_chi2"] == 1.07
    assert NoiseModel.from_dict(d) == m
    p = save_noise_model(m, tmp_path / "m.json")
    assert load_noise_model(p) == m
    with pytest.raises(OutputError, match="exists"):
        save_noise_model(m, p)
    save_noise_model(NoiseModel.from_coefficients("gyro", N=1.0), p, force=True)
    assert load_noise_model(p).channel_names == ("gyro_x", "gyro_y", "gyro_z")


def _base_dict() -> dict:
    return json.loads(dumps_json(_full_model().to_dict()))


@pytest.mark.parametrize(
    ("edit", "match", "exc"),
    [
        (lambda d: d.update(schema="inertia.noise-model/2"), "schema", InputDataError),
        (lambda d: d.update(extra=1), "unknown key 'extra'", InputDataError),
        (lambda d: d.pop("channels"), "missing required key 'channels'", InputDataError),
        (lambda d: d["channels"].update(gyro_w={}), "unknown channel 'gyro_w'", InputDataError),
        (lambda d: d["channels"]["gyro_x"].update(colour="pink"), "unknown key 'colour'", InputDataError),
        (lambda d: d["channels"]["gyro_x"]["terms"].update(W=1.0), "unknown key 'W'", InputDataError),
        (lambda d: d["channels"]["gyro_x"]["terms"]["N"].update(value=-2e-5), r"terms\.N\.value", InputDataError),
        (lambda d: d["channels"]["gyro_x"]["terms"]["N"].update(value=None), r"terms\.N\.value", InputDataError),
        (lambda d: d["channels"]["gyro_x"]["terms"]["N"].update(sigma=1), "unknown key 'sigma'", InputDataError),
        (lambda d: d["channels"]["gyro_x"]["terms"]["B"].update(ci68=[1.0]), r"B\.ci68", InputDataError),
        (lambda d: d["channels"]["gyro_x"]["terms"]["B"].update(status="ok"), r"B\.status", InputDataError),
        (lambda d: d["channels"]["gyro_x"].update(kind="accel"), "does not match", InputDataError),
        (lambda d: d["channels"]["gyro_x"]["units"].update(N="deg/sqrt(h)"), "not the SI unit", UnitError),
        (lambda d: d["channels"]["gyro_x"]["gauss_markov"][0].update(tau_c_s=0.0), "tau_c_s", InputDataError),
        (lambda d: d["channels"]["gyro_x"].update(bias="big"), r"gyro_x\.bias", InputDataError),
        (lambda d: d.update(sample_rate_hz=-5.0), "sample_rate_hz", InputDataError),
    ],
)
def test_strict_loading(edit, match: str, exc: type) -> None:
    d = _base_dict()
    edit(d)
    with pytest.raises(exc, match=match):
        NoiseModel.from_dict(d)


def test_hand_written_minimal_file(tmp_path) -> None:
    p = tmp_path / "datasheet.json"
    p.write_text(json.dumps({"schema": SCHEMA, "channels": {"gyro_z": {"kind": "gyro", "terms": {"N": 1e-5}}}}))
    m = load_noise_model(p)
    assert m["gyro_z"].value("N") == 1e-5 and m["gyro_z"].terms["N"].status == "given"
    assert m["gyro_z"].terms["K"].status == "absent"
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InputDataError, match="not valid JSON"):
        load_noise_model(bad)
    with pytest.raises(InputDataError, match="cannot read"):
        load_noise_model(tmp_path / "missing.json")


# --- display units (inertia_cli.units, noise-model section) --------------------------------
# Hand-computed SI value of ONE display unit: pi/180 = 0.0174532925199433 rad per degree,
# 1 h = 3600 s, sqrt(1 h) = 60 s^0.5, 1 ug = 9.80665e-6 m/s^2.
_ONE_UNIT_IN_SI = [
    ("gyro", "Q", "arcsec", 4.84813681109536e-6),  # pi/648000 rad
    ("gyro", "Q", "urad", 1e-6),
    ("gyro", "Q", "rad", 1.0),
    ("gyro", "N", "deg/sqrt(h)", 2.908882086657216e-4),  # (pi/180)/60 rad/s^0.5
    ("gyro", "N", "deg/h/sqrt(Hz)", 4.84813681109536e-6),  # (pi/180)/3600
    ("gyro", "N", "deg/s/sqrt(Hz)", 0.0174532925199433),
    ("gyro", "N", "rad/s/sqrt(Hz)", 1.0),
    ("gyro", "B", "deg/h", 4.84813681109536e-6),
    ("gyro", "B", "deg/s", 0.0174532925199433),
    ("gyro", "B", "rad/s", 1.0),
    ("gyro", "K", "deg/h/sqrt(h)", 8.0802280184922e-8),  # (pi/180)/3600/60 rad/s^1.5
    ("gyro", "K", "rad/s^2/sqrt(Hz)", 1.0),
    ("gyro", "R", "deg/h^2", 1.3467046697487e-9),  # (pi/180)/3600^2 rad/s^2
    ("gyro", "R", "rad/s^2", 1.0),
    ("gyro", "bias", "deg/h", 4.84813681109536e-6),
    ("gyro", "bias", "deg/s", 0.0174532925199433),
    ("gyro", "bias", "rad/s", 1.0),
    ("gyro", "gm_sigma", "deg/h", 4.84813681109536e-6),
    ("gyro", "gm_sigma", "deg/s", 0.0174532925199433),
    ("gyro", "gm_sigma", "rad/s", 1.0),
    ("gyro", "gm_tau_c", "s", 1.0),
    ("accel", "Q", "m/s", 1.0),
    ("accel", "Q", "mm/s", 1e-3),
    ("accel", "N", "m/s/sqrt(h)", 0.016666666666666666),  # 1/60 m/s^1.5
    ("accel", "N", "ug/sqrt(Hz)", 9.80665e-6),
    ("accel", "N", "m/s^2/sqrt(Hz)", 1.0),
    ("accel", "B", "ug", 9.80665e-6),
    ("accel", "B", "mg", 9.80665e-3),
    ("accel", "B", "m/s^2", 1.0),
    ("accel", "K", "ug/sqrt(s)", 9.80665e-6),
    ("accel", "K", "m/s/h^1.5", 4.6296296296296296e-6),  # 1/216000 m/s^2.5
    ("accel", "K", "m/s^3/sqrt(Hz)", 1.0),
    ("accel", "R", "ug/s", 9.80665e-6),
    ("accel", "R", "m/s^3", 1.0),
    ("accel", "bias", "ug", 9.80665e-6),
    ("accel", "bias", "mg", 9.80665e-3),
    ("accel", "bias", "m/s^2", 1.0),
    ("accel", "gm_sigma", "ug", 9.80665e-6),
    ("accel", "gm_sigma", "mg", 9.80665e-3),
    ("accel", "gm_sigma", "m/s^2", 1.0),
    ("accel", "gm_tau_c", "s", 1.0),
]


@pytest.mark.parametrize(("kind", "quantity", "unit", "si_of_one"), _ONE_UNIT_IN_SI)
def test_display_unit_conversion(kind: str, quantity: str, unit: str, si_of_one: float) -> None:
    from inertia_cli.units import from_display, to_display

    assert from_display(kind, quantity, 2.5, unit) == pytest.approx(2.5 * si_of_one, rel=1e-12)
    value, u = to_display(kind, quantity, 2.5 * si_of_one, unit)
    assert u == unit and value == pytest.approx(2.5, rel=1e-12)


def test_display_units_table_is_covered_and_defaults() -> None:
    from inertia_cli.units import NOISE_DISPLAY_UNITS, to_display

    listed = {(k, q, u) for (k, q), choices in NOISE_DISPLAY_UNITS.items() for u, _ in choices}
    assert listed == {(k, q, u) for k, q, u, _ in _ONE_UNIT_IN_SI}
    # defaults are the datasheet units of the issue
    defaults = {(k, q): to_display(k, q, 1.0)[1] for k, q in NOISE_DISPLAY_UNITS}
    assert [defaults[("gyro", n)] for n in TERM_NAMES] == ["arcsec", "deg/sqrt(h)", "deg/h", "deg/h/sqrt(h)", "deg/h^2"]
    assert [defaults[("accel", n)] for n in TERM_NAMES] == ["m/s", "m/s/sqrt(h)", "ug", "ug/sqrt(s)", "ug/s"]
    # every SI unit string of the model is offered as a display unit with factor 1
    for kind in ("gyro", "accel"):
        si = ChannelNoise(kind, {}).units()
        for q in TERM_NAMES:
            si_name = {"rad/s^0.5": "rad/s/sqrt(Hz)", "rad/s^1.5": "rad/s^2/sqrt(Hz)",
                       "m/s^1.5": "m/s^2/sqrt(Hz)", "m/s^2.5": "m/s^3/sqrt(Hz)"}.get(si[q], si[q])
            assert (kind, q, si_name) in listed, (kind, q, si_name)


def test_display_unit_errors() -> None:
    from inertia_cli.units import to_display

    with pytest.raises(UnitError, match="expected one of deg/sqrt"):
        to_display("gyro", "N", 1.0, "deg/h")
    with pytest.raises(UnitError, match="no display units"):
        to_display("mag", "N", 1.0)


def test_json_round_trip_property() -> None:
    from hypothesis import given, settings
    from hypothesis import strategies as st

    pos = st.floats(min_value=0.0, max_value=1e3, allow_nan=False, allow_infinity=False)
    term = st.builds(
        lambda v, lo, has_ci, status, msg: Term(v, (lo, lo + v) if has_ci else None, status, msg),
        pos, pos, st.booleans(), st.sampled_from(["fitted", "upper-bound", "absent", "given"]),
        st.one_of(st.none(), st.text(max_size=20)),
    )
    gm = st.builds(GaussMarkov, pos, st.floats(min_value=1e-6, max_value=1e6))
    chan = st.builds(
        lambda kind, terms, gms, bias: ChannelNoise(kind, terms, tuple(gms), bias),
        st.just("gyro"), st.dictionaries(st.sampled_from(TERM_NAMES), term), st.lists(gm, max_size=2),
        st.floats(min_value=-1e3, max_value=1e3, allow_nan=False),
    )

    @settings(max_examples=60, deadline=None)
    @given(st.dictionaries(st.sampled_from(["gyro_x", "gyro_y", "gyro_z"]), chan, min_size=1),
           st.one_of(st.none(), st.floats(min_value=1e-3, max_value=1e5)))
    def check(chans, rate) -> None:
        m = NoiseModel(chans, rate, None, "h")
        assert NoiseModel.from_dict(json.loads(dumps_json(m.to_dict()))) == m

    check()


def test_fit_block_is_stored_as_plain_json() -> None:
    ch = ChannelNoise("gyro", {"N": Term(1.0)}, fit={"taus_used": np.array([0.1, 0.2]), "chi2": np.float64("nan")})
    assert ch.fit == {"taus_used": [0.1, 0.2], "chi2": None}
    m = NoiseModel({"gyro_x": ch})
    assert NoiseModel.from_dict(json.loads(dumps_json(m.to_dict()))) == m
