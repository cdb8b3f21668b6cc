"""inertia_cli.io.output.check_plot_path: the figure format is checked from the suffix before
any work (UsageError, exit 2), then the usual never-overwrite rule (OutputError, exit 5)."""

from __future__ import annotations

import pytest

from inertia_cli.errors import OutputError, UsageError
from inertia_cli.io.output import check_plot_path


@pytest.mark.parametrize("name", ["f.png", "f.SVG", "f.pdf", "dir.v2/f.Png"])
def test_supported_suffixes_pass(tmp_path, name) -> None:
    p = tmp_path / name
    p.parent.mkdir(exist_ok=True)
    assert check_plot_path(p) == p


@pytest.mark.parametrize("name", ["f.xyz", "f", "f.png.txt", "f.jpg"])
def test_other_suffixes_are_usage_errors(tmp_path, name) -> None:
    with pytest.raises(UsageError, match=r"\.png, \.svg, \.pdf"):
        check_plot_path(tmp_path / name)


def test_existing_file_and_missing_folder_are_output_errors(tmp_path) -> None:
    p = tmp_path / "f.png"
    p.write_bytes(b"old")
    with pytest.raises(OutputError, match="--force"):
        check_plot_path(p)
    assert check_plot_path(p, force=True) == p and p.read_bytes() == b"old"
    with pytest.raises(OutputError, match="does not exist"):
        check_plot_path(tmp_path / "no" / "f.png")
