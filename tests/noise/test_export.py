"""Exporters: write -> parse back with independent tiny parsers -> the same numbers.

The parsers here are written from the target formats' documentation (Kalibr imu.yaml keys,
OpenVINS kalibr_imu_chain.yaml, MATLAB name-value calls, RFC 4180 CSV), not from export.py.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path

import pytest

from inertia_cli.errors import OutputError, UsageError
from inertia_cli.noise.export import export_model, render_export
from inertia_cli.noise.model import ChannelNoise, GaussMarkov, NoiseModel, Term


def _model() -> NoiseModel:
    def ch(kind: str, N: float, B: float, K: float, k_status: str = "fitted") -> ChannelNoise:
        terms = {
            "Q": Term(1.5e-7, (0.0, 1e-7), "upper-bound", "sample rate too low"),
            "N": Term(N, (0.99 * N, 1.01 * N), "fitted"),
            "B": Term(B, (0.9 * B, 1.1 * B), "fitted"),
            "K": Term(K, (0.0, 0.7 * K) if k_status == "upper-bound" else (0.8 * K, 1.2 * K), k_status,
                      "record too short" if k_status == "upper-bound" else None),
            "R": Term(0.0, None, "absent", "excluded by the user (--terms)"),
        }
        gm = (GaussMarkov(2e-5, 35.0, (1.5e-5, 2.5e-5), (20.0, 50.0), "fitted"),) if kind == "gyro" else ()
        return ChannelNoise(kind, terms, gm)

    chans = {
        "gyro_x": ch("gyro", 2.1e-4, 3.3e-5, 1.1e-6),
        "gyro_y": ch("gyro", 2.4e-4, 3.0e-5, 1.7e-6, "upper-bound"),
        "gyro_z": ch("gyro", 1.9e-4, 3.9e-5, 0.9e-6),
        "accel_x": ch("accel", 1.2e-3, 4.4e-4, 3.1e-5),
        "accel_y": ch("accel", 1.4e-3, 4.1e-4, 2.2e-5),
        "accel_z": ch("accel", 1.1e-3, 5.1e-4, 2.9e-5),
    }
    return NoiseModel(chans, 400.0, 3 * 3600.0, "test bench")


def parse_simple_yaml(text: str) -> dict:
    """Mappings by two-space indentation, scalars, '#' comments; lists of flow sequences."""
    root: dict = {}
    stack = [(-1, root)]
    last_key: tuple[dict, str] | None = None
    for raw in text.splitlines():
        if raw.startswith("%YAML"):
            continue
        line = re.sub(r"\s+#.*$", "", raw) if not raw.lstrip().startswith("#") else ""
        if not line.strip():
            continue
        ind = len(line) - len(line.lstrip())
        body = line.strip()
        while stack[-1][0] >= ind:
            stack.pop()
        parent = stack[-1][1]
        if body.startswith("- "):
            assert last_key is not None
            d, k = last_key
            if not isinstance(d[k], list):
                d[k] = []
            d[k].append([float(v) for v in body[2:].strip("[]").split(",")])
            continue
        key, _, val = body.partition(":")
        val = val.strip()
        if val == "":
            parent[key] = {}
            stack.append((ind, parent[key]))
            last_key = (parent, key)
        else:
            try:
                parent[key] = float(val)
            except ValueError:
                parent[key] = val
    return root


def test_kalibr_round_trip_worst_axis(tmp_path: Path) -> None:
    model = _model()
    p = export_model(model, "kalibr", tmp_path / "imu.yaml")
    d = parse_simple_yaml(p.read_text())
    # worst (largest) axis of each sensor; K of gyro_y is an upper bound and is used (conservative)
    assert d["gyroscope_noise_density"] == 2.4e-4
    assert d["gyroscope_random_walk"] == 1.7e-6
    assert d["accelerometer_noise_density"] == 1.4e-3
    assert d["accelerometer_random_walk"] == 3.1e-5
    assert d["update_rate"] == 400.0
    assert d["rostopic"] == "/imu0"
    text = p.read_text()
    assert "gyro_y K is a 95 % upper bound" in text
    assert "not folded in" in text  # B is never exported as a random walk


def test_kalibr_rms_axis_and_rate_required() -> None:
    model = _model()
    d = parse_simple_yaml(render_export(model, "kalibr", axis="rms"))
    assert d["gyroscope_noise_density"] == pytest.approx(math.sqrt((2.1e-4**2 + 2.4e-4**2 + 1.9e-4**2) / 3), rel=1e-15)
    no_rate = NoiseModel(dict(model.channels), None, None, None)
    with pytest.raises(UsageError, match="update_rate"):
        render_export(no_rate, "kalibr")
    assert parse_simple_yaml(render_export(no_rate, "kalibr", update_rate_hz=200.0))["update_rate"] == 200.0


def test_openvins_round_trip(tmp_path: Path) -> None:
    p = export_model(_model(), "openvins", tmp_path / "kalibr_imu_chain.yaml")
    d = parse_simple_yaml(p.read_text())["imu0"]
    assert d["gyroscope_noise_density"] == 2.4e-4
    assert d["accelerometer_random_walk"] == 3.1e-5
    assert d["update_rate"] == 400.0
    assert d["T_i_b"] == [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]
    assert d["model"] == "calibrated"


def parse_matlab(text: str) -> dict:
    """Name-value pairs of ``var = gyroparams(...)`` calls in a MATLAB script."""
    out: dict = {}
    code = "\n".join(re.sub(r"%.*$", "", ln) for ln in text.splitlines()).replace("...", " ")
    for obj, args in re.findall(r"=\s*(gyroparams|accelparams)\((.*?)\);", code, flags=re.S):
        pairs = re.findall(r"'(\w+)'\s*,\s*\[([^\]]*)\]", args)
        out[obj] = {k: [float(v) for v in vec.split()] for k, vec in pairs}
    return out


def test_matlab_script_round_trip(tmp_path: Path) -> None:
    p = export_model(_model(), "matlab", tmp_path / "imu_params.m")
    d = parse_matlab(p.read_text())
    assert d["gyroparams"]["NoiseDensity"] == [2.1e-4, 2.4e-4, 1.9e-4]
    assert d["gyroparams"]["BiasInstability"] == [3.3e-5, 3.0e-5, 3.9e-5]
    assert d["gyroparams"]["RandomWalk"] == [1.1e-6, 1.7e-6, 0.9e-6]
    assert d["accelparams"]["NoiseDensity"] == [1.2e-3, 1.4e-3, 1.1e-3]
    assert d["accelparams"]["BiasInstability"] == [4.4e-4, 4.1e-4, 5.1e-4]


def test_matlab_json_round_trip(tmp_path: Path) -> None:
    p = export_model(_model(), "matlab", tmp_path / "imu_params.json")
    d = json.loads(p.read_text())
    assert d["gyroparams"]["RandomWalk"] == [1.1e-6, 1.7e-6, 0.9e-6]
    assert d["accelparams"]["units"]["NoiseDensity"] == "(m/s^2)/sqrt(Hz)"


def test_matlab_missing_axis_repeats_worst() -> None:
    m = _model()
    one = NoiseModel({"gyro_x": m.channels["gyro_x"], "gyro_z": m.channels["gyro_z"]}, 400.0, None, None)
    d = parse_matlab(render_export(one, "matlab"))
    assert d["gyroparams"]["NoiseDensity"] == [2.1e-4, 2.1e-4, 1.9e-4]
    assert "accelparams" not in d


def test_csv_round_trip(tmp_path: Path) -> None:
    model = _model()
    p = export_model(model, "csv", tmp_path / "model.csv")
    rows = list(csv.DictReader(io.StringIO(p.read_text())))
    seen = 0
    for r in rows:
        ch = model.channels[r["channel"]]
        if r["term"].startswith("GM"):
            g = ch.gauss_markov[int(r["term"][2]) - 1]
            want = g.sigma if r["term"].endswith("sigma") else g.tau_c_s
            assert float(r["value"]) == want
            continue
        t = ch.terms[r["term"]]
        assert float(r["value"]) == t.value
        assert r["status"] == t.status
        assert r["unit"] == ch.units()[r["term"]]
        if t.ci68 is None:
            assert r["ci68_lo"] == "" and r["ci68_hi"] == ""
        else:
            assert (float(r["ci68_lo"]), float(r["ci68_hi"])) == t.ci68
        seen += 1
    assert seen == 6 * 5


def test_export_never_overwrites_without_force(tmp_path: Path) -> None:
    p = tmp_path / "imu.yaml"
    p.write_text("keep me")
    with pytest.raises(OutputError):
        export_model(_model(), "kalibr", p)
    assert p.read_text() == "keep me"
    export_model(_model(), "kalibr", p, force=True)
    assert "gyroscope_noise_density" in p.read_text()
    with pytest.raises(UsageError):
        render_export(_model(), "vins")


def test_round_trips_hold_for_any_coefficients() -> None:
    """Property test: arbitrary positive coefficients survive every text format exactly."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    pos = st.floats(min_value=1e-300, max_value=1e3, allow_nan=False, allow_infinity=False)

    @settings(max_examples=40, deadline=None)
    @given(st.lists(st.tuples(pos, pos, pos), min_size=3, max_size=3), st.sampled_from(["gyro", "accel"]))
    def check(coefs, kind):  # type: ignore[no-untyped-def]
        names = [f"{kind}_{a}" for a in "xyz"]
        chans = {n: ChannelNoise(kind, {"N": Term(c[0], None, "fitted"), "B": Term(c[1], None, "fitted"),
                                        "K": Term(c[2], None, "fitted")}) for n, c in zip(names, coefs)}
        model = NoiseModel(chans, 100.0, None, None)
        d = parse_simple_yaml(render_export(model, "kalibr"))
        prefix = "gyroscope" if kind == "gyro" else "accelerometer"
        assert d[f"{prefix}_noise_density"] == max(c[0] for c in coefs)
        assert d[f"{prefix}_random_walk"] == max(c[2] for c in coefs)
        obj = "gyroparams" if kind == "gyro" else "accelparams"
        mat = parse_matlab(render_export(model, "matlab"))[obj]
        assert mat["NoiseDensity"] == [c[0] for c in coefs]
        assert mat["BiasInstability"] == [c[1] for c in coefs]
        assert mat["RandomWalk"] == [c[2] for c in coefs]
        rows = list(csv.DictReader(io.StringIO(render_export(model, "csv"))))
        got = {(r["channel"], r["term"]): float(r["value"]) for r in rows}
        for n, c in zip(names, coefs):
            assert (got[(n, "N")], got[(n, "B")], got[(n, "K")]) == c

    check()


def test_matlab_json_is_the_project_json() -> None:
    """The MATLAB JSON is rendered by report.json.dumps_json (strict: no NaN/Infinity tokens,
    stable layout), like every other JSON the tool writes; no module of the fit/synth area calls
    json.dumps itself (that bypasses NaN -> null and the numpy conversions)."""
    import ast

    import inertia_cli
    from inertia_cli.report.json import dumps_json

    def strict(token: str) -> float:
        raise AssertionError(f"non-standard JSON constant {token}")

    text = render_export(_model(), "matlab", path="p.json")
    doc = json.loads(text, parse_constant=strict)
    assert text == dumps_json(doc)
    pkg = Path(inertia_cli.__file__).parent
    files = [*sorted((pkg / "noise").glob("*.py")), pkg / "report" / "fit_plot.py", pkg / "report" / "text.py"]
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "json":
                raise AssertionError(f"{f.name}:{node.lineno}: json.{node.attr}; use inertia_cli.report.json")
