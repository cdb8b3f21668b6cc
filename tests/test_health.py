"""The recording health screen (:mod:`inertia_cli.health`) against synthetic truth.

Channels are synthesized with :mod:`inertia_cli.noise.synth` (white, flicker, rate random walk)
and then given known defects: spikes, a bias step, a noise level that doubles, stuck runs,
quantization, tones, wrong units. Tolerances are stated where they are used.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from inertia_cli.health import (
    ALPHA,
    BLOCK_SAMPLES,
    FRAME_SAMPLES,
    N_SEGMENTS,
    STATIONARITY_MIN_BLOCKS,
    STATIONARITY_MIN_CLUSTERS,
    STEP_MIN_WINDOWS,
    HealthScreen,
    remove_outliers,
    screen_recording,
)
from inertia_cli.io.columns import resolve_unit
from inertia_cli.model import Recording
from inertia_cli.noise.model import NoiseModel
from inertia_cli.noise.synth import synthesize_channel
from inertia_cli.units import DEG_TO_RAD

FS = 100.0
N_2H = int(2 * 3600 * FS)
N_WHITE = 1e-4  # rad/s/sqrt(Hz): per-sample sigma 1e-3 rad/s at 100 Hz
SIGMA = N_WHITE * math.sqrt(FS)
#: rate random walk with the ADEV minimum at 100 s (sqrt(3) N / K = tau_min)
K_RW = math.sqrt(3.0) * N_WHITE / 100.0


def _white_rw(seed: int, n: int = N_2H) -> np.ndarray:
    ch = NoiseModel.from_coefficients("gyro", N=N_WHITE, K=K_RW)["gyro_x"]
    return synthesize_channel(ch, n, FS, rng=np.random.default_rng(seed)) + 2e-4


def _screen(x: np.ndarray, name: str = "gyro_x", **kw):  # type: ignore[no-untyped-def]
    return screen_recording(Recording.from_uniform({name: x}, FS), **kw).channels[name]


# -----------------------------------------------------------------------------------------
# acceptance (issue 11): 2 h at 100 Hz, white plus random walk
# -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_clean_channel_has_nothing(seed: int) -> None:
    h = _screen(_white_rw(seed))
    # family-wise rate ALPHA per check: on a clean channel nothing is expected; the issue allows
    # at most 2 false outliers
    assert h.outliers <= 2
    assert len(h.steps) == 0
    assert h.stationary and len(h.stationarity) >= 2  # one sample and >= 1 block tau tested
    assert h.runs == ()
    # the robust sigma is the white sigma: MAD over 2.56 s blocks sees no random walk; the block
    # median from 64 samples adds 1.2533^2/64 = 2.5 % variance, i.e. +1.2 % in sigma
    assert h.noise_sigma == pytest.approx(SIGMA * 1.012, rel=0.01)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fifty_spikes_of_forty_sigma(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    x = _white_rw(seed)
    where = np.sort(rng.choice(N_2H, 50, replace=False))
    x[where] += 40 * SIGMA * rng.choice([-1.0, 1.0], 50)
    h = _screen(x)
    assert 45 <= h.outliers <= 60  # the band; isolated 40 sigma spikes are all far above 5.8
    assert set(where) <= set(h.outlier_index.tolist())
    for o in h.worst_outliers:  # located by time, with the size they were given: 40 sigma plus the
        # sample's own noise (the 10 largest of 50 normals: up to ~+3 sigma) and a 2 % scale error
        assert o.index in where and o.time_s == pytest.approx(o.index / FS)
        assert 37.0 <= abs(o.z) <= 44.0
    assert len(h.steps) == 0 and h.stationary  # spikes are cleaned before the block statistics


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_bias_step_of_a_third_sigma(seed: int) -> None:
    x = _white_rw(seed)
    x[N_2H // 3:] += 0.3 * SIGMA
    h = _screen(x)
    assert len(h.steps) == 1 and h.outliers <= 2
    s = h.steps[0]
    # located to within one window of the step's scale (the boundary grid is one block)
    assert abs(s.index - N_2H // 3) <= max(BLOCK_SAMPLES, s.window_s * FS)
    # its size: sd of a difference of two window means is sqrt(2) ADEV(window) (< 10 % of the
    # step here: z > 10), so 30 % is more than three sd
    assert s.size == pytest.approx(0.3 * SIGMA, rel=0.3) and s.z > 10
    assert h.stationary  # the step is taken out before the segments are compared


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_noise_doubling_halfway_is_not_stationary(seed: int) -> None:
    x = _white_rw(seed)
    extra = synthesize_channel(NoiseModel.from_coefficients("gyro", N=math.sqrt(3.0) * N_WHITE)["gyro_x"],
                               N_2H, FS, rng=np.random.default_rng(50 + seed))
    x[N_2H // 2:] += extra[N_2H // 2:]  # white sigma 1 -> 2
    h = _screen(x)
    assert not h.stationary
    one = h.stationarity[0]
    assert one.tau_s == pytest.approx(1 / FS) and one.flagged
    assert one.adev_ratio == pytest.approx(2.0, rel=0.05)  # segment ADEVs 1 and 2 at one sample
    # a noise level that changes makes neither outliers nor steps
    assert h.outliers <= 2 and len(h.steps) == 0


# -----------------------------------------------------------------------------------------
# no wolf: quantization, tones, sub-LSB signals
# -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("lsb_per_sigma", [1 / 8, 1.0])  # ADIS16405 gyro (0.05 deg/s vs 0.4) and accel (~1 LSB)
def test_quantized_channel(lsb_per_sigma: float) -> None:
    lsb = lsb_per_sigma * SIGMA
    x = np.round(_white_rw(4) / lsb) * lsb
    h = _screen(x)
    assert h.outliers == 0 and len(h.steps) == 0 and h.stationary and h.runs == ()
    # the MAD is interpolated within its level: the robust sigma is that of the rounded signal,
    # sqrt(1 + lsb^2/12) sigma (Sheppard), plus the 1.2 % of the block median's own error
    expect = SIGMA * math.sqrt(1 + lsb_per_sigma**2 / 12) * 1.012
    assert h.noise_sigma == pytest.approx(expect, rel=0.03 if lsb_per_sigma < 1 else 0.08)


def test_signal_below_one_lsb_is_not_outliers_or_stuck() -> None:
    rng = np.random.default_rng(5)
    x = np.round(0.2 * rng.standard_normal(200_000)) * 1e-3  # mostly one level, a few toggles
    h = _screen(x)
    assert h.outliers == 0 and h.runs == ()


@pytest.mark.parametrize(("f_hz", "amp_sigma"), [(20.0, 2.0), (0.565, 3.0)])
def test_tones_are_not_defects(f_hz: float, amp_sigma: float) -> None:
    t = np.arange(N_2H) / FS
    x = _white_rw(6) + amp_sigma * SIGMA * np.sin(2 * np.pi * f_hz * t + 0.3)
    h = _screen(x)
    assert h.outliers == 0 and len(h.steps) == 0 and h.stationary


# -----------------------------------------------------------------------------------------
# stuck and clipped runs
# -----------------------------------------------------------------------------------------


def test_stuck_and_clipped_runs() -> None:
    rng = np.random.default_rng(7)
    x = np.round(rng.standard_normal(400_000) * 8) / 8  # quantized, 8 LSB per sigma
    x[100_000:100_300] = x[99_999]  # a logger freeze: 301 identical samples
    x[250_000:250_040] = x.max()  # 40 samples at the channel's largest value
    h = _screen(x, "accel_x")
    kinds = {(r.kind, r.index, r.n_samples) for r in h.runs}
    assert ("stuck", 99_999, 301) in kinds
    assert any(k == "clipped" and i == 250_000 and n >= 40 for k, i, n in kinds)
    assert len(h.runs) == 2
    # runs of chance: with P(repeat) ~ 5 % here, the threshold is a handful of samples
    assert h.run_min_samples is not None and h.run_min_samples <= 15


# -----------------------------------------------------------------------------------------
# gyro units at rest
# -----------------------------------------------------------------------------------------


def _gyro_triad(scale: float) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(8)
    bias_deg_s = np.array([0.38, -0.44, -0.27])  # the ADIS16405 biases, deg/s
    return {f"gyro_{a}": (b + 0.4 * rng.standard_normal(200_000)) * scale for a, b in zip("xyz", bias_deg_s)}


@pytest.mark.parametrize(("declared", "scale", "bad"), [("deg/s", DEG_TO_RAD, False), ("rad/s", 1.0, True)])
def test_deg_s_read_as_rad_s_is_named(declared: str, scale: float, bad: bool) -> None:
    chans = _gyro_triad(scale)  # deg/s numbers; scale 1 is what reading them as rad/s gives
    units = {n: resolve_unit(n, declared, where="test") for n in chans}
    scr = HealthScreen(list(chans), FS, declared_units=units)
    scr.update(np.arange(200_000) / FS, chans)
    res = scr.finish()
    found = [f for f in res.findings if f.check == "units"]
    if not bad:
        assert found == [] and res.verdict == "ok"
        return
    assert res.verdict == "bad" and len(found) == 1
    assert "look like deg/s, not rad/s" in found[0].message and "--gyro-unit deg/s" in found[0].message


# -----------------------------------------------------------------------------------------
# streaming: chunking, merging, memory
# -----------------------------------------------------------------------------------------


def test_result_does_not_depend_on_the_chunks() -> None:
    rng = np.random.default_rng(9)
    n = 3 * FRAME_SAMPLES + 12_345
    x = _white_rw(9, n)
    x[rng.choice(n, 20, replace=False)] += 30 * SIGMA
    x[n // 2:] += 0.5 * SIGMA
    t = np.arange(n) / FS
    results = []
    for chunk in (n, 1000, 65_536 + 7):
        scr = HealthScreen(["gyro_x"], FS)
        for i in range(0, n, chunk):
            scr.update(t[i:i + chunk], {"gyro_x": x[i:i + chunk]})
        results.append(scr.finish().channels["gyro_x"])
    a = results[0]
    for b in results[1:]:
        assert np.array_equal(a.outlier_index, b.outlier_index)
        assert a.steps == b.steps and a.stationarity == b.stationarity and a.noise_sigma == b.noise_sigma
    assert a.outliers == 20 and len(a.steps) == 1
    # 110,649 samples: the stationarity test runs on the 16-sample sub-blocks (the same whatever
    # the chunks), with the step taken out of them: stationary at 1, 16, 64 samples (256 needs
    # 16 x 32 x 256 = 131,072)
    assert a.stationary and [round(s.tau_s * FS) for s in a.stationarity] == [1, 16, 64]


def test_block_merging_keeps_memory_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    import inertia_cli.health as health

    monkeypatch.setattr(health.blocks, "MAX_BLOCKS", 256)  # 2812 blocks of 256 samples -> merged 4 times
    x = _white_rw(10)
    x[N_2H // 3:] += 0.3 * SIGMA
    h = _screen(x)
    ch = health.HealthScreen(["gyro_x"], FS)
    ch.update(np.arange(N_2H) / FS, {"gyro_x": x})
    blocks = ch._ch["gyro_x"].blocks
    ch.finish()
    assert blocks.n <= 256 and blocks.level >= 3
    tab = blocks.table()
    size = BLOCK_SAMPLES << blocks.level
    # every merged block holds the exact sums of its samples (cleaned samples: none here)
    k = tab.shape[0] // 2
    assert tab[k, 0] == pytest.approx(x[k * size:(k + 1) * size].sum(), rel=1e-12)
    # and the within-block sums of squared differences at 16 and 64 samples, with their counts
    base = x[k * size:(k + 1) * size].reshape(-1, BLOCK_SAMPLES)
    _, s16, s64 = health.blocks.within_block_sums(base)
    assert tab[k, 3:7] == pytest.approx([s16.sum(), 15 * base.shape[0], s64.sum(), 9 * base.shape[0]], rel=1e-12)
    assert len(h.steps) == 1 and abs(h.steps[0].index - N_2H // 3) <= h.steps[0].window_s * FS
    assert h.stationary


def test_within_block_sums_by_hand() -> None:
    from inertia_cli.health.blocks import within_block_sums

    b = np.random.default_rng(2).standard_normal((3, BLOCK_SAMPLES)) + 5.0
    total, s16, s64 = within_block_sums(b)
    m = b.reshape(3, 16, 16).mean(axis=2)  # 16-sample means
    w = np.array([[m[i, k:k + 4].mean() for k in range(13)] for i in range(3)])  # overlapping 64-sample means
    assert total == pytest.approx(b.sum(axis=1), rel=1e-13)
    assert s16 == pytest.approx(((m[:, 1:] - m[:, :-1]) ** 2).sum(axis=1), rel=1e-12)  # 15 adjacent pairs
    assert s64 == pytest.approx(((w[:, 4:] - w[:, :-4]) ** 2).sum(axis=1), rel=1e-12)  # 9 pairs one window apart


def test_short_records() -> None:
    rng = np.random.default_rng(11)
    for n in (100, 255, 1000, 8191, 8192, 16_383, 16_384, 40_000):
        x = rng.standard_normal(n) * 1e-3
        x[n // 2] += 0.1  # 100 sigma
        h = _screen(x)
        assert h.outliers == 1 and h.outlier_index[0] == n // 2
        assert h.steps == () and h.stationary
        # the step test needs 64 blocks of 256 samples; the stationarity test 16 half segments
        # of 2 blocks of 256 samples, 32 clusters of the 16-sample tau (docs/health.md)
        assert h.steps_tested == (n >= STEP_MIN_WINDOWS * BLOCK_SAMPLES)
        assert h.stationarity_tested == (n >= 2 * N_SEGMENTS * STATIONARITY_MIN_BLOCKS * BLOCK_SAMPLES)
        assert h.to_dict()["steps_tested"] == h.steps_tested


# -----------------------------------------------------------------------------------------
# stationarity on records of a few ten-thousand samples (review finding 7): 16-sample blocks
# -----------------------------------------------------------------------------------------

FS10 = 10.0


def _white_rw_10hz(seed: int, n: int) -> np.ndarray:
    ch = NoiseModel.from_coefficients("gyro", N=N_WHITE, K=math.sqrt(3.0) * N_WHITE / 100.0)["gyro_x"]
    return synthesize_channel(ch, n, FS10, rng=np.random.default_rng(seed))


@pytest.mark.parametrize("n", [8192, 36_000])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_noise_doubling_halfway_found_in_short_records(n: int, seed: int) -> None:
    """The issue's case at 1 h at 10 Hz (the README example) and at the shortest record tested:
    clean -> stationary with the taus 1, 16 (, 64) samples; white sigma 1 -> 2 halfway -> not
    stationary, at one sample with ADEV ratio 2 (within its statistical error: each half
    segment's one-sample ADEV from n / 16 samples, +/- 1 / sqrt(n / 16) ~ 4 % at 8192)."""
    x = _white_rw_10hz(seed, n)
    clean = screen_recording(Recording.from_uniform({"gyro_x": x}, FS10)).channels["gyro_x"]
    taus = [1, 16] + ([64] if n >= 2 * N_SEGMENTS * STATIONARITY_MIN_CLUSTERS * 64 else [])
    assert [round(t.tau_s * FS10) for t in clean.stationarity] == taus
    assert clean.stationary and clean.outliers <= 2 and clean.steps == ()
    extra = synthesize_channel(NoiseModel.from_coefficients("gyro", N=math.sqrt(3.0) * N_WHITE)["gyro_x"],
                               n, FS10, rng=np.random.default_rng(50 + seed))
    x[n // 2:] += extra[n // 2:]
    h = screen_recording(Recording.from_uniform({"gyro_x": x}, FS10)).channels["gyro_x"]
    assert not h.stationary
    one = h.stationarity[0]
    assert one.tau_s == pytest.approx(1 / FS10) and one.flagged
    assert one.adev_ratio == pytest.approx(2.0, rel=0.15)
    assert len(h.steps) == 0
    if n > FRAME_SAMPLES:
        # (at 8192 samples the record is one outlier frame whose blocks are half quiet, half
        # noisy: the outlier test's relative block level then sits between the two and gives
        # about one false outlier per record, 0-3 over 20 seeds; at 36,000 none over 20)
        assert h.outliers == 0


@pytest.mark.slow
def test_false_alarms_over_100_clean_channels_of_1h_at_10hz() -> None:
    """As the 100-channel check below, on 36,000-sample channels (where the stationarity test
    works on 16-sample blocks): at most 2 flagged by any check, 4 ALPHA = 2 % expected at most.
    (Over 10,000 such channels, benchmarks/health.py --false-alarms 2000 --samples 36000:
    0.4 % non-stationary, 0.8 % by any check.)"""
    flagged = []
    for k, model in enumerate(_clean_kinds().values()):
        for r in range(25):
            x = synthesize_channel(model, 36_000, FS10, rng=np.random.default_rng([2027, k, r])) + 3e-3
            if k == 3:
                x = np.round(x / (SIGMA / 8)) * (SIGMA / 8)
            h = screen_recording(Recording.from_uniform({"gyro_x": x}, FS10)).channels["gyro_x"]
            assert h.stationarity_tested
            if h.outliers or h.steps or not h.stationary or h.runs:
                flagged.append((k, r))
    assert len(flagged) <= 2, flagged


def _clean_kinds() -> dict:
    return {
        "white": NoiseModel.from_coefficients("gyro", N=N_WHITE)["gyro_x"],
        "flicker": NoiseModel.from_coefficients("gyro", N=N_WHITE, B=N_WHITE / math.sqrt(30))["gyro_x"],
        "rw": NoiseModel.from_coefficients("gyro", N=N_WHITE, K=math.sqrt(3) * N_WHITE / 30)["gyro_x"],
        "quantized": NoiseModel.from_coefficients("gyro", N=N_WHITE, B=N_WHITE / 10)["gyro_x"],
    }


# -----------------------------------------------------------------------------------------
# removing outliers; the fit acceptance
# -----------------------------------------------------------------------------------------


def test_remove_outliers_interpolates_only_the_flagged() -> None:
    x = _white_rw(12, 100_000)
    x[[500, 501, 70_000]] += 50 * SIGMA
    rec = Recording.from_uniform({"gyro_x": x}, FS)
    health = screen_recording(rec)
    clean, counts = remove_outliers(rec, health)
    y = clean.channels["gyro_x"]
    assert counts == {"gyro_x": 3}
    assert y[70_000] == pytest.approx(0.5 * (x[69_999] + x[70_001]))
    assert y[500] == pytest.approx(x[499] + (x[502] - x[499]) / 3)  # a run of two: linear between neighbours
    keep = np.ones(x.size, dtype=bool)
    keep[[500, 501, 70_000]] = False
    assert np.array_equal(y[keep], x[keep])


def test_fit_with_outliers_removed_recovers_n(recwarn: pytest.WarningsRecorder) -> None:
    from inertia_cli import api

    rng = np.random.default_rng(13)
    x = _white_rw(13)
    where = rng.choice(N_2H, 50, replace=False)
    x[where] += 40 * SIGMA * rng.choice([-1.0, 1.0], 50)
    rec = Recording.from_uniform({"gyro_x": x}, FS)
    kept = api.fit(rec, outliers="keep").model["gyro_x"]
    removed = api.fit(rec, outliers="remove").model["gyro_x"]
    # 50 spikes of 40 sigma add 50 * 1600 / 720000 = 11 % to the white variance (+5.4 % in N);
    # removed, N is back within its statistical error (0.1 % at 720000 samples): 3 % is the issue's
    assert removed.value("N") == pytest.approx(N_WHITE, rel=0.03)
    assert kept.value("N") > 1.04 * N_WHITE
    assert removed.fit["outliers"] == {"policy": "remove", "found": 50, "removed": 50}
    assert kept.fit["outliers"] == {"policy": "keep", "found": 50, "removed": 0}
    msgs = [str(w.message) for w in recwarn]
    assert any("50 outlier(s) kept in the fit" in m for m in msgs)
    assert any("replaced by linear interpolation" in m for m in msgs)


# -----------------------------------------------------------------------------------------
# false alarms over 100 clean channels (issue 11 acceptance; ~30 s)
# -----------------------------------------------------------------------------------------


@pytest.mark.slow
def test_false_alarms_over_100_clean_channels() -> None:
    """25 channels each of white, white + flicker, white + random walk, and white + flicker
    quantized like a MEMS ADC (8 LSB per sigma): at most 2 % (2 channels) flagged by any check.
    Each of the four checks holds ALPHA = 0.5 % per channel, so the expected count is at most 2."""
    kinds = _clean_kinds()
    flagged = []
    for k, (kind, model) in enumerate(kinds.items()):
        for r in range(25):
            x = synthesize_channel(model, N_2H, FS, rng=np.random.default_rng([2026, k, r])) + 3e-3
            if kind == "quantized":
                x = np.round(x / (SIGMA / 8)) * (SIGMA / 8)
            h = _screen(x)
            if h.outliers or h.steps or not h.stationary or h.runs:
                flagged.append((kind, r))
    assert 4 * ALPHA * 100 == pytest.approx(2.0)
    assert len(flagged) <= 2, flagged


# -----------------------------------------------------------------------------------------
# real data: ADIS16405 units 2 and 3 (skipped without ../shared)
# -----------------------------------------------------------------------------------------

_ADIS_COLUMNS = "gyro_x=gx_deg_s,gyro_y=gy_deg_s,gyro_z=gz_deg_s,accel_x=ax_g,accel_y=ay_g,accel_z=az_g"


@pytest.mark.slow
@pytest.mark.parametrize("unit", [2, 3])
def test_adis16405_no_wolf_on_quantization_or_tones(shared_dir, unit: int) -> None:  # type: ignore[no-untyped-def]
    from inertia_cli import api

    path = shared_dir / "data" / "real" / f"adis16405_imu{unit}.csv.gz"
    if not path.exists():
        pytest.skip(f"{path} is not available")
    s = api.info(path, columns=_ADIS_COLUMNS, gyro_unit="deg/s", accel_unit="g")
    h = s.health
    # gyros: quantized (0.05 deg/s LSB, sigma ~0.4 deg/s), filtered, gz with its 20 Hz hump:
    # nothing at all
    for g in ("gyro_x", "gyro_y", "gyro_z"):
        c = h.channels[g]
        assert c.outliers == 0 and c.steps == () and c.stationary and c.runs == ()
    # accelerometers (~1 LSB per sigma, 0.565 Hz line): no unit problem, no stuck or clipped
    # runs, stationary; what they do show (heavy-tailed upward excursions of 6-9 sigma and mg
    # bias jumps of 6-10 sd) is real, not an artefact of quantization or lines (see
    # test_quantized_channel and test_tones_are_not_defects)
    assert all(c.stationary and c.runs == () for c in h.channels.values())
    assert h.verdict == "warning" and not [f for f in h.findings if f.check == "units"]
    # read as rad/s (the deg/s-as-rad/s slip): warned, naming deg/s
    with pytest.warns(Warning, match="look like deg/s, not rad/s"):
        s2 = api.info(path, columns=_ADIS_COLUMNS, gyro_unit="rad/s", accel_unit="g")
    assert s2.health.verdict == "bad"
    assert "look like deg/s, not rad/s" in [f for f in s2.health.findings if f.check == "units"][0].message
