"""Chi-squared quantiles from numpy and the standard library alone, without scipy.special.

Why not scipy.special: importing it costs 0.13-0.2 s of every ``imuchar allan`` run on the
reference machine (scipy 1.17, numpy 2.4; ``python -X importtime -c "import numpy,
scipy.special"``), because scipy's array-API layer
(``scipy._lib.array_api_compat.numpy.clone_module``) calls ``hasattr(numpy, name)`` for every
name in ``dir(numpy)``, and that imports numpy's lazy submodules ``numpy.f2py`` (about 0.12 s),
``numpy.testing``, ``numpy.ma`` and ``numpy.random`` (``import imuchar.analysis`` took 0.37 s
with it, 0.13-0.17 s without).  The command needs only a few hundred quantiles, which this
module computes in about a millisecond.

Algorithm.  ``chi2.ppf(q, nu) = 2 x`` where x solves P(a, x) = q, a = nu / 2, P and Q = 1 - P
the regularized incomplete gamma functions; for q > 1/2 the equation solved is Q(a, x) = 1 - q
(1 - q is exact there).  Fourth-order steps on ln P (or ln Q) as a function of ln x, as in
Gil, Segura & Temme, SIAM J. Sci. Comput. 34 (2012) A2965, refine a start after Numerical
Recipes' ``invgammp`` (Press et al., 3rd ed., 6.2.1): the Cornish-Fisher expansion of the
chi-squared quantile (Abramowitz & Stegun 26.4.18) where it agrees with Wilson-Hilferty's
cube (26.4.17) to 10 % (from nu = 3), the cube elsewhere, the power law P ~ x^a / Gamma(1 + a)
in the lower tail, invgammp's guess below a = 1; their normal quantile is A&S 26.2.23
polished by two Newton steps on ``math.erfc``.  ln P and ln Q are concave in ln x for every
a (the log-gamma law is log-concave), so the steps cannot run away; one or two do from
a = 10, two or three below.
P and Q come from

- Temme's uniform asymptotic expansion for a >= 10 and |x / a - 1| <= 0.45 (DLMF 8.12.3,
  8.12.4, 8.12.7): a fixed number of terms where the series and the fraction below need
  O(sqrt(a)).  Its c_k(eta) are summed as Maclaurin series whose coefficients d_{k,n}
  (DLMF 8.12.11) were derived here from the recurrence of DLMF 8.12.9-8.12.14 in exact
  rational arithmetic; ``tests/allan/test_chi2.py`` derives them again and compares;
- for a < 1 and x < 1.5, P = x^a / Gamma(1 + a) (1 + a sum (-x)^n / (n! (a + n))) and Q from
  the same terms with expm1, which keeps Q's relative accuracy where P is close to 1
  (DiDonato & Morris, ACM TOMS 12 (1986) 377; Gil, Segura & Temme 2012);
- elsewhere the series P = x^a e^-x sum x^n / Gamma(a + n + 1) (DLMF 8.7.1), Q = 1 - P down to
  Q = 0.05, and below that Legendre's continued fraction for Q (DLMF 8.9.2) by the modified
  Lentz method.

ln Gamma(a) is Stirling's series (DLMF 5.11.1) from a = 10 and ``math.lgamma`` down to
a = 1/2; below, where math.lgamma's absolute error of 1e-15 would become 1e-12 of the quantile
at a = 5e-4, ln Gamma(1 + a) = ln Gamma(11 + a) - ln 10! - sum ln(1 + a / k) with the
Stirling difference written in log1p and expm1, good to a few ulps of a.

Accuracy, measured against quantiles solved in 32-digit mpmath on 664 points (nu from 1e-3 to
2e8 on a log grid, q from 1e-300 to 1 - 2^-50) and 5 more at nu = 5e8 and 1e9: a relative
error of at most 7.4 ulps (2^-52) times max(1, |ln x|), ln x being rounded on the way: below
2.5e-15 for results from 0.1 up, 8.7e-15 down to 1e-10 and 8.3e-14 down to the smallest
normal float; subnormal results (tiny nu, q not near 1) are within 3.3 subnormal spacings,
and those below 5e-324 are 0.  (Where nu > 2e6 and 1 - q < 1e-9 the 32-digit reference
itself falls short: re-solved at 45 digits, nu = 1e8 and q = 1 - 2^-50 agree to 1e-18.)  scipy
1.17's gammaincinv errs by up to 1e-5 for nu > 1e6 and q < 1e-6, and by 1e-12 at nu = 1e-3,
q = 0.9.  Speed: both quantiles of a 68 % interval for 300 nu from 0.5 to 2e6 take 1.0 ms,
of a 95 % interval 1.6 ms (the continued fraction, for nu < 20).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Final

import numpy as np
import numpy.typing as npt

from imuchar.errors import InputError

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
#: ln T and ln(x p(x)) at x (and at u = ln x), for the elements of one group.
Evaluator = Callable[[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]

_EPS: Final = 2.0**-53
_LN_2PI: Final = math.log(2.0 * math.pi)
#: From this a on: ln Gamma by Stirling's series, Temme's expansion near x = a.
_A_LARGE: Final = 10.0
#: Temme's expansion where |x / a - 1| starts below this (the coefficients below hold to
#: |eta| = 0.63, |x / a - 1| about 0.51 below a and 0.55 above).
_MU_TEMME: Final = 0.45
#: The small-a form of P and Q below these a and x.
_A_SMALL: Final = 1.0
_X_SMALL: Final = 1.5
#: Q from 1 - P (the series) down to this Q; the continued fraction below it.
_Q_SERIES: Final = 0.05
#: The steps stop once the last one, in units of the scale of ln T, is below this: the error
#: left is of the order of its fourth power.
_STEP_TOL: Final = 1e-4
_MAX_STEPS: Final = 50
#: Bernoulli numbers B_2j / (2j (2j - 1)), j = 1..9 (DLMF 5.11.1): Stirling's series.
_STIRLING: Final = (
    1 / 12,
    -1 / 360,
    1 / 1260,
    -1 / 1680,
    1 / 1188,
    -691 / 360360,
    1 / 156,
    -3617 / 122400,
    43867 / 244188,
)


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
        0 where q = 0, inf where q = 1.

    Raises
    ------
    InputError
        A q outside [0, 1] or NaN, or a nu that is not finite and > 0.

    Notes
    -----
    The method and its measured accuracy are in the module docstring.  Quantiles below the
    smallest float64 (tiny nu and q not close to 1) are 0, as scipy's.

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
    if q_arr.ndim == 0:
        return 2.0 * _quantile(float(q_arr), 0.5 * nu_arr.ravel()).reshape(nu_arr.shape)
    q_arr, nu_arr = np.broadcast_arrays(q_arr, nu_arr)
    return 2.0 * _gamma_quantile(0.5 * nu_arr.ravel(), q_arr.ravel()).reshape(q_arr.shape)


def _gamma_quantile(a: FloatArray, q: FloatArray) -> FloatArray:
    """x with P(a, x) = q, elementwise over one-dimensional a > 0 and 0 <= q <= 1.

    The work is vectorised over a for each distinct q (a confidence level or two in practice).
    """
    if q.size == 0:
        return np.empty_like(a)
    first = float(q[0])
    if np.count_nonzero(q != first) == 0:
        return _quantile(first, a)
    values, which = np.unique(q, return_inverse=True)
    x = np.empty_like(a)
    for j, p in enumerate(values.tolist()):
        i = np.flatnonzero(which == j)
        x[i] = _quantile(p, a[i])
    return x


def _quantile(p: float, a: FloatArray) -> FloatArray:
    """x with P(a, x) = p for one p in [0, 1], elementwise over a.

    The equation solved is ln T(x) = ln t, T = P where p <= 1/2 (t = p) and Q above
    (t = 1 - p, exact).  Each element keeps the method chosen at its start (the steps move it
    little): Temme's expansion, the small-a form, or the series (the continued fraction where
    Q < 0.05 is solved for).  One whose start was far enough off to end outside its method's
    range is solved again by the series or the fraction.
    """
    if p == 0.0 or a.size == 0:
        return np.zeros_like(a)
    if p == 1.0:
        return np.full_like(a, np.inf)
    upper = p > 0.5
    log_t = math.log(1.0 - p if upper else p)
    large = a >= _A_LARGE
    log_gamma = _log_gamma(a, large)
    u = _start(p, a, large, log_gamma)
    x = np.exp(u)
    temme = large & (np.abs(x - a) <= _MU_TEMME * a)
    small = (a < _A_SMALL) & (x < _X_SMALL)
    rest = ~(temme | small)
    classic = _fraction_evaluator if upper and p > 1.0 - _Q_SERIES else _series_evaluator
    for group, make in ((temme, _temme_evaluator), (small, _small_a_evaluator), (rest, classic)):
        count = np.count_nonzero(group)
        if count == a.size:
            x = _refine(make(a, upper, large, log_gamma), a, x, u, log_t, upper, large)
        elif count:
            i = np.flatnonzero(group)
            evaluate = make(a[i], upper, large[i], log_gamma[i])
            x[i] = _refine(evaluate, a[i], x[i], u[i], log_t, upper, large[i])
    stray = (temme & (np.abs(x - a) > 0.55 * a)) | (small & (x > 2.0))
    if stray.any():
        i = np.flatnonzero(stray)
        evaluate = classic(a[i], upper, large[i], log_gamma[i])
        x[i] = _refine(evaluate, a[i], x[i], np.log(x[i]), log_t, upper, large[i])
    return x


def _refine(
    evaluate: Evaluator,
    a: FloatArray,
    x: FloatArray,
    u: FloatArray,
    log_t: float,
    upper: bool,
    large: BoolArray,
) -> FloatArray:
    """Fourth-order steps on f(u) = ln T(e^u) - ln t, u = ln x, as Gil, Segura & Temme (2012).

    With p the gamma density, f1 = -+ x p(x) / T (minus for Q), f2 = f1 d with d = a - x - f1,
    and f3 = f1 (d^2 - x - f1 d).  The step reverts the cubic Taylor polynomial:
    -h (1 + c2 h + (2 c2^2 - c3) h^2) with h = f / f1, c2 = f2 / 2 f1, c3 = f3 / 6 f1 (the
    fourth-order member of Schroeder's first family), its factor kept within [1/2, 2] and the
    step within +-20; ln T is concave in u, so that even Newton's steps could not run away.
    The steps stop once |step| max(1, |f1|, |d|), the step in units of f's own scale, is
    below _STEP_TOL, the error left being of the order of its fourth power.  x is carried
    multiplied by e^step where a is large (no rounding of ln x), as e^u below a = 10, where
    it may underflow.
    """
    sign = -1.0 if upper else 1.0
    n_large = np.count_nonzero(large)
    for _ in range(_MAX_STEPS):
        log_tail, log_xp = evaluate(x, u)
        slope = sign * np.exp(log_xp - log_tail)
        h = (log_tail - log_t) / slope
        d = a - x - slope
        c2h = 0.5 * d * h
        c3h = (d * d - x - slope * d) * (h / 6.0)
        factor = np.minimum(np.maximum(1.0 + c2h + (2.0 * c2h * c2h - c3h * h), 0.5), 2.0)
        step = np.minimum(np.maximum(-h * factor, -20.0), 20.0)
        u = u + step
        if n_large == a.size:
            x = x * np.exp(step)
        elif n_large == 0:
            x = np.exp(u)
        else:
            x = np.where(large, x * np.exp(step), np.exp(u))
        size = np.abs(step) * np.maximum(np.maximum(np.abs(slope), np.abs(d)), 1.0)
        if np.count_nonzero(size > _STEP_TOL) == 0:
            break
    return x


def _log_gamma(a: FloatArray, large: BoolArray) -> FloatArray:
    """ln Gamma(1 + a) below _A_LARGE, Stirling's remainder ln Gamma*(a) from it on."""
    n_large = np.count_nonzero(large)
    if n_large == a.size:
        return _stirling(a)
    out = np.empty_like(a)
    if n_large:
        out[large] = _stirling(a[large])
    small = ~large
    a_small = a[small]
    # math.lgamma errs by up to 1.4e-15 (absolute) near a = 0 and 1; below a = 1/2, where
    # that error would be divided by a in the quantile, _log_gamma_1p.
    lg = np.array([math.lgamma(1.0 + v) for v in a_small.tolist()])
    tiny = a_small < 0.5
    if tiny.any():
        lg[tiny] = _log_gamma_1p(a_small[tiny])
    out[small] = lg
    return out


def _start(p: float, a: FloatArray, large: BoolArray, log_gamma: FloatArray) -> FloatArray:
    """Starting ln x, in the manner of Numerical Recipes' invgammp (3rd ed., section 6.2.1)."""
    z = _normal_quantile(p)
    cube = 1.0 - 1.0 / (9.0 * a) + z / (3.0 * np.sqrt(a))
    u = np.log(a) + 3.0 * np.log(np.maximum(cube, 1e-100))
    if float(a.max()) >= 1.5:
        # The Cornish-Fisher expansion of the chi-squared quantile (A&S 26.4.18) is closer from
        # nu = 3 on (4e-4 of the scale at nu = 20 and q = 0.01, 1e-8 at nu = 1000, where one
        # step then does), and is taken where it agrees with the cube to 10 %.
        nu = 2.0 * a
        r = np.sqrt(2.0 * nu)
        z2 = z * z
        chi = (
            nu
            + r * z
            + (2.0 / 3.0) * (z2 - 1.0)
            + z * (z2 - 7.0) / (9.0 * r)
            - (6.0 * z2 * z2 + 14.0 * z2 - 32.0) / (405.0 * nu)
            + z * (9.0 * z2 * z2 + 256.0 * z2 - 433.0) / (4860.0 * nu * r)
        )
        u_cf = np.log(np.maximum(0.5 * chi, 1e-300))
        u = np.where((a >= 1.5) & (np.abs(u_cf - u) < 0.1), u_cf, u)
    if p <= 0.5 and float(a.min()) < 30.0:
        # P(a, x) <= x^a / Gamma(1 + a), so that this start is never above the root; it is
        # the better one in the lower tail of small a, where the cube may even be negative.
        lg1p = np.where(large, log_gamma + (a + 0.5) * np.log(a) - a + 0.5 * _LN_2PI, log_gamma)
        u = np.maximum(u, (math.log(p) + lg1p) / a)
    small = a < 1.0
    if small.any():
        # invgammp below a = 1: x = (p / s)^(1/a) up to p = s, 1 - ln((1 - p) / (1 - s)) above.
        a_s = a[small]
        s = 1.0 - a_s * (0.253 + a_s * 0.12)
        low = p < s
        u_low = (math.log(p) - np.log(s)) / a_s
        u_high = np.log(1.0 - np.log(np.where(low, 0.5, (1.0 - p) / (1.0 - s))))
        u[small] = np.where(low, u_low, u_high)
    return u


def _normal_quantile(p: float) -> float:
    """The normal quantile of p for the start: Abramowitz & Stegun 26.2.23 and two Newton steps.

    Not ``statistics.NormalDist``, whose import (through fractions) costs 2 ms, as this is a
    start only: 26.2.23 is within 4.5e-4, and two Newton steps on ``math.erfc`` bring that to
    1e-12, so that from a = 20 or so one step from the Cornish-Fisher start is enough.
    """
    tail = min(p, 1.0 - p)
    r = math.sqrt(-2.0 * math.log(tail))
    y = r - (2.515517 + r * (0.802853 + r * 0.010328)) / (
        1.0 + r * (1.432788 + r * (0.189269 + r * 0.001308))
    )
    for _ in range(2):
        # Newton on erfc(y / sqrt 2) / 2 = tail for the upper-tail quantile y > 0.
        density = math.exp(-0.5 * y * y) / math.sqrt(2.0 * math.pi)
        if density == 0.0:
            break
        y += (0.5 * math.erfc(y / math.sqrt(2.0)) - tail) / density
    return -y if p < 0.5 else y


def _temme_evaluator(
    a: FloatArray, upper: bool, large: BoolArray, log_gamma: FloatArray
) -> Evaluator:
    """ln T by Temme's uniform expansion, for a >= 10 and |x / a - 1| up to about 1/2.

    Q = erfc(w) / 2 + e^(-w^2) S / sqrt(2 pi a) with w = eta sqrt(a / 2), and P the same with
    -w and -S, S = sum_k c_k(eta) a^-k (DLMF 8.12.3-8.12.7); ln(x p(x)) = -w^2 +
    ln sqrt(a / 2 pi) - ln Gamma*(a).
    """
    sigma = 1.0 if upper else -1.0
    n_rows, n_columns = _TEMME_MATRIX.shape
    # The rows that matter at the smallest a (a^-k below 1e-17 / d_k); all of them at a = 10.
    n_rows = min(n_rows, math.ceil(17.0 / math.log10(float(a.min()))) + 1)
    inverse_powers = np.vander(1.0 / a, n_rows, increasing=True)
    root = sigma * np.sqrt(0.5 * a)
    r_scale = sigma / np.sqrt(2.0 * math.pi * a)
    log_xp0 = 0.5 * (np.log(a) - _LN_2PI) - log_gamma

    def evaluate(x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        mu = (x - a) / a
        # mu - ln(1 + mu) errs by an ulp of mu, as much as the rounding of x itself does.
        eta = np.copysign(np.sqrt(2.0 * (mu - np.log1p(mu))), mu)
        # The columns that matter at the largest |eta| (|d_kn| < 0.35 and falling).
        largest = float(np.abs(eta).max())
        columns = n_columns
        if largest < 0.1:
            columns = max(2, math.ceil(-39.2 / math.log(max(largest, 1e-300))))
        powers = np.vander(eta, min(columns, n_columns), increasing=True)
        c = powers @ _TEMME_MATRIX[:n_rows, : powers.shape[1]].T
        s = np.einsum("ik,ik->i", c, inverse_powers)
        w = root * eta
        w2 = w * w
        e = np.array([math.erfc(v) for v in np.abs(w).tolist()])
        tail = np.where(w >= 0.0, 0.5 * e, 1.0 - 0.5 * e) + r_scale * s * np.exp(-w2)
        if w.max() <= 26.0:
            return np.log(tail), log_xp0 - w2
        # erfc(w) and e^(-w^2) underflow there: ln T = -w^2 + ln(erfcx(w) / 2 + r).
        far = w > 26.0
        log_tail = np.log(np.where(far, 1.0, tail))
        log_tail[far] = -w2[far] + np.log(0.5 * _erfcx_far(w[far]) + (r_scale * s)[far])
        return log_tail, log_xp0 - w2

    return evaluate


def _erfcx_far(w: FloatArray) -> FloatArray:
    """exp(w^2) erfc(w) for w > 26 by its asymptotic series (terms below 1e-26 at k = 9)."""
    y = -0.5 / (w * w)
    total = np.ones_like(w)
    term = np.ones_like(w)
    for k in range(1, 10):
        term = term * (2 * k - 1) * y
        total += term
    return total / (w * math.sqrt(math.pi))


def _small_a_evaluator(
    a: FloatArray, upper: bool, large: BoolArray, log_gamma: FloatArray
) -> Evaluator:
    """ln T for a < 1 and x < 1.5: P = x^a / Gamma(1 + a) (1 + a s), and Q = -expm1(v) - e^v a s.

    s = sum_n (-x)^n / (n! (a + n)) and v = a ln x - ln Gamma(1 + a): Q keeps its relative
    accuracy where it is of order a (DiDonato & Morris 1986; Gil, Segura & Temme 2012).
    """
    n = np.arange(1.0, 31.0)  # 2^30 / 30! < 1e-23
    log_a = np.log(a)

    def evaluate(x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        s = (np.cumprod(-x[:, None] / n, axis=1) / (a[:, None] + n)).sum(axis=1)
        v = a * u - log_gamma
        if upper:
            log_tail = np.log(-np.expm1(v) - np.exp(v) * (a * s))
        else:
            log_tail = v + np.log1p(a * s)
        return log_tail, log_a + v - x

    return evaluate


def _series_evaluator(
    a: FloatArray, upper: bool, large: BoolArray, log_gamma: FloatArray
) -> Evaluator:
    """ln T from P = x^a e^-x / Gamma(a + 1) sum_n x^n / ((a + 1) ... (a + n)) (DLMF 8.7.1).

    Q = 1 - P is used down to Q = 0.05 only (it then has 20 ulps of P's absolute error).
    """
    log_xp = _log_xp(a, large, log_gamma)
    log_a = np.log(a)

    def evaluate(x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        total = np.ones_like(x)
        last = np.ones_like(x)
        start = 1.0
        while True:  # 32 terms at a time
            n = np.arange(start, start + 32.0)
            terms = last[:, None] * np.cumprod(x[:, None] / (a[:, None] + n), axis=1)
            total += terms.sum(axis=1)
            last = terms[:, -1]
            start += 32.0
            if np.count_nonzero(last > 0.25 * _EPS * total) == 0 or start > 1e5:
                break
        lxp = log_xp(x, u)
        log_p = lxp - log_a + np.log(total)
        return (np.log1p(-np.exp(log_p)) if upper else log_p), lxp

    return evaluate


def _fraction_evaluator(
    a: FloatArray, upper: bool, large: BoolArray, log_gamma: FloatArray
) -> Evaluator:
    """ln Q from Legendre's continued fraction (DLMF 8.9.2) by the modified Lentz method,
    Q = x^a e^-x / Gamma(a) / (x + 1 - a - 1 (1 - a) / (x + 3 - a - 2 (2 - a) / ...))."""
    log_xp = _log_xp(a, large, log_gamma)

    def evaluate(x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            value = _lentz(a, x, guard=False)
        bad = ~(value > 0.0) | (value == np.inf)
        if bad.any():
            value[bad] = _lentz(a[bad], x[bad], guard=True)
        lxp = log_xp(x, u)
        return lxp + np.log(value), lxp

    return evaluate


def _lentz(a: FloatArray, x: FloatArray, guard: bool) -> FloatArray:
    """The value of Legendre's fraction, 1 / (b_0 + a_1 / (b_1 + ...)) with b_n = x + 2n + 1 - a
    and a_n = n (a - n), eight terms at a time; each element keeps its value from the check at
    which it has converged.  Without the guard against a zero denominator (of probability 0
    for real data: a nan or inf result is done again with it) each term costs 7 operations.
    """
    tiny = 1e-300
    b0 = x + 1.0 - a
    c = np.full_like(x, 1.0 / tiny)
    d = 1.0 / b0
    h = d.copy()
    value = np.full_like(x, np.nan)
    left = np.ones(x.shape, dtype=bool)
    start = 1.0
    while True:
        n = np.arange(start, start + 8.0)[:, None]
        an = n * (a - n)
        bn = b0 + 2.0 * n
        for k in range(8):
            if guard:
                d = an[k] * d + bn[k]
                d = 1.0 / np.where(d == 0.0, tiny, d)
                c = bn[k] + an[k] / c
                c = np.where(c == 0.0, tiny, c)
            else:
                d = 1.0 / (an[k] * d + bn[k])
                c = bn[k] + an[k] / c
            h *= c * d
        now = left & (np.abs(c * d - 1.0) <= 4.0 * _EPS)
        value[now] = h[now]
        left &= ~now
        start += 8.0
        if not left.any() or start > 1e5:
            return value


def _log_xp(
    a: FloatArray, large: BoolArray, log_gamma: FloatArray
) -> Callable[[FloatArray, FloatArray], FloatArray]:
    """ln(x p(x)) = a ln x - x - ln Gamma(a) as a function of (x, ln x).

    Below _A_LARGE directly, with ln Gamma(a) = ln Gamma(1 + a) - ln a; from it on as
    -a (lambda - 1 - ln lambda) + ln sqrt(a / 2 pi) - ln Gamma*(a), lambda = x / a, which has
    no cancellation however large a is.
    """
    log_a = np.log(a)
    c_small = log_a - log_gamma
    c_large = 0.5 * (log_a - _LN_2PI) - log_gamma
    n_large = np.count_nonzero(large)
    if n_large == 0:
        return lambda x, u: a * u - x + c_small
    if n_large == a.size:
        return lambda x, u: c_large - a * _phi(x / a)

    def mixed(x: FloatArray, u: FloatArray) -> FloatArray:
        out = a * u - x + c_small
        out[large] = c_large[large] - a[large] * _phi(x[large] / a[large])
        return out

    return mixed


def _phi(lam: FloatArray) -> FloatArray:
    """lambda - 1 - ln lambda (lambda = x / a, away from 1: the series and fraction groups).

    Its rounding error, an ulp of lambda - 1, is that of rounding x itself.
    """
    return lam - 1.0 - np.log(lam)


def _stirling(z: FloatArray) -> FloatArray:
    """ln Gamma*(z) = ln Gamma(z) - (z - 1/2) ln z + z - ln(2 pi) / 2, for z >= 10."""
    zi = 1.0 / z
    zi2 = zi * zi
    total = np.full_like(z, _STIRLING[-1])
    for c in _STIRLING[-2::-1]:
        total = total * zi2 + c
    return total * zi


def _log_gamma_1p(a: FloatArray) -> FloatArray:
    """ln Gamma(1 + a) for 0 <= a < 10, with an absolute error of a few ulps of a.

    ln Gamma(1 + a) = ln Gamma(11 + a) - ln Gamma(11) - sum_{k=1..10} ln(1 + a / k), and the
    first difference by Stirling's series: (21/2) ln(1 + a / 11) + a ln(11 + a) - a plus the
    difference of the remainders, each written with log1p / expm1.
    """
    z0 = 11.0
    ln_ratio = np.log1p(a / z0)
    out = 10.5 * ln_ratio + a * np.log(z0 + a) - a
    for j, c in enumerate(_STIRLING, start=1):
        k = 2 * j - 1
        out += c * z0**-k * np.expm1(-k * ln_ratio)
    for k in range(1, 11):
        out -= np.log1p(a / k)
    return out


# Maclaurin coefficients d_{k,n} of Temme's c_k(eta) = sum_n d_{k,n} eta^n (DLMF 8.12.11),
# from the exact recurrence of DLMF 8.12.9-8.12.14 (tests/allan/test_chi2.py derives them
# again).  Row k has the terms that matter at a >= 10, |eta| <= 0.63 (below 2e-18 in S).
_TEMME_D: Final = (
    (  # k = 0
        -0.3333333333333333,
        0.08333333333333333,
        -0.014814814814814815,
        0.0011574074074074073,
        0.0003527336860670194,
        -0.0001787551440329218,
        3.919263178522438e-05,
        -2.185448510679992e-06,
        -1.85406221071516e-06,
        8.296711340953087e-07,
        -1.7665952736826078e-07,
        6.707853543401498e-09,
        1.0261809784240309e-08,
        -4.382036018453353e-09,
        9.14769958223679e-10,
        -2.5514193994946248e-11,
        -5.830772132550426e-11,
        2.4361948020667415e-11,
        -5.0276692801141755e-12,
        1.1004392031956135e-13,
        3.371763262400985e-13,
        -1.392388722418162e-13,
    ),
    (  # k = 1
        -0.001851851851851852,
        -0.003472222222222222,
        0.0026455026455026454,
        -0.0009902263374485596,
        0.00020576131687242798,
        -4.018775720164609e-07,
        -1.8098550334489977e-05,
        7.64916091608111e-06,
        -1.6120900894563446e-06,
        4.647127802807434e-09,
        1.378633446915721e-07,
        -5.752545603517705e-08,
        1.1951628599778148e-08,
        -1.7543241719747647e-11,
        -1.0091543710600413e-09,
        4.162792991842583e-10,
        -8.56390702649298e-11,
        6.067215101604758e-14,
        7.1624989648114856e-12,
        -2.933186643771437e-12,
        5.996696365683689e-13,
    ),
    (  # k = 2
        0.004133597883597883,
        -0.0026813271604938273,
        0.0007716049382716049,
        2.0093878600823047e-06,
        -0.0001073665322636516,
        5.2923448829120125e-05,
        -1.2760635188618728e-05,
        3.423578734096138e-08,
        1.3721957309062934e-06,
        -6.298992138380055e-07,
        1.4280614206064242e-07,
        -2.0477098421990866e-10,
        -1.409252991086752e-08,
        6.228974084922022e-09,
        -1.3670488396617114e-09,
        9.428356159014678e-13,
        1.2872252400089318e-10,
        -5.5645956134363323e-11,
        1.197593554636698e-11,
    ),
    (  # k = 3
        0.0006494341563786008,
        0.00022947209362139917,
        -0.0004691894943952557,
        0.00026772063206283885,
        -7.561801671883977e-05,
        -2.396505113867297e-07,
        1.1082654115347302e-05,
        -5.6749528269915965e-06,
        1.4230900732435883e-06,
        -2.7861080291528143e-11,
        -1.6958404091930278e-07,
        8.099464905388083e-08,
        -1.9111168485973655e-08,
        2.3928620439808118e-12,
        2.0620131815488797e-09,
        -9.460496661855133e-10,
        2.1541049775774907e-10,
        -1.388823336813903e-14,
        -2.1894761681963938e-11,
    ),
    (  # k = 4
        -0.0008618882909167117,
        0.0007840392217200666,
        -0.0002990724803031902,
        -1.4638452578843418e-06,
        6.641498215465122e-05,
        -3.968365047179435e-05,
        1.1375726970678419e-05,
        2.507497226237533e-10,
        -1.6954149536558305e-06,
        8.907507532205309e-07,
        -2.292934834000805e-07,
        2.956794137544049e-11,
        2.8865829742708783e-08,
        -1.4189739437803219e-08,
        3.4463580499464896e-09,
        -2.3024517174528067e-13,
        -3.9409233028046403e-10,
        1.86023389685045e-10,
    ),
    (  # k = 5
        -0.00033679855336635813,
        -6.972813758365857e-05,
        0.0002772753244959392,
        -0.00019932570516188847,
        6.797780477937208e-05,
        1.419062920643967e-07,
        -1.3594048189768693e-05,
        8.018470256334202e-06,
        -2.291481176508095e-06,
        -3.252473551298454e-10,
        3.4652846491085265e-07,
        -1.8447187191171344e-07,
        4.8240967037894184e-08,
        -1.7989466721743514e-14,
        -6.306194500013523e-09,
        3.162417628774568e-09,
        -7.840924253697429e-10,
    ),
    (  # k = 6
        0.0005313079364639922,
        -0.0005921664373536939,
        0.0002708782096718045,
        7.902353232660328e-07,
        -8.153969367561969e-05,
        5.61168275310625e-05,
        -1.8329116582843375e-05,
        -3.0796134506033047e-09,
        3.465155368803609e-06,
        -2.0291327396058603e-06,
        5.788792863149004e-07,
        2.338630673826657e-13,
        -8.828600746330484e-08,
        4.7435958880408125e-08,
        -1.2545415020710383e-08,
    ),
    (  # k = 7
        0.00034436760689237765,
        5.171790908260592e-05,
        -0.00033493161081142234,
        0.0002812695154763237,
        -0.00010976582244684731,
        -1.2741009095484485e-07,
        2.7744451511563645e-05,
        -1.8263488805711332e-05,
        5.7876949497350525e-06,
        4.93875893393627e-10,
        -1.0595367014026043e-06,
        6.166714376110408e-07,
        -1.7562973359060463e-07,
        -1.297447328701544e-12,
        2.695423606288966e-08,
    ),
    (  # k = 8
        -0.0006526239185953094,
        0.0008394987206720873,
        -0.000438297098541721,
        -6.969091458420552e-07,
        0.00016644846642067547,
        -0.00012783517679769218,
        4.629953263691304e-05,
        4.557909867922708e-09,
        -1.0595271125805195e-05,
        6.783342904865167e-06,
        -2.1075476666258803e-06,
        -1.7213731432817144e-11,
        3.773587741611098e-07,
        -2.1867506700122867e-07,
    ),
    (  # k = 9
        -0.0005967612901927463,
        -7.204895416020011e-05,
        0.0006782308837667328,
        -0.0006401475260262758,
        0.00027750107634328704,
        1.819700838046515e-07,
        -8.479507117068503e-05,
        6.105192082501531e-05,
        -2.1073920183404862e-05,
        -8.858589014125599e-10,
        4.5284535953805374e-06,
        -2.8427815022504407e-06,
        8.708234177864641e-07,
    ),
    (  # k = 10
        0.0013324454494800656,
        -0.0019144384985654776,
        0.0011089369134596636,
        9.9324041226423e-07,
        -0.0005087450129309319,
        0.00042735056665392886,
        -0.00016858853767910798,
        -8.1301893922785e-09,
        4.5284402370562144e-05,
        -3.127053674781734e-05,
        1.044986828530338e-05,
    ),
    (  # k = 11
        0.001579727660730835,
        0.00016251626278391583,
        -0.0020633421035543276,
        0.00213896861856891,
        -0.0010108559391263003,
        -3.99127055299192e-07,
        0.0003623502508476469,
        -0.00028143901463712157,
        0.00010449513336495887,
        2.12114184918303e-09,
        -2.5779417251947842e-05,
    ),
    (  # k = 12
        -0.004072512119514016,
        0.00640336283380807,
        -0.004041016108167662,
        -2.1837328028662328e-06,
        0.002174044180125464,
        -0.001970044051841889,
        0.0008359546974796246,
        1.9445447567109655e-08,
        -0.000257793871204217,
        0.00019009987368139304,
    ),
    (  # k = 13
        -0.0059475779383993,
        -0.0005401647678926045,
        0.00879104135507679,
        -0.009857631558785612,
        0.005013469503102154,
        1.2807521786221875e-06,
        -0.0020626019342754685,
        0.0017109128573523059,
    ),
)
_TEMME_MATRIX: Final = np.array(
    [row + (0.0,) * (len(_TEMME_D[0]) - len(row)) for row in _TEMME_D], dtype=np.float64
)
