"""The closed-form laws, against the lecture's formulas, quadrature and their limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate

from imuchar.drift.laws import integral_sd, markov_factor, source_law
from imuchar.drift.sources import GM_PEAK_TAU, ErrorSource
from imuchar.errors import InputError
from imuchar.units import STANDARD_GRAVITY

T = np.array([0.5, 1.0, 10.0, 60.0, 7200.0])


def test_white_bias_and_walk_laws_are_the_lecture_formulas() -> None:
    n_, b, k = 2e-3, 3e-4, 5e-5
    hand = {
        ("white", 1): n_ * np.sqrt(T),
        ("white", 2): n_ * T**1.5 / math.sqrt(3.0),
        ("white", 3): n_ * T**2.5 / math.sqrt(20.0),
        ("bias", 1): b * T,
        ("bias", 2): b * T**2 / 2.0,
        ("bias", 3): b * T**3 / 6.0,
        ("walk", 1): k * T**1.5 / math.sqrt(3.0),
        ("walk", 2): k * T**2.5 / math.sqrt(20.0),
        ("walk", 3): k * T**3.5 / math.sqrt(252.0),
    }
    sizes = {"white": n_, "bias": b, "walk": k}
    for (process, n), expected in hand.items():
        got = integral_sd(process, n, T, sizes[process])  # type: ignore[arg-type]
        np.testing.assert_allclose(got, expected, rtol=1e-14)


def _remainder(n: int, u: float) -> float:
    return math.exp(-u) - sum((-u) ** k / math.factorial(k) for k in range(n))


@pytest.mark.parametrize("n", [1, 2, 3])
def test_markov_factor_against_quadrature(n: int) -> None:
    xs = [0.1, 0.7, 1.999, 2.001, 5.0, 40.0, 1000.0]
    got = markov_factor(n, xs)
    for x, value in zip(xs, got, strict=True):
        quad, _ = scipy.integrate.quad(
            lambda u: _remainder(n, u) ** 2, 0.0, x, limit=400, epsabs=0.0, epsrel=1e-13
        )
        assert value == pytest.approx(quad, rel=1e-10)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_markov_factor_limits(n: int) -> None:
    # x -> 0: x^(2n+1) / ((2n+1) (n!)^2), the next term relatively O(x).
    small = 1e-4
    leading = small ** (2 * n + 1) / ((2 * n + 1) * math.factorial(n) ** 2)
    assert markov_factor(n, small) == pytest.approx(leading, rel=2e-4)
    # x -> infinity: x^(2n-1) / ((2n-1) ((n-1)!)^2), relatively O(1/x).
    large = 1e7
    leading = large ** (2 * n - 1) / ((2 * n - 1) * math.factorial(n - 1) ** 2)
    assert markov_factor(n, large) == pytest.approx(leading, rel=1e-6)


def _markov_variance_by_covariance(n: int, t: float, q: float, tau: float) -> float:
    """Var of the n-fold integral by the double integral of the covariance of a Gauss-Markov
    process started at zero: cov(x(s), x(u)) = q^2 (exp(-|s-u|/T) - exp(-(s+u)/T)), and the
    n-fold integral weighs x(s) by (t - s)^(n-1) / (n-1)!."""

    def weight(s: float) -> float:
        return (t - s) ** (n - 1) / math.factorial(n - 1)

    def integrand(u: float, s: float) -> float:
        cov = q * q * (math.exp(-abs(s - u) / tau) - math.exp(-(s + u) / tau))
        return weight(s) * weight(u) * cov

    # Twice the triangle u < s, so that the kink of |s - u| is on the boundary.
    value, _ = scipy.integrate.dblquad(
        integrand, 0.0, t, 0.0, lambda s: s, epsabs=0.0, epsrel=1e-10
    )
    return 2.0 * float(value)


@pytest.mark.parametrize(("n", "t", "tau"), [(1, 60.0, 31.7), (2, 30.0, 100.0), (3, 60.0, 20.0)])
def test_markov_law_is_the_double_integral_of_its_covariance(n: int, t: float, tau: float) -> None:
    q = 3e-4
    expected = math.sqrt(_markov_variance_by_covariance(n, t, q, tau))
    got = float(integral_sd("markov", n, [t], q, tau)[0])
    assert got == pytest.approx(expected, rel=1e-6)


def test_markov_law_tends_to_a_walk_and_to_white_noise() -> None:
    q, t = 1e-3, 60.0
    for n in (1, 2, 3):
        long_tau = 1e6  # t << T: a rate random walk of K = q sqrt(2 / T)
        walk = integral_sd("walk", n, [t], q * math.sqrt(2.0 / long_tau))[0]
        assert integral_sd("markov", n, [t], q, long_tau)[0] == pytest.approx(walk, rel=1e-4)
        short = 1e-4  # t >> T: white noise of N = q sqrt(2 T)
        white = integral_sd("white", n, [t], q * math.sqrt(2.0 * short))[0]
        assert integral_sd("markov", n, [t], q, short)[0] == pytest.approx(white, rel=1e-4)


def test_peak_at_the_horizon_is_within_10_percent_of_the_worst() -> None:
    """The default correlation time (peak at the horizon) drifts about the most there."""
    horizon, q = 60.0, 1.0
    taus = np.geomspace(0.1, 1e5, 400)
    for n in (1, 2, 3):
        default = float(integral_sd("markov", n, [horizon], q, horizon / GM_PEAK_TAU)[0])
        worst = float(np.max(q * taus**n * np.sqrt(2.0 * markov_factor(n, horizon / taus))))
        assert 0.9 * max(worst, default) <= default


def test_tilt_law_is_exact_and_is_woodman_s_example() -> None:
    tilt = math.radians(0.05)
    law = source_law(ErrorSource("tilt", None, "tilt", tilt), [30.0])
    g = STANDARD_GRAVITY
    # Woodman (2007): 0.05 deg of tilt puts 0.0086 m/s^2 of gravity on the horizontal axes,
    # and 1/2 a t^2 = 3.85 m after 30 s (the report's 7.7 m is a t^2).
    a = g * math.sin(tilt)
    assert round(a, 4) == 0.0086
    assert law.horizontal_m[0] == pytest.approx(0.5 * a * 900.0, rel=1e-15)
    assert round(float(law.horizontal_m[0]), 2) == 3.85
    assert law.attitude_rad[0] == tilt
    assert law.vertical_m[0] == pytest.approx(g * (1.0 - math.cos(tilt)) * 450.0, rel=1e-12)
    speed = math.hypot(a, g * (1.0 - math.cos(tilt))) * 30.0
    assert law.velocity_m_s[0] == pytest.approx(speed, rel=1e-12)


def test_norm_laws_count_the_axes() -> None:
    """Attitude: 3 axes; horizontal: 2; gyro errors reach the vertical only at second order."""
    t = np.array([10.0, 60.0])
    g = STANDARD_GRAVITY
    gyro = source_law(ErrorSource("gyro_N", "gyro", "white", 1e-3), t)
    np.testing.assert_allclose(gyro.attitude_rad, math.sqrt(3.0) * 1e-3 * np.sqrt(t))
    np.testing.assert_allclose(
        gyro.horizontal_m, math.sqrt(2.0) * g * 1e-3 * t**2.5 / math.sqrt(20.0)
    )
    np.testing.assert_allclose(gyro.velocity_m_s, math.sqrt(2.0) * g * 1e-3 * t**1.5 / 3**0.5)
    assert gyro.vertical_m is None
    accel = source_law(ErrorSource("accel_bias", "accel", "bias", 2e-3), t)
    np.testing.assert_allclose(accel.attitude_rad, 0.0)
    np.testing.assert_allclose(accel.velocity_m_s, math.sqrt(3.0) * 2e-3 * t)
    np.testing.assert_allclose(accel.horizontal_m, math.sqrt(2.0) * 2e-3 * t**2 / 2.0)
    assert accel.vertical_m is not None
    np.testing.assert_allclose(accel.vertical_m, 2e-3 * t**2 / 2.0)


def test_bad_law_requests() -> None:
    with pytest.raises(InputError, match="1, 2 or 3"):
        markov_factor(4, [1.0])
    with pytest.raises(InputError, match="correlation time"):
        integral_sd("markov", 1, [1.0], 1.0)
