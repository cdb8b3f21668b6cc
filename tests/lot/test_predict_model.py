"""Prediction helpers that need only the noise model: completion to six channels, CI draws."""

from __future__ import annotations

import numpy as np
import pytest

from inertia_cli.units import DEG_TO_RAD, RTHOUR_TO_RTS

GYRO_N = 5e-4 * DEG_TO_RAD / RTHOUR_TO_RTS


def test_gyro_only_models_are_completed_with_documented_nominal_values() -> None:
    from inertia_cli.lot.predict import NOMINAL_ACCEL, complete_model
    from inertia_cli.noise.model import NoiseModel

    g = NoiseModel.from_coefficients("gyro", N=GYRO_N, channels=["gyro_z"])
    full, notes = complete_model(g)
    assert full.channel_names == ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")
    assert full.channels["gyro_x"].value("N") == GYRO_N
    assert full.channels["accel_y"].value("N") == NOMINAL_ACCEL["N"]
    assert full.channels["accel_y"].value("B") == NOMINAL_ACCEL["B"]
    assert any("nominal accel" in n for n in notes) and any("copied from gyro_z" in n for n in notes)
    fallback = NoiseModel.from_coefficients("accel", N=3e-4)
    full2, _ = complete_model(g, fallback=fallback)
    assert full2.channels["accel_x"].value("N") == 3e-4


def test_coefficient_draws_follow_the_confidence_interval(rng) -> None:
    """Log-normal draws: median = value, 16-84 % quantiles = the 68 % CI (to MC error)."""
    from inertia_cli.lot.predict import draw_models
    from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term

    ch = ChannelNoise("gyro", {"N": Term(1.0, (0.8, 1.25), "fitted"), "B": Term(2.0, (1.0, 3.0), "upper-bound"),
                               "K": Term(0.5, None, "given")})
    models = draw_models(NoiseModel({"gyro_x": ch}), 4000, rng=rng)
    n = np.array([m.channels["gyro_x"].value("N") for m in models])
    # quantile SE at p=0.16 with n=4000: sqrt(p(1-p)/n)/pdf ~ 0.011 in ln units -> 3 SE ~ 0.035
    assert np.log(np.median(n)) == pytest.approx(0.0, abs=0.035)
    assert np.log(np.quantile(n, 0.16)) == pytest.approx(np.log(0.8), abs=0.035)
    assert np.log(np.quantile(n, 0.84)) == pytest.approx(np.log(1.25), abs=0.035)
    assert all(m.channels["gyro_x"].value("B") == 2.0 for m in models)  # upper bound kept (conservative)
    assert all(m.channels["gyro_x"].value("K") == 0.5 for m in models)
