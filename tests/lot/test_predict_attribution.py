"""The heading attribution runs every single-term re-run (and the noiseless one) as one
vectorised simulation (issue 13), with exactly the numbers of separate simulations of the same
seed: run r of every group gets stream r of ``SeedSequence(seed)``."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from inertia_cli.units import DEG_TO_RAD, RAD_TO_DEG, RTHOUR_TO_RTS


def _model():
    from inertia_cli.lot.predict import complete_model
    from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term

    n = 5e-4 * DEG_TO_RAD / RTHOUR_TO_RTS
    gyro = ChannelNoise("gyro", {"N": Term(n, None, "fitted"), "K": Term(2e-9, None, "upper-bound"),
                                 "B": Term(1e-8, None, "given")})
    accel = ChannelNoise("accel", {"N": Term(2e-5, None, "fitted"), "B": Term(1e-5, None, "fitted")})
    return complete_model(NoiseModel({"gyro_x": gyro, "accel_z": accel}))[0]


def test_one_simulation_equals_separate_reruns_bit_for_bit(monkeypatch) -> None:
    import inertia_cli.ins.simulate as sim
    from inertia_cli.ins.scenario import NoiseSpec, Scenario
    from inertia_cli.lot.predict import _with_model, heading_contributions, single_term_model

    calls: list[int] = []
    real = sim.simulate_alignment

    def spy(scenario, **kw):
        calls.append(scenario.runs)
        return real(scenario, **kw)

    monkeypatch.setattr(sim, "simulate_alignment", spy)
    model, sc, runs, seed = _model(), Scenario(t_max_s=60.0), 4, 77
    got = heading_contributions(model, sc, runs=runs, seed=seed)
    assert calls == [runs * 6]  # gyro N, B, K, accel N, B and the noiseless row: one call
    monkeypatch.setattr(sim, "simulate_alignment", real)
    i = 2  # heading
    expected = {}
    for label, (kind, term) in {"gyro N": ("gyro", "N"), "gyro B": ("gyro", "B"), "gyro K": ("gyro", "K"),
                                "accel N": ("accel", "N"), "accel B": ("accel", "B")}.items():
        res = real(_with_model(sc, single_term_model(model, kind, term), runs), seed=seed)
        expected[label] = {a: float(np.std(r.final_error_rad[:, i], ddof=1)) * RAD_TO_DEG for a, r in res.aligners.items()}
    quiet = real(replace(sc, noise=NoiseSpec(kind="none"), runs=runs), seed=seed)
    expected["no sensor noise"] = {a: float(np.std(r.final_error_rad[:, i], ddof=1)) * RAD_TO_DEG
                                   for a, r in quiet.aligners.items()}
    for aligner, d in got["aligners"].items():
        rows = {t["term"]: t["heading_std_deg"] for t in d["terms"]}
        assert rows == {k: v[aligner] for k, v in expected.items()}  # exact equality


def test_attribution_riding_in_the_main_walk_changes_no_number() -> None:
    # predict lets the attribution re-runs ride in the main Monte Carlo's walk (issue 13): the
    # main runs, the optimistic runs and every attribution row must equal separate simulations
    # bit for bit. The criterion hand-over makes runs enter gyrocompassing at different steps,
    # so the walk holds runs in both stages and the per-group stage test is exercised.
    from inertia_cli.ins.scenario import Scenario
    from inertia_cli.ins.two_stage import TwoStageParams
    from inertia_cli.lot.predict import ATTRIBUTION_RUNS, heading_contributions, predict_alignment

    sc = Scenario(t_max_s=320.0, two_stage=TwoStageParams(handover="criterion", criterion_min_s=40.0,
                                                          criterion_hold_s=5.0))
    model, runs, seed = _model(), 6, 5
    together = predict_alignment(model, scenario=sc, runs=runs, seed=seed, attribute=True)
    alone = predict_alignment(model, scenario=sc, runs=runs, seed=seed, attribute=False)
    starts = np.array(together.alignment["aligners"]["two-stage"]["stage2_start_s"]["median"])
    assert np.isfinite(starts) and starts < 320.0  # gyrocompassing starts within the run
    # the same main and optimistic numbers (the alignment dict without the attribution rows)
    a, b = together.alignment, alone.alignment
    for name in a["aligners"]:
        for ch, c in a["aligners"][name]["channels"].items():
            c2 = b["aligners"][name]["channels"][ch]
            assert c["final_error_deg"] == c2["final_error_deg"] and c["alignment_time_s"] == c2["alignment_time_s"]
            assert c["unseen_zero"] == c2["unseen_zero"]
    assert together.transients == alone.transients
    attr_seed = together.contributions["seed"]
    separate = heading_contributions(together.model, sc, runs=min(runs, ATTRIBUTION_RUNS), seed=attr_seed)
    assert together.contributions == separate  # exact equality


def test_runs_in_both_stages_keep_the_numbers_of_their_own_walk() -> None:
    # two sets walked together, one all in gyrocompassing while the other hands over: the
    # two-stage aligner's scalar-gain branch is chosen per set, as in its own walk
    from inertia_cli.ins.scenario import Scenario
    from inertia_cli.ins.simulate import RunSet, simulate_alignment
    from inertia_cli.ins.two_stage import TwoStageParams
    from inertia_cli.lot.predict import _with_model

    sc = _with_model(Scenario(t_max_s=320.0, two_stage=TwoStageParams(handover="criterion", criterion_min_s=40.0,
                                                                     criterion_hold_s=5.0)), _model(), 5)
    from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term

    def loud(k: float):  # accelerometer white noise k times the model's: the hand-over moves
        chans = dict(sc.noise.model.channels)
        acc = ChannelNoise("accel", {"N": Term(2e-5 * k, None, "fitted")})
        chans.update({c: acc for c in ("accel_x", "accel_y", "accel_z")})
        return NoiseModel(chans)

    models = [loud(k) for k in (1.0, 3.0, 6.0, 10.0, 15.0)]
    rider = RunSet(9, models[:3], np.random.SeedSequence(9).spawn(3))
    walked = simulate_alignment(sc, seed=4, noise_models=models, ride_along=rider)
    alone = simulate_alignment(sc, seed=4, noise_models=models)
    alone_rider = simulate_alignment(replace(sc, runs=3), seed=9, noise_models=models[:3],
                                     run_seeds=np.random.SeedSequence(9).spawn(3))
    h = walked.aligners["two-stage"].extra["stage2_start_s"]
    assert np.all(np.isfinite(h)) and np.ptp(h) > 0  # the runs hand over at different steps
    for got, want in ((walked, alone), (walked.ride_along, alone_rider)):
        for name, res in want.aligners.items():
            assert np.array_equal(got.aligners[name].final_error_rad, res.final_error_rad), name
            assert np.array_equal(got.aligners[name].history_rad, res.history_rad), name
