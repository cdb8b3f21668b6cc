"""predict_alignment draws one model per Monte Carlo run and simulates them in one call."""

from __future__ import annotations

import numpy as np
import pytest

from inertia_cli.units import DEG_TO_RAD, RTHOUR_TO_RTS

GYRO_N = 5e-4 * DEG_TO_RAD / RTHOUR_TO_RTS
RUNS = 9


def _fitted_model():
    from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term

    def g():  # a channel object of its own per axis (shared objects are drawn once, as completed ones)
        return ChannelNoise("gyro", {"N": Term(GYRO_N, (0.8 * GYRO_N, 1.25 * GYRO_N), "fitted"),
                                     "K": Term(1e-9, (0.0, 3e-9), "upper-bound"), "B": Term(1e-8, None, "given")})

    return NoiseModel({"gyro_x": g(), "gyro_y": g(), "gyro_z": g()})


@pytest.fixture
def calls(monkeypatch):
    """Spy on the simulator: record each call's runs and per-run models."""
    import inertia_cli.ins.simulate as sim

    seen: list[dict] = []
    real = sim.simulate_alignment

    def spy(scenario, **kw):
        seen.append({"runs": scenario.runs, "models": kw.get("noise_models")})
        return real(scenario, **kw)

    monkeypatch.setattr(sim, "simulate_alignment", spy)
    return seen


def _predict(**kw):
    from inertia_cli.ins.scenario import Scenario
    from inertia_cli.lot.predict import predict_alignment

    return predict_alignment(_fitted_model(), scenario=Scenario(t_max_s=100.0), runs=RUNS, seed=21, **kw)


def _main(call):  # the main runs of the one simulation (the optimistic runs follow them)
    return {"runs": RUNS, "models": None if call["models"] is None else call["models"][:RUNS]}


def test_each_run_draws_its_own_coefficients_in_one_simulation(calls) -> None:
    from inertia_cli.ins.unseen import unseen_zero_runs

    pred = _predict()
    # one simulation: all runs, plus the optimistic runs (the unseen K at zero) in the same walk
    assert len(calls) == 1 and calls[0]["runs"] == RUNS + unseen_zero_runs(RUNS)
    models = _main(calls[0])["models"]
    assert len(models) == RUNS
    n = [m.channels[c].value("N") for m in models for c in ("gyro_x", "gyro_y", "gyro_z")]
    assert len(set(n)) == 3 * RUNS  # every run and channel has its own fitted-N draw
    # upper-bound terms stay at the bound, given terms fixed; completed accel channels are nominal
    assert {m.channels["gyro_x"].value("K") for m in models} == {1e-9}
    assert {m.channels["gyro_x"].value("B") for m in models} == {1e-8}
    assert len({m.channels["accel_x"].value("N") for m in models}) == 1
    unc = pred.alignment["uncertainty"]
    assert unc["per_run"] and unc["draws"] == RUNS and unc["batch_runs"] is None
    assert pred.alignment["aligners"]["two-stage"]["runs"] == RUNS
    assert any("one per run" in note for note in pred.notes)


def test_the_unseen_zero_runs_pair_the_draws_of_the_main_ones(calls) -> None:
    """The optimistic end (unseen terms at zero) rides in the same simulation, with a fifth of
    the main runs (10 to 20, at most all), on the same draws of the fitted terms (paired)."""
    from inertia_cli.ins.unseen import unseen_zero_runs

    pred = _predict()
    n = unseen_zero_runs(RUNS)
    assert n == RUNS  # fewer than 10 main runs: all of them
    assert pred.alignment["unseen"]["terms"] == ["gyro K"] and pred.alignment["unseen"]["zero"]["runs"] == n
    models = calls[0]["models"]
    for m0, m1 in zip(models[:n], models[RUNS:RUNS + n]):
        assert m1.channels["gyro_x"].value("K") == 0.0  # unseen: at zero
        assert m1.channels["gyro_x"].value("N") == m0.channels["gyro_x"].value("N")  # the same draw
    for c in pred.alignment["aligners"]["two-stage"]["channels"].values():
        assert c["unseen_zero"]["runs"] == n and c["unseen_zero"]["verdict"] in ("aligned", "not aligned",
                                                                                 "not achievable")


def test_draws_groups_runs_under_fewer_models(calls) -> None:
    pred = _predict(draws=4)
    assert len(calls) == 1
    n = np.array([m.channels["gyro_x"].value("N") for m in _main(calls[0])["models"]])
    # 9 runs over 4 draws: contiguous groups of 3, 2, 2, 2 runs
    groups = np.split(n, np.cumsum([3, 2, 2])[:])
    assert all(len(set(g)) == 1 for g in groups) and len(set(n)) == 4
    assert pred.alignment["uncertainty"]["batch_runs"] == [3, 2, 2, 2]
    assert not pred.alignment["uncertainty"]["per_run"]


def test_without_propagation_the_fit_is_used_as_is(calls) -> None:
    pred = _predict(propagate_uncertainty=False)
    assert len(calls) == 1
    models = calls[0]["models"]  # the fitted model for every main run, then the optimistic ones
    assert all(m is models[0] for m in models[:RUNS])
    assert pred.alignment["uncertainty"]["draws"] == 1
