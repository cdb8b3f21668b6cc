"""Streamed = in-memory (issue 13): the bounded-memory pass over a file gives the numbers of the
whole-array path, for every estimator, the fit and the PSD, with small chunks whose boundaries
fall at odd offsets and a history small enough that most taus go through the far passes.

Tolerance 1e-9 (the issue's): both paths add the same terms in a different order (per chunk,
per tile, per strip) and integrate with different mean offsets, which costs ~1e-13 relative on
these records (the deviations are sums of 1e5 squared second differences of a phase at most
~1e3 times larger than the differences)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from inertia_cli import api
from inertia_cli.io import read_recording
from inertia_cli.io.stream import ChunkStream, run_pass
from inertia_cli.io.writer import write_hdf5
from inertia_cli.model import Recording
from inertia_cli.noise.allan import compute_allan, compute_allan_streamed
from inertia_cli.noise.allan_engine import AllanEngine, PhaseIntegrator
from inertia_cli.noise.fit_stream import fit_streamed
from inertia_cli.noise.psd import compute_psd, compute_psd_streamed
from inertia_cli.report.json import dumps_json

RTOL = 1e-9
N = 60_007  # odd, prime-ish: chunk and strip boundaries never line up with it
FS = 50.0


@pytest.fixture(scope="module")
def h5(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Recording]:
    """A 6-channel static record (white + random walk + bias, 1 g on z) written in the canonical
    layout; returns its path and the in-memory recording read back from it."""
    rng = np.random.default_rng(20_13)
    names = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")
    ch = {}
    for i, nm in enumerate(names):
        white = rng.normal(size=N) * (2e-6 if nm.startswith("gyro") else 3e-4)
        walk = np.cumsum(rng.normal(size=N)) * (5e-9 if nm.startswith("gyro") else 2e-7)
        ch[nm] = white + walk + (7.3e-5 * (i + 1) if nm.startswith("gyro") else (9.80665 if nm == "accel_z" else 0.0))
    path = tmp_path_factory.mktemp("streamed") / "rec.h5"
    write_hdf5(Recording.from_uniform(ch, FS), path)
    return str(path), read_recording(path)


def _close(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=RTOL, atol=0)


@pytest.mark.parametrize("estimator", ["oadev", "ohdev", "mdev", "adev", "hdev"])
@pytest.mark.parametrize("taus", ["octave", "log:6"])
def test_allan_streamed_file_equals_in_memory(h5, estimator, taus) -> None:
    path, rec = h5
    ref = compute_allan(rec, taus=taus, estimator=estimator, backend="numpy")  # the oracle path
    # 6 channels x 8 B x 6000 points: a history of 3000 points, so every tau with a span
    # d m > 3000 (most of the grid) is finished by the far passes; chunks of 4099 rows
    with ChunkStream(path, chunk_rows=4099) as st:
        got = compute_allan_streamed(st, taus=taus, estimator=estimator, memory_bytes=6 * 8 * 6000)
    assert list(got.channels) == list(ref.channels)
    for nm, r in ref.channels.items():
        g = got.channels[nm]
        _close(g.tau_s, r.tau_s)
        _close(g.dev, r.dev)
        _close(g.dev_lo, r.dev_lo)
        _close(g.dev_hi, r.dev_hi)
        np.testing.assert_array_equal(g.n_terms, r.n_terms)
        np.testing.assert_array_equal(g.alpha, r.alpha)
        assert g.alpha_source == r.alpha_source


def test_far_passes_are_exercised(h5) -> None:
    """The test above is not vacuous: at that budget most taus are far, of each far kind."""
    _, rec = h5
    from inertia_cli.noise.taus import tau_grid

    for est in ("oadev", "mdev", "adev"):
        m = tau_grid("octave", rec.n_samples, FS, est)
        eng = AllanEngine(m, est, rec.n_samples + 1, 6, history_points=3000, id_rows=[], tau0_s=1 / FS)
        assert (~eng.near).sum() >= 4, est


@pytest.mark.parametrize("chunk", [997, 4099, 65_537])
def test_engine_chunk_boundaries_at_odd_offsets(chunk) -> None:
    """Engine driven by hand: ring buffer shifts, checkpoints every 16384 points, strips of odd
    width; the sums equal the whole-array numpy sums for every estimator."""
    from inertia_cli.noise.allan import _sums_numpy, phase_from_rates
    from inertia_cli.noise.taus import tau_grid

    rng = np.random.default_rng(chunk)
    n = 40_009
    y = np.stack([rng.normal(size=n) + 3.0, np.cumsum(rng.normal(size=n)) * 1e-2])
    x = phase_from_rates([y[0], y[1]], 1.0, backend="numpy")
    for est in ("oadev", "ohdev", "mdev", "adev", "hdev"):
        m = np.unique(np.concatenate([tau_grid("log:5", n, 1.0, est), [1, 3, 7777]]))
        ref = _sums_numpy(x, m, est)
        hist = 2_500
        eng = AllanEngine(m, est, n + 1, 2, history_points=hist, id_rows=[], tau0_s=1.0)
        integ = PhaseIntegrator(2, 1.0, y[:, :chunk].mean(axis=1), n + 1, read_rates=lambda s, e: y[:, s:e])
        cap = 2 * hist + 3
        buf = np.empty((2, cap))
        buf[:, 0] = 0.0
        p0, fill = 0, 1
        for s in range(0, n, chunk):
            part = y[:, s : s + chunk]
            pos = 0
            while pos < part.shape[1]:
                if fill == cap:
                    k = eng.history + 1
                    buf[:, :k] = buf[:, fill - k : fill]
                    p0, fill = p0 + fill - k, k
                step = min(part.shape[1] - pos, cap - fill)
                integ.push(np.ascontiguousarray(part[:, pos : pos + step]), buf[:, fill : fill + step])
                fill, pos = fill + step, pos + step
                eng.update(buf, p0, p0 + fill)
        eng.far_pass(integ.window, 2 * 20_000)
        np.testing.assert_allclose(eng.finish()[0], ref, rtol=RTOL)


@pytest.mark.parametrize("segment", [None, 1000, 4097])
def test_psd_streamed_equals_scipy_welch(h5, segment) -> None:
    path, rec = h5
    ref = compute_psd(rec, segment_samples=segment)
    with ChunkStream(path, chunk_rows=3001) as st:
        got = compute_psd_streamed(st, segment_samples=segment)
    assert got.segment_samples == ref.segment_samples
    for nm, r in ref.channels.items():
        _close(got.channels[nm].f_hz, r.f_hz)
        _close(got.channels[nm].psd, r.psd)
        _close(got.channels[nm].slope, r.slope)


def _numbers_equal(a, b, path="") -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _numbers_equal(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (u, v) in enumerate(zip(a, b)):
            _numbers_equal(u, v, f"{path}[{i}]")
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=RTOL, abs=1e-300), path
    else:
        assert a == b, path


@pytest.mark.parametrize("method", ["weighted", "ieee-points"])
def test_fit_streamed_equals_in_memory(h5, method) -> None:
    """The model JSON (coefficients, intervals, statuses, notes, means; the same key order) and
    the diagnostics (ADEV with model CIs, PSD) of the streamed fit equal the in-memory fit's."""
    from inertia_cli.noise.fit import fit_recording

    path, rec = h5
    ref = fit_recording(rec, method=method, diagnostics=True, source=rec.meta.source)
    with ChunkStream(path, chunk_rows=5003) as st:
        got = fit_streamed(st, method=method, diagnostics=True, source=rec.meta.source, memory_bytes=6 * 8 * 8000)
    assert dumps_json(got).count("\n") == dumps_json(ref).count("\n")
    _numbers_equal(json.loads(dumps_json(got)), json.loads(dumps_json(ref)))
    for nm, r in ref.allan.channels.items():
        _close(got.allan.channels[nm].dev, r.dev)
        _close(got.allan.channels[nm].dev_lo, r.dev_lo)
        np.testing.assert_array_equal(got.allan.channels[nm].alpha, r.alpha)
        _close(got.psd[nm][1], ref.psd[nm][1])


def test_api_fit_streamed_with_health_screen_equals_in_memory(h5) -> None:
    """api.fit on the HDF5 path (streamed, the health screen in the same pass) gives the JSON of
    api.fit on the recording (screened in memory), outlier records included."""
    path, rec = h5
    got, ref = api.fit(path), api.fit(rec)
    _numbers_equal(json.loads(dumps_json(got)), json.loads(dumps_json(ref)))
    assert all(ch.fit["outliers"]["policy"] == "keep" for ch in got.model.channels.values())


def test_api_streams_hdf5_and_checks_run(h5, tmp_path) -> None:
    """api.allan on the path (streamed) equals api.allan on the recording; a file the checks
    refuse is still refused (exit 3) on the streamed path."""
    path, rec = h5
    a, b = api.allan(path, taus="log:4"), api.allan(rec, taus="log:4")
    for nm in b.channels:
        _close(a.channels[nm].dev, b.channels[nm].dev)
    bad = dict(rec.channels)
    bad["gyro_y"] = np.full(rec.n_samples, 1e-4)  # stuck channel
    p = tmp_path / "stuck.h5"
    write_hdf5(Recording.from_uniform(bad, FS), p)
    from inertia_cli.errors import InputDataError

    with pytest.raises(InputDataError, match="constant"):
        api.allan(str(p))


def test_chunk_stream_overlap_and_random_access(h5) -> None:
    path, rec = h5

    class Collect:
        def __init__(self) -> None:
            self.starts: list[tuple[int, int, int]] = []

        def update(self, chunk) -> None:
            self.starts.append((chunk.start, chunk.new, chunk.stop))
            np.testing.assert_array_equal(chunk.channels["gyro_z"], rec.channels["gyro_z"][chunk.start : chunk.stop])

        def finish(self, stream) -> None:
            return None

    c = Collect()
    with ChunkStream(path, chunk_rows=7001, overlap=123) as st:
        checks = run_pass(st, [c])
        assert checks.n_samples == rec.n_samples
        np.testing.assert_array_equal(st.read_rates(12_345, 23_456, ["accel_x"])[0], rec.channels["accel_x"][12_345:23_456])
    assert c.starts[0] == (0, 0, 7001) and c.starts[1] == (7001 - 123, 123, 14_002)
    assert c.starts[-1][2] == rec.n_samples
