"""Noise through both aligners: common random numbers, reproducibility, colour orderings,
linear response to white gyro noise and the gyrocompassing information limit."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from inertia_cli.constants import OMEGA_IE_RAD_S
from inertia_cli.ins.metrics import heading_information_limit_rad
from inertia_cli.ins.scenario import NoiseSpec, Scenario
from inertia_cli.ins.simulate import CHANNELS, simulate_alignment
from inertia_cli.noise.model import NoiseModel
from inertia_cli.units import DEG_TO_RAD, RTHOUR_TO_RTS


def _gyro_white_model(n_deg_rt_h: float) -> NoiseModel:
    return NoiseModel.from_coefficients("gyro", N=n_deg_rt_h * DEG_TO_RAD / RTHOUR_TO_RTS)


def test_runs_are_reproducible_and_independent_of_the_number_of_runs() -> None:
    noise = NoiseSpec(kind="color", color="pink", level=50.0)
    one = simulate_alignment(Scenario(runs=1, t_max_s=300.0, noise=noise), seed=7)
    three = simulate_alignment(Scenario(runs=3, t_max_s=300.0, noise=noise), seed=7)
    again = simulate_alignment(Scenario(runs=3, t_max_s=300.0, noise=noise), seed=7)
    other = simulate_alignment(Scenario(runs=3, t_max_s=300.0, noise=noise), seed=8)
    for name in ("two-stage", "optimization"):
        a, b, c, d = (r.aligners[name].final_error_rad for r in (one, three, again, other))
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(b, c)
        assert not np.allclose(b, d)
        assert not np.allclose(b[0], b[1])  # runs draw independent noise


def test_common_random_numbers_drive_both_aligners() -> None:
    # red (random-walk) east-gyro noise sets both aligners' heading: with the same realisation
    # their run-to-run heading errors are strongly correlated (independent draws: rho ~ 0)
    noise = NoiseSpec(kind="color", color="red", level=1.0)
    res = simulate_alignment(Scenario(runs=10, t_max_s=600.0, noise=noise, steady_window_s=(400.0, 600.0)), seed=3)
    ts = res.aligners["two-stage"].window_mean_rad[:, 2]
    op = res.aligners["optimization"].window_mean_rad[:, 2]
    assert np.corrcoef(ts, op)[0, 1] > 0.7


@pytest.mark.slow
def test_colour_orderings_both_aligners() -> None:
    runs, seed = 8, 11
    res = {}
    for color in ("white", "pink", "red", "blue", "violet"):
        sc = Scenario(runs=runs, noise=NoiseSpec(kind="color", color=color), steady_window_s=(700.0, 900.0))
        res[color] = simulate_alignment(sc, seed=seed)
    for name in ("two-stage", "optimization"):
        std = {c: r.aligners[name].steady_std_rad()[2] for c, r in res.items()}
        # red is the worst in std and in time (heading censored or latest)
        assert std["red"] == max(std.values())
        t_red = res["red"].aligners[name].time_summary("heading")
        for c in ("white", "pink", "blue", "violet"):
            t_c = res[c].aligners[name].time_summary("heading")
            assert t_red.censored > t_c.censored or t_red.median_s > t_c.median_s
        # std ordering red >> pink > white
        assert std["red"] > 5.0 * std["pink"] and std["pink"] > std["white"]
        # violet and blue within 25 % of white (alignment times, every channel)
        for c in ("violet", "blue"):
            for ch in CHANNELS:
                tw = res["white"].aligners[name].time_summary(ch).median_s
                tc = res[c].aligners[name].time_summary(ch).median_s
                assert abs(tc / tw - 1.0) <= 0.25, (name, c, ch)


@pytest.mark.slow
def test_doubling_white_gyro_noise_doubles_heading_std() -> None:
    runs = 24
    out = {}
    for n_deg_rt_h, seed in ((2e-4, 21), (4e-4, 22)):  # independent seeds: a statistical test
        sc = Scenario(runs=runs, t_max_s=900.0, steady_window_s=(600.0, 900.0))
        sc = sc.with_overrides(noise=NoiseSpec(kind="model", model=_gyro_white_model(n_deg_rt_h)))
        out[n_deg_rt_h] = simulate_alignment(sc, seed=seed)
    for name in ("two-stage", "optimization"):
        ratio = out[4e-4].aligners[name].steady_std_rad()[2] / out[2e-4].aligners[name].steady_std_rad()[2]
        assert ratio == pytest.approx(2.0, rel=0.25), name


@pytest.mark.slow
def test_heading_std_against_information_limit() -> None:
    n_si = 3e-4 * DEG_TO_RAD / RTHOUR_TO_RTS
    sc = Scenario(runs=24, t_max_s=900.0, steady_window_s=(300.0, 900.0),
                  noise=NoiseSpec(kind="model", model=_gyro_white_model(3e-4)))
    sd = replace(sc, optimization=replace(sc.optimization, optimizer="sd"))
    res = simulate_alignment(sd, seed=5)
    lat = sc.lat_rad
    # steepest descent + exact virtual line search is a full Newton correction every cycle:
    # the heading is re-read from the east gyro averaged over one cycle (30 s), so its std is
    # the information limit at t = T_avg_H (the 3" actuator floor is negligible). 24 runs x
    # 20 independent cycles: relative standard error of the std ~ 3 %.
    opt = res.aligners["optimization"].steady_std_rad()[2]
    limit_cycle = heading_information_limit_rad(n_si, lat, 30.0)
    assert opt == pytest.approx(limit_cycle, rel=0.15)
    # every other method too: the heading block of the step is one-dimensional and its virtual
    # line search exact, so each cycle is a full correction whatever the CG beta or the
    # learned curvature; and the gyro noise never reaches the tilt (actuator floor 3").
    # (Before the block-wise update and search, BFGS/DFP reached 0.77-0.80 of the limit only
    # by kicking the tilt with the heading noise: tilt std 6-7x the floor.)
    only_opt = replace(sc, aligner="optimization")
    for method in ("fr", "pr", "hs", "dfp", "bfgs"):
        other = replace(only_opt, optimization=replace(sc.optimization, optimizer=method))
        std = simulate_alignment(other, seed=5).aligners["optimization"].steady_std_rad()
        assert std[2] == pytest.approx(limit_cycle, rel=0.15), method
        assert std[2] <= opt * 1.02, method
        assert np.all(std[:2] < 1.5 * sc.optimization.actuator.error_sigma_rad), method
    # nothing beats the limit over the whole gyrocompassing time
    ts = res.aligners["two-stage"].steady_std_rad()[2]
    assert ts > heading_information_limit_rad(n_si, lat, 900.0 - 250.0)
    lim = res.information_limit()
    assert lim["gyro_white_n_rad_rt_s"] == pytest.approx(n_si)
    assert lim["aligners"]["optimization"]["equivalent_averaging_time_s"] == pytest.approx(30.0, rel=0.4)
    assert n_si / (OMEGA_IE_RAD_S * math.cos(lat) * math.sqrt(30.0)) == pytest.approx(limit_cycle)
