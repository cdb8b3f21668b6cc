"""`inertia qualify` end to end on a synthesized lot with known coefficients.

Six sensors, six channels each, 30 min at 10 Hz, synthesized by the team synthesizer from
known IEEE 952 coefficients, plus one corrupt file. Three are out of spec on purpose, each by a
factor of 2 or more while the estimate of the judged coefficient from such a record is good to
a few per cent (N: ~18000 samples, relative SE ~1 %; B: the plateau is well inside the record),
so the expected verdicts hold for any seed:

- s02: gyro_y N = 0.004 deg/sqrt(h) against a 0.002 limit (the others 0.001);
- s04: accel B = 60 ug against 20 ug (the others 5 ug);
- s05: 10 min long against quality.min_duration_s = 1200;
- zz_corrupt.csv: not a recording -> error.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from html.parser import HTMLParser

import numpy as np
import pytest

from inertia_cli.units import DEG_TO_RAD

from lot_helpers import ACCEL_B, GYRO_N, nb_model


SPEC = """
name = "test lot"
judge = "value"
[gyro]
N_max_deg_rt_h = 0.002
[accel]
B_max_ug = 20
[quality]
min_duration_s = 1200
allow_gaps = false
"""

EXPECTED = {"s00": "pass", "s01": "pass", "s02": "fail", "s03": "pass", "s04": "fail", "s05": "fail",
            "zz_corrupt": "error"}
FAILED_CHECK = {"s02": "gyro_y.N", "s04": "accel_x.B", "s05": "quality.duration"}


def _model(gyro_n_y=GYRO_N, accel_b_x=ACCEL_B):
    return nb_model({"gyro_y": gyro_n_y}, {"accel_x": accel_b_x})


@pytest.fixture(scope="module")
def lot_dir(tmp_path_factory):
    from inertia_cli.io import write_hdf5
    from inertia_cli.noise.synth import synthesize_recording

    d = tmp_path_factory.mktemp("lot")
    streams = np.random.SeedSequence(6006).spawn(6)
    for i, ss in enumerate(streams):
        model = _model(gyro_n_y=4 * GYRO_N if i == 2 else GYRO_N, accel_b_x=12 * ACCEL_B if i == 4 else ACCEL_B)
        duration = 600.0 if i == 5 else 1800.0
        rec = synthesize_recording(model, duration, 10.0, rng=np.random.default_rng(ss), lat_rad=45 * DEG_TO_RAD)
        write_hdf5(rec, d / f"s{i:02d}.h5")
    (d / "zz_corrupt.csv").write_text("time_s,gyro_x [rad/s]\n0.0,1e-5\nthis is,not a number\n\x00\x01\n")
    (d / "spec.toml").write_text(SPEC)
    return d


@pytest.fixture(scope="module")
def summary(lot_dir):
    from inertia_cli import api

    return api.qualify([lot_dir], lot_dir / "spec.toml", seed=42, workers=1, command="inertia qualify (test)")


def test_qualify_fails_exactly_the_out_of_spec_sensors(summary) -> None:
    got = {s["id"]: s["status"] for s in summary["sensors"]}
    assert got == EXPECTED
    for s in summary["sensors"]:
        not_passed = {c["check"] for c in s["checks"] if c["status"] != "pass"}
        if s["id"] in FAILED_CHECK:
            assert not_passed == {FAILED_CHECK[s["id"]]}, s["checks"]
        elif s["id"] == "zz_corrupt":
            assert [c["status"] for c in s["checks"]] == ["error"] and "zz_corrupt" in s["checks"][0]["message"]
        else:
            assert not_passed == set()
    assert summary["exit_code"] == 1 and summary["status"] == "fail"
    assert summary["counts"] == {"sensors": 7, "pass": 3, "marginal": 0, "fail": 3, "error": 1}
    # the measured N of the in-spec gyros is the synthesized truth within a few per cent
    s0 = next(s for s in summary["sensors"] if s["id"] == "s00")
    n = s0["model"]["channels"]["gyro_x"]["terms"]["N"]["value"]
    assert n == pytest.approx(GYRO_N, rel=0.06)


def test_lot_statistics_flag_the_deviant_sensor(summary) -> None:
    gy = summary["lot"]["coefficients"]["gyro_y"]["N"]
    assert gy["n"] == 6 and gy["median"] == pytest.approx(GYRO_N, rel=0.06)
    flagged = {o["sensor"]: o["z"] for o in gy["outliers"]}
    # s02 is 4x its lot; with N known to ~1 % the robust z-score is far beyond 3.5. The
    # 10-minute s05 scatters more than the lot's tiny MAD, but within its own (wider) CI: the
    # floor of the spread keeps it unflagged (docs/lot.md, Lot statistics)
    assert flagged.get("s02", 0) > 20 and set(flagged) == {"s02"}
    # no coefficient of this one-model lot (s02's N and s04's accel B planted) flags anyone else
    others = {(ch, term, o["sensor"]) for ch, terms in summary["lot"]["coefficients"].items()
              for term, e in terms.items() for o in e["outliers"]}
    assert others <= {("gyro_y", "N", "s02"), ("accel_x", "B", "s04")}


def test_cli_exit_code_junit_json_and_report(lot_dir, cli, tmp_path) -> None:
    junit, js = tmp_path / "q.xml", tmp_path / "q.json"
    r = cli("qualify", lot_dir, "--spec", lot_dir / "spec.toml", "--seed", "42", "--workers", "1",
            "--junit", junit, "--json", js, "--quiet")
    assert r.exit_code == 1, r.stderr
    assert "s02" in r.stdout and "FAIL" in r.stdout and "gyro_y.N" in r.stdout
    root = ET.parse(junit).getroot()
    cases = root.findall(".//testcase")
    doc = json.loads(js.read_text())
    assert len(cases) == sum(len(s["checks"]) for s in doc["sensors"])
    failed = {(c.get("classname"), c.get("name")) for c in cases if c.find("failure") is not None}
    assert failed == {(k, v) for k, v in FAILED_CHECK.items()}
    errors = {c.get("classname") for c in cases if c.find("error") is not None}
    assert errors == {"zz_corrupt"}
    assert root.get("failures") == "3" and root.get("errors") == "1"
    # outputs are never overwritten without --force (exit 5, checked before any work)
    again = cli("qualify", lot_dir, "--spec", lot_dir / "spec.toml", "--junit", junit, "--quiet")
    assert again.exit_code == 5


def test_every_input_unreadable_is_exit_3(tmp_path, cli) -> None:
    (tmp_path / "a.csv").write_text("garbage\n")
    (tmp_path / "spec.toml").write_text(SPEC)
    rep = tmp_path / "q.html"
    r = cli("qualify", tmp_path / "a.csv", "--spec", tmp_path / "spec.toml", "--quiet", "--workers", "1",
            "--report", rep, "--json", "-")
    assert r.exit_code == 3
    assert json.loads(r.stdout)["status"] == "error"
    assert "a.csv" in rep.read_text()
    bad_spec = tmp_path / "bad.toml"
    bad_spec.write_text("[gyro]\nN_max_furlong = 1\n")
    r = cli("qualify", tmp_path / "a.csv", "--spec", bad_spec, "--quiet")
    assert r.exit_code == 3 and "N_max_furlong" in r.stderr


def _canonical(doc) -> str:
    from inertia_cli.report.json import dumps_json

    return dumps_json(doc)


@pytest.mark.slow
def test_process_pool_and_dask_give_identical_json(lot_dir, summary) -> None:
    distributed = pytest.importorskip("distributed")
    from inertia_cli import api

    pooled = api.qualify([lot_dir], lot_dir / "spec.toml", seed=42, workers=2, command="inertia qualify (test)")
    assert _canonical(pooled) == _canonical(summary)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        on_dask = api.qualify([lot_dir], lot_dir / "spec.toml", seed=42, scheduler=client,
                              command="inertia qualify (test)")
    assert _canonical(on_dask) == _canonical(summary)
    # a different lot seed changes the seeds (and nothing is cached between runs)
    other = api.qualify([lot_dir / "s00.h5"], lot_dir / "spec.toml", seed=43, workers=1)
    assert other["sensors"][0]["seed"] != next(s["seed"] for s in summary["sensors"] if s["id"] == "s00")


class _Collect(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.imgs: list[str] = []
        self.links: list[str] = []
        self.text: list[str] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if tag == "img":
            self.imgs.append(a.get("src", ""))
        for k in ("href", "src"):
            if k in a and tag != "img":
                self.links.append(a[k])

    def handle_data(self, data):
        self.text.append(data)


def test_html_report_is_self_contained_and_lists_every_sensor(summary) -> None:
    import base64

    from inertia_cli.api import render_report

    page = render_report([summary], command="inertia report (test)")
    p = _Collect()
    p.feed(page)
    p.close()
    text = " ".join(p.text)
    for sid in EXPECTED:
        assert sid in text
    assert p.imgs, "no figures"
    for src in p.imgs:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    # one Allan plot per readable sensor plus the lot distribution plot
    assert len(p.imgs) == 6 + 1
    assert all(link.startswith("#") for link in p.links)  # only in-page anchors, no network
    assert "script" not in p.tags
    for s in summary["sensors"]:
        assert s["sha256"] in text
    assert "@media print" in page and "inertia report (test)" in text


@pytest.mark.slow
def test_alignment_limits_are_judged_on_the_predicted_alignment(lot_dir, tmp_path) -> None:
    """A spec with alignment limits runs the prediction per sensor: a generous limit passes,
    an impossible one (heading aligned in 1 s) fails, and the result is in the summary."""
    from inertia_cli import api

    (tmp_path / "short.toml").write_text("[run]\nt_max_s = 300\n")
    (tmp_path / "spec.toml").write_text(
        '[alignment]\nruns = 2\nscenario = "short.toml"\nunseen = "zero"\n'
        "[alignment.two-stage]\nroll_median_s_max = 290\nheading_median_s_max = 1\n"
    )
    summary = api.qualify([lot_dir / "s00.h5"], tmp_path / "spec.toml", seed=1, workers=1)
    (s,) = summary["sensors"]
    got = {c["check"]: c["status"] for c in s["checks"]}
    assert got["alignment.two-stage.roll_median_s"] == "pass"
    assert got["alignment.two-stage.heading_median_s"] == "fail"
    assert s["alignment"]["schema"] == "inertia.alignment/1" and s["alignment"]["scenario"]["t_max_s"] == 300
    assert summary["exit_code"] == 1
    page = api.render_report([summary])
    assert "Predicted alignment budget" in page and 'alt="alignment error transients"' in page
    assert 'class="verdict"' in page and "alignment verdict" in page


def test_a_spec_on_the_kalman_aligner_runs_it_and_judges_its_verdict(lot_dir, tmp_path) -> None:
    from inertia_cli import api
    from inertia_cli.report.lot_text import qualify_text

    (tmp_path / "short.toml").write_text("[run]\nt_max_s = 300\n")
    (tmp_path / "spec.toml").write_text(
        '[alignment]\nruns = 2\nscenario = "short.toml"\nunseen = "zero"\n[alignment.kalman]\nroll_aligned = true\n')
    summary = api.qualify([lot_dir / "s00.h5"], tmp_path / "spec.toml", seed=1, workers=1)
    (s,) = summary["sensors"]
    assert set(s["alignment"]["aligners"]) == {"two-stage", "optimization", "kalman"}
    check = next(c for c in s["checks"] if c["check"] == "alignment.kalman.roll_aligned")
    verdict = s["alignment"]["aligners"]["kalman"]["channels"]["roll"]["verdict"]
    assert check["status"] == ("pass" if verdict == "aligned" else "fail")
    assert "alignment verdict" in qualify_text(summary)


def test_scheduler_without_dask_is_a_usage_error(lot_dir, monkeypatch) -> None:
    import sys

    from inertia_cli import api
    from inertia_cli.errors import UsageError

    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(UsageError, match=r"dask"):
        api.qualify([lot_dir / "s00.h5"], lot_dir / "spec.toml", seed=1, scheduler="tcp://127.0.0.1:1")


def test_json_dash_prints_only_the_summary_on_stdout(tmp_path, cli, monkeypatch) -> None:
    """`--json FILE` writes a file; `--json -` prints the summary JSON on stdout like every other
    command's `--json` (nothing else on stdout, no file called '-'), and --help says so."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a.csv").write_text("garbage\n")
    (tmp_path / "spec.toml").write_text(SPEC)
    r = cli("qualify", "a.csv", "--spec", "spec.toml", "--workers", "1", "--seed", "3", "--json", "-")
    doc = json.loads(r.stdout)  # the whole of stdout is one JSON document
    assert r.exit_code == 3 and doc["schema"] == "inertia.qualify/1" and doc["seed"] == 3
    assert not (tmp_path / "-").exists()
    h = cli("qualify", "--help")
    assert h.exit_code == 0 and "'-' for stdout" in " ".join(h.stdout.split())
