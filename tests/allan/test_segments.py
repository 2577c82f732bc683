"""Gapped records: the curve pools the contiguous segments (issue 7, "gaps done right")."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from imuchar.allan.confidence import edf
from imuchar.allan.deviation import allan_deviation
from imuchar.errors import RecordTooShortError


def _brute_pooled_overlapping(parts: list[np.ndarray], m: int, tau0: float) -> float:
    """SP 1065 eq. 10 transcribed, summed over segments: sum of (x[i+2m]-2x[i+m]+x[i])^2 over
    every segment's terms, over 2 tau^2 times their total count."""
    total, count = 0.0, 0
    for y in parts:
        x = np.concatenate([[0.0], np.cumsum(y)]) * tau0
        for i in range(x.size - 2 * m):
            d = x[i + 2 * m] - 2.0 * x[i + m] + x[i]
            total += d * d
            count += 1
    return total / (2.0 * (m * tau0) ** 2 * count)


def _brute_pooled_nonoverlapping(parts: list[np.ndarray], m: int, tau0: float) -> float:
    """Adjacent m-sample means, differenced within each segment, pooled."""
    total, count = 0.0, 0
    for y in parts:
        means = [y[k * m : (k + 1) * m].mean() for k in range(y.size // m)]
        for a, b in itertools.pairwise(means):
            total += (b - a) ** 2
            count += 1
    return total / (2.0 * count)


@pytest.mark.parametrize("estimator", ["overlapping", "non-overlapping"])
def test_pooled_variance_is_the_definition_over_segments(estimator: str) -> None:
    rng = np.random.default_rng(7)
    y = rng.normal(0.0, 1.0, 700) + np.cumsum(rng.normal(0.0, 0.05, 700))
    starts = [300, 420]  # segments of 300, 120 and 280 samples
    parts = [y[:300], y[300:420], y[420:]]
    ad = allan_deviation(y, 10.0, taus=[0.1, 0.4, 1.6, 6.4, 12.8], estimator=estimator,  # type: ignore[arg-type]
                         segments=starts)  # fmt: skip
    brute = (
        _brute_pooled_overlapping if estimator == "overlapping" else _brute_pooled_nonoverlapping
    )
    for tau, var in zip(ad.tau_s, ad.variance, strict=True):
        m = round(tau * 10.0)
        assert var == pytest.approx(brute(parts, m, 0.1), rel=1e-10)
    assert ad.n_segments == 3
    # tau = 12.8 s (m = 128) fits the 300- and 280-sample segments only
    if estimator == "overlapping":
        expected = sum(p.size + 1 - 2 * 128 for p in (parts[0], parts[2]))
    else:
        expected = sum(p.size // 128 - 1 for p in (parts[0], parts[2]))
    assert ad.n_terms[-1] == expected


def test_no_segments_is_the_plain_curve() -> None:
    y = np.random.default_rng(3).normal(0.0, 1.0, 5000)
    a = allan_deviation(y, 100.0)
    b = allan_deviation(y, 100.0, segments=[])
    c = allan_deviation(y, 100.0, segments=[0, 5000])  # boundaries at the ends are no cuts
    np.testing.assert_array_equal(a.deviation, b.deviation)
    np.testing.assert_array_equal(a.deviation, c.deviation)
    np.testing.assert_array_equal(a.edf, c.edf)
    assert c.n_segments == 1


def test_edf_of_segments_adds_up() -> None:
    """Segments of 4000 and 3000 samples: each tau's EDF is the sum of the segments' EDFs at
    the noise type identified on the longer one; alpha is the longer segment's."""
    y = np.random.default_rng(5).normal(0.0, 1.0, 7000)
    whole = allan_deviation(y, 1.0, segments=[4000])
    taus = list(whole.tau_s)
    first = allan_deviation(y[:4000], 1.0, taus=taus)
    np.testing.assert_array_equal(whole.alpha, first.alpha)
    fits = whole.m <= 1500  # the taus the 3000-sample segment supports
    second = edf("overlapping", whole.alpha[fits], whole.m[fits], 3000)
    np.testing.assert_allclose(whole.edf[fits], first.edf[fits] + second, rtol=1e-12)
    np.testing.assert_allclose(whole.edf[~fits], first.edf[~fits], rtol=1e-12)


def test_gapped_random_walk_matches_the_ungapped_record() -> None:
    """Cutting 20% out of a record with rate random walk: joining the pieces puts a step in
    the rate and inflates the long taus; pooling the segments agrees with the whole record
    within the confidence interval (3 sigma), and with the closed form of the noise."""
    rng = np.random.default_rng(11)
    rate, n = 50.0, 200_000
    tau0 = 1.0 / rate
    white_n, walk_k = 1e-3, 2e-4  # N (unit/sqrt(Hz)) and K (unit/s/sqrt(Hz))
    y = rng.normal(0.0, white_n / np.sqrt(tau0), n) + np.cumsum(
        rng.normal(0.0, walk_k * np.sqrt(tau0), n)
    )
    cut = slice(90_000, 130_000)
    kept = np.concatenate([y[: cut.start], y[cut.stop :]])
    taus = [0.04, 0.32, 2.56, 20.48, 163.84]
    full = allan_deviation(y, rate, taus=taus, confidence=0.997)
    pooled = allan_deviation(kept, rate, taus=taus, confidence=0.997, segments=[cut.start])
    joined = allan_deviation(kept, rate, taus=taus, confidence=0.997)
    truth = np.sqrt(white_n**2 / np.array(taus) + walk_k**2 * np.array(taus) / 3.0)
    assert np.all((pooled.lower <= truth) & (truth <= pooled.upper))
    assert np.all((pooled.lower <= full.deviation) & (full.deviation <= pooled.upper))
    # the step that joining makes is visible at the longest tau (the rate wandered meanwhile)
    step = abs(y[cut.stop : cut.stop + 5000].mean() - y[cut.start - 5000 : cut.start].mean())
    assert step > 2 * pooled.deviation[-1]  # this seed puts a real step at the join
    assert joined.deviation[-1] > pooled.deviation[-1]


def test_the_grid_is_the_longest_segments() -> None:
    y = np.random.default_rng(2).normal(0.0, 1.0, 1000)
    ad = allan_deviation(y, 1.0, segments=[100, 200, 300])  # longest: 700 samples
    assert ad.tau_s.max() <= 350
    with pytest.raises(RecordTooShortError):
        allan_deviation(y[:6], 1.0, segments=[1, 2, 3, 4, 5])
