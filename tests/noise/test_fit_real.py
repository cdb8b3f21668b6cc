"""Issue 9 acceptance on real sensors (skipped when ../shared/data/real is absent).

Independent truths: the measured Allan deviation itself (a model fitted to it must pass
through it), the published avar/avlr values of the NavChip table and the research note's
checked log-GLS numbers for the same table (``research/real-sensor-identification.md`` s. 6),
and the Allan floor read-off of the ADIS gyros. Thresholds are the issue's; where a test
departs from the issue's literal wording the docstring says why.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

ADIS_COLUMNS = "gyro_x=gx_deg_s,gyro_y=gy_deg_s,gyro_z=gz_deg_s,accel_x=ax_g,accel_y=ay_g,accel_z=az_g"
NAVCHIP_COLUMNS = "gyro_x=Gyro. X,gyro_y=Gyro. Y,gyro_z=Gyro. Z,accel_x=Accel. X,accel_y=Accel. Y,accel_z=Accel. Z"
#: avar vignette "avar-example", pooled avlr fit of navchip_av (data README), SI
AVLR = {"gyro": {"N": 5.945877e-05, "Q": 7.208553e-06, "K": 3.062325e-05}, "accel": {"N": 5.233402e-04, "K": 6.422082e-05}}


def _real(shared_dir, name):  # type: ignore[no-untyped-def]
    p = shared_dir / "data" / "real" / name
    if not p.is_file():
        pytest.skip(f"{p} is not available")
    return p


@pytest.fixture(scope="module")
def adis(shared_dir):  # type: ignore[no-untyped-def]
    from inertia_cli.io import read_recording
    from inertia_cli.noise.fit import fit_noise_model

    out = {}
    for unit in (2, 3):
        rec = read_recording(_real(shared_dir, f"adis16405_imu{unit}.csv.gz"), columns=ADIS_COLUMNS,
                             gyro_unit="deg/s", accel_unit="g")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out[unit] = (rec, fit_noise_model(rec))
    return out


def _octave_adev(rec):  # type: ignore[no-untyped-def]
    """(tau, {channel: overlapping ADEV}) at the octave taus, all channels in one pass."""
    from inertia_cli.noise.allan import deviations_from_phase, phase_from_rates
    from inertia_cli.noise.taus import tau_grid

    fs, n = rec.sample_rate_hz, rec.n_samples
    m = tau_grid("octave", n, fs, "oadev")
    names = list(rec.channel_names)
    dev, _ = deviations_from_phase(phase_from_rates([rec.channels[c] for c in names], 1.0 / fs), 1.0 / fs, m, "oadev")
    return m / fs, {c: dev[:, i] for i, c in enumerate(names)}


@pytest.mark.slow
def test_adis_model_passes_through_the_measured_curve(adis) -> None:  # type: ignore[no-untyped-def]
    """Issue 9: the model as synth and predict use it (upper bounds at their bounds) has an ADEV
    within x/1.15 of the measured one in median and within [0.6, 1.6] at every octave tau from
    0.02 s to T/30, on all 12 channels. Checked on the model's closed-form ADEV (the team
    synthesizer's expected ADEV equals it within 0.04 % up to T/30, docs/noise-model.md
    s. 4.1), and on one synthesized record per unit (seeded) for the median; a single
    record's ADEV at T/30 (about 20 EDF) scatters by about 16 %, so its per-tau extremes are
    reported by benchmarks/fit_real.py rather than pinned."""
    from inertia_cli.noise.synth import synthesize_recording

    for unit, (rec, model) in adis.items():
        tau, meas = _octave_adev(rec)
        sel = (tau >= 0.02 - 1e-12) & (tau <= rec.duration_s / 30)
        syn_rec = synthesize_recording(model, rec.duration_s, rec.sample_rate_hz, rng=np.random.default_rng(100 + unit),
                                       noise_only=True)
        _, syn = _octave_adev(syn_rec)
        for name, ch in model.channels.items():
            r = ch.adev(tau[sel]) / meas[name][sel]
            assert 1 / 1.15 <= np.median(r) <= 1.15, (unit, name, r)
            assert np.all((r >= 0.6) & (r <= 1.6)), (unit, name, r)
            rs = syn[name][sel] / meas[name][sel]
            assert 1 / 1.15 <= np.median(rs) <= 1.15, (unit, name, rs)


@pytest.mark.slow
def test_adis_gyro_bias_instability_is_fitted_near_the_floor_and_every_channel_has_a_verdict(adis) -> None:  # type: ignore[no-untyped-def]
    """Gyro B is `fitted` and within [0.4, 1.2] of the floor read-off, min ADEV / 0.664. The
    floor is taken over 10 s <= tau <= T/10 (points with >= 8 EDF): unit 3 gyro_x's curve
    keeps falling to its last point (T/4, 2.5 EDF), 30 % below its plateau, and the literal
    'min beyond 10 s' would put the floor there (ratio 1.41 then; benchmarks/fit_real.py
    prints both). Every channel is adequate, or poor with a reason."""
    for unit, (rec, model) in adis.items():
        tau, meas_all = _octave_adev(rec)
        for name, ch in model.channels.items():
            a = ch.adequacy
            assert a["verdict"] in ("adequate", "poor")
            assert (a["verdict"] == "poor") == bool(a["reason"]), (unit, name, a)
            if ch.kind != "gyro":
                continue
            assert ch.terms["B"].status == "fitted", (unit, name)
            meas = meas_all[name]
            floor = meas[(tau >= 10) & (tau <= rec.duration_s / 10)].min() / 0.664
            assert 0.4 <= ch.value("B") / floor <= 1.2, (unit, name, ch.value("B") / floor)
            # the old fit put gyro_x B at 216 deg/h; the floor read-off is 5-7x smaller
            assert ch.value("B") < 60 * 4.848136811e-6


@pytest.mark.slow
def test_adis_bounds_are_used_jointly(adis) -> None:  # type: ignore[no-untyped-def]
    """Issue 9: "a model with the term at its bound must still pass through the measured
    curve". Unit 3's gyros have K and R both unseen; with each at its own bound on top of the
    fitted terms, gyro_z's model reached 1.53x the measured ADEV at 328 s (T/30). Used at their
    joint bounds (one common factor, docs/fit.md step 8) the model stays at most 1.45x up to
    T/30 on every channel (measured 1.43-1.47 with the fitted K alone at 1.41 on unit 2
    accel_y; 1.5 is the limit here, inside the issue's 1.6), each joint value is at most the
    term's own bound, and where two terms are bounded it is strictly lower (s < 0.9)."""
    for unit, (rec, model) in adis.items():
        tau, meas = _octave_adev(rec)
        sel = (tau >= 0.02 - 1e-12) & (tau <= rec.duration_s / 30)
        for name, ch in model.channels.items():
            r = ch.adev(tau[sel]) / meas[name][sel]
            assert r.max() <= 1.5, (unit, name, r)
            bounded = [t for t, x in ch.terms.items() if x.status == "upper-bound"]
            for t in bounded:
                x = ch.terms[t]
                assert x.joint_bound is not None and x.joint_bound <= x.value and ch.value(t) == x.joint_bound
                if len(bounded) >= 2:
                    assert x.joint_bound < math.sqrt(0.9) * x.value, (unit, name, t)
            assert "used_model" in ch.adequacy and (ch.adequacy["caution"] is None
                                                     or "long taus" in ch.adequacy["caution"])


@pytest.mark.slow
def test_adis_low_pass_filter_is_a_nuisance_not_quantization(adis) -> None:  # type: ignore[no-untyped-def]
    """The ADIS16405 output filter (lag-1 ACF 0.17 on the gyros; AVAR 38 % below the white
    line at m = 1, research note s. 5.2) is fitted as the negative 1/tau^2 nuisance and Q is
    not reported. The deficit at the first tau agrees with 1 - 1/(1 + 2 rho1) ... the research
    note's 38 % for gyro_x within 0.3-0.45."""
    rec, model = adis[2]
    for name in ("gyro_x", "gyro_y"):
        ch = model.channels[name]
        assert ch.terms["Q"].status == "absent" and "filter" in ch.terms["Q"].message
        filt = ch.fit["short_tau_filter"]
        assert filt is not None and filt["lrt"] > 100
        assert 0.3 <= filt["deficit_first_tau"] <= 0.45, filt


@pytest.fixture(scope="module")
def navchip(shared_dir):  # type: ignore[no-untyped-def]
    from inertia_cli.io.allan_table import read_allan_table
    from inertia_cli.noise.fit import fit_noise_model

    tab = read_allan_table(_real(shared_dir, "navchip_av.csv"), columns=NAVCHIP_COLUMNS, rate_hz=250)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tab, fit_noise_model(tab)


def _avlr(term: str, tau: np.ndarray, sig: np.ndarray) -> float:
    """The avlr recipe (data README): fixed-slope geometric mean over the chosen scales."""
    if term == "N":
        return math.exp(np.mean(np.log(sig) + 0.5 * np.log(tau)))
    if term == "Q":
        return math.exp(np.mean(np.log(sig) + np.log(tau))) / math.sqrt(3)
    return math.sqrt(3) * math.exp(np.mean(np.log(sig) - 0.5 * np.log(tau)))


_AVLR_SCALES = {"gyro": {"Q": range(1, 5), "N": range(6, 9), "K": range(10, 14)},
                "accel": {"N": range(1, 7), "K": range(14, 17)}}


@pytest.mark.slow
def test_navchip_table_fit(navchip) -> None:  # type: ignore[no-untyped-def]
    """NavChip table (avar package, 3,105,250 samples at 250 Hz).

    - The joint fit reproduces the research note's checked log-GLS values (s. 6: gyro X/Y/Z
      Q 5.8/6.1/5.7e-6, N 3.64/5.1/3.9e-5, B 7.6/8.1/7.9e-5, K 1.7e-5/5.9e-6/7.6e-6) within
      5 % (the note rounds to two digits; K within 10 %).
    - Against avlr (issue: within 35 %): gyro Q and accelerometer N per axis are. Gyro N and K
      per axis are not, for a reason the note explains: avlr reads each slope over scales where
      the neighbouring terms contribute (at 0.26-1 s the flicker plateau adds as much AVAR as
      white noise), so its N and K exceed a joint fit's (the fit: N 0.61/0.86/0.65, K
      0.55/0.20/0.25 of avlr). What must hold instead is that the fitted model gives avlr's
      numbers when avlr's recipe is applied to it: per axis within 35 % for gyro Q, N, K and
      accelerometer N.
    - The model passes through the table: median ratio within x/1.15 and every tau up to
      T/30 within [0.6, 1.6].
    """
    tab, model = navchip
    note = {"gyro_x": (5.8e-6, 3.64e-5, 7.6e-5, 1.7e-5), "gyro_y": (6.1e-6, 5.1e-5, 8.1e-5, 5.9e-6),
            "gyro_z": (5.7e-6, 3.9e-5, 7.9e-5, 7.6e-6)}
    for name, (q, nn, b, k) in note.items():
        ch = model.channels[name]
        assert all(ch.terms[t].status == "fitted" for t in "QNBK"), name
        for t, v, tol in (("Q", q, 0.05), ("N", nn, 0.05), ("B", b, 0.05), ("K", k, 0.10)):
            assert ch.value(t) == pytest.approx(v, rel=tol), (name, t, ch.value(t), v)
    for name, ch in model.channels.items():
        tc = tab.channels[name]
        kind = ch.kind
        if kind == "gyro":
            assert ch.value("Q") / AVLR["gyro"]["Q"] == pytest.approx(1.0, abs=0.35), name
        else:
            assert ch.value("N") / AVLR["accel"]["N"] == pytest.approx(1.0, abs=0.35), name
        model_adev = ch.adev(tc.tau_s)
        for t, scales in _AVLR_SCALES[kind].items():
            if kind == "accel" and t == "K":
                continue
            idx = np.array(list(scales)) - 1
            assert _avlr(t, tc.tau_s[idx], model_adev[idx]) / AVLR[kind][t] == pytest.approx(1.0, abs=0.35), (name, t)
        r = model_adev / tc.adev
        sel = tc.tau_s <= tc.n_samples / 250.0 / 30
        assert 1 / 1.15 <= np.median(r) <= 1.15, (name, r)
        assert np.all((r[sel] >= 0.6) & (r[sel] <= 1.6)), (name, r[sel])
        assert ch.adequacy["verdict"] == "adequate", (name, ch.adequacy["reason"])


IMU_UTILS = {"xsens": (100.0, 524287), "gx4": (1.0 / 0.002017963589, 1049530), "16448": (200.0, 524288)}


@pytest.mark.slow
@pytest.mark.parametrize("sensor", sorted(IMU_UTILS))
def test_imu_utils_curves(shared_dir, sensor) -> None:  # type: ignore[no-untyped-def]
    """imu_utils ADEV curves (92-93 log-spaced taus; record length not published: its
    m_max = 2^floor(log2(N/2)) brackets N in [2 m_max, 4 m_max), the lower end taken, the
    conservative choice of the research note s. 6). The model passes through each curve for
    tau >= 10 / rate: median ratio within x/1.15, every tau up to T/30 within [0.6, 1.6]."""
    from inertia_cli.io.allan_table import read_allan_table
    from inertia_cli.noise.fit import fit_noise_model

    fs, m_max = IMU_UTILS[sensor]
    n = 2 * m_max
    cols = ",".join([f"gyro_{a}=gyr_{a}_adev_deg_h" for a in "xyz"] + [f"accel_{a}=acc_{a}_adev_m_s2" for a in "xyz"])
    tab = read_allan_table(_real(shared_dir, f"imu_utils_{sensor}_adev.csv"), columns=cols, gyro_unit="deg/h",
                           rate_hz=fs, samples=n)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = fit_noise_model(tab)
    for name, ch in model.channels.items():
        tc = tab.channels[name]
        r = ch.adev(tc.tau_s) / tc.adev
        sel = (tc.tau_s >= 10 / fs) & (tc.tau_s <= n / fs / 30)
        assert 1 / 1.15 <= np.median(r[tc.tau_s >= 10 / fs]) <= 1.15, (sensor, name, r)
        assert np.all((r[sel] >= 0.6) & (r[sel] <= 1.6)), (sensor, name, r[sel])
