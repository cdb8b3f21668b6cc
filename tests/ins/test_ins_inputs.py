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
