"""Scenario files and CLI wiring of ``inertia align`` / ``inertia reproduce paper``:
defaults, overrides, unknown keys (exit 3), JSON schema, output files, metrics helpers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from inertia_cli.errors import InputDataError
from inertia_cli.ins.metrics import alignment_times, quantile_with_ci, summarize_times
from inertia_cli.ins.scenario import Scenario, apply_overrides
from inertia_cli.units import DEG_TO_RAD


def test_scenario_defaults_are_the_paper_setup() -> None:
    sc = Scenario()
    assert math.degrees(sc.lat_rad) == pytest.approx(45.0)
    np.testing.assert_allclose(np.degrees(sc.initial_rad), [4.0, 4.0, -4.0])
    assert math.degrees(sc.tolerance_rad) == pytest.approx(0.05)
    assert sc.noise.kind == "none" and sc.runs == 1


def test_toml_keys_units_and_unknown_keys(tmp_path) -> None:
    p = tmp_path / "s.toml"
    p.write_text(
        """
[site]
lat_deg = -33.9
[initial]
roll_deg = 2.0
pitch_deg = 3.0
heading_deg = -5.0
[run]
runs = 4
seed = 9
t_max_s = 600.0
[sensors]
gyro_bias_deg_h = [0.01, 0.0, 0.0]
accel_bias_m_s2 = [1e-4, 0.0, 0.0]
mounting_arcsec = {xy = 10.0}
[noise]
color = "pink"
level = 2.0
[optimization]
optimizer = "pr"
priority = "speed"
[actuator]
error_sigma_arcsec = 1.0
"""
    )
    sc = Scenario.from_toml(p)
    assert math.degrees(sc.lat_rad) == pytest.approx(-33.9)
    np.testing.assert_allclose(np.degrees(sc.initial_rad), [3.0, 2.0, -5.0])  # (pitch, roll, heading)
    assert sc.sensors.gyro_bias_rad_s[0] == pytest.approx(0.01 * math.pi / 180 / 3600)
    assert sc.sensors.mounting_rad[0] == pytest.approx(10 * math.pi / 180 / 3600)
    assert sc.noise.kind == "color" and sc.noise.color == "pink" and sc.noise.level == 2.0
    assert sc.optimization.resolved().avg_level_s == 10.0
    assert sc.optimization.actuator.error_sigma_rad == pytest.approx(math.radians(1 / 3600))
    for bad in ("[run]\nrunz = 3\n", "[sited]\nlat_deg = 1\n", "[run]\nruns = 'x'\n", "[site]\nlat_deg = 95\n",
                "[noise]\ncolor = 'green'\n", "[optimization]\noptimizer = 'lbfgs'\n"):
        p.write_text(bad)
        with pytest.raises(InputDataError):
            Scenario.from_toml(p)


def test_overrides_replace_file_values() -> None:
    sc = apply_overrides(Scenario(runs=5), runs=2, optimizer="hs", noise_color="red", noise_level=0.5,
                         accel_bias_m_s2=[0.0, 1e-4, 0.0])
    assert sc.runs == 2 and sc.optimization.optimizer == "hs"
    assert sc.noise.kind == "color" and sc.noise.color == "red" and sc.noise.level == 0.5
    assert sc.sensors.accel_bias_m_s2[1] == 1e-4


def test_cli_align_json_schema_and_outputs(cli, tmp_path) -> None:
    out = tmp_path / "r.json"
    r = cli("align", "--runs", "2", "--seed", "5", "--t-max-s", "600", "--json", "-q", "-o", str(out))
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert d == json.loads(out.read_text())
    assert d["schema"] == "inertia.alignment/1" and d["scenario"]["seed"] == 5
    for name in ("two-stage", "optimization"):
        a = d["aligners"][name]
        assert a["runs"] == 2
        for ch in ("roll", "pitch", "heading"):
            t = a["channels"][ch]["alignment_time_s"]
            assert set(t) >= {"median", "p95", "ci95_median", "censored"}
            assert set(a["channels"][ch]["final_error_deg"]) == {"mean", "std", "rms"}
            assert a["channels"][ch]["verdict"] in ("aligned", "not aligned", "not achievable")
            assert a["channels"][ch]["reason"]
    assert "information_limit" in d
    assert set(d["bound"]["channels"]["heading"]) >= {"std_deg", "verdict", "reason", "budget", "dominant_term"}
    assert set(d["bound"]["curve"]) == {"t_s", "roll", "pitch", "heading"}
    # existing output is not overwritten without --force (exit 5), and is left untouched
    before = out.read_bytes()
    r2 = cli("align", "--runs", "1", "--seed", "6", "-q", "-o", str(out))
    assert r2.exit_code == 5 and out.read_bytes() == before
    assert cli("align", "--runs", "1", "--seed", "6", "-q", "-o", str(out), "--force").exit_code == 0


def test_cli_align_flags_and_errors(cli, tmp_path) -> None:
    r = cli("align", "--aligner", "optimization", "--initial-deg", "1,2,-3", "--lat-deg", "-45", "--seed", "1",
            "--t-max-s", "300", "--json", "-q", "--plot", str(tmp_path / "t.png"))
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert list(d["aligners"]) == ["optimization"]
    assert d["scenario"]["initial_rad"]["roll"] == pytest.approx(math.radians(1.0))
    assert d["scenario"]["initial_rad"]["pitch"] == pytest.approx(math.radians(2.0))
    assert (tmp_path / "t.png").stat().st_size > 1000
    bad = tmp_path / "bad.toml"
    bad.write_text("[run]\nnope = 1\n")
    assert cli("align", "--scenario", str(bad), "-q").exit_code == 3
    assert cli("align", "--optimizer", "newton", "-q").exit_code == 2  # option value: usage error
    assert cli("align", "--initial-deg", "1,2", "-q").exit_code == 2
    assert cli("align", "--scenario", str(tmp_path / "missing.toml"), "-q").exit_code == 3


def test_alignment_time_enter_and_stay_and_censoring() -> None:
    t = np.arange(11.0)
    e = np.zeros((3, 11, 1))
    e[0, :4, 0] = 1.0  # leaves the tube for the last time at t = 3 -> aligned at 4
    e[1, [2, 7], 0] = 1.0  # re-exits at 7 -> aligned at 8
    e[2, -1, 0] = 1.0  # outside at the end -> censored at T_end
    ta, cens = alignment_times(t, e, 0.5)
    np.testing.assert_array_equal(ta[:, 0], [4.0, 8.0, 10.0])
    np.testing.assert_array_equal(cens[:, 0], [False, False, True])
    s = summarize_times(ta[:, 0], cens[:, 0])
    assert s.censored == 1 and s.median_s == 8.0 and s.p95_s == 10.0 and s.p95_censored


def test_order_statistic_ci_coverage(rng) -> None:
    # distribution-free CI of the median: coverage >= 95 % for any continuous distribution
    n, trials, hits = 30, 2000, 0
    true_median = math.log(2.0)  # Exp(1)
    for _ in range(trials):
        _, lo, hi = quantile_with_ci(rng.exponential(size=n), 0.5)
        hits += lo <= true_median <= hi
    cover = hits / trials
    assert 0.94 <= cover <= 0.99  # exact coverage for n = 30 is 0.957 (ranks 10 and 21)
    med, lo, hi = quantile_with_ci(np.array([3.0]), 0.5)
    assert med == 3.0 and lo is None and hi is None


def test_cli_align_with_noise_model_file(cli, tmp_path) -> None:
    from inertia_cli.noise.model import NoiseModel, save_noise_model
    from inertia_cli.units import DEG_TO_RAD, RTHOUR_TO_RTS

    n_si = 1e-3 * DEG_TO_RAD / RTHOUR_TO_RTS
    path = save_noise_model(NoiseModel.from_coefficients("gyro", N=n_si), tmp_path / "m.json")
    r = cli("align", "--noise-model", str(path), "--runs", "3", "--seed", "2", "--t-max-s", "400",
            "--aligner", "optimization", "--json", "-q")
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["scenario"]["noise"]["kind"] == "model"
    assert d["information_limit"]["gyro_white_n_rad_rt_s"] == pytest.approx(n_si)
    # the scenario file form, path relative to the file
    (tmp_path / "s.toml").write_text('[noise]\nmodel = "m.json"\n[run]\nruns = 2\nseed = 1\nt_max_s = 300.0\n')
    r2 = cli("align", "--scenario", str(tmp_path / "s.toml"), "--aligner", "optimization", "--json", "-q")
    assert r2.exit_code == 0, r2.stderr
    assert cli("align", "--noise-model", str(path), "--noise-color", "red", "-q").exit_code == 3


def test_cli_align_attribute_shows_both_attributions_labelled(cli, tmp_path) -> None:
    """Review finding 9: align and predict name the heading's dominant term the same way, both
    attributions labelled (bound budget; Monte Carlo re-runs)."""
    from inertia_cli.noise.model import NoiseModel, save_noise_model
    from inertia_cli.units import DEG_TO_RAD, DPH_TO_RAD_S, RTHOUR_TO_RTS

    model = NoiseModel.merge(NoiseModel.from_coefficients("gyro", N=1e-3 * DEG_TO_RAD / RTHOUR_TO_RTS,
                                                          B=0.01 * DPH_TO_RAD_S),
                             NoiseModel.from_coefficients("accel", N=1e-5))
    path = save_noise_model(model, tmp_path / "m.json")
    r = cli("align", "--noise-model", str(path), "--runs", "2", "--seed", "2", "--t-max-s", "120",
            "--aligner", "two-stage", "--attribute", "-q", "-o", str(tmp_path / "a.json"))
    assert r.exit_code == 0, r.stderr
    d = json.loads((tmp_path / "a.json").read_text())
    h = d["aligners"]["two-stage"]["channels"]["heading"]
    assert h["dominant_term"]["from"] == "bound budget" and h["dominant_term"]["name"].startswith("east gyro ")
    assert h["dominant_term_mc"]["from"] == "Monte Carlo re-runs"
    assert h["dominant_term_mc"]["source"] in ("gyro N", "gyro B", "accel N")
    header = r.stdout.splitlines()[1]
    assert "dominant: bound budget" in header and "dominant: MC re-runs" in header
    # the attribution re-runs a noise model term by term: without one it is a usage error, before any work
    bad = cli("align", "--attribute", "--runs", "2", "-q")
    assert bad.exit_code == 2 and "--attribute" in bad.stderr


def test_cli_reproduce_refuses_existing_files_before_simulating(cli, tmp_path) -> None:
    (tmp_path / "tables.md").write_text("keep")
    r = cli("reproduce", "paper", "-o", str(tmp_path), "--runs", "1", "-q")
    assert r.exit_code == 5 and (tmp_path / "tables.md").read_text() == "keep"
    assert cli("reproduce", "paper", "-o", str(tmp_path), "--runs", "0", "-q").exit_code == 2


def test_cli_align_prints_the_verdict_first_and_runs_kalman_with_all(cli, tmp_path) -> None:
    r = cli("align", "--aligner", "all", "--runs", "2", "--seed", "3", "--t-max-s", "300", "-q",
            "-o", str(tmp_path / "a.json"))
    assert r.exit_code == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("VERDICT")
    rows = [ln.split() for ln in lines[2:17]]
    names = [r[0] if r[0] != "bound" else " ".join(r[:2]) for r in rows]
    # the bound of each information set is a row of its own: torqued (two-stage, kalman), geo-held (optimization)
    assert names == (["bound (torqued)"] * 3 + ["bound (geo-held)"] * 3 + ["two-stage"] * 3 + ["optimization"] * 3
                     + ["kalman"] * 3)
    assert "x bound" in lines[1] and "dominant: bound budget" in lines[1]
    d = json.loads((tmp_path / "a.json").read_text())
    assert set(d["aligners"]) == {"two-stage", "optimization", "kalman"}
    assert d["scenario"]["aligner"] == "all" and d["scenario"]["confidence"] == 0.95
    r2 = cli("align", "--aligner", "kalman", "--runs", "1", "--seed", "3", "--t-max-s", "60", "--json", "-q")
    assert set(json.loads(r2.stdout)["aligners"]) == {"kalman"}
    both = cli("align", "--aligner", "both", "--runs", "1", "--seed", "3", "--t-max-s", "60", "--json", "-q")
    assert set(json.loads(both.stdout)["aligners"]) == {"two-stage", "optimization"}


def test_kalman_and_confidence_scenario_keys(tmp_path) -> None:
    p = tmp_path / "s.toml"
    p.write_text("[run]\naligner = 'all'\nconfidence = 0.9\n[kalman]\ntau_c_s = 1.0\nrate_max_deg_s = 0.5\n"
                 "poles_per_decade = 2\nprior_deg = [1, 1, 5]\n")
    sc = Scenario.from_toml(p)
    assert sc.aligners == ("two-stage", "optimization", "kalman") and sc.confidence == 0.9
    assert sc.kalman.tau_c_s == 1.0 and sc.kalman.rate_max_rad_s == pytest.approx(0.5 * DEG_TO_RAD)
    assert sc.prior_rad == pytest.approx(tuple(x * DEG_TO_RAD for x in (1, 1, 5)))
    p.write_text("[kalman]\ntau_c_s = -1\n")
    with pytest.raises(InputDataError, match=r"s.toml.*kalman.tau_c_s"):
        Scenario.from_toml(p)
    p.write_text("[run]\nconfidence = 1.5\n")
    with pytest.raises(InputDataError, match=r"run.confidence"):
        Scenario.from_toml(p)
