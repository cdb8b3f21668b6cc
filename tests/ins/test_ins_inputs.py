"""Bad inputs of ``inertia align`` / ``reproduce``: unreadable scenario and noise-model files
(exit 3, file named), bad option values (exit 2, flag named), bad plot suffix (exit 2 before
any work), output folders left untouched."""

from __future__ import annotations

import pytest

from inertia_cli.errors import InputDataError
from inertia_cli.ins.scenario import Scenario
from inertia_cli.noise.model import load_noise_model


@pytest.mark.parametrize("kind", ["directory", "binary", "missing", "syntax"])
def test_unreadable_scenario_exits_3_naming_the_file(cli, tmp_path, kind) -> None:
    p = {"directory": tmp_path, "missing": tmp_path / "missing.toml"}.get(kind, tmp_path / "s.toml")
    if kind == "binary":
        p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe")
    if kind == "syntax":
        p.write_text("[run]\nruns = \n")
    r = cli("align", "--scenario", str(p), "-q")
    assert r.exit_code == 3, (r.exit_code, r.stderr)
    assert "scenario file" in r.stderr and str(p) in r.stderr
    expected = {"directory": "directory", "binary": "not UTF-8", "missing": "no such file", "syntax": "line 2"}[kind]
    assert expected in r.stderr


def test_unreadable_noise_model_exits_3_naming_the_file(cli, tmp_path) -> None:
    b = tmp_path / "m.json"
    b.write_bytes(b"\xff\xd8\xff\xe0 jpeg")
    for p, expected in ((tmp_path, "directory"), (b, "not UTF-8")):
        with pytest.raises(InputDataError, match=f"noise model file .*{expected}"):
            load_noise_model(p)
        r = cli("align", "--noise-model", str(p), "-q")
        assert r.exit_code == 3 and "noise model file" in r.stderr and expected in r.stderr, r.stderr


def test_scenario_content_errors_name_the_file_and_key(tmp_path) -> None:
    p = tmp_path / "s.toml"
    p.write_text("[run]\nnope = 1\n")
    with pytest.raises(InputDataError, match=r"scenario file .*s\.toml: unknown key\(s\) nope in \[run\]"):
        Scenario.from_toml(p)
    p.write_text("[run]\nruns = 0\n")
    with pytest.raises(InputDataError, match=r"scenario file .*s\.toml: run\.runs: expected an integer >= 1, got 0"):
        Scenario.from_toml(p)


# (flag, value, allowed-values text, the same value as a scenario-file line, key in the message)
BAD_OPTIONS = [
    ("--runs", "0", ">= 1", "[run]\nruns = 0", "run.runs"),
    ("--optimizer", "foo", "sd, fr, pr, hs, dfp, bfgs", '[optimization]\noptimizer = "foo"', "optimization.optimizer"),
    ("--aligner", "foo", "two-stage, optimization, kalman, both, all", '[run]\naligner = "foo"', "run.aligner"),
    ("--tolerance-deg", "-1", "> 0 deg", "[run]\ntolerance_deg = -1.0", "run.tolerance_deg"),
    ("--lat-deg", "95", "-80..80 deg", "[site]\nlat_deg = 95.0", "site.lat_deg"),
    ("--priority", "fast", "speed", '[optimization]\npriority = "fast"', "optimization.priority"),
    ("--noise-color", "green", "violet, blue, white, pink, red", '[noise]\ncolor = "green"', "noise.color"),
    ("--noise-level", "-2", ">= 0", "[noise]\nlevel = -2.0", "noise.level"),
    ("--seed", "-1", ">= 0", "[run]\nseed = -1", "run.seed"),
    ("--initial-deg", "1,2,30", "-20..20 deg", "[initial]\nheading_deg = 30.0", "initial.heading_deg"),
]


@pytest.mark.parametrize("flag,value,allowed,toml,key", BAD_OPTIONS, ids=[b[0] for b in BAD_OPTIONS])
def test_bad_option_value_is_usage_error_but_bad_file_value_is_input_error(cli, tmp_path, flag, value, allowed,
                                                                           toml, key) -> None:
    out = tmp_path / "a.json"
    r = cli("align", flag, value, "-q", "-o", str(out))
    assert r.exit_code == 2, (r.exit_code, r.stderr)
    assert flag in r.stderr and allowed in r.stderr, r.stderr
    assert not out.exists()
    sc = tmp_path / "s.toml"
    sc.write_text(toml + "\n")
    r = cli("align", "--scenario", str(sc), "-q")
    assert r.exit_code == 3, (r.exit_code, r.stderr)
    assert str(sc) in r.stderr and key in r.stderr and allowed in r.stderr, r.stderr


def test_reproduce_bad_runs_and_seed_are_usage_errors(cli, tmp_path) -> None:
    r = cli("reproduce", "paper", "-o", str(tmp_path / "out"), "--runs", "0", "-q")
    assert r.exit_code == 2 and "--runs: expected an integer >= 1, got 0" in r.stderr, r.stderr
    r = cli("reproduce", "paper", "-o", str(tmp_path / "out"), "--seed", "-3", "-q")
    assert r.exit_code == 2 and "--seed" in r.stderr, r.stderr


def test_bad_plot_suffix_is_refused_before_any_work(cli, tmp_path) -> None:
    out, plot = tmp_path / "a.json", tmp_path / "t.xyz"
    r = cli("align", "--runs", "1", "-q", "-o", str(out), "--plot", str(plot))
    assert r.exit_code == 2, (r.exit_code, r.stderr)
    assert ".png, .svg, .pdf" in r.stderr and not out.exists() and not plot.exists()
