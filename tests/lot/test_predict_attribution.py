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
