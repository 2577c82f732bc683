"""allan_deviation as a whole: confidence intervals that cover, and its refusals."""

from __future__ import annotations

import numpy as np
import pytest

from imuchar import allan_deviation
from imuchar.errors import InputError, RecordTooShortError
from imuchar.simulate import NoiseModel, simulate


def _runs(model: NoiseModel, runs: int, n: int) -> list[np.ndarray]:
    out = []
    for seed in range(runs):
        log = simulate(1.0, float(n), gyro=model, accel=None, seed=1000 + seed)
        assert log.gyro is not None
        out.append(log.gyro.data[:, 0])
    return out


@pytest.mark.slow
@pytest.mark.parametrize(
    ("model", "expected_alpha"),
    [
        (NoiseModel(bias_instability=1.0), -1),  # flicker rate noise: the bias floor
        (NoiseModel(rate_random_walk=1.0), -2),  # rate random walk
    ],
    ids=["flicker", "random-walk"],
)
def test_intervals_cover_the_expected_variance(model: NoiseModel, expected_alpha: int) -> None:
    """Coverage of the 68.3 % interval, with the noise identified per tau (not assumed).

    The oracle for the expected variance is the mean of the estimates over all runs (each
    estimate is unbiased); with 160 runs its own error is a few per cent of the interval.
    """
    runs, n = 160, 4096
    curves = [allan_deviation(y, 1.0, taus=[16, 64, 256]) for y in _runs(model, runs, n)]
    var = np.array([c.variance for c in curves])
    lower = np.array([c.lower for c in curves]) ** 2
    upper = np.array([c.upper for c in curves]) ** 2
    expected = var.mean(axis=0)
    alpha = np.array([c.alpha for c in curves])
    # The noise type is found at each tau in most runs, its neighbour in the rest (flicker is
    # taken for random walk in about 40 % of runs here: the lag-1 method's known weakness,
    # which moves the EDF little, as the coverage below shows).
    assert np.mean(np.abs(alpha - expected_alpha) <= 1) > 0.95
    assert np.mean(alpha == expected_alpha) > 0.45, np.mean(alpha == expected_alpha, axis=0)
    covered = np.mean((lower <= expected) & (expected <= upper), axis=0)
    # Binomial(160, 0.683): sd 0.037; accept 0.55 .. 0.82 (3.5 sd), per tau.
    assert np.all((covered > 0.55) & (covered < 0.82)), covered


def test_input_is_not_modified_and_errors_are_imuchar_errors() -> None:
    y = np.random.default_rng(0).standard_normal(1000)
    before = y.copy()
    allan_deviation(y, 10.0, estimator="total")
    np.testing.assert_array_equal(y, before)
    with pytest.raises(InputError, match="one-dimensional"):
        allan_deviation(np.ones((10, 3)), 1.0)
    with pytest.raises(InputError, match="NaN or infinite"):
        allan_deviation(np.r_[y[:10], np.nan], 1.0)
    with pytest.raises(InputError, match="rate_hz"):
        allan_deviation(y, -1.0)
    with pytest.raises(InputError, match="confidence"):
        allan_deviation(y, 1.0, confidence=1.5)
    with pytest.raises(InputError, match="estimator"):
        allan_deviation(y, 1.0, estimator="fancy")  # type: ignore[arg-type]
    with pytest.raises(RecordTooShortError):
        allan_deviation(y[:2], 1.0)


def test_result_fields_are_consistent() -> None:
    y = np.random.default_rng(1).standard_normal(5000)
    r = allan_deviation(y, 50.0, taus=[0.02, 1.0, 40.0, 1e5])
    np.testing.assert_allclose(r.tau_s, r.m / 50.0)
    assert list(r.dropped_tau_s) == [1e5]
    assert np.all(r.lower <= r.deviation) and np.all(r.deviation <= r.upper)
    assert np.all(r.edf > 0) and r.n_samples == 5000 and r.estimator == "overlapping"
    assert r.duration_s == pytest.approx(100.0)
    np.testing.assert_array_equal(r.n_terms, 5001 - 2 * r.m)


def test_samples_whose_squares_overflow_are_refused() -> None:
    with pytest.raises(InputError, match="beyond 1e\\+100"):
        allan_deviation(np.full(1000, 1e200) * np.arange(1000), 100.0)
