"""Synthesis: the overlapping ADEV of synthesized noise matches the closed form.

Oracle: ``allantools.oadev(..., data_type='freq')`` (an independent implementation) with
chi-square confidence intervals from Greenhall's EDF (``allantools.edf_greenhall``). Each
point is tested at the 99.9 % two-sided level, so a correct generator fails a given case with
probability < 1 % whatever the seed; at tau = 1/fs the interval is a few tenths of a percent
wide, so a wrong scale (sqrt(2), sqrt(3), a per-sample sigma reused at another rate, the 1.5x
short-tau excess of a point-sampled random walk) fails every time.
"""

from __future__ import annotations

import math

import allantools
import numpy as np
import pytest
from scipy.stats import chi2

from inertia_cli.errors import InputDataError, UsageError
from inertia_cli.noise.model import FLICKER_AVAR_FACTOR, ChannelNoise, GaussMarkov, NoiseModel, Term
from inertia_cli.noise.synth import (
    COLORS,
    DEFAULT_LAT_RAD,
    color_coefficients,
    color_noise,
    expected_avar,
    expected_color_avar,
    static_signal,
    synthesize_channel,
    synthesize_recording,
)

FS = 100.0
N_SAMPLES = 1 << 18
M = np.array([1, 2, 4, 16, 64, 256, 1024, 4096, 16384])  # tau = 0.01 ... 164 s = T/16
_ALPHA = {"Q": 2, "N": 0, "B": -1, "K": -2, "R": -2}


def _oadev(y: np.ndarray, m: np.ndarray, fs: float = FS) -> np.ndarray:
    taus, dev, _, _ = allantools.oadev(y, rate=fs, data_type="freq", taus=m / fs)
    assert np.allclose(taus * fs, m)
    return np.asarray(dev)


def _alpha_of(ch: ChannelNoise, tau_s: float) -> int:
    """Power-law alpha of the term that dominates the model AVAR at tau (for the EDF)."""
    comp = {k: float(v) for k, v in ch.avar_components(tau_s).items()}
    name = max(comp, key=comp.get)
    if name.startswith("GM"):
        gm = ch.gauss_markov[int(name[2:]) - 1]
        return -2 if tau_s < 3.0 * gm.tau_c_s else 0
    return _ALPHA[name]


def _assert_in_ci(dev: np.ndarray, truth: np.ndarray, m: np.ndarray, alphas, n: int, level: float = 0.999) -> None:
    for d, t, mm, a in zip(dev, truth, m, alphas):
        edf = allantools.edf_greenhall(alpha=a, d=2, m=int(mm), N=n + 1, overlapping=True, modified=False)
        lo = d * math.sqrt(edf / chi2.ppf(0.5 + level / 2, edf))
        hi = d * math.sqrt(edf / chi2.ppf(0.5 - level / 2, edf))
        assert lo <= t <= hi, f"m={mm}: truth {t:.6g} outside [{lo:.6g}, {hi:.6g}] (dev {d:.6g}, edf {edf:.3g})"


CASES = {
    "Q": ChannelNoise("gyro", {"Q": Term(2e-6)}),
    "N": ChannelNoise("gyro", {"N": Term(1e-4)}),
    "B": ChannelNoise("gyro", {"B": Term(3e-5)}),
    "K": ChannelNoise("gyro", {"K": Term(2e-6)}),
    "GM": ChannelNoise("accel", {}, (GaussMarkov(5e-4, 2.0),)),
    # every term visible somewhere on the grid: Q below 0.03 s, N to ~3 s, B ~3-60 s, K beyond
    "all": ChannelNoise(
        "gyro",
        {"Q": Term(2e-6), "N": Term(1e-4), "B": Term(3e-5), "K": Term(1e-6), "R": Term(1e-9)},
        (GaussMarkov(2e-5, 0.5),),
        bias=1e-3,
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_adev_matches_closed_form(case: str) -> None:
    ch = CASES[case]
    rng = np.random.default_rng(1000 + list(CASES).index(case))
    y = synthesize_channel(ch, N_SAMPLES, FS, rng=rng)
    assert y.shape == (N_SAMPLES,) and y.dtype == np.float64
    dev = _oadev(y, M)
    truth = ch.adev(M / FS)
    _assert_in_ci(dev, truth, M, [_alpha_of(ch, m / FS) for m in M], N_SAMPLES)


def test_rate_ramp_is_exact() -> None:
    ch = ChannelNoise("gyro", {"R": Term(1e-6)})
    y = synthesize_channel(ch, 1 << 14, FS, rng=np.random.default_rng(1))
    m = np.array([1, 10, 100, 1000])
    np.testing.assert_allclose(_oadev(y, m), ch.adev(m / FS), rtol=1e-6)
    assert y[0] == pytest.approx(1e-6 * 0.5 / FS)  # sample average of R t over the first interval


def test_bias_and_include_bias() -> None:
    ch = ChannelNoise("accel", {"N": Term(1e-4)}, bias=0.02)
    a = synthesize_channel(ch, 4096, FS, rng=np.random.default_rng(5))
    b = synthesize_channel(ch, 4096, FS, rng=np.random.default_rng(5), include_bias=False)
    np.testing.assert_allclose(a - b, 0.02, rtol=1e-12)


def test_flicker_plateau_of_the_generator_is_exact() -> None:
    """Exact expected ADEV of the flicker generator / (0.6643 B), from its spectrum."""
    ch = ChannelNoise("gyro", {"B": Term(1.0)})
    n = 1 << 16
    m = np.array([1, 2, 3, 10, 100, n // 100, n // 20, n // 10, n // 4])
    ratio = np.sqrt(expected_avar(ch, m, n, FS) / FLICKER_AVAR_FACTOR)
    np.testing.assert_allclose(ratio[:6], 1.0, atol=2e-5)  # tau <= T/100
    assert 0.9994 < ratio[6] < 1.0 and 0.998 < ratio[7] < 1.0 and 0.988 < ratio[8] < 1.0


def test_flicker_monte_carlo_plateau_with_n_series() -> None:
    """16 independent series in one call: mean AVAR at the plateau within 2.5 sigma of 0.4413 B^2."""
    ch = ChannelNoise("gyro", {"B": Term(1e-5)})
    ys = synthesize_channel(ch, 1 << 16, FS, rng=np.random.default_rng(77), n_series=16)
    assert ys.shape == (16, 1 << 16)
    m = np.array([8, 64, 512, 4096])
    avars = np.array([_oadev(y, m) ** 2 for y in ys])
    truth = FLICKER_AVAR_FACTOR * 1e-10
    for j, mm in enumerate(m):
        edf = allantools.edf_greenhall(alpha=-1, d=2, m=int(mm), N=(1 << 16) + 1, overlapping=True)
        sd_mean = truth * math.sqrt(2.0 / edf) / 4.0  # std of the mean of 16 chi2/edf variables
        assert abs(avars[:, j].mean() - truth) < 2.5 * sd_mean, mm


def test_n_series_independent_and_reproducible() -> None:
    ch = NoiseModel.from_coefficients("gyro", N=1e-4, B=1e-5, K=1e-7)["gyro_x"]
    a = synthesize_channel(ch, 1 << 15, FS, rng=np.random.default_rng(9), n_series=4)
    b = synthesize_channel(ch, 1 << 15, FS, rng=np.random.default_rng(9), n_series=4)
    np.testing.assert_array_equal(a, b)
    c = synthesize_channel(ch, 1 << 15, FS, rng=np.random.default_rng(10), n_series=4)
    assert not np.allclose(a, c)
    # rows are independent: correlation of the white-dominated increments ~ N(0, 1/n)
    d = np.diff(a, axis=1)
    r = np.corrcoef(d)
    off = r[~np.eye(4, dtype=bool)]
    assert np.all(np.abs(off) < 4.5 / math.sqrt(d.shape[1]))


def test_argument_checks() -> None:
    ch = ChannelNoise("gyro", {"N": Term(1.0)})
    rng = np.random.default_rng(0)
    with pytest.raises(UsageError, match="n_samples"):
        synthesize_channel(ch, 1, FS, rng=rng)
    with pytest.raises(UsageError, match="sample_rate_hz"):
        synthesize_channel(ch, 10, -1.0, rng=rng)
    with pytest.raises(UsageError, match="rng"):
        synthesize_channel(ch, 10, FS, rng=5)  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="color"):
        color_noise("green", 10, FS, 1.0, rng=rng)  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="level"):
        color_noise("pink", 10, FS, -1.0, rng=rng)


# --- colours --------------------------------------------------------------------------------

_COLOR_ALPHA_FM = {"violet": 2, "blue": 1, "white": 0, "pink": -1, "red": -2}


@pytest.mark.parametrize("color", COLORS)
def test_color_adev_matches_exact_expectation(color: str) -> None:
    n = 1 << 17
    y = color_noise(color, n, 10.0, 3e-3, rng=np.random.default_rng(COLORS.index(color)))
    m = np.array([1, 4, 32, 256, 2048, 8192])
    dev = _oadev(y, m, 10.0)
    truth = np.sqrt(expected_color_avar(color, m, n, 3e-3))
    _assert_in_ci(dev, truth, m, [_COLOR_ALPHA_FM[color]] * len(m), n)


def test_color_levels_mean_what_the_docs_say() -> None:
    rng = np.random.default_rng(3)
    n, lv = 1 << 16, 2e-3
    white = color_noise("white", n, 10.0, lv, rng=rng)
    assert white.std() == pytest.approx(lv, rel=0.02)
    red = color_noise("red", n, 10.0, lv, rng=rng)
    assert np.diff(red).std() == pytest.approx(lv, rel=0.02)  # per-sample step = level
    violet = color_noise("violet", n, 10.0, lv, rng=rng)
    assert violet.std() == pytest.approx(lv * math.sqrt(2.0), rel=0.02)
    assert np.corrcoef(violet[1:], violet[:-1])[0, 1] == pytest.approx(-0.5, abs=0.02)
    # pink: Kasdin Q_d = level^2 is flicker with B = level (plateau 0.6643 level)
    big = np.array([1000, 3000])
    np.testing.assert_allclose(expected_color_avar("pink", big, 1 << 20) / FLICKER_AVAR_FACTOR, 1.0, rtol=2e-3)
    # blue (flicker angle noise): AVAR m^2 grows as (3/pi) ln m (NIST SP 1065 table 5 slope)
    a = expected_color_avar("blue", np.array([100, 1000]), 1 << 20)
    slope = math.pi * (a[1] * 1e6 - a[0] * 1e4) / math.log(10.0)
    assert slope == pytest.approx(3.0, rel=0.01)
    # violet: the equivalent quantization coefficient Q = level / fs
    q = color_coefficients("violet", lv, 10.0)["Q"]
    assert expected_color_avar("violet", np.array([7]), n, lv)[0] == pytest.approx(3 * q**2 / 0.7**2)
    assert color_coefficients("red", lv, 10.0) == {"K": lv * math.sqrt(10.0)}


def test_color_variance_normalization_and_shapes() -> None:
    rng = np.random.default_rng(4)
    for color in COLORS:
        y = color_noise(color, 5000, 10.0, 0.5, rng=rng, n_series=3, normalization="variance")
        assert y.shape == (3, 5000)
        np.testing.assert_allclose(y.std(axis=1), 0.5, rtol=1e-12)


# --- recordings -----------------------------------------------------------------------------


def test_static_signal_and_recording() -> None:
    lat = math.radians(-30.0)
    assert static_signal("gyro_y", lat) == pytest.approx(7.292115e-5 * math.cos(lat))
    assert static_signal("gyro_z", lat) == pytest.approx(-7.292115e-5 * 0.5)
    assert static_signal("accel_z", lat) == 9.80665
    with pytest.raises(InputDataError):
        static_signal("mag_x", lat)
    model = NoiseModel.merge(
        NoiseModel.from_coefficients("gyro", N=1e-6), NoiseModel.from_coefficients("accel", N=1e-5)
    )
    rec = synthesize_recording(model, 20.0, 50.0, rng=np.random.default_rng(1), lat_rad=lat)
    assert rec.n_samples == 1000 and rec.sample_rate_hz == 50.0 and len(rec.channels) == 6
    assert rec.channels["accel_z"].mean() == pytest.approx(9.80665, abs=1e-5)
    assert rec.channels["gyro_z"].mean() == pytest.approx(-7.292115e-5 * 0.5, abs=1e-6)
    assert rec.meta.attributes["lat_rad"] == pytest.approx(lat)
    quiet = synthesize_recording(model, 20.0, 50.0, rng=np.random.default_rng(1), noise_only=True)
    np.testing.assert_allclose(quiet.channels["accel_z"], rec.channels["accel_z"] - 9.80665, atol=1e-12)
    # a channel's stream does not depend on the other channels generated
    only = synthesize_recording(model, 20.0, 50.0, rng=np.random.default_rng(1), lat_rad=lat, channels=["accel_z"])
    np.testing.assert_array_equal(only.channels["accel_z"], rec.channels["accel_z"])
    default = synthesize_recording(model, 20.0, 50.0, rng=np.random.default_rng(1))
    assert default.meta.attributes["lat_rad"] == pytest.approx(DEFAULT_LAT_RAD)


def test_color_only_recording() -> None:
    rec = synthesize_recording(None, 100.0, 10.0, rng=np.random.default_rng(2), color="red", level=1e-5,
                               channels=["accel_x", "accel_y"], noise_only=True)
    assert rec.channel_names == ("accel_x", "accel_y")
    assert np.diff(rec.channels["accel_x"]).std() == pytest.approx(1e-5, rel=0.1)
    with pytest.raises(UsageError, match="colour and a level"):
        synthesize_recording(None, 10.0, 10.0, rng=np.random.default_rng(2))
    with pytest.raises(UsageError, match="duration_s"):
        synthesize_recording(None, -1.0, 10.0, rng=np.random.default_rng(2), color="red", level=1.0)


# --- writing and CLI wiring -----------------------------------------------------------------


def test_write_synthesized_streams_the_same_data(tmp_path) -> None:
    from inertia_cli.io import read_recording
    from inertia_cli.noise.synth import write_synthesized

    model = NoiseModel.from_coefficients("gyro", N=1e-5, B=1e-6, K=1e-8)
    path = write_synthesized(tmp_path / "s.h5", model, 30.0, 100.0, rng=np.random.default_rng(8),
                             lat_rad=0.5, chunk_samples=700)
    back = read_recording(path)
    mem = synthesize_recording(model, 30.0, 100.0, rng=np.random.default_rng(8), lat_rad=0.5)
    assert back.channel_names == mem.channel_names and back.n_samples == 3000
    for c in mem.channel_names:
        np.testing.assert_array_equal(back.channels[c], mem.channels[c])


def test_cli_synth(cli, tmp_path) -> None:
    import json

    from inertia_cli.io import read_recording
    from inertia_cli.noise.model import save_noise_model

    mpath = save_noise_model(
        NoiseModel.merge(NoiseModel.from_coefficients("gyro", N=1e-5, sample_rate_hz=50.0),
                         NoiseModel.from_coefficients("accel", N=1e-4, B=1e-5)),
        tmp_path / "m.json",
    )
    out = tmp_path / "o.h5"
    r = cli("synth", mpath, "--duration", "20", "--seed", "12", "-o", out, "--lat-deg", "60")
    assert r.exit_code == 0, r.stderr
    assert "seed      12" in r.stdout and "latitude 60 deg" in r.stdout
    rec = read_recording(out)
    assert rec.sample_rate_hz == 50.0 and rec.n_samples == 1000 and len(rec.channels) == 6
    assert rec.channels["gyro_z"].mean() == pytest.approx(7.292115e-5 * math.sin(math.radians(60)), abs=1e-5)
    # same seed, same data; existing output without --force is refused (exit 5)
    assert cli("synth", mpath, "--duration", "20", "--seed", "12", "-o", out).exit_code == 5
    r = cli("synth", mpath, "--duration", "20", "--seed", "12", "-o", out, "--force", "--json",
            "--lat-deg", "60")
    assert r.exit_code == 0 and json.loads(r.stdout)["seed"] == 12
    np.testing.assert_array_equal(read_recording(out).channels["accel_x"], rec.channels["accel_x"])
    # no seed: a fresh one is drawn and printed
    r = cli("synth", mpath, "--duration", "2", "-o", tmp_path / "f.csv", "--json", "--noise-only")
    assert r.exit_code == 0 and json.loads(r.stdout)["seed"] > 0 and json.loads(r.stdout)["lat_rad"] is None
    # colour-only, per-kind levels
    r = cli("synth", "--color", "red", "--level", "gyro=1e-8,accel=1e-5", "--duration", "100", "--rate", "10",
            "-o", tmp_path / "c.h5", "--seed", "3")
    assert r.exit_code == 0, r.stderr
    c = read_recording(tmp_path / "c.h5")
    assert np.diff(c.channels["accel_y"]).std() == pytest.approx(1e-5, rel=0.15)
    assert np.diff(c.channels["gyro_y"]).std() == pytest.approx(1e-8, rel=0.15)
    # errors: bad colour (usage, 2), missing model (input data, 3), no rate for colour noise (2)
    assert cli("synth", "--color", "green", "--level", "1", "--duration", "9", "--rate", "10",
               "-o", tmp_path / "g.h5").exit_code == 2
    assert cli("synth", tmp_path / "none.json", "--duration", "9", "-o", tmp_path / "n.h5").exit_code == 3
    r = cli("synth", "--color", "pink", "--level", "1", "--duration", "9", "-o", tmp_path / "r.h5")
    assert r.exit_code == 2 and "sample_rate_hz" in r.stderr
    assert not (tmp_path / "g.h5").exists() and not (tmp_path / "r.h5").exists()


def test_api_synth_in_memory_matches_library() -> None:
    from inertia_cli import api

    model = NoiseModel.from_coefficients("accel", N=1e-4, K=1e-6, sample_rate_hz=20.0)
    res = api.synth(model, duration_s=50.0, seed=31, lat_rad=0.3)
    ref = synthesize_recording(model, 50.0, 20.0, rng=np.random.default_rng(31), lat_rad=0.3)
    assert res.path is None and res.seed == 31 and res.n_samples == 1000 and res.lat_rad == 0.3
    for c in ref.channel_names:
        np.testing.assert_array_equal(res.recording.channels[c], ref.channels[c])
    assert res.to_dict()["schema"] == "inertia.synth/1"


def test_color_coefficients_hold_only_for_long_tau() -> None:
    # documented limit of the pink -> B and red -> K equivalents (docstring, docs/noise-model.md §5):
    # exact discrete-process ADEV / IEEE closed form = 1.20 (pink), sqrt(3/2) (red) at m = 1,
    # within 1 % for m >= 10; violet and white are exact at every m.
    from inertia_cli.noise.synth import expected_color_avar

    fs, n = 10.0, 2**16
    m = np.array([1, 10, 30, 100, 1000])
    ratio = {}
    for color in ("violet", "white", "pink", "red"):
        ch = NoiseModel.from_coefficients("gyro", **color_coefficients(color, 1.0, fs), channels=("gyro_x",))["gyro_x"]
        ratio[color] = np.sqrt(expected_color_avar(color, m, n, 1.0) / ch.avar(m / fs))
    np.testing.assert_allclose(ratio["violet"], 1.0, rtol=1e-9)
    np.testing.assert_allclose(ratio["white"], 1.0, rtol=1e-9)
    assert ratio["pink"][0] == pytest.approx(1.20, abs=0.005)
    np.testing.assert_allclose(ratio["red"], np.sqrt(1 + 1 / (2 * m**2)), rtol=1e-9)
    assert ratio["red"][0] == pytest.approx(1.22, abs=0.005)
    assert np.all(np.abs(ratio["pink"][1:] - 1) < 0.01) and np.all(np.abs(ratio["red"][1:] - 1) < 0.01)


def test_cli_synth_bad_option_values_are_usage_errors(cli, tmp_path) -> None:
    """Unknown channels or level keys are bad options (exit 2, naming the option), not data
    errors or silently ignored keys; nothing is written."""
    base = ("synth", "--duration", "9", "--rate", "10", "--color", "white")
    r = cli(*base, "--level", "1", "--channels", "gyro_q", "-o", tmp_path / "a.h5")
    assert r.exit_code == 2 and "channels" in r.stderr and "gyro_x" in r.stderr
    r = cli(*base, "--level", "gyr=1", "-o", tmp_path / "b.h5")
    assert r.exit_code == 2 and "level" in r.stderr and "'gyr'" in r.stderr
    model = NoiseModel.from_coefficients("gyro", N=1e-5)
    with pytest.raises(UsageError, match="channels: 'accel_x'"):
        synthesize_recording(model, 1.0, 10.0, rng=np.random.default_rng(0), channels=["accel_x"])
    assert not (tmp_path / "a.h5").exists() and not (tmp_path / "b.h5").exists()


def test_cli_synth_checks_the_output_before_generating(cli, tmp_path, monkeypatch) -> None:
    """An unsupported output suffix or an unwritable folder is refused before the model is read
    and before any sample is generated."""
    import inertia_cli.noise.synth as synth_mod

    def no_generation(*a, **k):  # type: ignore[no-untyped-def]
        raise AssertionError("samples were generated although the output cannot be written")

    monkeypatch.setattr(synth_mod, "_generate_channels", no_generation)
    missing_model = tmp_path / "none.json"  # would be exit 3 if it were read first
    r = cli("synth", missing_model, "--duration", "9", "--rate", "10", "-o", tmp_path / "x.xyz")
    assert r.exit_code == 2 and ".h5, .hdf5, .csv or .csv.gz" in r.stderr
    r = cli("synth", missing_model, "--duration", "9", "--rate", "10", "-o", tmp_path / "nodir" / "x.h5")
    assert r.exit_code == 5 and "does not exist" in r.stderr
    with pytest.raises(UsageError):
        synth_mod.write_synthesized(tmp_path / "y.dat", None, 1.0, 10.0, rng=np.random.default_rng(0),
                                    color="white", level=1.0)
