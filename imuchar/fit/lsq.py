"""Weighted non-negative least squares of the IEEE 952 model, with its nuisance terms.

The weights come from each point's chi-squared variance (sd = sigma^2 sqrt(2 / edf)),
iterated with the model in place of the noisy estimate; terms that fail are dropped one at
a time (:func:`lsq`).  Tones and a band limit's deficit are fitted beside the five terms and
never reported as noise terms (:class:`Nuisance`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from imuchar.allan.deviation import AllanDeviation
from imuchar.fit.model import CORRELATION_INFLATION, TERM_NAMES, NoiseTerm, basis, reason
from imuchar.fit.nnls import nnls
from imuchar.fit.tones import Tone

#: Indices into TERM_NAMES of R and Q: dropped first when the fit cannot tell them from K and N.
_RARE_FIRST = (4, 0)


@dataclass(frozen=True)
class Nuisance:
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
class Fit:
    """One least-squares fit: the terms, the points' standard errors it weighted by, the
    tones with their fitted amplitudes, and the deficit D^2."""

    terms: dict[str, NoiseTerm]
    sd: npt.NDArray[np.float64]
    tones: tuple[Tone, ...] = ()
    deficit: float = 0.0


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

    def weights(sd: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        # a point of zero model and zero variance (a curve that is exactly 0 there) gets the
        # largest standard error of the others, not an infinite weight
        out: npt.NDArray[np.float64] = 1.0 / np.where(sd > 0, sd, np.max(sd, initial=1.0))
        return out

    for _ in range(4):  # iteratively reweighted: sd from the model, not the noisy estimate
        w = weights(sd)
        aw = sub * w[:, None]
        scale = np.max(np.abs(aw), axis=0)
        scale[scale == 0] = 1.0
        sol = nnls(aw / scale, v * w)
        coeff[cols] = sol / scale
        model = a @ coeff
        sd = np.where(model > 0, model, v) * np.sqrt(2.0 / nu)
    w = weights(sd)
    active = cols[(coeff[cols] > 0) | always[cols]]
    if active.size:
        aw = a[:, active] * w[:, None]
        scale = np.max(np.abs(aw), axis=0)
        scale[scale == 0] = 1.0
        info = (aw / scale).T @ (aw / scale)
        cov[np.ix_(active, active)] = np.linalg.pinv(info) / np.outer(scale, scale)
    return coeff, cov


def lsq(
    result: AllanDeviation,
    min_share: float,
    min_significance: float,
    nuisance: Nuisance | None = None,
    without: tuple[str, ...] = (),
) -> Fit:
    """The terms (but those ``without``), the standard errors of the points that the final
    fit weighted by, and the nuisance terms: the tones' amplitudes and the band limit's
    deficit.

    A filter of -3 dB frequency f_c takes about N^2 0.15 / (f_c tau^2) off the variance at
    taus past its time scale (the Allan transfer function's 1/f^2 tail beyond f_c): the shape
    of the quantization term with the opposite sign.  With ``nuisance.deficit`` it is fitted
    as a term of its own, never reported as a noise term; so are the tones.
    """
    tau = result.tau_s
    extra = (nuisance or Nuisance()).columns(tau)
    a = np.column_stack([basis(tau), extra])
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
            terms[name] = NoiseTerm(name, None, reason=reason(name, result))
    model = a @ coeff
    sd = np.where(model > 0, model, result.variance) * np.sqrt(2.0 / nu)
    tones_in = (nuisance or Nuisance()).tones
    tones = tuple(
        Tone(t.frequency_hz, math.sqrt(float(coeff[5 + i])))
        for i, t in enumerate(tones_in)
        if coeff[5 + i] > 0
    )
    d2 = float(coeff[-1]) if nuisance is not None and nuisance.deficit else 0.0
    return Fit(terms, sd, tones, d2)  # fit_noise sets the upper bounds of the terms not resolved
