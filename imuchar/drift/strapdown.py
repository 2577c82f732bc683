"""The strapdown navigation equations, vectorised over runs: attitude, velocity, position.

Frames: the navigation frame is local level, x and y horizontal, z up; gravity is
``(0, 0, -g)`` in it and a still, level accelerometer reads ``(0, 0, +g)``.  ``C`` is the
attitude matrix from body to navigation frame (``a_n = C a_b``).  Arrays carry the runs first:
``C`` has shape (runs, 3, 3), velocity and position (runs, 3); float64; SI units.

The attitude update is the exact rotation of the lecture notes (Woodman 2007, section 6.1):
for the angular increment theta of a step, with B its skew matrix and s = |theta|,
``C <- C (I + sin(s)/s B + (1 - cos(s))/s^2 B^2)``, the closed form of the series of
``exp(B)``.  With the Earth rate the navigation frame itself turns at ``omega_ie`` (in its own
axes), and ``C <- exp(-[omega_ie dt]) C exp(B)``.  The velocity increment of the step, measured
in the body frame, is rotated with the mean of the attitude before and after the step, gravity
and (with the Earth rate) the Coriolis term ``-2 omega_ie x v`` are added, and position is the
trapezoidal integral of velocity; both are exact for a constant attitude and a constant
specific force.  No transport rate and no Schuler feedback: a flat, non-rotating Earth unless
the Earth rate is given, which is what the errors of a still IMU over minutes need.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from imuchar.units import STANDARD_GRAVITY

FloatArray = npt.NDArray[np.float64]

EARTH_RATE_RAD_S = 7.2921150e-5
"""The Earth's rotation rate, rad/s (WGS 84)."""


def skew(vector: npt.ArrayLike) -> FloatArray:
    """The skew matrix ``[v x]`` of vectors, shape (..., 3) -> (..., 3, 3)."""
    v = np.asarray(vector, dtype=np.float64)
    out = np.zeros((*v.shape[:-1], 3, 3), dtype=np.float64)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    out[..., 0, 1] = -z
    out[..., 0, 2] = y
    out[..., 1, 0] = z
    out[..., 1, 2] = -x
    out[..., 2, 0] = -y
    out[..., 2, 1] = x
    return out


def rotation_step(theta: npt.ArrayLike) -> FloatArray:
    """The exact rotation of an angular increment: ``I + sin(s)/s B + (1 - cos s)/s^2 B^2``.

    Parameters
    ----------
    theta : array_like, shape (..., 3)
        Angular increments (rotation vectors), rad.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``exp(B)``, B the skew matrix of theta; the identity where theta is zero.

    Notes
    -----
    ``(1 - cos s)/s^2`` is computed as ``(sin(s/2) / (s/2))^2 / 2``, without the cancellation
    of ``1 - cos s``; both coefficients are 1 (and 1/2) at s = 0.  ``B^2 = theta theta^T -
    s^2 I`` saves a matrix product, so the result is ``cos(s) I + sin(s)/s B + (1 - cos s)/s^2
    theta theta^T``.
    """
    t = np.asarray(theta, dtype=np.float64)
    s = np.sqrt(np.einsum("...i,...i->...", t, t))
    nonzero = s > 0.0
    a = np.divide(np.sin(s), s, out=np.ones_like(s), where=nonzero)
    half = np.divide(np.sin(0.5 * s), 0.5 * s, out=np.ones_like(s), where=nonzero)
    b = 0.5 * half * half
    out: FloatArray = np.einsum("...i,...j->...ij", b[..., None] * t, t)
    diagonal = np.cos(s)  # 1 - b s^2
    for i in range(3):
        out[..., i, i] += diagonal
    at = a[..., None] * t
    out[..., 0, 1] -= at[..., 2]
    out[..., 0, 2] += at[..., 1]
    out[..., 1, 0] += at[..., 2]
    out[..., 1, 2] -= at[..., 0]
    out[..., 2, 0] -= at[..., 1]
    out[..., 2, 1] += at[..., 0]
    return out


def rotation_angle(matrix: npt.ArrayLike) -> FloatArray:
    """The angle of rotation matrices, rad, shape (..., 3, 3) -> (...), in [0, pi].

    ``atan2(|vee(C - C^T)| / 2, (trace C - 1) / 2)``: accurate for small angles, where
    ``arccos`` of the trace alone loses half the digits.
    """
    c = np.asarray(matrix, dtype=np.float64)
    sx = c[..., 2, 1] - c[..., 1, 2]
    sy = c[..., 0, 2] - c[..., 2, 0]
    sz = c[..., 1, 0] - c[..., 0, 1]
    sine = 0.5 * np.sqrt(sx * sx + sy * sy + sz * sz)
    cosine = 0.5 * (c[..., 0, 0] + c[..., 1, 1] + c[..., 2, 2] - 1.0)
    result: FloatArray = np.arctan2(sine, cosine)
    return result


def tilt_matrix(angle_rad: float) -> FloatArray:
    """A rotation by ``angle_rad`` about the navigation x axis, shape (3, 3)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]], dtype=np.float64)


def earth_rate_n(latitude_deg: float) -> FloatArray:
    """The Earth rate in the local-level frame (x east, y north, z up), rad/s, shape (3,)."""
    lat = math.radians(latitude_deg)
    rate: FloatArray = np.array([0.0, math.cos(lat), math.sin(lat)]) * EARTH_RATE_RAD_S
    return rate


@dataclass
class NavState:
    """The navigation solution of ``runs`` runs (mutable: :func:`step` updates it in place).

    Attributes
    ----------
    attitude : ndarray, shape (runs, 3, 3)
        C, body to navigation frame.
    velocity_m_s : ndarray, shape (runs, 3)
        In the navigation frame, m/s.
    position_m : ndarray, shape (runs, 3)
        In the navigation frame, m.
    """

    attitude: FloatArray
    velocity_m_s: FloatArray
    position_m: FloatArray

    @classmethod
    def start(cls, initial_attitude: FloatArray) -> NavState:
        """At rest at the origin, attitude (runs, 3, 3) copied."""
        runs = initial_attitude.shape[0]
        return cls(
            np.array(initial_attitude, dtype=np.float64),
            np.zeros((runs, 3), dtype=np.float64),
            np.zeros((runs, 3), dtype=np.float64),
        )


def step(
    state: NavState,
    delta_theta_b: FloatArray,
    delta_v_b: FloatArray,
    dt_s: float,
    *,
    earth_rate: FloatArray | None = None,
    gravity_m_s2: float = STANDARD_GRAVITY,
) -> None:
    """Advance the navigation solution by one step of ``dt_s`` seconds, in place.

    Parameters
    ----------
    state : NavState
    delta_theta_b : ndarray, shape (runs, 3)
        The gyros' angular increments over the step (integral of the measured rate), rad.
    delta_v_b : ndarray, shape (runs, 3)
        The accelerometers' velocity increments over the step (integral of the measured
        specific force), m/s.
    dt_s : float
        The step, s.
    earth_rate : ndarray, shape (3,), optional
        The navigation frame's rotation (the Earth rate in local-level axes), rad/s; ``None``
        for a non-rotating frame.
    gravity_m_s2 : float
        g; gravity is ``(0, 0, -g)`` in the navigation frame.
    """
    before = state.attitude
    after = before @ rotation_step(delta_theta_b)
    if earth_rate is not None:
        after = rotation_step(-earth_rate * dt_s) @ after
    mean_attitude = 0.5 * (before + after)
    dv_n = np.einsum("nij,nj->ni", mean_attitude, delta_v_b)
    dv_n[:, 2] -= gravity_m_s2 * dt_s
    v0 = state.velocity_m_s
    if earth_rate is not None:
        v_mid = v0 + 0.5 * dv_n
        dv_n -= 2.0 * dt_s * np.cross(earth_rate, v_mid)
    v1 = v0 + dv_n
    state.position_m += 0.5 * dt_s * (v0 + v1)
    state.velocity_m_s = v1
    state.attitude = after
