"""The IEEE Std 952 noise terms from an Allan deviation curve.

The Allan variance of a sensor with quantization Q, random walk N, bias instability B, rate
random walk K and rate ramp R is (IEEE Std 952-1997, annex C; IEEE Std 1293 annex):

    sigma^2(tau) = 3 Q^2 / tau^2 + N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3 + R^2 tau^2 / 2

Two ways to read the terms off a curve are offered: a weighted non-negative least-squares fit
of that model (the default), and the IEEE slope-read, where each term is the asymptote line of
its slope that touches the curve, read at tau = sqrt(3), 1, -, 3 and sqrt(2) s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from imuchar.allan.chi2 import chi2_quantile
from imuchar.allan.deviation import AllanDeviation
from imuchar.errors import InputError
from imuchar.fit.goodness import FitRange, assess, below_extrapolation, subset
from imuchar.fit.lsq import Fit, Nuisance, lsq
from imuchar.fit.model import (
    FITTABLE,
    FLICKER_FLOOR,
    METHODS,
    MIN_EDF,
    TERM_NAMES,
    Method,
    NoiseFit,
    NoiseTerm,
    basis,
)
from imuchar.fit.slopes import slopes
from imuchar.fit.tones import Tone


def fit_noise(
    result: AllanDeviation,
    *,
    method: Method = "lsq",
    min_share: float = 0.3,
    min_significance: float = 2.0,
    fit_taus: tuple[float | None, float | None] | None = None,
    tones: Sequence[Tone] = (),
    max_band_tau_s: float | None = None,
) -> NoiseFit:
    """Fit the IEEE Std 952 terms to an Allan deviation curve.

    Parameters
    ----------
    result : AllanDeviation
        An overlapping or non-overlapping deviation of rate samples.
    method : {"lsq", "slopes"}
        ``"lsq"``: weighted non-negative least squares of the five-term Allan variance model
        on the points of the curve at least an octave apart,
        weights from the chi-squared variance of each point (sd = sigma^2 sqrt(2 / edf),
        iterated with the model in place of the noisy estimate).  ``"slopes"``: IEEE 952
        asymptote lines.
    min_share : float
        lsq: a term is resolved only where it makes at least this share of the fitted variance
        at some tau of the curve.
    min_significance : float
        lsq: and only if its squared value is at least this many standard errors above zero.
    fit_taus : (float or None, float or None), optional
        The taus to fit, s (either end open).  By default every tau but the leading ones
        that a band limit (the sensor's internal filter) puts below the white-noise line.
    tones : sequence of Tone
        Sinusoids in the samples (:func:`imuchar.departures.find_departures` finds them):
        their Allan variance, A^2 sin^4(pi f tau) / (pi f tau)^2, is taken off the curve
        before the terms are fitted, and is part of the model; a tau where they make most of
        the curve (over 80 %) is left out.
    max_band_tau_s : float, optional
        The longest tau a band limit may be found at, s.  A filter of -3 dB frequency f_c
        lowers the variance by about 0.15 / (f_c tau) past its own time scale (the Allan
        transfer function's 1/f^2 tail), 3 % at tau = 5 / f_c, so 20 / f_c is generous;
        without it, up to half the octave points may be left out.

    Returns
    -------
    NoiseFit

    Raises
    ------
    InputError
        For an estimator that the model does not describe, an unknown method, or a
        ``fit_taus`` that holds fewer than two taus of the curve.  A curve of one tau, or of
        a constant channel, gives five unresolved terms with the reason.

    Notes
    -----
    The least-squares covariance treats the points as independent.  Overlapping estimates at
    neighbouring taus are correlated, so the covariance is inflated by
    :data:`CORRELATION_INFLATION`, measured by simulate-then-recover.  When the model misses
    the curve beyond chance (:mod:`imuchar.fit.goodness`), the sigmas are inflated again by the
    square root of the reduced chi-squared and the fit is flagged.  A term that the record is
    too short to show is reported with ``value=None``, the reason, and the largest value the
    points of the fit range allow.
    """
    _check_curve(result, method)
    floor, floor_tau = _floor(result)
    unusable = _unusable_fit(result, method, floor, floor_tau)
    if unusable is not None:
        return unusable
    nuisance = Nuisance(tuple(tones))
    span = _user_span(result, fit_taus)
    chosen = result if span is None else subset(result, span)
    fitted, fitted_terms, fit_range, dense = _fit_range(
        result, chosen, span is None, min_share, min_significance, max_band_tau_s, nuisance
    )
    if method == "slopes":
        return _read_slopes(result, chosen, fit_range, floor, floor_tau)
    return _finish(
        result, fitted, dense, fitted_terms, fit_range, floor, floor_tau, nuisance, min_share,
        min_significance,
    )  # fmt: skip


def _check_curve(result: AllanDeviation, method: str) -> None:
    """Refuse an estimator the IEEE 952 model does not describe, or an unknown method."""
    if result.estimator not in FITTABLE:
        raise InputError(
            f"the IEEE 952 model describes the Allan variance, not the {result.estimator} "
            f"estimator; fit a curve of one of {', '.join(FITTABLE)}"
        )
    if method not in METHODS:
        raise InputError(f"unknown fit method {method!r}; use lsq or slopes")


def _unusable_fit(
    result: AllanDeviation, method: Method, floor: float | None, floor_tau: float | None
) -> NoiseFit | None:
    """Five unusable terms with the reason, for a constant channel or a curve of one tau;
    None for a curve that can be fitted."""
    unusable = None
    if not np.any(result.deviation > 0):
        unusable = "the channel is constant (a stuck or disconnected sensor?)"
    elif result.tau_s.size < 2:
        unusable = f"the curve has a single tau ({result.tau_s[0]:.3g} s); use more taus"
    if unusable is None:
        return None
    terms = {k: NoiseTerm(k, None, reason=unusable, unusable=True) for k in TERM_NAMES}
    return NoiseFit(method, terms, floor, floor_tau, result)


def _fit_range(
    result: AllanDeviation,
    chosen: AllanDeviation,
    automatic: bool,
    min_share: float,
    min_significance: float,
    max_band_tau_s: float | None,
    nuisance: Nuisance,
) -> tuple[AllanDeviation, Fit, FitRange, AllanDeviation]:
    """The points fitted (``chosen`` an octave apart, past a band-limited start when the range
    is ``automatic``), their least-squares fit, their range (s), and every point of
    ``result`` in that range."""
    thin = _thinned(chosen)
    if thin.tau_s.size < 2:
        raise InputError(
            f"the fit range {chosen.tau_s[0]:g}-{chosen.tau_s[-1]:g} s holds one tau an octave "
            "from the others; give a range of at least an octave"
        )
    if automatic:
        start, fit = _band_limited_start(
            thin, min_share, min_significance, max_band_tau_s, nuisance
        )
    else:
        start, fit = 0, lsq(thin, min_share, min_significance, nuisance)
    fitted = subset(thin, np.arange(start, thin.tau_s.size))
    band = float(fitted.tau_s[0]) if start > 0 else None
    fit_range = FitRange(float(fitted.tau_s[0]), float(fitted.tau_s[-1]),
                         "auto" if automatic else "user", band)  # fmt: skip
    in_range = (result.tau_s >= fit_range.tau_min_s * (1 - 1e-9)) & (
        result.tau_s <= fit_range.tau_max_s * (1 + 1e-9)
    )
    return fitted, fit, fit_range, subset(result, np.flatnonzero(in_range))


def _read_slopes(
    result: AllanDeviation,
    chosen: AllanDeviation,
    fit_range: FitRange,
    floor: float | None,
    floor_tau: float | None,
) -> NoiseFit:
    """The IEEE slope-read of the points of ``chosen`` from the fit range's first tau on."""
    read = subset(chosen, np.flatnonzero(chosen.tau_s >= fit_range.tau_min_s * (1 - 1e-9)))
    terms = slopes(read, _upper_bounds(read))
    return NoiseFit("slopes", terms, floor, floor_tau, result, fit_range)


def _finish(
    result: AllanDeviation,
    fitted: AllanDeviation,
    dense: AllanDeviation,
    fit: Fit,
    fit_range: FitRange,
    floor: float | None,
    floor_tau: float | None,
    nuisance: Nuisance,
    min_share: float,
    min_significance: float,
) -> NoiseFit:
    """The least-squares fit made honest: B dropped (and the rest refitted) where it stands
    above the floor, the goodness of what is left, its sigmas inflated for a misfit, and the
    bounds of the terms not resolved from the fit range's taus."""
    reason_b = inconsistent_b(fit.terms, floor, floor_tau, result)
    if reason_b is not None:  # refit without it: the others take what it held
        nuisance_b = replace(nuisance, deficit=fit.deficit > 0 or nuisance.deficit)
        fit = lsq(fitted, min_share, min_significance, nuisance_b, without=("B",))
        fit = replace(fit, terms={**fit.terms, "B": NoiseTerm("B", None, reason=reason_b)})
    terms = fit.terms
    fitted_tones = fit.tones
    d2 = fit.deficit
    coeff = np.array([(terms[k].value or 0.0) ** 2 for k in TERM_NAMES])

    def variance(tau: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        out: npt.NDArray[np.float64] = basis(tau) @ coeff - 3.0 * d2 / tau**2
        for tone in fitted_tones:
            out = out + tone.allan_variance(tau)
        return out

    n_fitted = sum(t.resolved for t in terms.values()) + (d2 > 0) + len(fitted_tones)
    goodness = assess(
        fitted, variance(fitted.tau_s), n_fitted, fit.sd, (dense, variance(dense.tau_s))
    )
    if reason_b is not None and not goodness.misfit:  # the model without B misses the floor
        goodness = replace(goodness, misfit=True, sigma_inflation=max(
            goodness.sigma_inflation, goodness.worst_ratio))  # fmt: skip
    if goodness.misfit:
        terms = {
            k: t if t.sigma is None else replace(t, sigma=t.sigma * goodness.sigma_inflation)
            for k, t in terms.items()
        }
    b = terms["B"]
    if not b.resolved and floor_tau is not None and reason_b is None:  # the generic reason
        reason = (
            f"the curve's minimum (at {floor_tau:.3g} s) is where the lines of the other terms "
            "meet, not a flat (bias instability) region of its own"
        )
        terms = {**terms, "B": replace(b, reason=reason)}
    # Bounds from the points of the fit range only: a band-limited point lies below the
    # white-noise line and would bound N below its true value.
    bounds = _upper_bounds(dense)
    terms = {
        k: (t if t.resolved else replace(t, upper_bound=float(bounds[i])))
        for i, (k, t) in enumerate(terms.items())
    }
    return NoiseFit("lsq", terms, floor, floor_tau, result, fit_range, goodness, fitted_tones, d2)


def _user_span(
    result: AllanDeviation, fit_taus: tuple[float | None, float | None] | None
) -> npt.NDArray[np.int64] | None:
    """Indices of the taus within ``fit_taus``, or None for the automatic range."""
    if fit_taus is None:
        return None
    lo, hi = fit_taus
    lo_s = 0.0 if lo is None else float(lo)
    hi_s = math.inf if hi is None else float(hi)
    keep = np.flatnonzero((result.tau_s >= lo_s * (1 - 1e-9)) & (result.tau_s <= hi_s * (1 + 1e-9)))
    if keep.size < 2:
        raise InputError(
            f"the fit range {lo_s:g}-{hi_s:g} s holds {keep.size} of the curve's taus "
            f"({result.tau_s[0]:.3g}-{result.tau_s[-1]:.3g} s); give a range with at least two"
        )
    return keep


#: At most this share of the octave points may be left out as band-limited, and at least
#: this many points stay in the fit.
_MAX_BAND_SHARE = 0.5
_MIN_FIT_POINTS = 5
#: How much flatter (in log-log slope of the variance) the first segment must be than the
#: second for the start to be looked at as band-limited.
_CONCAVE_TOLERANCE = 0.02


def _band_limited_start(
    thin: AllanDeviation,
    min_share: float,
    min_significance: float,
    max_tau_s: float | None,
    nuisance: Nuisance,
) -> tuple[int, Fit]:
    """The first point of the fit: past the leading points that lie below the model fitted to
    the points after them (:func:`imuchar.fit.goodness.below_extrapolation`), and the fit
    from there: with the band limit's deficit (see :func:`_lsq`) where one was found.  Points
    past ``max_tau_s`` are never left out."""
    n = thin.tau_s.size
    limit = min(int(n * _MAX_BAND_SHARE), n - _MIN_FIT_POINTS)
    if max_tau_s is not None:
        limit = min(limit, int(np.searchsorted(thin.tau_s, max_tau_s, side="right")))
    fit = lsq(thin, min_share, min_significance, nuisance)
    if n >= 3 and np.all(thin.variance[:3] > 0):
        # The model's log-log curve is convex: its slope never falls as tau grows.  A band
        # limit makes the first segment flatter than the next (concave); a start that is not
        # concave has none, and needs no second fit to say so.
        lt, lv = np.log(thin.tau_s[:3]), np.log(thin.variance[:3])
        first, second = (lv[1] - lv[0]) / (lt[1] - lt[0]), (lv[2] - lv[1]) / (lt[2] - lt[1])
        if first <= second + _CONCAVE_TOLERANCE:
            return 0, fit
    start = 0
    while start < limit:
        rest = lsq(subset(thin, np.arange(start + 1, n)), min_share, min_significance, nuisance)
        parts = basis(thin.tau_s[start : start + 1])[0] * np.array(
            [(rest.terms[k].value or 0.0) ** 2 for k in TERM_NAMES]
        )
        model = float(parts.sum()) + sum(
            float(t.allan_variance(thin.tau_s[start : start + 1])[0]) for t in rest.tones
        )
        # The relative standard error of that prediction (each term's variance share times
        # its own relative error, 2 sigma / value; correlations ignored).
        rel = [
            2.0 * (t.sigma or 0.0) / t.value * parts[i] / model
            for i, t in enumerate(rest.terms.values())
            if t.value and model > 0
        ]
        if not below_extrapolation(
            float(thin.variance[start]), model, float(thin.edf[start]), math.hypot(*rel)
        ):
            break
        start += 1
        fit = rest
    if start == 0:
        return 0, fit
    deficit = replace(nuisance, deficit=True)
    return start, lsq(subset(thin, np.arange(start, n)), min_share, min_significance, deficit)


#: A fitted B is not reported when its floor 0.664 B passes the measured floor's one-sided
#: 99 % upper limit (from the EDF of the floor's point), or 1.25 times the floor if higher:
#: the minimum of many noisy points lies below the curve's level, so the margin must be the
#: point's own scatter, not a fixed factor.
B_FLOOR_LEVEL = 0.99


def inconsistent_b(
    terms: dict[str, NoiseTerm],
    floor: float | None,
    floor_tau: float | None,
    result: AllanDeviation,
) -> str | None:
    """Why a fitted B cannot stand (its floor 0.664 B above the curve's measured floor beyond
    that point's scatter), or None.

    The model's value at any tau is at least 0.664 B, so such a B puts the model above the
    curve where the curve is lowest: the fit has traded other terms for it.
    """
    b = terms["B"]
    if b.value is None or floor is None or floor_tau is None:
        return None
    i = int(np.argmin(np.abs(result.tau_s - floor_tau)))
    nu = max(float(result.edf[i]), 1e-3)
    upper = floor * math.sqrt(nu / float(chi2_quantile(1.0 - B_FLOOR_LEVEL, nu)[()]))
    if b.value * FLICKER_FLOOR <= max(upper, floor * B_FLOOR_TOLERANCE):
        return None
    return (
        f"the fit's B ({b.value:.3g}) would put its floor, 0.664 B, above the curve's measured "
        f"floor ({floor:.3g} at {floor_tau:.3g} s) beyond that point's scatter: the model does "
        "not describe the curve there"
    )


#: ... and never below this factor on the floor.
B_FLOOR_TOLERANCE = 1.25


def _floor(result: AllanDeviation) -> tuple[float | None, float | None]:
    """The minimum of the reliable part of the curve, if it is a minimum and not the end of a
    curve still falling."""
    reliable = np.flatnonzero(result.edf >= MIN_EDF)
    if reliable.size < 3 or not np.any(result.deviation > 0):
        return None, None
    dev, lower = result.deviation, result.lower
    i = int(reliable[np.argmin(dev[reliable])])
    # At an end of the reliable part the minimum is a floor only if the curve is flat there
    # (the neighbour's lower confidence limit reaches down to it), or if the points past it,
    # less reliable as they are, rise beyond their own intervals.
    rises = bool(np.any(lower[i + 1 :] > dev[i]))
    if i == reliable[-1] and lower[reliable[-2]] > dev[i] and not rises:
        return None, None  # still falling at its reliable end
    if i == reliable[0] and lower[reliable[1]] > dev[i]:
        return None, None  # already rising from its start
    return float(dev[i]), float(result.tau_s[i])


def _thinned(result: AllanDeviation) -> AllanDeviation:
    """The curve at taus at least an octave apart, the grid the fit's sigma is calibrated on.

    Dense grids (``all``, many points per decade) hold many strongly correlated points at long
    taus; weighted as independent they would pull the fit there and shrink its sigma.
    """
    keep = [0]
    for i in range(1, result.tau_s.size):
        if result.tau_s[i] >= 2.0 * result.tau_s[keep[-1]] * (1 - 1e-9):
            keep.append(i)
    if len(keep) == result.tau_s.size:
        return result
    return subset(result, np.array(keep))


#: One-sided level of the per-point upper limit behind a term's upper bound.
BOUND_LEVEL = 0.99


def _upper_bounds(result: AllanDeviation) -> npt.NDArray[np.float64]:
    """Per term (Q, N, B, K, R), the largest whose variance line stays below every point's
    99 % upper limit.

    The limit of each point is its chi-squared one-sided 99 % bound (edf from the curve), so
    that the minimum over many points is still a bound a true term rarely exceeds.
    """
    nu = np.maximum(result.edf, 1e-3)
    upper = result.variance * nu / chi2_quantile(1.0 - BOUND_LEVEL, nu)
    bounds: npt.NDArray[np.float64] = np.sqrt(np.min(upper[:, None] / basis(result.tau_s), axis=0))
    return bounds
