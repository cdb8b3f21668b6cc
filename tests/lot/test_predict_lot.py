"""`inertia predict`: fit -> both aligners, against `simulate_alignment` on the true model.

A one-hour 10 Hz six-channel recording is synthesized from a known model (gyro N and B,
accelerometer N and B; all visible in an hour). Predicting from it must give the same budget as
simulating the aligners on the true model directly, within Monte Carlo error: with 30 runs a
standard deviation is known to about 1/sqrt(2 * 29) = 13 %, the ratio of two independent ones to
~19 %, and the fitted coefficients (a few % off) and their propagated CI add a little more, so
the heading std ratio must lie in [0.55, 1.8] (about 3 sigma). Alignment-time medians are
compared through their distribution-free 95 % confidence intervals (order statistics, reported
by the simulator). Roll and pitch: the two intervals must overlap. Heading: an hour does not
show the gyro bias instability (1e-3 deg/h under N = 5e-4 deg/sqrt(h)) nor any random walk,
so the fit reports B, K, R as upper bounds; ``--unseen bound`` (the default, terms at their
profile 95 % bounds) must not predict a faster heading alignment than the truth, and
``--unseen zero`` (those terms at 0) not a slower one: the two bracket the truth. The
two-stage tilt times are set by the loop dynamics (noise barely moves them): those medians
agree within 5 %.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from inertia_cli.units import DEG_TO_RAD, DPH_TO_RAD_S, RTHOUR_TO_RTS


RUNS = 30
GYRO_N = 5e-4 * DEG_TO_RAD / RTHOUR_TO_RTS  # a navigation-grade FOG (alignment design note s. 7)
GYRO_B = 1e-3 * DPH_TO_RAD_S
ACCEL_N = 1e-5
ACCEL_B = 1e-5


def _true_model():
    from inertia_cli.noise.model import NoiseModel

    return NoiseModel.merge(NoiseModel.from_coefficients("gyro", N=GYRO_N, B=GYRO_B),
                            NoiseModel.from_coefficients("accel", N=ACCEL_N, B=ACCEL_B))


@pytest.fixture(scope="module")
def recording_path(tmp_path_factory):
    from inertia_cli.io import write_hdf5
    from inertia_cli.noise.synth import synthesize_recording

    p = tmp_path_factory.mktemp("pred") / "imu.h5"
    rec = synthesize_recording(_true_model(), 3600.0, 10.0, rng=np.random.default_rng(77), lat_rad=45 * DEG_TO_RAD)
    write_hdf5(rec, p)
    return p


@pytest.mark.slow
def test_predict_budget_matches_simulation_on_the_true_model(recording_path, tmp_path) -> None:
    from inertia_cli import api
    from inertia_cli.ins.scenario import NoiseSpec, Scenario
    from inertia_cli.ins.simulate import simulate_alignment

    doc = api.predict(recording_path, outdir=tmp_path / "out", runs=RUNS, seed=5, attribute=False, draws=3)
    zero = api.predict(recording_path, outdir=tmp_path / "zero", runs=RUNS, seed=5, attribute=False, draws=3,
                       unseen="zero")["sensor"]["alignment"]
    direct = simulate_alignment(Scenario.paper(runs=RUNS, noise=NoiseSpec(kind="model", model=_true_model())),
                                seed=11).to_dict()
    pred = doc["sensor"]["alignment"]
    for aligner in ("two-stage", "optimization"):
        p, d = pred["aligners"][aligner]["channels"], direct["aligners"][aligner]["channels"]
        z = zero["aligners"][aligner]["channels"]
        ratio = p["heading"]["final_error_deg"]["std"] / d["heading"]["final_error_deg"]["std"]
        assert 0.55 < ratio < 1.8, (aligner, ratio)
        for ch in ("roll", "pitch"):
            (lo_p, hi_p), (lo_d, hi_d) = p[ch]["alignment_time_s"]["ci95_median"], d[ch]["alignment_time_s"]["ci95_median"]
            assert lo_p <= hi_d and lo_d <= hi_p, (aligner, ch, (lo_p, hi_p), (lo_d, hi_d))
        (lo_p, hi_p), (lo_d, hi_d) = p["heading"]["alignment_time_s"]["ci95_median"], d["heading"]["alignment_time_s"]["ci95_median"]
        (lo_z, hi_z) = z["heading"]["alignment_time_s"]["ci95_median"]
        assert hi_p >= lo_d and lo_z <= hi_d, (aligner, (lo_z, hi_z), (lo_d, hi_d), (lo_p, hi_p))
    for ch in ("roll", "pitch"):
        p_t = pred["aligners"]["two-stage"]["channels"][ch]["alignment_time_s"]["median"]
        d_t = direct["aligners"]["two-stage"]["channels"][ch]["alignment_time_s"]["median"]
        assert p_t == pytest.approx(d_t, rel=0.05)
    assert pred["aligners"]["two-stage"]["runs"] == RUNS
    assert pred["uncertainty"]["draws"] == 3 and pred["uncertainty"]["batch_runs"] == [10, 10, 10]
    # the fitted white gyro noise is the truth
    n_fit = doc["sensor"]["model"]["channels"]["gyro_x"]["terms"]["N"]["value"]
    assert n_fit == pytest.approx(GYRO_N, rel=0.05)
    out = tmp_path / "out"
    names = sorted(p.name for p in out.iterdir())
    assert names == [".inertia-manifest.json", "alignment.json", "allan.png", "model.json", "predict.json",
                     "report.html", "transients.png"]
    assert json.loads((out / "model.json").read_text())["schema"] == "inertia.noise-model/1"
    assert json.loads((out / "alignment.json").read_text())["schema"] == "inertia.alignment/1"


@pytest.mark.slow
def test_predict_cli_prints_budget_and_dominant_term_and_refuses_overwrite(recording_path, tmp_path, cli) -> None:
    out = tmp_path / "o"
    scenario = tmp_path / "short.toml"
    scenario.write_text("[run]\nt_max_s = 300\n")  # a wiring test: short runs, few of them
    r = cli("predict", recording_path, "-o", out, "--runs", "2", "--seed", "1", "--scenario", scenario,
            "--unseen", "zero", "--quiet")
    assert r.exit_code == 0, r.stderr
    for word in ("two-stage", "optimization", "heading", "median time", "p95 time", "dominated by"):
        assert word in r.stdout
    # the verdict first: per aligner and channel, before the statistics
    first = r.stdout.splitlines()
    assert first[0].startswith("VERDICT") and first[1].split()[:3] == ["aligner", "channel", "verdict"]
    assert any(line.startswith("optimal (bound)  heading") for line in first[:6])
    doc = json.loads((out / "predict.json").read_text())
    assert doc["sensor"]["alignment"]["scenario"]["t_max_s"] == 300 and doc["unseen"] == "zero"
    for c in doc["contributions"]["aligners"].values():
        assert sum(t["share"] for t in c["terms"]) == pytest.approx(1.0)
        assert c["dominant"] in {t["term"] for t in c["terms"]}
    again = cli("predict", recording_path, "-o", out, "--runs", "2", "--quiet")
    assert again.exit_code == 5 and "--force" in again.stderr
    rep = tmp_path / "r.html"
    assert cli("report", out, "-o", rep, "--quiet").exit_code == 0
    assert "data:image/png;base64," in rep.read_text()


@pytest.mark.slow
def test_heading_attribution_finds_the_term_that_dominates_by_construction() -> None:
    """White gyro noise 10x a navigation-grade FOG and near-perfect accelerometers: the
    information limit N / (Omega cos L sqrt(t)) makes gyro N the heading driver."""
    from inertia_cli.ins.scenario import Scenario
    from inertia_cli.lot.predict import heading_contributions
    from inertia_cli.noise.model import NoiseModel

    model = NoiseModel.merge(NoiseModel.from_coefficients("gyro", N=10 * GYRO_N, B=0.1 * GYRO_B),
                             NoiseModel.from_coefficients("accel", N=1e-7, B=1e-8))
    c = heading_contributions(model, Scenario.paper(aligner="two-stage"), runs=8, seed=3)
    rows = {t["term"]: t for t in c["aligners"]["two-stage"]["terms"]}
    assert c["aligners"]["two-stage"]["dominant"] == "gyro N"
    assert rows["gyro N"]["share"] > 0.8
    assert set(rows) == {"gyro N", "gyro B", "accel N", "accel B", "no sensor noise"}
