"""The fit range and the goodness of fit, by simulate-then-recover with real sensors' departures.

The oracles: the simulator's known terms (it draws the departures with scipy.signal's
Butterworth filter, or an exact Gauss-Markov recursion, code the fit does not share), a
closed-form model curve, and the Wilson-Hilferty transform against scipy's chi-squared.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from imuchar import allan_deviation, fit_noise
from imuchar.allan.deviation import AllanDeviation
from imuchar.errors import InputError
from imuchar.fit import FLICKER_FLOOR
from imuchar.fit.goodness import MODEL_TOLERANCE, normalised_residuals
from imuchar.simulate import NoiseModel, simulate
from imuchar.simulate.departures import Departures, GaussMarkov, LowPass

RATE = 200.0
TRUE_N, TRUE_B = 1e-4, 3e-5


def _curve(seed: int, hours: float, departures: Departures | None = None) -> AllanDeviation:
    gyro = NoiseModel(random_walk=TRUE_N, bias_instability=TRUE_B)
    log = simulate(RATE, hours * 3600.0, gyro=gyro, accel=None, seed=seed,
                   gyro_departures=departures)  # fmt: skip
    assert log.gyro is not None
    return allan_deviation(log.gyro.data[:, 0], RATE)


@pytest.mark.parametrize(("cutoff_hz", "order"), [(30.0, 4), (5.0, 2)])
def test_a_band_limited_short_end_is_left_out_and_n_b_recovered(
    cutoff_hz: float, order: int
) -> None:
    curve = _curve(4, 1.0, Departures(lowpass=LowPass(cutoff_hz, order=order)))
    fit = fit_noise(curve)
    assert fit.fit_range is not None and fit.fit_range.band_limit_tau_s is not None
    # The filter's time constant 1 / (2 pi fc) is 5 ms at 30 Hz, 32 ms at 5 Hz: the curve is
    # distorted to a few times that, and the range must start there, not far beyond it.
    start = fit.fit_range.tau_min_s
    assert 2.0 / (2 * math.pi * cutoff_hz) < start < 200.0 / (2 * math.pi * cutoff_hz)
    n, b = fit["N"], fit["B"]
    assert n.value == pytest.approx(TRUE_N, rel=0.03)
    assert b.value is not None and b.value == pytest.approx(TRUE_B, rel=0.25)
    assert fit.goodness is not None and not fit.goodness.misfit
    # Without the range, the leading points (edf ~ 1e5-1e6) drag the fit: the old failure.
    whole = fit_noise(curve, fit_taus=(None, None))
    assert abs((whole["N"].value or 0.0) / TRUE_N - 1) > 2 * abs(n.value / TRUE_N - 1)


def test_ieee_curves_keep_every_tau_and_are_not_called_misfits() -> None:
    # 12 curves of the model itself: the range starts at the first tau, and the test of
    # misfit at its 99.9 % level does not fire (0 of 60 on a longer run).
    for seed in range(4):
        gyro = NoiseModel(random_walk=TRUE_N, bias_instability=TRUE_B, rate_random_walk=3e-6,
                          quantization=1e-6 * (seed % 2))  # fmt: skip
        log = simulate(100.0, 2 * 3600.0, gyro=gyro, accel=None, seed=seed)
        assert log.gyro is not None
        for axis in range(3):
            fit = fit_noise(allan_deviation(log.gyro.data[:, axis], 100.0))
            assert fit.fit_range is not None and fit.fit_range.band_limit_tau_s is None
            assert fit.goodness is not None and not fit.goodness.misfit, (seed, axis)
            assert fit.goodness.sigma_inflation == 1.0
            assert fit.goodness.reduced < 1.5


def test_a_gauss_markov_hump_is_a_misfit_with_inflated_sigmas() -> None:
    # A Gauss-Markov bias of 1.5e-4 rad/s and 60 s puts a hump near 80 s that no sum of the
    # five power laws follows.
    curve = _curve(4, 2.0, Departures(gauss_markov=(GaussMarkov(1.5e-4, 60.0),)))
    fit = fit_noise(curve)
    g = fit.goodness
    assert g is not None and g.misfit and g.sigma_inflation > 1.3
    assert g.off_tau_s is not None and g.off_tau_s[0] < 200.0 < g.off_tau_s[1]
    plain = fit_noise(curve, min_share=0.3)  # the same call: sigmas are those of the misfit
    assert plain["N"].sigma == fit["N"].sigma
    assert "does not describe" in g.describe()


def test_fit_taus_restricts_the_fit_and_is_checked() -> None:
    curve = _curve(1, 1.0)
    fit = fit_noise(curve, fit_taus=(1.0, 100.0))
    assert fit.fit_range is not None and fit.fit_range.source == "user"
    assert 1.0 <= fit.fit_range.tau_min_s and fit.fit_range.tau_max_s <= 100.0
    assert fit.goodness is not None
    assert np.all((fit.goodness.tau_s >= 1.0) & (fit.goodness.tau_s <= 100.0))
    with pytest.raises(InputError, match="fit range"):
        fit_noise(curve, fit_taus=(5000.0, None))


def _model(tau: np.ndarray, n: float, b: float, edf: float) -> AllanDeviation:
    var = n**2 / tau + FLICKER_FLOOR**2 * b**2
    dev = np.sqrt(var)
    ones = np.ones_like(tau)
    return AllanDeviation(
        estimator="overlapping", rate_hz=100.0, n_samples=10**7, confidence=0.683,
        tau_s=tau, m=np.round(tau * 100).astype(np.int64), deviation=dev,
        lower=dev * 0.99, upper=dev * 1.01, edf=edf * ones,
        n_terms=(10**7 * ones).astype(np.int64), alpha=np.zeros(tau.size, dtype=np.int64),
        dropped_tau_s=np.empty(0),
    )  # fmt: skip


def test_b_is_never_reported_above_the_measured_floor() -> None:
    # The model's value is at least 0.664 B at every tau, so a fitted B whose 0.664 B passes
    # the curve's measured floor (by 25 %, or its upper limit) puts the model above the curve
    # where it is lowest: such a B is not reported, and says why.
    from imuchar.fit.ieee952 import inconsistent_b
    from imuchar.fit.model import NoiseTerm

    tau = 0.01 * 2.0 ** np.arange(18)
    curve = _model(tau, 1e-4, 5e-5, 1e4)
    floor = float(curve.deviation.min())
    floor_tau = float(tau[np.argmin(curve.deviation)])
    terms = {k: NoiseTerm(k, None, reason="-") for k in "QNBKR"}
    # edf 1e4 at the floor: its 99 % upper limit is 2.3 % above it, so 1.25x is the margin.
    for b, kept in ((1.2 * floor / FLICKER_FLOOR, True), (1.3 * floor / FLICKER_FLOOR, False)):
        terms_b = {**terms, "B": NoiseTerm("B", b, b * 0.01, 1.0)}
        reason = inconsistent_b(terms_b, floor, floor_tau, curve)
        assert (reason is None) is kept
        if not kept:
            assert "above the curve's measured floor" in (reason or "")
    # With few degrees of freedom at the floor, its scatter is the margin: a point of 8 EDF
    # may lie 2.2x below the level in deviation at the 99 % level.
    few = AllanDeviation(**{**curve.__dict__, "edf": np.full(tau.size, 8.0)})
    terms_b = {**terms, "B": NoiseTerm("B", 2.0 * floor / FLICKER_FLOOR, 1e-6, 1.0)}
    assert inconsistent_b(terms_b, floor, floor_tau, few) is None


def test_the_n_bound_of_a_filtered_log_comes_from_the_fit_range() -> None:
    # White noise through a 2 Hz low-pass at 200 Hz, 20 minutes: the leading taus lie far
    # below N / sqrt(tau).  Whatever the fit resolves, an N it bounds is not bounded by them.
    curve = _curve(2, 1 / 3, Departures(lowpass=LowPass(2.0, order=2)))
    fit = fit_noise(curve)
    n = fit["N"]
    assert (n.value or n.upper_bound or 0.0) > 0.9 * TRUE_N


def test_wilson_hilferty_scores_match_scipy_beyond_the_tolerance() -> None:
    # The upper tail (where a false misfit would come from) within 0.06 from 1 EDF on; the
    # lower tail is conservative (smaller scores) below about 5 EDF.
    edf = np.array([1.0, 2.0, 5.0, 30.0, 1e4])
    for q in (0.2, 0.8, 0.99, 0.999):
        ratio = stats.chi2.ppf(q, edf) / edf * (1 + MODEL_TOLERANCE) ** np.sign(q - 0.5)
        z = normalised_residuals(ratio, edf)
        assert np.allclose(z, stats.norm.ppf(q), atol=0.06), (q, z)
    low = normalised_residuals(stats.chi2.ppf(0.01, edf) / edf / (1 + MODEL_TOLERANCE), edf)
    assert np.all(low <= 0) and np.all(low >= stats.norm.ppf(0.01) - 0.01)
    assert np.allclose(low[2:], stats.norm.ppf(0.01), atol=0.08)
    # Within the tolerance a point scores as if it were on the model.
    assert np.allclose(normalised_residuals(np.array([1.04, 0.96]), np.array([1e6, 1e6])), 0.0,
                       atol=1e-2)  # fmt: skip
