"""imuchar.simulate: each IEEE 952 term against a closed-form law (no Allan estimator).

Tolerances are a few standard errors of the statistic checked, so that a seeded run passes
with a wide margin and a scale error of a few percent fails.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math

import numpy as np
import pytest
from scipy.signal import welch
from scipy.special import gammaln

from imuchar.errors import ImucharError, InputError
from imuchar.simulate import (
    CONSUMER_ACCEL,
    CONSUMER_GYRO,
    FLICKER_FLOOR,
    TERMS,
    NoiseModel,
    simulate,
    truth,
)
from imuchar.units import STANDARD_GRAVITY

FS = 100.0
DT = 1.0 / FS


def _gyro(model: NoiseModel, n: int, seed: int = 0, rate_hz: float = FS) -> np.ndarray:
    log = simulate(rate_hz, n / rate_hz, gyro=model, seed=seed)
    assert log.gyro is not None
    return log.gyro.data


# --- the terms, one at a time ------------------------------------------------------------


def test_white_noise_sample_sd_is_n_sqrt_fs() -> None:
    n, noise = 200_000, 1e-3
    data = _gyro(NoiseModel(random_walk=noise), n)
    expected = noise * math.sqrt(FS)
    # sd of a sample sd is sd / sqrt(2 n): 0.16 % here; 5 of them.
    np.testing.assert_allclose(data.std(axis=0), expected, rtol=5 / math.sqrt(2 * n))
    np.testing.assert_allclose(data.mean(axis=0), 0.0, atol=5 * expected / math.sqrt(n))


def test_white_noise_angle_variance_grows_as_n2_t() -> None:
    n, noise = 1_000_000, 2e-4
    data = _gyro(NoiseModel(random_walk=noise), n)
    for m in (1, 10, 100, 1000):
        blocks = n // m
        angles = data[: blocks * m].reshape(blocks, m, 3).sum(axis=1) * DT  # rad over m dt
        count = angles.size
        expected = noise**2 * m * DT  # N^2 t
        assert np.mean(angles**2) == pytest.approx(expected, rel=4 * math.sqrt(2 / count))


def test_rate_random_walk_increments_have_variance_k2_dt() -> None:
    n, k = 200_000, 1e-4
    data = _gyro(NoiseModel(rate_random_walk=k), n)
    steps = np.diff(data, axis=0)
    np.testing.assert_allclose(steps.var(axis=0), k**2 * DT, rtol=5 * math.sqrt(2 / n))
    # White steps: no correlation between one step and the next.
    for axis in range(3):
        lag1 = np.corrcoef(steps[1:, axis], steps[:-1, axis])[0, 1]
        assert abs(lag1) < 5 / math.sqrt(n)
    # A walk from one first step: the first sample is one step, not a constant.
    assert np.all(np.abs(data[0]) < 6 * k * math.sqrt(DT))


def test_quantization_angle_error_between_two_samples_has_sd_q_sqrt2() -> None:
    n, q = 200_000, 3e-5
    data = _gyro(NoiseModel(quantization=q), n)
    angle = np.concatenate([np.zeros((1, 3)), np.cumsum(data, axis=0) * DT])
    for gap in (1, 7, 1000, 50_000):
        error = angle[gap:] - angle[:-gap]  # Q (w_j - w_i): does not grow with the gap
        assert error.std() == pytest.approx(q * math.sqrt(2), rel=0.03)
    # The whole record integrates to the same bounded error: the angle never walks.
    assert np.all(np.abs(angle) < 10 * q)


def test_flicker_psd_follows_b2_over_2_pi_f_over_two_decades() -> None:
    n, b = 2**20, 2e-3
    data = _gyro(NoiseModel(bias_instability=b), n, seed=4)
    # welch's one-sided density is twice the two-sided PSD at f > 0 (IEEE 952 is two-sided).
    f, one_sided = welch(data, fs=FS, nperseg=2**14, axis=0, return_onesided=True)
    two_sided = one_sided.mean(axis=1) / 2.0
    band = (f >= 0.05) & (f <= 5.0)  # two decades, at most a tenth of the Nyquist frequency
    f, two_sided = f[band], two_sided[band]
    ratio = two_sided / (b**2 / (2.0 * np.pi * f))
    # The discrete filter's PSD is larger by (pi f dt) / sin(pi f dt) < 0.5 % here.  The band
    # means scatter by 0.3-2 % between seeds; 8 % is four times the worst of them.
    edges = np.geomspace(0.05, 5.0, 7)
    for low, high in itertools.pairwise(edges):
        assert np.mean(ratio[(f >= low) & (f < high)]) == pytest.approx(1.0, abs=0.08)
    slope = np.polyfit(np.log(f), np.log(two_sided), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.02)


@pytest.mark.parametrize("n", [8, 12])  # odd and even FFT lengths (15 and 24)
def test_flicker_covariance_is_that_of_the_full_history_filter(n: int) -> None:
    # Every sample is B sum_{j<n} h_j w_{k-j} with h_j = Gamma(j + 1/2) / (Gamma(1/2) j!)
    # (Kasdin & Walter 1992, alpha = 1) and the full n-tap history, so
    # E[x_k x_l] = B^2 sum_{j < n - |k-l|} h_j h_{j+|k-l|} at every k, l: no start-up transient
    # (a filter started from zero gives x_0 the variance B^2) and no wrap-around (a circular
    # convolution correlates the ends).
    b, runs = 0.5, 3000
    j = np.arange(n)
    h = np.exp(gammaln(j + 0.5) - gammaln(0.5) - gammaln(j + 1.0))
    lag = np.abs(j[:, np.newaxis] - j[np.newaxis, :])
    expected = b**2 * np.array([[h[: n - m] @ h[m:] for m in row] for row in lag])
    rows = np.concatenate(
        [_gyro(NoiseModel(bias_instability=b), n, seed=seed).T for seed in range(runs)]
    )
    measured = rows.T @ rows / rows.shape[0]
    # sd of each entry is at most sqrt(2) var / sqrt(3 runs), under 0.007 here; five of them.
    sd = math.sqrt(2.0) * expected[0, 0] / math.sqrt(rows.shape[0])
    np.testing.assert_allclose(measured, expected, rtol=0, atol=5 * sd)
    assert expected[0, 0] > 1.6 * b**2  # the check can tell the full history from a zero start


def test_rate_ramp_is_exact() -> None:
    n, ramp, bias = 5000, 2e-5, (1.0, -2.0, 0.5)
    data = _gyro(NoiseModel(rate_ramp=ramp, bias=bias), n)
    expected = np.asarray(bias) + ramp * (np.arange(n) / FS)[:, np.newaxis]
    np.testing.assert_allclose(data, expected, rtol=1e-14, atol=1e-15)


def test_bias_and_gravity_are_exact() -> None:
    gyro = NoiseModel(bias=(0.01, -0.02, 0.03))
    accel = NoiseModel(bias=(0.1, 0.2, -0.3))
    log = simulate(FS, 10.0, gyro=gyro, accel=accel)
    assert log.gyro is not None and log.accel is not None
    assert np.all(log.gyro.data == np.array([0.01, -0.02, 0.03]))
    assert np.all(log.accel.data == np.array([0.1, 0.2, -0.3 + STANDARD_GRAVITY]))
    level = simulate(FS, 10.0, accel=accel, gravity=False)
    assert level.accel is not None
    assert np.all(level.accel.data == np.array([0.1, 0.2, -0.3]))


def test_noisy_means_are_bias_and_gravity() -> None:
    n, noise = 100_000, 1e-3
    accel = NoiseModel(random_walk=noise, bias=(0.05, -0.08, 0.03))
    log = simulate(FS, n / FS, accel=accel, seed=9)
    assert log.accel is not None
    tol = 5 * noise * math.sqrt(FS) / math.sqrt(n)
    np.testing.assert_allclose(
        log.accel.data.mean(axis=0), [0.05, -0.08, 0.03 + 9.80665], rtol=0, atol=tol
    )


def test_axes_are_independent() -> None:
    n = 100_000
    model = NoiseModel(random_walk=1e-3, bias_instability=1e-3, quantization=1e-4)
    data = _gyro(model, n, seed=5)
    corr = np.corrcoef(data.T)
    off_diagonal = corr[~np.eye(3, dtype=bool)]
    # White and quantization samples: sd of r is 1/sqrt(n); the flicker part is correlated
    # in time, so allow more.
    assert np.all(np.abs(off_diagonal) < 0.05)


# --- the record ------------------------------------------------------------------------


def test_record_time_timing_and_source() -> None:
    rate, t0 = 200.0, 1.7e9
    log = simulate(rate, 3.0, gyro=NoiseModel(random_walk=1e-3), accel=CONSUMER_ACCEL, t0_s=t0)
    assert log.source.path == "<simulated>"
    assert log.source.format == "simulated"
    assert log.source.time_source == "rate"
    assert log.warnings == ()
    for series in log.sensors:
        assert series.data.shape == (600, 3)
        assert series.data.dtype == np.float64
        assert series.time_s.dtype == np.float64
        np.testing.assert_array_equal(series.time_s, t0 + np.arange(600) / rate)
        assert series.timing.rate_hz == rate
        assert series.timing.period_s == 1.0 / rate
        assert series.timing.n_samples == 600
        assert series.timing.duration_s == pytest.approx(599 / rate, rel=1e-15)
        assert series.timing.gaps == ()
        assert series.channel_names[0] == f"{series.sensor}_x"
    only_accel = simulate(rate, 3.0, accel=CONSUMER_ACCEL)
    assert only_accel.gyro is None and only_accel.accel is not None


def test_sample_count_is_rate_times_duration() -> None:
    assert _gyro(NoiseModel(), 7).shape == (7, 3)
    log = simulate(100.0, 20 * 60, gyro=CONSUMER_GYRO)
    assert log.gyro is not None and log.gyro.timing.n_samples == 120_000


def test_seed_reproduces_and_streams_are_separate() -> None:
    full = dataclasses.replace(CONSUMER_GYRO, quantization=1e-5, rate_ramp=1e-6)
    a = simulate(FS, 300.0, gyro=full, accel=CONSUMER_ACCEL, seed=11)
    b = simulate(FS, 300.0, gyro=full, accel=CONSUMER_ACCEL, seed=11)
    c = simulate(FS, 300.0, gyro=full, accel=CONSUMER_ACCEL, seed=12)
    assert a.gyro is not None and b.gyro is not None and c.gyro is not None
    assert a.accel is not None and b.accel is not None
    np.testing.assert_array_equal(a.gyro.data, b.gyro.data)
    np.testing.assert_array_equal(a.accel.data, b.accel.data)
    assert not np.any(a.gyro.data == c.gyro.data)
    # The gyro draws do not depend on the accelerometer being simulated.
    alone = simulate(FS, 300.0, gyro=full, seed=11)
    assert alone.gyro is not None
    np.testing.assert_array_equal(alone.gyro.data, a.gyro.data)
    # Each term has its own stream: the sum of the terms drawn alone is the whole.
    parts = [
        _gyro(NoiseModel(**{name: getattr(full, name)}), 30_000, seed=11)
        for name in (
            "quantization",
            "random_walk",
            "bias_instability",
            "rate_random_walk",
            "rate_ramp",
        )
    ]
    whole = _gyro(dataclasses.replace(full, bias=(0.0, 0.0, 0.0)), 30_000, seed=11)
    np.testing.assert_allclose(whole, sum(parts), rtol=0, atol=1e-15)


def test_generator_seed() -> None:
    model = NoiseModel(random_walk=1e-3)
    a = simulate(FS, 10.0, gyro=model, seed=np.random.default_rng(5))
    b = simulate(FS, 10.0, gyro=model, seed=np.random.default_rng(5))
    assert a.gyro is not None and b.gyro is not None
    np.testing.assert_array_equal(a.gyro.data, b.gyro.data)


def test_inputs_are_not_modified() -> None:
    bias = np.array([0.1, 0.2, 0.3])
    model = NoiseModel(random_walk=1e-3, bias_instability=1e-3, bias=bias)  # type: ignore[arg-type]
    before = dataclasses.asdict(model)
    log = simulate(FS, 10.0, gyro=model, accel=model, seed=1)
    truth(model, model)
    np.testing.assert_array_equal(bias, [0.1, 0.2, 0.3])
    assert dataclasses.asdict(model) == before
    assert model.bias == (0.1, 0.2, 0.3) and isinstance(model.bias, tuple)
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.random_walk = 0.0  # type: ignore[misc]
    assert log.gyro is not None
    assert not log.gyro.time_s.flags.writeable  # shared by both sensors


# --- the model, the truth and the defaults -----------------------------------------------


def test_terms_are_keyed_like_the_json() -> None:
    model = NoiseModel(1.0, 2.0, 3.0, 4.0, 5, bias=(6, 7, 8))
    assert model.terms() == {"Q": 1.0, "N": 2.0, "B": 3.0, "K": 4.0, "R": 5.0}
    assert tuple(model.terms()) == TERMS
    assert all(isinstance(v, float) for v in (*model.terms().values(), *model.bias))


def test_truth_is_plain_json_in_si() -> None:
    result = truth(CONSUMER_GYRO, None)
    assert result["accel"] is None
    gyro = result["gyro"]
    assert gyro is not None
    assert set(gyro) == {"Q", "N", "B", "K", "R", "bias"}
    assert gyro["N"] == CONSUMER_GYRO.random_walk
    assert gyro["bias"] == list(CONSUMER_GYRO.bias)
    assert json.loads(json.dumps(result)) == result


@pytest.mark.parametrize("model", [CONSUMER_GYRO, CONSUMER_ACCEL], ids=["gyro", "accel"])
def test_consumer_defaults_show_every_slope_within_20_minutes(model: NoiseModel) -> None:
    # Where the lines of the closed-form Allan deviation meet (IEEE 952 annex C).
    floor = FLICKER_FLOOR * model.bias_instability
    white_meets_floor_s = (model.random_walk / floor) ** 2
    walk_meets_floor_s = 3.0 * (floor / model.rate_random_walk) ** 2
    assert 3.0 < white_meets_floor_s < 15.0
    assert 100.0 < walk_meets_floor_s < 300.0
    # At 20 minutes the overlapping estimator reaches tau = 600 s: well into the rise.
    assert 600.0 / walk_meets_floor_s > 2.5


# --- bad input ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        {"random_walk": -1e-3},
        {"quantization": float("nan")},
        {"bias_instability": float("inf")},
        {"rate_random_walk": "1e-3"},
        {"rate_ramp": True},
        {"bias": (0.0, 0.0)},
        {"bias": (0.0, float("nan"), 0.0)},
        {"bias": "abc"},
        {"bias": 1.0},
    ],
)
def test_bad_noise_model(kwargs: dict[str, object]) -> None:
    with pytest.raises(InputError) as info:
        NoiseModel(**kwargs)  # type: ignore[arg-type]
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    ("args", "kwargs", "words"),
    [
        ((0.0, 10.0), {}, "rate_hz must be positive"),
        ((-100.0, 10.0), {}, "rate_hz must be positive"),
        ((float("nan"), 10.0), {}, "rate_hz must be finite"),
        ((100.0, 0.0), {}, "duration_s must be positive"),
        ((100.0, float("inf")), {}, "duration_s must be finite"),
        ((100.0, 0.01), {}, "at least 2"),
        ((100.0, 10.0), {"gyro": None}, "at least one sensor"),
        ((100.0, 10.0), {"seed": -1}, "non-negative"),
        ((100.0, 10.0), {"seed": 1.5}, "seed"),
        ((100.0, 10.0), {"accel": "mems"}, "NoiseModel"),
        ((100.0, 10.0), {"t0_s": float("nan")}, "t0_s"),
    ],
)
def test_bad_simulate_arguments(
    args: tuple[float, float], kwargs: dict[str, object], words: str
) -> None:
    kwargs = {"gyro": NoiseModel(), **kwargs}
    with pytest.raises(ImucharError, match=words):
        simulate(*args, **kwargs)  # type: ignore[arg-type]


# --- the package's front door -------------------------------------------------------------


def test_every_name_of_the_former_module_is_still_importable() -> None:
    import imuchar
    import imuchar.simulate as package

    # The building blocks were underscored in the single module; the package's modules share
    # them, so they lost the underscore.
    former = ["CONSUMER_ACCEL", "CONSUMER_GYRO", "FLICKER_FLOOR", "TERMS", "FloatArray",
              "NoiseModel", "Term", "simulate", "truth", "add_flicker", "draw",
              "flicker_filter", "FlickerFilter", "real", "root_seed", "sample_count",
              "stream", "MICRO_G", "SENSOR_KEY", "TERM_KEY"]  # fmt: skip
    for name in former:
        assert hasattr(package, name), name
    for name in package.__all__:
        assert hasattr(package, name), name
    assert imuchar.NoiseModel is NoiseModel
