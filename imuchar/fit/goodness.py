"""Where the IEEE 952 model may be fitted, and how well it describes the curve there.

Two facts about real sensors drive this module.  An internal anti-alias or decimation filter
takes power out of the highest frequencies, so at the shortest taus the curve falls *below*
the white-noise line N/sqrt(tau) and is flatter than -1/2 there; those points carry the most
degrees of freedom of the curve (10^5-10^6) and, left in, they dominate a weighted fit,
which then trades N for a bias instability the curve does not show.  And a curve need not
follow the five-term model at all (tones, Gauss-Markov humps, temperature), in which case
the least-squares sigmas, which assume it does, understate the uncertainty.

The first is detected from a property of the model: its log-log curve is convex (the log of a
sum of power laws is a log-sum-exp of lines), so no term of it can put a point below the model
that the points after it imply.  The leading points that lie below that extrapolation beyond
their noise are the band-limited region, and are left out.  The second is a chi-squared
test of the residuals over the fit range, with a tolerance for departures too small to
matter, and a check that the summed model stays within a factor of the curve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from imuchar.allan.chi2 import chi2_quantile
from imuchar.allan.deviation import AllanDeviation

FloatArray = npt.NDArray[np.float64]

#: A leading point is band-limited when its variance lies below the model implied by the
#: points after it by more than this fraction, or three of its standard errors if more.
BAND_LIMIT_TOLERANCE = 0.03
#: Relative departure of the variance from the model that is never called a misfit (the
#: five-term model is an idealisation; 5 % in variance is 2.5 % in deviation).
MODEL_TOLERANCE = 0.05
#: The expected chi2 / dof of a curve that follows the model, which the misfit threshold and
#: the inflation are scaled by.  Measured on 60 simulated curves of the model (2 h at 100 Hz,
#: N, B, K, half with Q): chi2 / dof (with the tolerance) had mean 0.21, 95th percentile 0.56,
#: maximum 0.80, so 1 is conservative; no curve was called a misfit
#: (tests/fit/test_goodness.py holds 12 of them).
NULL_FACTOR = 1.0
#: The chi-squared level beyond which a curve is called a misfit.
MISFIT_LEVEL = 0.999
#: A point whose tolerant residual passes this many standard errors is off the model.
OFF_SIGMAS = 3.0
#: The summed model must stay within this factor of the curve between 1 s and a twentieth of
#: the record (where the points are reliable), or the fit is a misfit.
RATIO_LIMIT = 1.5


@dataclass(frozen=True)
class FitRange:
    """The taus the terms were fitted on.

    Attributes
    ----------
    tau_min_s, tau_max_s : float
        The first and last tau of the fit, s.
    source : {"auto", "user"}
        Chosen by imuchar, or given (``fit_taus``).
    band_limit_tau_s : float or None
        Taus below this were left out because the curve lies below the white-noise line
        there (the sensor's internal filter), s; None if none were.
    """

    tau_min_s: float
    tau_max_s: float
    source: Literal["auto", "user"] = "auto"
    band_limit_tau_s: float | None = None


@dataclass(frozen=True)
class Goodness:
    """How well the fitted model describes the curve over the fit range.

    Attributes
    ----------
    tau_s : ndarray
        The points tested (the fit's, an octave apart), s.
    z : ndarray
        Normalised residual of each (:func:`normalised_residuals`): the normal score of its
        variance over the model's, with the point's EDF, beyond :data:`MODEL_TOLERANCE`.
    chi2 : float
        Sum of ``z**2``.
    dof : int
        Points less fitted terms (at least 1).
    reduced : float
        ``chi2 / dof``.
    worst_ratio : float
        The largest of model/curve and curve/model between 1 s and a twentieth of the
        record (1 if no tau of the fit range is there).
    misfit : bool
        Whether the model misses the curve beyond chance (chi-squared beyond its
        :data:`MISFIT_LEVEL` quantile, or ``worst_ratio`` beyond :data:`RATIO_LIMIT`).
    off_tau_s : tuple of float or None
        The span of taus whose points are off the model (|z| > :data:`OFF_SIGMAS`), s.
    sigma_inflation : float
        The factor applied to the terms' sigmas: for a misfit the larger of
        ``sqrt(reduced / NULL_FACTOR)`` of the fit's own weights and ``worst_ratio``, else 1.
    """

    tau_s: FloatArray
    z: FloatArray
    chi2: float
    dof: int
    reduced: float
    worst_ratio: float
    misfit: bool
    off_tau_s: tuple[float, float] | None
    sigma_inflation: float

    def describe(self) -> str:
        """One phrase for a warning: where the model misses, and by how much."""
        if self.off_tau_s is not None:
            lo, hi = self.off_tau_s
            where = f"at {lo:.3g} s" if lo == hi else f"between {lo:.3g} and {hi:.3g} s"
        else:
            where = f"between {self.tau_s[0]:.3g} and {self.tau_s[-1]:.3g} s"
        return (
            f"the five-term model does not describe this curve {where} "
            f"(chi2/dof {self.reduced:.3g}, off by up to {self.worst_ratio:.2g}x)"
        )


def subset(result: AllanDeviation, keep: npt.NDArray[np.int64]) -> AllanDeviation:
    """``result`` at the taus of index ``keep``."""
    from dataclasses import replace

    return replace(
        result,
        tau_s=result.tau_s[keep], m=result.m[keep], deviation=result.deviation[keep],
        lower=result.lower[keep], upper=result.upper[keep], edf=result.edf[keep],
        n_terms=result.n_terms[keep], alpha=result.alpha[keep],
    )  # fmt: skip


def below_extrapolation(
    variance: float, model: float, edf: float, model_rel_sd: float = 0.0
) -> bool:
    """Whether a point lies below the model the later points imply, beyond its noise and the
    prediction's (``model_rel_sd``, relative)."""
    if not model > 0.0:
        return False
    noise = math.hypot(math.sqrt(2.0 / max(edf, 1e-3)), model_rel_sd)
    threshold = max(BAND_LIMIT_TOLERANCE, 3.0 * noise)
    return variance / model - 1.0 < -threshold


def normalised_residuals(ratio: FloatArray, edf: FloatArray) -> FloatArray:
    """The normal score of each point's variance over the model's, beyond the tolerance.

    ``ratio`` (variance / model) is first moved towards 1 by :data:`MODEL_TOLERANCE`; then
    Wilson and Hilferty's cube-root transform of a chi-squared variable, ``(ratio^(1/3) -
    (1 - 2 / (9 edf))) / sqrt(2 / (9 edf))``, which is close to normal for any EDF (the plain
    ``(ratio - 1) sqrt(edf / 2)`` is not below about 10: a point of 1 EDF is often 5 of its
    standard errors above its mean).
    """
    factor = 1.0 + MODEL_TOLERANCE
    moved = np.where(ratio > factor, ratio / factor, np.where(ratio * factor < 1.0,
                                                              ratio * factor, 1.0))  # fmt: skip
    k = 2.0 / (9.0 * np.maximum(edf, 1e-3))
    z: FloatArray = (np.cbrt(moved) - (1.0 - k)) / np.sqrt(k)
    return z


def assess(
    result: AllanDeviation,
    model_variance: FloatArray,
    n_terms: int,
    weights_sd: FloatArray,
    dense: tuple[AllanDeviation, FloatArray] | None = None,
) -> Goodness:
    """The goodness of a fit over the points of ``result`` (the fit range, thinned).

    Parameters
    ----------
    result : AllanDeviation
        The points the model was fitted to.
    model_variance : ndarray
        The fitted model's variance at those taus, unit^2.
    n_terms : int
        Terms fitted (resolved).
    weights_sd : ndarray
        The standard errors the fit weighted the points with, unit^2.
    dense : (AllanDeviation, ndarray), optional
        Every tau of the fit range and the model's variance there, for ``worst_ratio`` (the
        points of a dense grid between the octave points count too).
    """
    v = result.variance
    m = np.where(model_variance > 0, model_variance, np.finfo(float).tiny)
    z = normalised_residuals(v / m, result.edf)
    chi2 = float(z @ z)
    dof = max(1, int(v.size) - n_terms)
    stat = m * np.sqrt(2.0 / np.maximum(result.edf, 1e-3))
    own = (v - m) / np.where(weights_sd > 0, weights_sd, stat)
    reduced_own = float(own @ own) / dof
    curve, curve_model = (result, m) if dense is None else dense
    cv = curve.variance
    tiny = np.finfo(float).tiny
    ratio = np.sqrt(np.maximum(curve_model, tiny) / np.maximum(cv, tiny))
    span = (curve.tau_s >= 1.0) & (curve.tau_s <= curve.duration_s / 20.0)
    # Without reliable taus there (a record of seconds), the ratio says nothing beyond chance.
    worst = float(np.max(np.maximum(ratio[span], 1.0 / ratio[span]))) if span.any() else 1.0
    limit = float(chi2_quantile(MISFIT_LEVEL, float(dof))[()]) * NULL_FACTOR
    misfit = chi2 > limit or worst > RATIO_LIMIT
    off = np.flatnonzero(np.abs(z) > OFF_SIGMAS)
    off_tau = (float(result.tau_s[off[0]]), float(result.tau_s[off[-1]])) if off.size else None
    # A misfit's terms are uncertain by at least the scatter the model leaves (the square root
    # of the reduced chi-squared) and by the factor it misses the curve by.
    inflation = max(math.sqrt(max(1.0, reduced_own / NULL_FACTOR)), worst) if misfit else 1.0
    return Goodness(result.tau_s, z, chi2, dof, chi2 / dof, worst, bool(misfit), off_tau, inflation)
