"""Chi-squared quantiles from numpy and the standard library alone, without scipy.special,
whose import costs 0.13-0.3 s of every ``imuchar allan`` run (its array-API layer calls
``hasattr(numpy, name)`` for every name in ``dir(numpy)``, importing ``numpy.f2py``...).

``chi2.ppf(q, nu) = 2 x``, x solving P(a, x) = q (a = nu / 2; P and Q = 1 - P the regularized
incomplete gamma functions), or Q(a, x) = 1 - q for q > 1/2 (1 - q is exact there): Halley's
steps on ln P (ln Q) in ln x from the start of Numerical Recipes' ``invgammp`` (3rd ed.,
6.2.1).  P and Q: below a = 100 the series (DLMF 8.7.1) and Legendre's continued fraction
(DLMF 8.9.2); from a = 100 Gauss-Legendre quadrature of the integral, as NR's ``gammpapprox``.

Accuracy against mpmath (tests/allan/test_chi2.py): relative errors below 4e-15 for nu in
0.5 .. 1e7 and q in 1e-6 .. 1 - 1e-6; 3.2e-14 for nu >= 0.5 and q from 1e-300 to 1 - 1e-12
(ln x is rounded on the way: up to 8 ulps times |ln x|); 1.4e-12 down to nu = 1e-3 (the
rounding of math.lgamma and of 1 - P).  scipy 1.17's gammaincinv errs by up to 1e-5 for
nu > 1e5 and q < 3e-6.  The few hundred quantiles of a run take a few milliseconds.
"""

from __future__ import annotations

import functools
import math
from typing import Final

import numpy as np
import numpy.typing as npt

from imuchar.errors import InputError

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_EPS: Final = 2.0**-53
_LN_2PI: Final = math.log(2.0 * math.pi)
#: From this a on: ln Gamma by Stirling's series, and x carried as x e^step (not e^u).
_A_LARGE: Final = 10.0
#: From this a on, P and Q by quadrature, the integrand cut at e^-_CUT of its value at x.
_A_QUADRATURE: Final = 100.0
_CUT: Final = 40.0
#: Below a = 100, Q = 1 - P (the series) where the Q solved for is at least e^this.
_LOG_Q_SERIES: Final = math.log(0.05)
#: The steps stop once the last, in units of ln T's scale, is below this (Halley's steps
#: leave an error of the order of its cube).
_STEP_TOL: Final = 1e-6
#: B_2j / (2j (2j - 1)), j = 1..7: Stirling's series of ln Gamma*(a) = ln Gamma(a) -
#: (a - 1/2) ln a + a - ln(2 pi) / 2 (DLMF 5.11.1), below 1e-16 from a = 10.
_STIRLING: Final = (1 / 12, -1 / 360, 1 / 1260, -1 / 1680, 1 / 1188, -691 / 360360, 1 / 156)


def chi2_quantile(q: float | npt.ArrayLike, nu: npt.ArrayLike) -> FloatArray:
    """Quantile of the chi-squared distribution: x with P(chi2_nu <= x) = q.

    Parameters
    ----------
    q : float or array_like of float
        Probabilities, 0 <= q <= 1.
    nu : array_like of float
        Degrees of freedom, finite and > 0 (need not be integers); broadcast against ``q``.

    Returns
    -------
    ndarray of float64, the broadcast shape of ``q`` and ``nu``
        ``scipy.stats.chi2.ppf(q, nu)``, i.e. ``2 scipy.special.gammaincinv(nu / 2, q)``:
        0 where q = 0 (and, as scipy's, where it is below the smallest float), inf where q = 1.

    Raises
    ------
    InputError
        A q outside [0, 1] or NaN, or a nu that is not finite and > 0.

    Examples
    --------
    >>> round(float(chi2_quantile(0.95, 1.0)), 12)
    3.841458820694
    """
    q_arr = np.asarray(q, dtype=np.float64)
    nu_arr = np.asarray(nu, dtype=np.float64)
    if np.count_nonzero((q_arr >= 0.0) & (q_arr <= 1.0)) != q_arr.size:
        raise InputError(f"probabilities must be within 0 .. 1, got {q_arr.ravel()[:5]} ...")
    if np.count_nonzero((nu_arr > 0.0) & (nu_arr < np.inf)) != nu_arr.size:
        raise InputError(f"degrees of freedom must be finite and > 0, got {nu_arr.ravel()[:5]} ...")
    q_arr, nu_arr = np.broadcast_arrays(q_arr, nu_arr)
    p = q_arr.ravel()
    x = np.where(p == 1.0, np.inf, 0.0)
    inside = np.flatnonzero((p > 0.0) & (p < 1.0))
    if inside.size:
        x[inside] = _gamma_quantile(0.5 * nu_arr.ravel()[inside], p[inside])
    return (2.0 * x).reshape(q_arr.shape)


def _gamma_quantile(a: FloatArray, p: FloatArray) -> FloatArray:
    """x with P(a, x) = p, elementwise, for a > 0 and 0 < p < 1.

    Halley's steps on f(u) = ln T(e^u) - ln t (T = P, t = p up to p = 1/2; T = Q, t = 1 - p
    above): f' = +-x p(x) / T (p the density), f'' = f' d, d = a - x - f', so the step is
    -h / (1 - h d / 2), h = f / f' (its factor kept within [1/2, 2], the step within +-20).
    """
    upper = p > 0.5
    log_t = np.log(np.where(upper, 1.0 - p, p))
    sign = np.where(upper, -1.0, 1.0)
    large = a >= _A_LARGE
    lgam = np.array([math.lgamma(v) for v in a.tolist()])  # below a = 10 (and for the start)
    a_large = a[large]
    # ln sqrt(a / 2 pi) - ln Gamma*(a), ln Gamma* by Stirling's series
    c_large = 0.5 * (np.log(a_large) - _LN_2PI) - np.polyval(_STIRLING[::-1], a_large**-2) / a_large
    u = _start(a, p, upper, lgam)
    x = np.exp(u)
    live = np.ones(a.shape, dtype=bool)  # each element's steps end with its own convergence
    for _ in range(60):
        log_xp = a * u - x - lgam  # ln(x^a e^-x / Gamma(a))
        # From a = 10: -a (lambda - 1 - ln lambda) + ln sqrt(a / 2 pi) - ln Gamma*(a), lambda
        # = x / a, with lambda - 1 - ln lambda = mu - ln(1 + mu) near 1: no cancellation.
        mu = (x[large] - a_large) / a_large
        near = np.abs(mu) < 0.5
        phi = mu - np.where(near, np.log1p(np.where(near, mu, 0.0)), np.log(x[large] / a_large))
        log_xp[large] = c_large - a_large * phi
        log_tail = _log_tail(a, x, upper, log_t, log_xp)
        slope = sign * np.exp(log_xp - log_tail)
        h = (log_tail - log_t) / slope
        d = a - x - slope
        factor = np.clip(1.0 / (1.0 - 0.5 * h * d), 0.5, 2.0)
        step = np.where(live, np.clip(-h * factor, -20.0, 20.0), 0.0)
        u = u + step
        x = np.where(large, x * np.exp(step), np.exp(u))  # from a = 10 ln x is not rounded
        live &= np.abs(step) * np.maximum(np.maximum(np.abs(slope), np.abs(d)), 1.0) > _STEP_TOL
        if not live.any():  # NaN too ends the steps
            break
    return x


def _start(a: FloatArray, p: FloatArray, upper: BoolArray, lgam: FloatArray) -> FloatArray:
    """Starting ln x, as Numerical Recipes' invgammp (3rd ed., section 6.2.1)."""
    r = np.sqrt(-2.0 * np.log(np.where(upper, 1.0 - p, p)))
    z = r - (2.515517 + r * (0.802853 + r * 0.010328)) / (
        1.0 + r * (1.432788 + r * (0.189269 + r * 0.001308))
    )  # A&S 26.2.23: the normal quantile of the tail, within 4.5e-4
    cube = 1.0 - 1.0 / (9.0 * a) + np.where(upper, z, -z) / (3.0 * np.sqrt(a))
    u = np.log(a) + 3.0 * np.log(np.maximum(cube, 1e-100))
    # P(a, x) <= x^a / Gamma(1 + a): never above the root, the better start in the lower tail.
    u = np.where(upper, u, np.maximum(u, (np.log(p) + lgam + np.log(a)) / a))
    small = a < 1.0
    if small.any():
        # invgammp below a = 1: x = (p / s)^(1/a) up to p = s, 1 - ln((1 - p) / (1 - s)) above.
        a_s, p_s = a[small], p[small]
        s = 1.0 - a_s * (0.253 + a_s * 0.12)
        low = p_s < s
        u_high = np.log(1.0 - np.log(np.where(low, 0.5, (1.0 - p_s) / (1.0 - s))))
        u[small] = np.where(low, (np.log(p_s) - np.log(s)) / a_s, u_high)
    return u


def _log_tail(
    a: FloatArray, x: FloatArray, upper: BoolArray, log_t: FloatArray, log_xp: FloatArray
) -> FloatArray:
    """ln P(a, x), or ln Q(a, x) where ``upper``, given ln(x^a e^-x / Gamma(a)).

    Below a = 100 by the series, also as Q = 1 - P where x < a + 1 or Q >= 0.05, and by the
    continued fraction elsewhere; from it by quadrature, over the tail on the side of x away
    from the peak of the density at a - 1 (the other one as 1 minus it).
    """
    out = np.empty_like(x)
    quadrature = a >= _A_QUADRATURE
    series = ~quadrature & (~upper | (x < a + 1.0) | (log_t >= _LOG_Q_SERIES))
    if (i := quadrature).any():
        above = x[i] >= a[i] - 1.0
        log_c = log_xp[i] - np.log(x[i]) + np.log(_quadrature(a[i], x[i], above))
        out[i] = np.where(above == upper[i], log_c, np.log1p(-np.exp(log_c)))
    if (i := series).any():
        log_p = log_xp[i] - np.log(a[i]) + np.log(_series(a[i], x[i]))
        out[i] = np.where(upper[i], np.log1p(-np.exp(log_p)), log_p)
    if (i := ~quadrature & ~series).any():
        out[i] = log_xp[i] + np.log(_continued_fraction(a[i], x[i]))
    return out


def _series(a: FloatArray, x: FloatArray) -> FloatArray:
    """sum_{n >= 0} x^n / ((a + 1) ... (a + n)), 64 terms a time, to the rounding of float64:
    once x < a + n + 1, the rest after the term t_n is below t_n x / (a + n + 1 - x)."""
    total = np.ones_like(x)
    last = np.ones_like(x)
    live = np.ones(x.shape, dtype=bool)
    for j in range(1, 100_000, 64):
        terms = last[:, None] * np.cumprod(x[:, None] / (a[:, None] + np.arange(j, j + 64)), 1)
        total += np.where(live, terms.sum(axis=1), 0.0)
        last = terms[:, -1]
        gap = a + (j + 64) - x
        live &= (gap <= 0.0) | (last * x > 0.25 * _EPS * gap * total)
        if not live.any():
            break
    return total


def _continued_fraction(a: FloatArray, x: FloatArray) -> FloatArray:
    """Legendre's fraction 1 / (b_0 - 1 (1 - a) / (b_1 - 2 (2 - a) / (b_2 - ...))),
    b_n = x + 2 n + 1 - a, by the modified Lentz method (here 10 to 60 terms)."""
    b = x + 1.0 - a
    c = np.full_like(x, 1e300)
    d = 1.0 / b
    h = d.copy()
    value = np.full_like(x, np.nan)
    live = np.ones(x.shape, dtype=bool)
    for start in range(1, 10_000, 8):
        for n in range(start, start + 8):
            an = n * (a - n)
            b = b + 2.0
            d = 1.0 / (an * d + b)
            c = b + an / c
            h *= c * d
        done = live & ~(np.abs(c * d - 1.0) > 2.0 * _EPS)
        value[done] = h[done]
        live &= ~done
        if not live.any():
            break
    return value


def _quadrature(a: FloatArray, x: FloatArray, above: BoolArray) -> FloatArray:
    """Gamma(a, x) where ``above`` (x >= a - 1), gamma(a, x) elsewhere, over x^(a-1) e^-x:
    the integral over tau > 0 (tau < x) of e^-h, h = tau - b ln(1 + tau / x) (-tau - b ln(1 -
    tau / x)), b = a - 1, convex and rising from 0, up to h = _CUT by 32-point Gauss-Legendre:
    relative errors of about 1e-13 (rounding at the nodes), below 1e-15 in the quantile."""
    b = a - 1.0
    sign = np.where(above, 1.0, -1.0)
    slope = np.abs(b / x - 1.0)
    curvature = b / (x * x)
    w = (np.sqrt(slope * slope + 2.0 * _CUT * curvature) - slope) / curvature
    w = np.where(above, w, np.minimum(w, 0.999 * x))
    for _ in range(6):  # monotone from the second step on (h is convex)
        s = sign * w / x
        w = w - (sign * w - b * np.log1p(s) - _CUT) / (sign * (1.0 - b / (x * (1.0 + s))))
    nodes, weights = _gauss_legendre()
    tau = w[:, None] * nodes
    h = sign[:, None] * tau - b[:, None] * np.log1p(sign[:, None] * tau / x[:, None])
    integral: FloatArray = w * (np.exp(-h) * weights).sum(axis=1)  # not @: BLAS rounds by shape
    return integral


@functools.cache
def _gauss_legendre(n: int = 32) -> tuple[FloatArray, FloatArray]:
    """Nodes and weights of Gauss-Legendre quadrature on [0, 1]: Newton's steps on P_n."""
    y = np.cos(np.pi * (np.arange(1, n + 1) - 0.25) / (n + 0.5))
    for _ in range(8):
        p0, p1 = np.ones_like(y), y
        for k in range(2, n + 1):
            p0, p1 = p1, ((2 * k - 1) * y * p1 - (k - 1) * p0) / k
        derivative = n * (y * p1 - p0) / (y * y - 1.0)
        y = y - p1 / derivative
    return 0.5 * (1.0 - y), 1.0 / ((1.0 - y * y) * derivative * derivative)
