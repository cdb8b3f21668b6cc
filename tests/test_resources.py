"""Resource bounds (issue 14, defect 11): absurd sizes are refused before any work, with the estimate.

`align --runs 10000000` grew to 3.5 GB after 45 s and 6 GB after 400 s; `align --sample-rate-hz 1e9`,
a spec with `alignment.runs = 1e7` and `fit --n-boot 1e8` kept growing too. Each is now refused
up front (exit 4 with the estimated memory, what is available and what would fit; exit 2 for
--n-boot, bounded by statistics).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from inertia_cli import resources
from inertia_cli.errors import ResourceError

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "recordings"
REC = FIXTURES / "static_imu.h5"


def _no_work(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    def boom(*args, **kwargs):
        raise AssertionError("the work started although it cannot fit in memory")

    monkeypatch.setattr("inertia_cli.io.read_recording", boom)


def test_align_ten_million_runs_is_refused_at_once_in_little_memory() -> None:
    # run as a user would, measuring the peak memory of the whole process
    # (VmHWM, not ru_maxrss: Linux carries ru_maxrss over from the forked pytest process through exec)
    if not Path("/proc/self/status").exists():
        pytest.skip("needs /proc/self/status for the peak memory")
    code = ("import re\nfrom inertia_cli.cli import main\n"
            "rc = main(['align', '--runs', '10000000', '-q'])\n"
            "hwm = re.search(r'VmHWM:\\s+(\\d+) kB', open('/proc/self/status').read()).group(1)\n"
            "print(rc, hwm)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    rc, peak_kb = (int(x) for x in r.stdout.split())
    assert rc == 4, r.stderr
    assert "alignment simulation of 10,000,000 runs of 9,001 steps" in r.stderr
    assert "needs an estimated" in r.stderr and "is available: at most about" in r.stderr
    assert peak_kb < 400_000  # refused from the estimate: nothing was allocated (it was 3.5 GB after 45 s)


def test_align_at_one_gigahertz_is_refused(cli) -> None:
    r = cli("align", "--sample-rate-hz", "1e9", "-q")
    assert r.exit_code == 4, r.stderr
    assert "900,000,000,001 steps" in r.stderr and "not even one run fits; lower the simulation rate" in r.stderr


def test_spec_with_ten_million_runs_is_refused_before_any_sensor(cli, tmp_path, monkeypatch) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text("[gyro]\nN_max_deg_rt_h = 1\n[alignment]\nruns = 1e7\nheading_std_deg_max = 1\n")
    r = cli("qualify", REC, "--spec", spec, "-q", "--workers", "1")  # a float: the spec refuses it
    assert r.exit_code == 3 and "alignment.runs must be a positive integer, got 10000000.0" in r.stderr
    spec.write_text("[gyro]\nN_max_deg_rt_h = 1\n[alignment]\nruns = 10000000\nheading_std_deg_max = 1\n")
    _no_work(monkeypatch)
    r = cli("qualify", REC, "--spec", spec, "-q", "--workers", "1")
    assert r.exit_code == 4 and "10,000,000 runs" in r.stderr and "needs an estimated" in r.stderr, r.stderr


def test_predict_ten_million_runs_is_refused_before_reading(cli, tmp_path, monkeypatch) -> None:
    _no_work(monkeypatch)
    r = cli("predict", REC, "-o", tmp_path / "pred", "--runs", "10000000", "-q")
    assert r.exit_code == 4 and "10,000,000 runs" in r.stderr, r.stderr
    assert not (tmp_path / "pred").exists()


def test_fit_hundred_million_bootstrap_replicates_is_a_usage_error(cli, monkeypatch) -> None:
    _no_work(monkeypatch)
    r = cli("fit", REC, "--ci", "bootstrap", "--n-boot", "1e8", "-q")
    assert r.exit_code == 2  # not an integer for the option parser
    r = cli("fit", REC, "--ci", "bootstrap", "--n-boot", "100000000", "-q")
    assert r.exit_code == 2 and "100,000,000 replicates; expected at most 1,000,000" in r.stderr, r.stderr


def test_synth_of_an_absurd_length_is_refused(cli, tmp_path) -> None:
    r = cli("synth", "--color", "white", "--level", "1", "--rate", "1e6", "--duration", "1e9", "-o",
            tmp_path / "s.h5", "-q")
    assert r.exit_code == 4 and "needs an estimated 154 PB" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_check_memory_arithmetic_and_message(monkeypatch) -> None:
    monkeypatch.setattr(resources, "available_memory_bytes", lambda: 10_000)
    # budget 0.8 * 10 kB = 8 kB: 100 B fixed + 10 B per run leaves room for 790 runs
    resources.check_memory("job", per_item_bytes=10, items=790, item="run", fixed_bytes=100)
    with pytest.raises(ResourceError, match=r"job: needs an estimated 8.11 kB .*10 kB is available: "
                                            r"at most about 790 runs fit; lower the number of runs"):
        resources.check_memory("job", per_item_bytes=10, items=801, item="run", fixed_bytes=100)
    with pytest.raises(ResourceError, match="not even one run fits; shorter"):
        resources.check_memory("job", per_item_bytes=10, items=1, item="run", fixed_bytes=9_000, remedy="shorter")
    monkeypatch.setattr(resources, "available_memory_bytes", lambda: None)  # unknown: no check
    resources.check_memory("job", per_item_bytes=1e30, items=1, item="run")


def test_available_memory_is_known_here() -> None:
    avail = resources.available_memory_bytes()
    if sys.platform.startswith("linux"):
        assert avail is not None and 0 < avail < 1 << 50
    assert resources.format_bytes(2.24e11) == "224 GB" and resources.format_bytes(512) == "512 B"
