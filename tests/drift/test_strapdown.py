"""The strapdown propagator: the rotation update, orthogonality, the integration scheme."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from imuchar.drift import strapdown
from imuchar.drift.predict import predict_drift
from imuchar.spec.model import ImuSpec
from imuchar.units import STANDARD_GRAVITY


def _random_vectors(rng: np.random.Generator, norms: list[float]) -> np.ndarray:
    directions = rng.standard_normal((len(norms), 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return directions * np.asarray(norms)[:, None]


NORMS = [0.0, 1e-300, 1e-12, 1e-8, 1e-4, 0.01, 0.3, 1.0, 2.0, math.pi - 1e-9, math.pi, 4.0, 10.0]


def test_rotation_step_is_the_matrix_exponential_of_the_skew_matrix() -> None:
    rng = np.random.default_rng(1)
    theta = _random_vectors(rng, NORMS * 3)
    got = strapdown.rotation_step(theta)
    for vector, matrix in zip(theta, got, strict=True):
        brute = scipy.linalg.expm(strapdown.skew(vector))
        # expm's own rounding grows with the norm (scaling and squaring): 3.6e-14 at s = 4,
        # where the closed form is within 8e-16 of a 40-digit exponential.
        tolerance = 1e-14 * max(1.0, float(np.linalg.norm(vector)))
        np.testing.assert_allclose(matrix, brute, rtol=0, atol=tolerance)


def test_rotation_step_literal_lecture_formula() -> None:
    """I + sin(s)/s B + (1 - cos s)/s^2 B^2 with B @ B, as the lecture writes it."""
    rng = np.random.default_rng(2)
    for vector in _random_vectors(rng, [0.1, 1.0, 2.5]):
        b = strapdown.skew(vector)
        s = float(np.linalg.norm(vector))
        literal = np.eye(3) + math.sin(s) / s * b + (1.0 - math.cos(s)) / s**2 * (b @ b)
        np.testing.assert_allclose(strapdown.rotation_step(vector), literal, atol=1e-15)


def test_skew_is_the_cross_product() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((2, 3))
    np.testing.assert_allclose(strapdown.skew(a) @ b, np.cross(a, b), atol=1e-15)


def test_rotation_angle_recovers_the_norm_even_when_small() -> None:
    rng = np.random.default_rng(4)
    norms = [1e-10, 1e-7, 1e-3, 0.5, 2.0, 3.0, math.pi - 1e-6]
    theta = _random_vectors(rng, norms)
    matrices = np.array([scipy.linalg.expm(strapdown.skew(v)) for v in theta])
    np.testing.assert_allclose(strapdown.rotation_angle(matrices), norms, rtol=1e-9, atol=0)
    assert strapdown.rotation_angle(np.eye(3)) == 0.0


def test_attitude_stays_orthogonal_over_many_steps() -> None:
    rng = np.random.default_rng(5)
    runs, steps = 8, 20000
    state = strapdown.NavState.start(np.broadcast_to(np.eye(3), (runs, 3, 3)).copy())
    dv = np.zeros((runs, 3))
    for _ in range(steps):
        strapdown.step(state, rng.standard_normal((runs, 3)) * 0.05, dv, 0.01)
    c = state.attitude
    error = np.einsum("nji,njk->nik", c, c) - np.eye(3)
    assert np.max(np.abs(error)) < 1e-12
    np.testing.assert_allclose(np.linalg.det(c), 1.0, atol=1e-12)


def test_rotations_about_one_axis_add_up() -> None:
    """n steps of a constant rate about a fixed axis give exp(n B) (they commute)."""
    axis = np.array([[0.3, -0.5, 0.8]]) / math.sqrt(0.98)
    state = strapdown.NavState.start(np.eye(3)[None].copy())
    for _ in range(1000):
        strapdown.step(state, axis * 0.0123, np.zeros((1, 3)), 0.01)
    expected = scipy.linalg.expm(strapdown.skew(axis[0] * 12.3))
    np.testing.assert_allclose(state.attitude[0], expected, atol=1e-12)


def test_constant_tilt_gives_exact_quadratic_position() -> None:
    """A constant attitude and specific force: v = a t and p = a t^2 / 2 to rounding."""
    tilt = math.radians(1.0)
    g = STANDARD_GRAVITY
    state = strapdown.NavState.start(strapdown.tilt_matrix(tilt)[None].copy())
    dt, n = 0.05, 600
    for _ in range(n):
        strapdown.step(state, np.zeros((1, 3)), np.array([[0.0, 0.0, g * dt]]), dt)
    t = n * dt
    # R_x(tilt) (0, 0, g) = (0, -g sin, g cos): y and z receive the error.
    expected_a = np.array([0.0, -g * math.sin(tilt), g * (math.cos(tilt) - 1.0)])
    np.testing.assert_allclose(state.velocity_m_s[0], expected_a * t, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(
        state.position_m[0], expected_a * t * t / 2.0, rtol=1e-11, atol=1e-12
    )


@pytest.mark.parametrize("n", [1, 2, 10, 100])
def test_gyro_bias_position_after_n_steps_is_the_trapezoid_rule(n: int) -> None:
    """A small gyro bias b about y over n equal steps: p_x = g b t^3 / 6 (1 + 1 / (2 n^2)).

    By hand: phi_k = b k h; the mean attitude of step k tips g by b (k + 1/2) h, so
    v_n = g b h^2 n^2 / 2 (exact), and the trapezoid p_n = (h / 2) sum (v_k + v_(k+1))
    = g b h^3 (2 n^3 + n) / 12.
    """
    b, h, g = 1e-9, 0.1, STANDARD_GRAVITY
    state = strapdown.NavState.start(np.eye(3)[None].copy())
    for _ in range(n):
        strapdown.step(state, np.array([[0.0, b * h, 0.0]]), np.array([[0.0, 0.0, g * h]]), h)
    t = n * h
    assert state.velocity_m_s[0, 0] == pytest.approx(g * b * t * t / 2.0, rel=1e-6)
    exact = g * b * t**3 / 6.0
    assert state.position_m[0, 0] == pytest.approx(exact * (1.0 + 1.0 / (2 * n * n)), rel=1e-6)


def test_earth_rate_is_sensed_and_compensated() -> None:
    """A still IMU senses the Earth rate; without compensation it would turn at that rate."""
    lat = 48.0
    omega = strapdown.earth_rate_n(lat)
    np.testing.assert_allclose(np.linalg.norm(omega), strapdown.EARTH_RATE_RAD_S, rtol=1e-15)
    assert omega[1] == pytest.approx(strapdown.EARTH_RATE_RAD_S * math.cos(math.radians(lat)))
    dt, n = 0.1, 600
    dv = np.array([[0.0, 0.0, STANDARD_GRAVITY * dt]])
    for rate, expected_angle in ((omega, 0.0), (None, strapdown.EARTH_RATE_RAD_S * n * dt)):
        state = strapdown.NavState.start(np.eye(3)[None].copy())
        for _ in range(n):
            strapdown.step(state, omega[None] * dt, dv, dt, earth_rate=rate)
        angle = float(strapdown.rotation_angle(state.attitude)[0])
        assert angle == pytest.approx(expected_angle, abs=1e-14)


@pytest.mark.parametrize("latitude", [None, 45.0, -89.0])
def test_no_sensor_error_no_drift(latitude: float | None) -> None:
    p = predict_drift(ImuSpec(), duration_s=60.0, runs=20, latitude_deg=latitude)
    assert p.sources == ()
    assert np.max(p.curves["attitude_deg"].p95) < 1e-12
    assert np.max(p.curves["velocity_m_s"].p95) < 1e-11
    assert np.max(p.curves["horizontal_m"].p95) < 1e-9
    assert np.max(p.curves["vertical_m"].p95) < 1e-9
