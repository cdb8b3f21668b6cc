"""Deviation engine: allantools as a differential oracle, closed forms, grids, results, CIs."""

from __future__ import annotations

import json
import warnings

import allantools
import numpy as np
import pytest

from inertia_cli.errors import InertiaWarning, InsufficientDataError, UsageError
from inertia_cli.model import Recording
from inertia_cli.noise.allan import SCHEMA, AllanResult, allan_deviation, compute_allan
from inertia_cli.noise.edf import chi2_interval, equivalent_dof, noise_id_lag1
from inertia_cli.noise.taus import max_m, tau_grid
from inertia_cli.report.json import dumps_json

_AT = {"oadev": allantools.oadev, "adev": allantools.adev, "mdev": allantools.mdev,
       "ohdev": allantools.ohdev, "hdev": allantools.hdev}


def _colour(kind: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """Power-law rate noise S_y ~ f^alpha by spectral shaping (alpha = +2 .. -2)."""
    alpha = {"violet": 2, "blue": 1, "white": 0, "pink": -1, "red": -2}[kind]
    w = rng.normal(size=n)
    if alpha == 0:
        return w
    spec = np.fft.rfft(w)
    f = np.fft.rfftfreq(n)
    f[0] = f[1]
    return np.fft.irfft(spec * f ** (alpha / 2.0), n)


@pytest.mark.parametrize("estimator", ["oadev", "adev", "mdev", "ohdev", "hdev"])
@pytest.mark.parametrize("kind", ["violet", "blue", "white", "pink", "red"])
@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_allantools_oracle_every_colour(estimator, kind, backend, rng) -> None:
    fs = 50.0
    y = 1e-3 * _colour(kind, 6000, rng) + 0.01
    m = tau_grid("log:7", y.size, fs, estimator)
    dev, n = allan_deviation(y, fs, m, estimator, backend=backend)
    taus, adev, _, ns = _AT[estimator](y, rate=fs, data_type="freq", taus=m / fs)
    # allantools drops the last tau of some estimators (one term left); compare the common ones
    assert taus.size >= m.size - 1
    np.testing.assert_allclose(taus, m[: taus.size] / fs)
    np.testing.assert_allclose(dev[: taus.size], adev, rtol=1e-9)
    np.testing.assert_array_equal(n[: taus.size], ns)


def test_multichannel_equals_single_channel(rng) -> None:
    y = rng.normal(size=(20_000, 3)) * [1.0, 2.0, 3.0] + [5.0, -1.0, 0.0]
    for est in ("oadev", "ohdev", "mdev", "adev", "hdev"):
        m = tau_grid("octave", 20_000, 100.0, est)
        for backend in ("numpy", "numba"):
            dev, _ = allan_deviation(y, 100.0, m, est, backend=backend)
            for c in range(3):
                one, _ = allan_deviation(np.ascontiguousarray(y[:, c]), 100.0, m, est, backend="numpy")
                np.testing.assert_allclose(dev[:, c], one, rtol=1e-12)


def test_large_bias_does_not_cost_precision(rng) -> None:
    """Mean removal before integration: an Earth-rate-sized bias leaves the deviations intact."""
    y = 1e-6 * rng.normal(size=200_000)
    m = tau_grid("octave", y.size, 100.0, "oadev")
    ref, _ = allan_deviation(y, 100.0, m, backend="numpy")
    for backend in ("numpy", "numba"):
        biased, _ = allan_deviation(y + 7.292115e-5, 100.0, m, backend=backend)
        np.testing.assert_allclose(biased, ref, rtol=1e-8)


def test_white_noise_closed_form(rng) -> None:
    """White rate noise of IEEE coefficient N: sigma(tau) = N / sqrt(tau) (docs/conventions.md)."""
    fs, n_coef = 100.0, 2e-3
    y = n_coef * np.sqrt(fs) * rng.normal(size=360_000)
    rec = Recording.from_uniform({"gyro_x": y}, fs)
    res = compute_allan(rec, taus="octave", ci_level=0.997).channels["gyro_x"]
    at1 = compute_allan(rec, taus=[1.0], ci_level=0.997).channels["gyro_x"]  # 3-sigma interval
    assert at1.dev_lo[0] <= n_coef <= at1.dev_hi[0]
    assert at1.dev[0] == pytest.approx(n_coef, rel=0.03)  # EDF ~ 900 -> 1 sigma ~ 2.4 %
    sel = res.tau_s <= 100.0
    slope = np.polyfit(np.log(res.tau_s[sel]), np.log(res.dev[sel]), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.03)
    assert np.all(res.alpha[res.tau_s <= 100.0] == 0)


def test_rate_ramp_closed_form() -> None:
    """A pure rate ramp R [unit/s]: ADEV = R tau / sqrt(2) exactly for every estimator but Hadamard."""
    fs, ramp = 10.0, 3e-4
    y = ramp * np.arange(5000) / fs
    m = tau_grid("octave", y.size, fs, "oadev")
    for est in ("oadev", "adev"):
        for backend in ("numpy", "numba"):
            dev, _ = allan_deviation(y, fs, m, est, backend=backend)
            np.testing.assert_allclose(dev, ramp * (m / fs) / np.sqrt(2.0), rtol=1e-9)
    # the Hadamard deviation cancels a linear rate drift
    dev, _ = allan_deviation(y, fs, tau_grid("octave", y.size, fs, "ohdev"), "ohdev")
    assert np.all(dev < 1e-9 * ramp)


def test_tau_grids() -> None:
    assert tau_grid("octave", 1000, 1.0).tolist() == [1, 2, 4, 8, 16, 32, 64, 128, 256]
    assert tau_grid("octave", 1000, 1.0, "ohdev").max() == 256
    assert tau_grid("decade", 5000, 1.0).tolist() == [1, 2, 4, 10, 20, 40, 100, 200, 400, 1000, 2000]
    g = tau_grid("log:10", 10**6, 100.0)
    assert g[0] == 1 and g[-1] <= max_m(10**6, "oadev") and np.all(np.diff(g) > 0)
    # explicit taus in s: rounded, out-of-range dropped with a warning
    assert tau_grid([0.1, 0.2, 1.0], 1000, 10.0).tolist() == [1, 2, 10]
    with pytest.warns(InertiaWarning, match="dropped"):
        assert tau_grid([1.0, 1e6], 1000, 10.0).tolist() == [10]
    with pytest.warns(InertiaWarning, match="rounded"):
        assert tau_grid([0.26], 1000, 10.0).tolist() == [3]
    with pytest.warns(InertiaWarning, match="O\\(N\\^2\\)"):
        assert tau_grid("all", 10_000, 1.0).size == 5000
    with pytest.raises(InsufficientDataError), pytest.warns(InertiaWarning):
        tau_grid([1e6], 1000, 10.0)
    with pytest.raises(UsageError):
        tau_grid("weekly", 1000, 10.0)
    with pytest.raises(InsufficientDataError):
        tau_grid("octave", 2, 1.0, "hdev")
    # never beyond what the data supports: every m leaves >= 1 term
    for est in ("oadev", "adev", "mdev", "ohdev", "hdev"):
        for n in (3, 4, 7, 100, 1001):
            m = tau_grid("octave", n, 1.0, est)
            _, terms = allan_deviation(np.arange(n, dtype=float) ** 2, 1.0, m, est)
            assert terms.min() >= 1
            with pytest.raises(InsufficientDataError):
                allan_deviation(np.ones(n), 1.0, [max_m(n, est) + 1], est)


def test_result_json_schema(rng) -> None:
    y = rng.normal(size=(3, 4096))
    rec = Recording.from_uniform({"gyro_x": y[0], "accel_y": y[1], "gyro_z": y[2]}, 200.0)
    res = compute_allan(rec, channels=["gyro_z", "accel_y"])
    assert isinstance(res, AllanResult) and res.n_samples == 4096
    d = json.loads(dumps_json(res))
    assert list(d) == ["schema", "estimator", "ci_level", "sample_rate_hz", "channels"]
    assert d["schema"] == SCHEMA == "inertia.allan/1" and d["estimator"] == "oadev"
    assert d["ci_level"] == 0.683 and d["sample_rate_hz"] == 200.0
    assert list(d["channels"]) == ["gyro_z", "accel_y"]  # canonical order
    ch = d["channels"]["accel_y"]
    assert list(ch) == ["unit", "tau_s", "dev", "dev_lo", "dev_hi", "n_terms", "alpha"]
    assert ch["unit"] == "m/s^2" and d["channels"]["gyro_z"]["unit"] == "rad/s"
    assert all(lo < v < hi for lo, v, hi in zip(ch["dev_lo"], ch["dev"], ch["dev_hi"]))
    with pytest.raises(UsageError):
        compute_allan(rec, channels=["accel_x"])
    with pytest.raises(UsageError):
        compute_allan(rec, estimator="totdev")
    with pytest.raises(UsageError):
        compute_allan(rec, ci_level=1.5)


def test_ci_matches_allantools_and_levels() -> None:
    for edf in (1.3, 7.0, 250.0):
        lo, hi = chi2_interval(1.0, edf, 0.9)
        a_lo, a_hi = allantools.confidence_interval(1.0, edf, 0.9)
        assert float(lo) == pytest.approx(a_lo, rel=1e-12) and float(hi) == pytest.approx(a_hi, rel=1e-12)
    lo68, hi68 = chi2_interval(1.0, 10.0, 0.683)
    lo95, hi95 = chi2_interval(1.0, 10.0, 0.95)
    assert lo95 < lo68 < 1.0 < hi68 < hi95


def test_edf_never_fails_at_long_tau(rng) -> None:
    """Every grid point gets finite CIs, including where allantools' noise-ID path raises."""
    y = rng.normal(size=10_000)
    rec = Recording.from_uniform({"gyro_y": y}, 1.0)
    for est in ("oadev", "adev", "mdev", "ohdev", "hdev"):
        r = compute_allan(rec, estimator=est).channels["gyro_y"]
        assert np.all(np.isfinite(r.dev_lo)) and np.all(np.isfinite(r.dev_hi)) and np.all(r.edf > 0)
        assert r.alpha_source[-1] in ("b1", "neighbour")
    # white PM with fewer than d + 1 strides (allantools.edf_greenhall raises there)
    assert equivalent_dof(2, 3000, 9999, "adev") > 0
    # allantools' own automatic path gives up on short decimated series:
    with pytest.raises(NotImplementedError), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        allantools.confidence_interval_noiseID(np.cumsum(y), 1.0, af=1024, dev_type="oadev", data_type="phase")


def test_noise_id_lag1_on_power_law_noise(rng) -> None:
    for kind, alpha in (("violet", 2), ("white", 0), ("pink", -1), ("red", -2)):
        y = _colour(kind, 2**16, rng)
        assert noise_id_lag1(y, 4) == alpha
    with pytest.raises(InsufficientDataError):
        noise_id_lag1(np.ones(100), 10)


def test_noise_model_alphas(rng) -> None:
    class _Ch:  # a NoiseModel channel stand-in with the contract's .avar(tau_s)
        def avar(self, tau_s):
            return 1e-6 / tau_s + 1e-10 * tau_s / 3.0

    class _Model:
        channels = {"gyro_x": _Ch()}

    y = rng.normal(size=200_000)
    rec = Recording.from_uniform({"gyro_x": y}, 100.0)
    r = compute_allan(rec, taus=[0.01, 1.0, 3e4 / 100, 900.0], noise_model=_Model()).channels["gyro_x"]
    assert r.alpha.tolist()[0] == 0 and r.alpha.tolist()[-1] == -2
    assert set(r.alpha_source) == {"model"}
    g = compute_allan(rec, noise_model={"gyro_x": -1}).channels["gyro_x"]
    assert np.all(g.alpha == -1) and set(g.alpha_source) == {"given"}


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["white", "random-walk"])
def test_monte_carlo_coverage_of_68_percent_intervals(kind) -> None:
    """The 68.3 % intervals (alpha identified from each data set) cover the truth 55-80 %.

    Discrete white rate noise of unit std: AVAR(m) = 1/m. Discrete random-walk rate with unit
    steps: AVAR(m) = (2 m^2 + 1) / (6 m) (sum of the triangular weights of the steps).
    400 seeds: the binomial standard error of a coverage is 2.3 %, so 55-80 % is a > 5 sigma
    band around 68.3 % for a correct interval; pooled over the 12 taus it is much tighter.
    """
    n, reps = 4096, 400
    m = tau_grid("octave", n, 1.0)
    truth = np.sqrt(1.0 / m) if kind == "white" else np.sqrt((2.0 * m**2 + 1.0) / (6.0 * m))
    hits = np.zeros(m.size)
    for ss in np.random.SeedSequence(20261212).spawn(reps):
        w = np.random.default_rng(ss).normal(size=n)
        y = w if kind == "white" else np.cumsum(w)
        r = compute_allan(Recording.from_uniform({"gyro_x": y}, 1.0), taus="octave").channels["gyro_x"]
        hits += (r.dev_lo <= truth) & (truth <= r.dev_hi)
    cover = hits / reps
    assert np.all((cover >= 0.55) & (cover <= 0.80)), cover
    assert 0.63 <= cover.mean() <= 0.75, cover.mean()


def test_gaps_warn(rng) -> None:
    from inertia_cli.model import Gap

    n = 2000
    t = np.arange(n) / 10.0
    t[1000:] += 5.0
    rec = Recording(t, {"gyro_x": rng.normal(size=n)}, 10.0, gaps=(Gap(1000, t[999], 5.1),))
    with pytest.warns(InertiaWarning, match="gap"):
        compute_allan(rec)


def test_non_finite_rate_is_an_input_error() -> None:
    from inertia_cli.errors import InputDataError

    y = np.ones(100)
    y[50] = np.nan
    for backend in ("numpy", "numba"):
        with pytest.raises(InputDataError, match="NaN"):
            allan_deviation(y, 1.0, [1, 2], backend=backend)


def test_real_noise_model_gives_alpha_per_tau(rng) -> None:
    from inertia_cli.noise.model import NoiseModel

    # white noise N and rate random walk K cross at tau = sqrt(3) N / K = 173 s
    model = NoiseModel.from_coefficients("gyro", N=1e-3, K=1e-5, channels=["gyro_x"])
    rec = Recording.from_uniform({"gyro_x": rng.normal(size=100_000)}, 100.0)
    r = compute_allan(rec, taus=[0.1, 10.0, 173.0, 400.0], noise_model=model).channels["gyro_x"]
    assert r.alpha.tolist() == [0, 0, -1, -2]  # at the crossover the slope is that of flicker
    assert set(r.alpha_source) == {"model"}
    # channels the model does not cover fall back to the data
    rec2 = Recording.from_uniform({"gyro_x": rec.channels["gyro_x"], "gyro_y": rec.channels["gyro_x"]}, 100.0)
    r2 = compute_allan(rec2, taus=[0.1], noise_model=model)
    assert r2.channels["gyro_y"].alpha_source == ("lag1",)


@pytest.mark.parametrize("estimator", ["oadev", "ohdev", "mdev"])
def test_allantools_oracle_across_many_tiles(estimator, rng) -> None:
    """Several kernel tiles (16384 points) and taus longer than a tile, odd length."""
    y = np.cumsum(rng.normal(size=100_003)) * 1e-3 + rng.normal(size=100_003)
    m = tau_grid("log:8", y.size, 10.0, estimator)
    dev, n = allan_deviation(y, 10.0, m, estimator, backend="numba")
    _, ref, _, ns = _AT[estimator](y, rate=10.0, data_type="freq", taus=m / 10.0)
    np.testing.assert_allclose(dev[: ref.size], ref, rtol=1e-9)
    np.testing.assert_array_equal(n[: ref.size], ns)
    assert ref.size >= m.size - 1


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_extra_memory_at_most_twice_the_input(backend, rng) -> None:
    """The issue's memory budget: the phase array (1x) plus bounded temporaries."""
    import tracemalloc

    y = rng.normal(size=(1_000_000, 2))
    m = tau_grid("log:10", y.shape[0], 100.0)
    allan_deviation(y[:1000], 100.0, [1], backend=backend)  # imports / compilation outside
    tracemalloc.start()
    allan_deviation(y, 100.0, m, backend=backend)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak <= 2.0 * y.nbytes, peak / y.nbytes
