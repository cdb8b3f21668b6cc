"""Resource bounds of the deviation engine (issue 14 defects 8c and 9, issue 13).

* ``--taus all`` on a long record is refused with exit 4 stating the memory and work.
* Every kernel call does bounded work, so the interpreter sees Ctrl-C / SIGTERM between calls
  (the latency itself is measured by ``benchmarks/interrupt.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from inertia_cli.errors import ExitCode, InsufficientDataError
from inertia_cli.model import Recording
from inertia_cli.noise import allan as A
from inertia_cli.noise import allan_engine as E
from inertia_cli.noise.taus import tau_grid


def test_taus_all_on_1e7_samples_is_refused_with_memory_and_work() -> None:
    n = 10_000_000
    m = np.arange(1, n // 2 + 1, dtype=np.int64)  # what "all" gives for oadev
    with pytest.raises(InsufficientDataError) as exc:
        A.check_tau_count(m, n, 1, "oadev")
    msg = str(exc.value)
    assert exc.value.exit_code == ExitCode.NOT_COMPUTABLE == 4
    assert "5000000 averaging times" in msg and "GB of memory" in msg and "point operations" in msg
    assert "log:N" in msg
    A.check_tau_count(tau_grid("log:100", n, 100.0), n, 6, "oadev")  # a dense log grid passes


def test_cli_taus_all_exit_4(cli, tmp_path, monkeypatch) -> None:
    from inertia_cli.io.writer import write_hdf5

    y = np.random.default_rng(1).normal(size=4000) * 1e-5
    p = tmp_path / "r.h5"
    write_hdf5(Recording.from_uniform({"gyro_x": y}, 10.0), p)
    monkeypatch.setattr(A, "MAX_RESULT_POINTS", 1000)  # 4000 samples -> 2000 taus: "too many"
    r = cli("allan", str(p), "--taus", "all", "--json")
    assert r.exit_code == 4, r.stderr
    assert "averaging times" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("estimator", ["oadev", "mdev", "adev"])
def test_every_kernel_call_is_bounded(estimator, monkeypatch) -> None:
    """With a small WORK_PER_CALL the sums still equal the numpy oracle and no call exceeds it
    (times the tile granularity): the whole-record work is issued in many short calls."""
    from inertia_cli.noise import allan_kernels as ak

    work: list[int] = []
    for name, at in (("range_sums", 4), ("strided_range_sums", 4), ("modified_range", 3)):
        real = getattr(ak, name)

        def spy(*args, _real=real, _at=at):  # type: ignore[no-untyped-def]
            lo, hi = args[_at], args[_at + 1]
            work.append(int(np.sum(np.maximum(hi - lo, 0))))
            return _real(*args)

        monkeypatch.setattr(ak, name, spy)
    monkeypatch.setattr(E, "WORK_PER_CALL", 1 << 16)
    rng = np.random.default_rng(3)
    y = rng.normal(size=200_003)
    m = tau_grid("log:4", y.size, 1.0, estimator)
    x = A.phase_from_rates([y], 1.0, backend="numpy")
    got = A._sums_numba(x, m, estimator)
    np.testing.assert_allclose(got, A._sums_numpy(x, m, estimator), rtol=1e-9)
    assert len(work) >= 3
    assert max(work) <= m.size * ((1 << 14) + 65536)  # per call: a piece (+ one mdev block), not the record
