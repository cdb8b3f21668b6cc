"""inertia_cli.io.textfile: every unreadable input file becomes InputDataError naming the file,
what it is and the problem (never OSError / UnicodeDecodeError, which the CLI maps to exit 70)."""

from __future__ import annotations

import os
import sys

import pytest

from inertia_cli.errors import InputDataError
from inertia_cli.io.textfile import load_json, load_toml, read_text


def test_read_text_problems_name_file_kind_and_problem(tmp_path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(InputDataError, match=r"scenario file .*nope\.toml: no such file"):
        read_text(missing, "scenario")
    with pytest.raises(InputDataError, match=r"noise model file .*: it is a directory"):
        read_text(tmp_path, "noise model")
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"a = 1\n\xff\xfe\x00junk")
    with pytest.raises(InputDataError, match=r"b\.toml: not UTF-8 text \(byte 0xff at offset 6\)"):
        read_text(binary, "scenario")
    good = tmp_path / "g.txt"
    good.write_text("héllo", encoding="utf-8")
    assert read_text(good, "x") == "héllo"


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0, reason="root reads anything")
def test_read_text_permission_denied(tmp_path) -> None:
    p = tmp_path / "secret.json"
    p.write_text("{}")
    p.chmod(0)
    try:
        with pytest.raises(InputDataError, match="permission denied"):
            read_text(p, "noise model")
    finally:
        p.chmod(0o600)


def test_load_toml_and_json_syntax_errors_give_the_line(tmp_path) -> None:
    t = tmp_path / "s.toml"
    t.write_text("[run]\nruns = 2\nseed = = 3\n")
    with pytest.raises(InputDataError, match=r"scenario file .*s\.toml: not valid TOML .*line 3"):
        load_toml(t, "scenario")
    t.write_text("[run]\nruns = 2\n")
    assert load_toml(t, "scenario") == {"run": {"runs": 2}}
    j = tmp_path / "m.json"
    j.write_text('{"a": 1,\n "b": }\n')
    with pytest.raises(InputDataError, match=r"noise model file .*m\.json: not valid JSON \(.* at line 2, column 7\)"):
        load_json(j, "noise model")
    j.write_text('{"a": [1, 2]}')
    assert load_json(j, "noise model") == {"a": [1, 2]}
