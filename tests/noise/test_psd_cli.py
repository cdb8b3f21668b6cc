"""CLI and report wiring of issue 10: ``inertia fit --method psd``, lines and cross-check in the
JSON, the table, the plot and the HTML report (numerics are in test_psd_fit.py)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from inertia_cli.model import Recording


@pytest.fixture(scope="module")
def line_csv(tmp_path_factory):
    """30 min at 100 Hz of white gyro/accel noise with a 12 Hz line on gyro_z, as HDF5."""
    from inertia_cli.io import write_hdf5

    fs, n = 100.0, 180_000
    rng = np.random.default_rng(3)
    t = np.arange(n) / fs
    ch = {f"gyro_{a}": 2e-3 * np.sqrt(fs) * rng.normal(size=n) for a in "xyz"}
    ch["gyro_z"] = ch["gyro_z"] + 5e-3 * np.sin(2 * np.pi * 12.0 * t)
    ch.update({f"accel_{a}": 1e-3 * np.sqrt(fs) * rng.normal(size=n) + (9.80665 if a == "z" else 0.0) for a in "xyz"})
    path = tmp_path_factory.mktemp("psdcli") / "rec.h5"
    write_hdf5(Recording.from_uniform(ch, fs), path)
    return path


def test_fit_method_psd_json_table_and_plot(cli, line_csv, tmp_path) -> None:  # type: ignore[no-untyped-def]
    png = tmp_path / "psd.png"
    r = cli("fit", line_csv, "--method", "psd", "--json", "--plot", png, "--channels", "gyro_x,gyro_z", "-q")
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    gz = d["channels"]["gyro_z"]
    assert gz["fit"]["method"] == "psd" and gz["terms"]["N"]["status"] == "fitted"
    assert {"f_hz", "psd", "dof", "model"} <= set(gz["fit"]["psd_bins"])
    assert [round(ln["frequency_hz"]) for ln in gz["lines"]] == [12]
    assert {"frequency_hz", "amplitude", "rms", "kind", "p_value"} <= set(gz["lines"][0])
    assert d["channels"]["gyro_x"]["lines"] == []
    assert png.stat().st_size > 10_000
    r = cli("fit", line_csv, "--method", "psd", "--channels", "gyro_z", "-q")
    assert r.exit_code == 0 and "log-PSD regression" in r.stdout
    assert "spectral lines in the PSD: 1" in r.stdout and "12 Hz line" in r.stdout


def test_default_fit_has_the_cross_check(cli, line_csv) -> None:  # type: ignore[no-untyped-def]
    r = cli("fit", line_csv, "--json", "-q")
    assert r.exit_code == 0, r.stderr
    d = json.loads(r.stdout)
    for name, ch in d["channels"].items():
        cc = ch["cross_check"]
        assert {"avar", "psd", "ratio", "agree"} <= set(cc["N"]), name
        assert cc["N"]["agree"] is True, (name, cc["N"])
    r = cli("fit", line_csv, "--channels", "gyro_x,gyro_z", "-q")
    assert "PSD fit" in r.stdout and "PSD/AV" in r.stdout
    assert "gyro_x: Allan and PSD fits agree" in r.stdout


def test_psd_option_errors(cli, line_csv) -> None:  # type: ignore[no-untyped-def]
    r = cli("fit", line_csv, "--method", "psd", "--gauss-markov", "1")
    assert r.exit_code == 2 and "gauss-markov" in r.stderr
    assert cli("fit", line_csv, "--method", "psdx").exit_code == 2


def test_disagreement_is_flagged_in_table_and_html() -> None:
    """A channel whose fits disagree is flagged: text table (verdict line first) and HTML."""
    from inertia_cli.noise.model import ChannelNoise, NoiseModel, Term
    from inertia_cli.report.html import _coefficient_table
    from inertia_cli.report.text import render_fit

    cc = {"N": {"avar": 1e-3, "psd": 1.2e-3, "ratio": 1.2, "agree": False, "z": 5.0, "avar_status": "fitted",
                "psd_status": "fitted"}}
    ch = ChannelNoise("gyro", {"N": Term(1e-3, (0.99e-3, 1.01e-3), "fitted")}, fit={"method": "weighted"},
                      lines=(), cross_check=cc)
    m = NoiseModel({"gyro_x": ch}, 100.0, 3600.0)
    text = render_fit(m)
    assert "gyro_x: Allan and PSD fits DISAGREE on N (PSD/Allan 1.2, z = +5.0)" in text
    assert "DISAGREE" in text.splitlines()[[i for i, s in enumerate(text.splitlines()) if "gyro_x    N" in s][0]]
    html = _coefficient_table(m.to_dict())
    assert "DISAGREE" in html and "Spectral lines" in html and "None found" in html


def test_qualify_model_carries_lines_and_cross_check(line_csv) -> None:
    """The lot pipeline fits from the recording, so its model (and the report) has both."""
    from inertia_cli.io import read_recording
    from inertia_cli.lot.predict import analyse_recording

    rec = read_recording(line_csv, quiet=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, model = analyse_recording(rec, rng=np.random.default_rng(1))
    gz = model.channels["gyro_z"]
    assert gz.cross_check is not None and any(abs(ln.frequency_hz - 12) < 0.1 for ln in gz.lines)
