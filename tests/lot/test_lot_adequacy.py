"""qualify and predict carry the fit's adequacy verdict (issue 9): a spec can require an adequate
fit per channel, and a poor channel is named in the prediction's notes."""

from __future__ import annotations

from inertia_cli.units import DEG_TO_RAD, RTHOUR_TO_RTS


def _model_dict(verdicts):  # type: ignore[no-untyped-def]
    chans = {}
    for ch, v in verdicts.items():
        chans[ch] = {"kind": "gyro", "terms": {}, "fit": {"reduced_chi2": 1.0},
                     "adequacy": None if v is None else {"verdict": v, "reason": "a hump at 0.64 s" if v == "poor" else None}}
    return {"channels": chans}


def test_spec_can_require_an_adequate_fit() -> None:
    from inertia_cli.lot.qualify import _fit_quality_checks
    from inertia_cli.lot.spec import parse_spec

    spec = parse_spec({"quality": {"require_adequate_fit": True}})
    assert spec.quality.require_adequate_fit and spec.to_dict()["quality"]["require_adequate_fit"]
    checks = {c.check: c for c in _fit_quality_checks(_model_dict({"gyro_x": "adequate", "gyro_y": "poor",
                                                                    "gyro_z": None}), spec)}
    assert checks["quality.gyro_x.adequacy"].status == "pass"
    assert checks["quality.gyro_y.adequacy"].status == "fail" and "hump at 0.64 s" in checks["quality.gyro_y.adequacy"].message
    assert checks["quality.gyro_z.adequacy"].status == "error"
    assert _fit_quality_checks(_model_dict({"gyro_x": "poor"}), parse_spec({})) == []


def test_predict_names_the_poor_channels() -> None:
    from inertia_cli.lot.predict import predict_alignment
    from inertia_cli.noise.model import NoiseModel

    m = NoiseModel.from_coefficients("gyro", N=5e-4 * DEG_TO_RAD / RTHOUR_TO_RTS)
    import dataclasses

    chans = dict(m.channels)
    chans["gyro_y"] = dataclasses.replace(chans["gyro_y"], adequacy={"verdict": "poor", "reason": "x"})
    pred = predict_alignment(NoiseModel(chans, 10.0, 3600.0, None), runs=2, seed=1, attribute=False,
                             propagate_uncertainty=False)
    assert "POOR fit" in pred.notes[0] and "gyro_y" in pred.notes[0] and "gyro_x" not in pred.notes[0]
