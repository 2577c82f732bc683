"""Error synthesis: the Gauss-Markov model of B, the sources a spec gives, the streams."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize

from imuchar import allan_deviation
from imuchar.drift.laws import markov_factor
from imuchar.drift.predict import predict_drift
from imuchar.drift.sources import (
    GM_ADEV_PEAK,
    GM_PEAK_TAU,
    ErrorProcess,
    ErrorSource,
    _markov_integral_factor_of,
    gauss_markov_adev,
    markov_integral_factor,
    source_rng,
    sources_from_spec,
)
from imuchar.errors import InputError
from imuchar.spec.model import FLICKER_FLOOR, ImuSpec, SensorSpec
from imuchar.spec.presets import get_preset


def test_peak_constants_are_the_maximum_of_the_closed_form() -> None:
    result = scipy.optimize.minimize_scalar(
        lambda x: -float(gauss_markov_adev([x], 1.0, 1.0)[0]),
        bounds=(0.5, 5.0),
        method="bounded",
        options={"xatol": 1e-10},
    )
    # The location of a maximum is known to about sqrt(eps) of its flat top.
    assert result.x == pytest.approx(GM_PEAK_TAU, rel=1e-6)
    assert -result.fun == pytest.approx(GM_ADEV_PEAK, rel=1e-9)


def test_gauss_markov_adev_limits() -> None:
    q, tau = 2.0, 5.0
    # tau >> T: white noise of density q sqrt(2 T), adev = N / sqrt(tau).
    long = 1e6
    assert gauss_markov_adev([long], q, tau)[0] == pytest.approx(
        q * math.sqrt(2.0 * tau / long), rel=1e-5
    )
    # tau << T: a random walk of K = q sqrt(2 / T), adev = K sqrt(tau / 3).
    short = 1e-4
    assert gauss_markov_adev([short], q, tau)[0] == pytest.approx(
        q * math.sqrt(2.0 / tau) * math.sqrt(short / 3.0), rel=1e-4
    )


def test_markov_integral_factor_is_the_law_s_g1() -> None:
    """The sampler's step variance and the law's G_1 (computed apart) are one function."""
    x = np.geomspace(1e-6, 1e3, 200)
    np.testing.assert_allclose(markov_integral_factor(x), markov_factor(1, x), rtol=1e-12)
    scalar = [_markov_integral_factor_of(float(a)) for a in x]
    np.testing.assert_allclose(scalar, markov_factor(1, x), rtol=1e-12)


def test_simulated_bias_instability_has_the_spec_s_allan_floor() -> None:
    """The Gauss-Markov B of a spec, drawn step by step, through imuchar.allan_deviation.

    The draws over each step are exact integrals, so the step means are the samples of an
    integrating sensor and their Allan deviation at tau = m dt is the process's.  24 series
    (8 runs, 3 axes) of 2000 correlation times each; the tolerance is 4 standard errors of
    their mean Allan variance, from their spread.
    """
    floor = 1e-4
    spec = ImuSpec(gyro=SensorSpec("gyro", B=floor / FLICKER_FLOOR))
    peak_tau = 10.0 * GM_PEAK_TAU  # T = 10 s
    (source,) = sources_from_spec(spec, horizon_s=60.0, floor_tau_s={"gyro": peak_tau}).sources
    assert source.process == "markov" and source.floor_s == pytest.approx(floor, rel=1e-15)
    assert source.correlation_time_s == pytest.approx(10.0, rel=1e-12)
    assert source.sigma == pytest.approx(floor / GM_ADEV_PEAK, rel=1e-15)

    dt, n, runs = 0.4, 50000, 8
    process = ErrorProcess(source, runs, source_rng(3, "gyro_B"))
    rates = np.empty((n, runs, 3))
    for k in range(n):
        rates[k] = process.increment(dt) / dt
    series = rates.reshape(n, runs * 3).T
    taus = [2.0, 8.0, 18.8, 40.0, 100.0]
    avar = np.array([allan_deviation(s, 1.0 / dt, taus=taus).deviation ** 2 for s in series])
    mean = avar.mean(axis=0)
    error = avar.std(axis=0, ddof=1) / math.sqrt(len(series))
    theory = gauss_markov_adev(taus, source.sigma, 10.0) ** 2
    assert np.all(np.abs(mean - theory) < 4.0 * error), (mean / theory, error / theory)
    # The peak, at 18.8 s (1.89 T), is the spec's floor.
    assert math.sqrt(mean[2]) == pytest.approx(floor, rel=4.0 * error[2] / mean[2] / 2.0)


def test_white_and_walk_increments_have_their_variances() -> None:
    """One step from zero: white N(0, N^2 dt); walk int = K dt^1.5 (z1/2 + z2/sqrt 12), so
    var K^2 dt^3 / 3 (the integral of a Wiener process)."""
    runs, dt = 20000, 0.5
    white = ErrorProcess(ErrorSource("gyro_N", "gyro", "white", 2.0), runs, source_rng(1, "gyro_N"))
    walk = ErrorProcess(ErrorSource("gyro_K", "gyro", "walk", 3.0), runs, source_rng(1, "gyro_K"))
    expected = {"white": 4.0 * dt, "walk": 9.0 * dt**3 / 3.0}
    for name, process in (("white", white), ("walk", walk)):
        values = process.increment(dt).ravel()
        # The sample variance of m normal draws has relative sd sqrt(2 / m).
        assert np.var(values) == pytest.approx(expected[name], rel=4.0 * math.sqrt(2.0 / 60000))
    # The walk's rate after the step: var K^2 dt.
    assert np.var(walk.state) == pytest.approx(9.0 * dt, rel=4.0 * math.sqrt(2.0 / 60000))


def test_bias_is_a_random_constant_per_run_and_axis() -> None:
    runs = 20000
    process = ErrorProcess(
        ErrorSource("accel_bias", "accel", "bias", 0.01), runs, source_rng(0, "accel_bias")
    )
    first = process.increment(1.0)
    np.testing.assert_array_equal(process.increment(2.0), 2.0 * first)
    assert np.std(first) == pytest.approx(0.01, rel=4.0 * math.sqrt(0.5 / (3 * runs)))


def test_tilt_is_not_a_process() -> None:
    with pytest.raises(InputError, match="initial condition"):
        ErrorProcess(ErrorSource("tilt", None, "tilt", 0.1), 10, source_rng(0, "tilt"))


def _bounded_spec() -> ImuSpec:
    return ImuSpec(
        gyro=SensorSpec("gyro", N=1e-3, K=1e-5, Q=1e-6, upper_bounds=frozenset({"K"})),
        accel=SensorSpec("accel", N=1e-3, R=1e-6),
    )


def test_upper_bounds_are_left_out_unless_asked() -> None:
    default = sources_from_spec(_bounded_spec(), horizon_s=60.0)
    assert [s.name for s in default.sources] == ["gyro_N", "accel_N"]
    assert default.left_out == ("gyro K",)
    text = " ".join(map(str, default.notes))
    assert "upper bounds only" in text and "pass include_bounds to include" in text
    assert "not propagated: gyro Q, accel R" in text
    included = sources_from_spec(_bounded_spec(), horizon_s=60.0, include_bounds=True)
    assert [s.name for s in included.sources] == ["gyro_N", "gyro_K", "accel_N"]
    assert included.left_out == ()
    assert "included at their upper bounds: gyro K" in " ".join(map(str, included.notes))


def test_sources_follow_the_spec_in_si() -> None:
    spec = ImuSpec(
        gyro=SensorSpec("gyro", N=1e-3, bias=2e-4, B=3e-5, K=0.0),
        accel=SensorSpec("accel", bias=0.01),
    )
    chosen = sources_from_spec(spec, horizon_s=60.0, tilt_rad=-0.01).sources
    assert [(s.name, s.process) for s in chosen] == [
        ("tilt", "tilt"), ("gyro_bias", "bias"), ("gyro_N", "white"), ("gyro_B", "markov"),
        ("accel_bias", "bias"),
    ]  # fmt: skip
    assert chosen[0].sigma == 0.01 and chosen[1].sigma == 2e-4 and chosen[2].sigma == 1e-3
    # No floor tau known: the peak at the horizon, T = 60 s / 1.89.
    assert chosen[3].correlation_time_s == pytest.approx(60.0 / GM_PEAK_TAU)
    assert chosen[3].sigma == pytest.approx(FLICKER_FLOOR * 3e-5 / GM_ADEV_PEAK)


def test_where_the_floor_tau_comes_from() -> None:
    mtx = get_preset("MTx")
    gyro, accel = (s for s in sources_from_spec(mtx, horizon_s=60.0).sources if s.floor_s)
    # The lecture's MTx table: gyro z floor at 270 s, accelerometer x at 670 s.
    assert gyro.correlation_time_s == pytest.approx(270.0 / GM_PEAK_TAU)
    assert accel.correlation_time_s == pytest.approx(670.0 / GM_PEAK_TAU)
    given = sources_from_spec(mtx, horizon_s=60.0, floor_tau_s={"gyro": 100.0}).sources
    assert next(s.correlation_time_s for s in given if s.floor_s) == pytest.approx(
        100.0 / GM_PEAK_TAU
    )
    # A floor tau carried by the spec (a field the spec may gain) is taken before the preset's.
    part = SensorSpec("gyro", B=1e-4)
    object.__setattr__(part, "floor_tau_s", 50.0)
    carried = sources_from_spec(ImuSpec(gyro=part), horizon_s=60.0).sources[0]
    assert carried.correlation_time_s == pytest.approx(50.0 / GM_PEAK_TAU)
    with pytest.raises(InputError, match="floor tau"):
        sources_from_spec(mtx, horizon_s=60.0, floor_tau_s={"gyro": -1.0})


def test_leaving_a_source_out_keeps_the_draws_of_the_others() -> None:
    both = ImuSpec(gyro=SensorSpec("gyro", N=1e-3), accel=SensorSpec("accel", N=1e-3))
    alone = ImuSpec(gyro=SensorSpec("gyro", N=1e-3))
    a = predict_drift(both, duration_s=5.0, runs=20, seed=9)
    b = predict_drift(alone, duration_s=5.0, runs=20, seed=9)
    np.testing.assert_array_equal(
        a.by_source["gyro_N"]["horizontal_m"].rms, b.by_source["gyro_N"]["horizontal_m"].rms
    )
    c = predict_drift(alone, duration_s=5.0, runs=20, seed=10)
    assert not np.array_equal(
        c.by_source["gyro_N"]["horizontal_m"].rms, b.by_source["gyro_N"]["horizontal_m"].rms
    )
