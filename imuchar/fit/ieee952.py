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
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import numpy.typing as npt

from imuchar.allan.chi2 import chi2_quantile
from imuchar.allan.deviation import AllanDeviation
from imuchar.errors import InputError
from imuchar.fit.goodness import FitRange, Goodness, assess, below_extrapolation, subset
from imuchar.fit.nnls import nnls
from imuchar.fit.tones import Tone

Method = Literal["lsq", "slopes"]
METHODS: tuple[Method, ...] = ("lsq", "slopes")
TERM_NAMES = ("Q", "N", "B", "K", "R")

#: Allan-deviation floor of flicker rate noise per unit of the IEEE coefficient B.
FLICKER_FLOOR = math.sqrt(2.0 * math.log(2.0) / math.pi)  # 0.6643

# Log-log slope of each term's asymptote, and the tau (s) at which IEEE 952 reads it.
SLOPE = {"Q": -1.0, "N": -0.5, "B": 0.0, "K": 0.5, "R": 1.0}
READ_TAU_S = {"Q": math.sqrt(3.0), "N": 1.0, "B": math.nan, "K": 3.0, "R": math.sqrt(2.0)}
# Only these estimators follow the model above.  The total variance is biased low at long
# taus for flicker and random walk (SP 1065: 1 - a tau/T, a = 0.75 for random walk), exactly
# where K is read, so its curves are fitted through an overlapping curve like the others.
FITTABLE = ("overlapping", "non-overlapping")

#: Factor on the least-squares covariance for the correlation between overlapping estimates at
#: octave-spaced taus.  Measured by simulate-then-recover (white noise, flicker and rate random
#: walk, 2 and 4 h at 100 Hz, 40 seeds each): without it the spread of (fit - truth) / sigma
#: was 1.2-1.4 for N and B and 1.55-1.8 for K; with it, 0.8-0.95 and 1.05-1.2.
#: tests/test_fit.py checks the coverage that results.
CORRELATION_INFLATION = 2.25

# Indices into TERM_NAMES of R and Q: dropped first when the fit cannot tell them from K and N.
_RARE_FIRST = (4, 0)

_WHAT = {
    "Q": "-1 slope (quantization) region at the shortest taus",
    "N": "-1/2 slope (white noise) region",
    "B": "flat (bias instability) region",
    "K": "+1/2 slope (rate random walk) region",
    "R": "+1 slope (rate ramp) region",
}


def _basis(tau_s: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Columns f_k(tau) with sigma^2 = sum_k term_k^2 f_k(tau), for Q, N, B, K, R."""
    t = np.asarray(tau_s, dtype=np.float64)
    return np.column_stack(
        [3.0 / t**2, 1.0 / t, np.full_like(t, FLICKER_FLOOR**2), t / 3.0, t**2 / 2.0]
    )


@dataclass(frozen=True)
class NoiseTerm:
    """One IEEE 952 term.

    Attributes
    ----------
    name : {"Q", "N", "B", "K", "R"}
    value : float or None
        SI value (Q rad or m/s; N rad/s/sqrt(Hz) or m/s^2/sqrt(Hz); B rad/s or m/s^2;
        K rad/s^2/sqrt(Hz) or m/s^3/sqrt(Hz); R rad/s^2 or m/s^3); None when not resolved.
    sigma : float or None
        One-standard-deviation uncertainty of ``value``, same unit.
    tau_s : float or None
        Where the term was read: the tangent point (slopes) or where the term's share of the
        fitted variance is largest (lsq), s.
    reason : str or None
        Why the term is not resolved.
    upper_bound : float or None
        For a term not resolved: the largest value the curve allows (its asymptote line may
        not rise above any point's one-sided 99 % upper limit), SI.
    """

    name: str
    value: float | None
    sigma: float | None = None
    tau_s: float | None = None
    reason: str | None = None
    upper_bound: float | None = None

    @property
    def resolved(self) -> bool:
        """Whether the curve shows the term."""
        return self.value is not None


@dataclass(frozen=True)
class NoiseFit:
    """The five IEEE 952 terms of one channel.

    Attributes
    ----------
    method : {"lsq", "slopes"}
    terms : dict of str to NoiseTerm
        Keyed "Q", "N", "B", "K", "R".
    floor : float or None
        Minimum of the reliable part of the curve (points with edf >= 8): the raw
        bias-instability floor, SI rate unit; None when that part has no minimum inside it.
    floor_tau_s : float or None
        Tau of the minimum, s.
    curve : AllanDeviation
        The curve the terms were read from.
    fit_range : FitRange or None
        The taus fitted (None for a curve that could not be fitted).
    goodness : Goodness or None
        How well the model describes the curve over the fit range (lsq only).
    tones : tuple of Tone
        Sinusoids whose Allan variance is part of the model (and was taken off the curve).
    band_deficit : float
        What a band limit takes off the variance past the fit range's start: the model has
        ``- 3 band_deficit / tau^2`` (0 when there is no band limit), SI unit^2 s^2.
    """

    method: Method
    terms: dict[str, NoiseTerm]
    floor: float | None
    floor_tau_s: float | None
    curve: AllanDeviation = field(repr=False)
    fit_range: FitRange | None = None
    goodness: Goodness | None = None
    tones: tuple[Tone, ...] = ()
    band_deficit: float = 0.0

    @property
    def misfit(self) -> bool:
        """Whether the model misses the curve beyond chance over the fit range."""
        return self.goodness is not None and self.goodness.misfit

    def __getitem__(self, name: str) -> NoiseTerm:
        return self.terms[name]

    def model(self, tau_s: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The Allan deviation of the resolved terms (and the tones) at ``tau_s``."""
        t = np.atleast_1d(np.asarray(tau_s, dtype=np.float64))
        coeff = np.array([(self.terms[k].value or 0.0) ** 2 for k in TERM_NAMES])
        variance: npt.NDArray[np.float64] = _basis(t) @ coeff
        for tone in self.tones:
            variance = variance + tone.allan_variance(t)
        if self.band_deficit:  # valid in the fit range; below it, no less than nothing
            variance = np.maximum(variance - 3.0 * self.band_deficit / t**2, 0.0)
        return np.sqrt(variance)

    def line(self, name: str, tau_s: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The asymptote line of one resolved term at ``tau_s`` (NaN if not resolved)."""
        t = np.atleast_1d(np.asarray(tau_s, dtype=np.float64))
        value = self.terms[name].value
        if value is None:
            return np.full_like(t, np.nan)
        return np.sqrt(_basis(t)[:, TERM_NAMES.index(name)]) * value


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
    if result.estimator not in FITTABLE:
        raise InputError(
            f"the IEEE 952 model describes the Allan variance, not the {result.estimator} "
            f"estimator; fit a curve of one of {', '.join(FITTABLE)}"
        )
    if method not in METHODS:
        raise InputError(f"unknown fit method {method!r}; use lsq or slopes")
    floor, floor_tau = _floor(result)
    unusable = None
    if not np.any(result.deviation > 0):
        unusable = "the channel is constant (a stuck or disconnected sensor?)"
    elif result.tau_s.size < 2:
        unusable = f"the curve has a single tau ({result.tau_s[0]:.3g} s); use more taus"
    if unusable is not None:
        terms = {k: NoiseTerm(k, None, reason=unusable) for k in TERM_NAMES}
        return NoiseFit(method, terms, floor, floor_tau, result)
    tones = tuple(tones)
    span = _user_span(result, fit_taus)
    chosen = result if span is None else subset(result, span)
    thin = _thinned(chosen)
    if thin.tau_s.size < 2:
        raise InputError(
            f"the fit range {chosen.tau_s[0]:g}-{chosen.tau_s[-1]:g} s holds one tau an octave "
            "from the others; give a range of at least an octave"
        )
    nuisance = _Nuisance(tones)
    if span is None:
        start, fitted_terms = _band_limited_start(
            thin, min_share, min_significance, max_band_tau_s, nuisance
        )
    else:
        start, fitted_terms = 0, _lsq(thin, min_share, min_significance, nuisance)
    fitted = subset(thin, np.arange(start, thin.tau_s.size))
    band = float(fitted.tau_s[0]) if start > 0 else None
    fit_range = FitRange(float(fitted.tau_s[0]), float(fitted.tau_s[-1]),
                         "auto" if span is None else "user", band)  # fmt: skip
    in_range = (result.tau_s >= fit_range.tau_min_s * (1 - 1e-9)) & (
        result.tau_s <= fit_range.tau_max_s * (1 + 1e-9)
    )
    dense = subset(result, np.flatnonzero(in_range))
    if method == "slopes":
        terms = _slopes(subset(chosen, np.flatnonzero(chosen.tau_s >= fit_range.tau_min_s
                                                      * (1 - 1e-9))))  # fmt: skip
        return NoiseFit(method, terms, floor, floor_tau, result, fit_range)
    fit = fitted_terms
    reason_b = _inconsistent_b(fit.terms, floor, floor_tau, result)
    if reason_b is not None:  # refit without it: the others take what it held
        nuisance_b = replace(nuisance, deficit=fit.deficit > 0 or nuisance.deficit)
        fit = _lsq(fitted, min_share, min_significance, nuisance_b, without=("B",))
        fit = replace(fit, terms={**fit.terms, "B": NoiseTerm("B", None, reason=reason_b)})
    terms = fit.terms
    fitted_tones = fit.tones
    d2 = fit.deficit
    coeff = np.array([(terms[k].value or 0.0) ** 2 for k in TERM_NAMES])

    def variance(tau: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        out: npt.NDArray[np.float64] = _basis(tau) @ coeff - 3.0 * d2 / tau**2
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
    if not b.resolved and floor_tau is not None and (b.reason or "").startswith("no "):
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
    return NoiseFit(method, terms, floor, floor_tau, result, fit_range, goodness, fitted_tones, d2)


@dataclass(frozen=True)
class _Nuisance:
    """Columns fitted beside the five terms and never reported as noise terms: the tones
    found in the spectrum (their shape A^2 sin^4(pi f tau) / (pi f tau)^2, A fitted) and a
    band limit's deficit (-3 D^2 / tau^2, see :func:`_lsq`)."""

    tones: tuple[Tone, ...] = ()
    deficit: bool = False

    def columns(self, tau: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        cols = [Tone(t.frequency_hz, 1.0).allan_variance(tau) for t in self.tones]
        if self.deficit:
            cols.append(-3.0 / tau**2)
        return np.column_stack(cols) if cols else np.empty((tau.size, 0))


@dataclass(frozen=True)
class _Fit:
    """One least-squares fit: the terms, the points' standard errors it weighted by, the
    tones with their fitted amplitudes, and the deficit D^2."""

    terms: dict[str, NoiseTerm]
    sd: npt.NDArray[np.float64]
    tones: tuple[Tone, ...] = ()
    deficit: float = 0.0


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
    nuisance: _Nuisance,
) -> tuple[int, _Fit]:
    """The first point of the fit: past the leading points that lie below the model fitted to
    the points after them (:func:`imuchar.fit.goodness.below_extrapolation`), and the fit
    from there: with the band limit's deficit (see :func:`_lsq`) where one was found.  Points
    past ``max_tau_s`` are never left out."""
    n = thin.tau_s.size
    limit = min(int(n * _MAX_BAND_SHARE), n - _MIN_FIT_POINTS)
    if max_tau_s is not None:
        limit = min(limit, int(np.searchsorted(thin.tau_s, max_tau_s, side="right")))
    fit = _lsq(thin, min_share, min_significance, nuisance)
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
        rest = _lsq(subset(thin, np.arange(start + 1, n)), min_share, min_significance, nuisance)
        parts = _basis(thin.tau_s[start : start + 1])[0] * np.array(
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
    return start, _lsq(subset(thin, np.arange(start, n)), min_share, min_significance, deficit)


#: A fitted B is not reported when its floor 0.664 B passes the measured floor's one-sided
#: 99 % upper limit (from the EDF of the floor's point), or 1.25 times the floor if higher:
#: the minimum of many noisy points lies below the curve's level, so the margin must be the
#: point's own scatter, not a fixed factor.
B_FLOOR_LEVEL = 0.99


def _inconsistent_b(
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


#: A point of the curve is reliable enough to hold the floor or touch a slope line when its
#: equivalent degrees of freedom reach this (the deviation then known to about 25 %).
MIN_EDF = 8.0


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
    bounds: npt.NDArray[np.float64] = np.sqrt(np.min(upper[:, None] / _basis(result.tau_s), axis=0))
    return bounds


def _reason(name: str, result: AllanDeviation) -> str:
    lo, hi = result.tau_s[0], result.tau_s[-1]
    text = f"no {_WHAT[name]} in the curve ({lo:.3g}-{hi:.3g} s)"
    if name in ("K", "R"):
        text += "; a longer record may show it"
    return text


def _weighted_nnls(
    a: npt.NDArray[np.float64],
    v: npt.NDArray[np.float64],
    nu: npt.NDArray[np.float64],
    allowed: npt.NDArray[np.bool_],
    always: npt.NDArray[np.bool_],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Coefficients and covariance of the model restricted to the ``allowed`` columns; the
    ``always`` columns are in the covariance even at zero (a nuisance term at its bound still
    widens the others' uncertainty)."""
    cols = np.flatnonzero(allowed)
    coeff = np.zeros(a.shape[1])
    cov = np.zeros((a.shape[1], a.shape[1]))
    sub = a[:, cols]
    sd = v * np.sqrt(2.0 / nu)
    for _ in range(4):  # iteratively reweighted: sd from the model, not the noisy estimate
        w = 1.0 / np.where(sd > 0, sd, np.max(sd, initial=1.0))
        aw = sub * w[:, None]
        scale = np.max(np.abs(aw), axis=0)
        scale[scale == 0] = 1.0
        sol = nnls(aw / scale, v * w)
        coeff[cols] = sol / scale
        model = a @ coeff
        sd = np.where(model > 0, model, v) * np.sqrt(2.0 / nu)
    w = 1.0 / sd
    active = cols[(coeff[cols] > 0) | always[cols]]
    if active.size:
        aw = a[:, active] * w[:, None]
        scale = np.max(np.abs(aw), axis=0)
        scale[scale == 0] = 1.0
        info = (aw / scale).T @ (aw / scale)
        cov[np.ix_(active, active)] = np.linalg.pinv(info) / np.outer(scale, scale)
    return coeff, cov


def _lsq(
    result: AllanDeviation,
    min_share: float,
    min_significance: float,
    nuisance: _Nuisance | None = None,
    without: tuple[str, ...] = (),
) -> _Fit:
    """The terms (but those ``without``), the standard errors of the points that the final
    fit weighted by, and the nuisance terms: the tones' amplitudes and the band limit's
    deficit.

    A filter of -3 dB frequency f_c takes about N^2 0.15 / (f_c tau^2) off the variance at
    taus past its time scale (the Allan transfer function's 1/f^2 tail beyond f_c): the shape
    of the quantization term with the opposite sign.  With ``nuisance.deficit`` it is fitted
    as a term of its own, never reported as a noise term; so are the tones.
    """
    tau = result.tau_s
    extra = (nuisance or _Nuisance()).columns(tau)
    a = np.column_stack([_basis(tau), extra])
    nu = np.maximum(result.edf, 1e-3)
    # Overlapping estimates at neighbouring taus are correlated, so the covariance of an
    # independent-points fit is too small: count the points of one octave as one point, and
    # scale the reported sigma by CORRELATION_INFLATION (see its comment).
    octaves = max(math.log2(tau[-1] / tau[0]), 1.0)
    per_octave = max(1.0, (tau.size - 1) / octaves)
    allowed = np.ones(a.shape[1], dtype=bool)
    for name in without:
        allowed[TERM_NAMES.index(name)] = False
    always = np.zeros(a.shape[1], dtype=bool)
    always[5:] = True
    while True:
        coeff, cov = _weighted_nnls(a, result.variance, nu, allowed, always)
        sd_c = np.sqrt(np.maximum(np.diag(cov), 0.0) * per_octave)
        model = a @ coeff
        share = (a * coeff) / np.where(model > 0, model, 1.0)[:, None]
        passes = (coeff > 0) & (share.max(axis=0) >= min_share) & (coeff >= min_significance * sd_c)
        passes[5:] = True  # the nuisance terms: the fit sets them, never drops them
        failing = np.flatnonzero(allowed & ~passes)
        if failing.size == 0:
            break
        # Backward elimination: drop one failing term and fit the others again, so that two
        # terms sharing one feature (K and R over the last octaves) do not both fail.  The
        # rarer processes go first (a rate ramp before a rate random walk, quantization before
        # white noise); among the rest, the least significant.
        rare = [k for k in _RARE_FIRST if k in failing]
        if rare:
            drop = rare[0]
        else:
            strength = coeff[failing] / np.maximum(sd_c[failing], 1e-300)
            drop = int(failing[int(np.argmin(strength))])
        allowed[drop] = False
        if not allowed[:5].any():
            break
    terms: dict[str, NoiseTerm] = {}
    for k, name in enumerate(TERM_NAMES):
        if allowed[k] and coeff[k] > 0:
            value = math.sqrt(float(coeff[k]))
            best = int(np.argmax(share[:, k]))
            sigma = float(sd_c[k]) * math.sqrt(CORRELATION_INFLATION) / (2.0 * value)
            terms[name] = NoiseTerm(name, value, sigma, float(tau[best]))
        else:
            terms[name] = NoiseTerm(name, None, reason=_reason(name, result))
    model = a @ coeff
    sd = np.where(model > 0, model, result.variance) * np.sqrt(2.0 / nu)
    tones_in = (nuisance or _Nuisance()).tones
    tones = tuple(
        Tone(t.frequency_hz, math.sqrt(float(coeff[5 + i])))
        for i, t in enumerate(tones_in)
        if coeff[5 + i] > 0
    )
    d2 = float(coeff[-1]) if nuisance is not None and nuisance.deficit else 0.0
    return _Fit(terms, sd, tones, d2)  # fit_noise sets the upper bounds of the terms not resolved


def _local_slope(result: AllanDeviation, i: int) -> float:
    lt, ld = np.log(result.tau_s), np.log(result.deviation)
    j0, j1 = max(i - 1, 0), min(i + 1, lt.size - 1)
    return float((ld[j1] - ld[j0]) / (lt[j1] - lt[j0]))


def _slopes(
    result: AllanDeviation, tolerance: float = 0.25, min_edf: float = MIN_EDF
) -> dict[str, NoiseTerm]:
    from statistics import NormalDist  # here: its import (fractions) costs 2 ms

    z = NormalDist().inv_cdf(0.5 + result.confidence / 2.0)
    tau, dev = result.tau_s, result.deviation
    rel_sd = (result.upper - result.lower) / (2.0 * z * dev)
    # A line may touch the curve only where the curve is known to better than about 25 %
    # (edf >= 8): the last few points of a record would otherwise "show" any slope.
    usable = result.edf >= min_edf
    if usable.sum() < 2:
        usable[:] = True
    terms: dict[str, NoiseTerm] = {}
    bounds = _upper_bounds(result)
    for k, name in enumerate(TERM_NAMES):
        s = SLOPE[name]
        # the line of slope s that touches the curve
        i = int(np.argmin(np.where(usable, dev / tau**s, np.inf)))
        # B sits at the minimum, which is a real floor only away from the ends of the curve;
        # every other term is there only where the curve runs along its slope.
        last = int(np.flatnonzero(usable)[-1])
        ok = 0 < i < last if name == "B" else abs(_local_slope(result, i) - s) <= tolerance
        if not ok:
            terms[name] = NoiseTerm(
                name, None, reason=_reason(name, result), upper_bound=float(bounds[k])
            )
            continue
        if name == "B":
            value = float(dev[i]) / FLICKER_FLOOR
        else:
            value = float(dev[i] / tau[i] ** s * READ_TAU_S[name] ** s)
        terms[name] = NoiseTerm(name, value, value * float(rel_sd[i]), float(tau[i]))
    return terms
