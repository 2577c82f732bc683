"""predict_drift: the Monte Carlo against the closed-form laws, Woodman's example, the MTx."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats

from imuchar.drift.predict import (
    CHECKPOINTS_S,
    DriftPrediction,
    checkpoints,
    curve_times,
    predict_drift,
    sampling_errors,
    time_grid,
)
from imuchar.errors import OptionError
from imuchar.spec.model import ImuSpec, SensorSpec
from imuchar.spec.presets import get_preset
from imuchar.units import STANDARD_GRAVITY

# How many i.i.d. axes each norm sums, for each sensor: the attitude angle has 3, the
# velocity 2 (gyro: through tilt, horizontal only) or 3, horizontal 2, vertical 1.
AXES = {
    "gyro": {"attitude_deg": 3, "velocity_m_s": 2, "horizontal_m": 2},
    "accel": {"velocity_m_s": 3, "horizontal_m": 2, "vertical_m": 1},
}
RUNS = 2000
CHECK_S = (1.0, 10.0, 30.0, 60.0)


@pytest.fixture(scope="module")
def every_source() -> DriftPrediction:
    """All eight sources, small enough that the errors are linear (tilt below 1e-3 rad)."""
    spec = ImuSpec(
        gyro=SensorSpec("gyro", N=1e-4, bias=1e-5, B=1.5e-5, K=1e-6),
        accel=SensorSpec("accel", N=1e-3, bias=1e-3, B=1e-3, K=1e-4),
    )
    return predict_drift(
        spec, duration_s=60.0, runs=RUNS, seed=1, floor_tau_s={"gyro": 20.0, "accel": 100.0}
    )


def test_woodman_tilt_example() -> None:
    """Woodman (2007), quoted by the lecture: 0.05 deg of tilt puts 0.0086 m/s^2 of gravity on
    the horizontal, and after 30 s the position error is 1/2 a t^2 = 3.85 m (the lecture's
    7.7 m is a t^2)."""
    p = predict_drift(ImuSpec(), duration_s=30.0, tilt_rad=math.radians(0.05), runs=20)
    a = STANDARD_GRAVITY * math.sin(math.radians(0.05))
    assert round(a, 4) == 0.0086
    i = p.index(30.0)
    for stat in ("rms", "p05", "p95"):
        value = float(getattr(p.curves["horizontal_m"], stat)[i])
        assert value == pytest.approx(0.5 * a * 30.0**2, rel=1e-12)
    assert f"{p.curves['horizontal_m'].rms[i]:.3g}" == "3.85"
    assert "g sin(tilt) = 0.00856 m/s^2" in " ".join(map(str, p.notes))
    assert p.curves["attitude_deg"].rms[i] == pytest.approx(0.05, rel=1e-12)
    assert p.shares["tilt"]["horizontal_m"][i] == 1.0


@pytest.mark.slow
def test_each_source_alone_follows_its_law(every_source: DriftPrediction) -> None:
    """MC RMS / law - 1 within 4 standard errors: the RMS of R runs of a norm of m i.i.d.
    Gaussian axes has relative sd 1 / sqrt(2 m R) (chi^2_m: mean m, variance 2m; halved for
    the root).  The integration error (below 0.01 % from 1 s on) is far below it."""
    p = every_source
    errors = sampling_errors(RUNS)
    assert {s.name for s in p.sources} == {
        "gyro_bias", "gyro_N", "gyro_B", "gyro_K", "accel_bias", "accel_N", "accel_B", "accel_K",
    }  # fmt: skip
    for source in p.sources:
        assert source.sensor is not None
        for quantity, m in AXES[source.sensor].items():
            law = p.analytic[source.name][quantity]
            assert law is not None
            for t in CHECK_S:
                i = p.index(t)
                ratio = p.by_source[source.name][quantity].rms[i] / law[i]
                assert abs(ratio - 1.0) < 4.0 * errors.rms[m], (source.name, quantity, t, ratio)


@pytest.mark.slow
def test_second_order_and_zero_errors(every_source: DriftPrediction) -> None:
    p = every_source
    end = p.t_s.size - 1
    for name in ("accel_bias", "accel_N", "accel_B", "accel_K"):
        np.testing.assert_array_equal(p.by_source[name]["attitude_deg"].rms, 0.0)
        law = p.analytic[name]["attitude_deg"]
        assert law is not None
        np.testing.assert_array_equal(law, 0.0)
    for name in ("gyro_bias", "gyro_N", "gyro_B", "gyro_K"):
        assert p.analytic[name]["vertical_m"] is None
        # g phi^2 / 2 integrated twice: far below the horizontal g phi.
        vertical = p.by_source[name]["vertical_m"].rms[end]
        assert vertical < 1e-3 * p.by_source[name]["horizontal_m"].rms[end]


@pytest.mark.slow
def test_a_bias_follows_its_law_exactly_in_time(every_source: DriftPrediction) -> None:
    """A random constant gives the same runs at every time, scaled by t^n: the ratio of the MC
    to the law is one number (its sampling error) at every time, to the integration error."""
    p = every_source
    for name in ("gyro_bias", "accel_bias"):
        law = p.analytic[name]["horizontal_m"]
        assert law is not None
        ratio = p.by_source[name]["horizontal_m"].rms / law
        after = p.t_s >= 1.0
        np.testing.assert_allclose(ratio[after], ratio[-1], rtol=1e-4)


@pytest.mark.slow
def test_95th_percentiles_are_the_chi_quantiles(every_source: DriftPrediction) -> None:
    """The norm of m i.i.d. N(0, s^2) axes is s chi_m: p95 = RMS chi_m.ppf(0.95) / sqrt(m);
    the tolerance is 4 standard errors of a sample quantile (sampling_errors)."""
    p = every_source
    errors = sampling_errors(RUNS)
    cases = [
        ("gyro_N", "attitude_deg", 3), ("gyro_N", "horizontal_m", 2),
        ("accel_N", "vertical_m", 1), ("accel_K", "velocity_m_s", 3),
        ("gyro_bias", "horizontal_m", 2), ("accel_bias", "vertical_m", 1),
    ]  # fmt: skip
    for name, quantity, m in cases:
        law = p.analytic[name][quantity]
        assert law is not None
        factor = float(scipy.stats.chi.ppf(0.95, m)) / math.sqrt(m)
        for t in (10.0, 60.0):
            i = p.index(t)
            ratio = p.by_source[name][quantity].p95[i] / (law[i] * factor)
            assert abs(ratio - 1.0) < 4.0 * errors.p95[m], (name, quantity, t, ratio)


@pytest.mark.slow
def test_all_together_is_the_sum_of_the_mean_squares(every_source: DriftPrediction) -> None:
    """The together runs add the alone runs' draws: MS_all = sum MS_s + 2 sum of cross terms,
    each cross term the mean over R runs of a product of independent zero-mean errors, sd
    r_s r_s' / sqrt(m R) for norms of m axes."""
    p = every_source
    for quantity, m in (("horizontal_m", 2), ("velocity_m_s", 2)):
        for t in (10.0, 60.0):
            i = p.index(t)
            rms = np.array([p.by_source[s.name][quantity].rms[i] for s in p.sources])
            total = p.curves[quantity].rms[i] ** 2
            cross = np.outer(rms, rms)[np.triu_indices(rms.size, 1)]
            tolerance = 4.0 * 2.0 * math.sqrt(np.sum(cross**2) / (m * RUNS))
            assert abs(total - np.sum(rms**2)) < tolerance
    shares = sum(p.shares[s.name]["horizontal_m"] for s in p.sources)
    np.testing.assert_allclose(shares, 1.0, rtol=1e-12)


def test_xsens_mtx_still_for_60_s() -> None:
    """The lecture: an average drift of 152.67 m after 60 s, measured on a still MTx; from the
    MTx's Allan figures the prediction must be of that order, gyro white noise dominant.

    By hand, gyro white noise alone: sqrt(2) g N t^2.5 / sqrt(20) with N = 0.079 deg/sqrt(s)
    is 119 m RMS horizontal; its mean (Rayleigh: RMS sqrt(pi) / 2) is 106 m."""
    p = predict_drift(get_preset("MTx"), duration_s=60.0, seed=0)
    i = p.index(60.0)
    horizontal = float(p.curves["horizontal_m"].rms[i])
    assert 100.0 <= horizontal <= 150.0
    assert p.dominant("horizontal_m") == "gyro_N"
    assert p.shares["gyro_N"]["horizontal_m"][i] > 0.5
    by_hand = math.sqrt(2.0) * STANDARD_GRAVITY * math.radians(0.079) * 60.0**2.5 / math.sqrt(20)
    assert by_hand == pytest.approx(119.2, abs=0.05)
    law = p.analytic["gyro_N"]["horizontal_m"]
    assert law is not None and law[i] == pytest.approx(by_hand, rel=1e-12)
    alone = p.by_source["gyro_N"]["horizontal_m"].rms[i]
    assert abs(alone / by_hand - 1.0) < 4.0 * sampling_errors(p.runs).rms[2]


def test_earth_rate_changes_a_minute_of_drift_very_little() -> None:
    spec = ImuSpec(gyro=SensorSpec("gyro", N=1.4e-3))
    flat = predict_drift(spec, duration_s=60.0, runs=200)
    turning = predict_drift(spec, duration_s=60.0, runs=200, latitude_deg=45.0)
    # The same draws: the difference is the Earth rate's coupling, Omega t ~ 0.004 rad.
    ratio = turning.curves["horizontal_m"].rms / flat.curves["horizontal_m"].rms
    np.testing.assert_allclose(ratio, 1.0, atol=1e-3)
    assert "latitude 45 deg" in str(turning.notes[0])


def test_sampling_errors_against_brute_force() -> None:
    """The formulas against the spread of the statistics over 400 repeated Monte Carlos."""
    rng = np.random.default_rng(0)
    runs, repeats = 1000, 400
    errors = sampling_errors(runs)
    for m in (1, 2, 3):
        norms = np.linalg.norm(rng.standard_normal((repeats, runs, m)), axis=2)
        rms = np.sqrt(np.mean(norms**2, axis=1))
        p95 = np.percentile(norms, 95.0, axis=1)
        # The sd of a sd estimated from 400 repeats is known to about 1/sqrt(800) = 3.5 %.
        assert np.std(rms) / np.mean(rms) == pytest.approx(errors.rms[m], rel=0.15)
        assert np.std(p95) / np.mean(p95) == pytest.approx(errors.p95[m], rel=0.15)
    assert errors.p95[2] == pytest.approx(0.023, abs=0.001)  # DEFAULT_RUNS' docstring


def test_time_grid() -> None:
    for duration, rate in ((60.0, 100.0), (7200.0, 100.0), (0.5, 100.0), (1.234, 50.0)):
        grid = time_grid(duration, rate)
        steps = np.diff(grid)
        assert grid[0] == 0.0 and grid[-1] == duration and np.all(steps > 0.0)
        h = min(1.0 / rate, duration / 100.0)
        assert np.all(steps <= np.maximum(h, 0.01 * grid[1:]) * (1 + 1e-9))
        assert np.all(np.isin(curve_times(duration, rate), grid))
        assert np.all(np.isin(checkpoints(duration), grid))
    # About 100 + 100 ln(duration rate / 100) steps, plus the curve times.
    assert 500 < time_grid(60.0, 100.0).size < 650
    assert 1000 < time_grid(7200.0, 100.0).size < 1200
    assert list(checkpoints(60.0)) == [1.0, 10.0, 30.0, 60.0]
    assert list(checkpoints(100.0)) == [1.0, 10.0, 30.0, 60.0, 100.0]
    assert list(checkpoints(7200.0)) == [t for t in CHECKPOINTS_S if t <= 7200.0]
    assert list(checkpoints(0.5)) == [0.5]


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"duration_s": -5.0}, "duration_s=-5.0"),
        ({"duration_s": 0.0}, "must be > 0"),
        ({"duration_s": math.inf}, "finite"),
        ({"rate_hz": 0.0}, "rate"),
        ({"runs": 5}, "runs=5"),
        ({"runs": 2.5}, "integer"),
        ({"seed": -1}, "seed"),
        ({"latitude_deg": 91.0}, "latitude"),
        ({"tilt_rad": 2.0}, "below 90 deg"),
    ],
)
def test_bad_values(kwargs: dict[str, float], words: str) -> None:
    arguments: dict[str, float] = {"duration_s": 10.0, **kwargs}
    with pytest.raises(OptionError, match=words) as info:
        predict_drift(ImuSpec(), **arguments)  # type: ignore[arg-type]
    assert info.value.option == next(iter(kwargs))
