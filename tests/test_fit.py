"""The IEEE 952 fit: exact on the model itself, recovers simulated truth within its sigma."""

from __future__ import annotations

import math

import numpy as np
import pytest

from imuchar import allan_deviation, fit_noise
from imuchar.allan.deviation import AllanDeviation
from imuchar.errors import InputError
from imuchar.fit import FLICKER_FLOOR
from imuchar.simulate import NoiseModel, simulate


def model_curve(
    q: float, n: float, b: float, k: float, r: float, edf: float = 1e6
) -> AllanDeviation:
    """An AllanDeviation that is exactly the IEEE 952 model (written out, not via fit.py)."""
    tau = 0.01 * 2.0 ** np.arange(0, 20)
    var = 3 * q**2 / tau**2 + n**2 / tau + 2 * math.log(2) / math.pi * b**2
    var = var + k**2 * tau / 3 + r**2 * tau**2 / 2
    dev = np.sqrt(var)
    ones = np.ones_like(tau)
    return AllanDeviation(
        estimator="overlapping", rate_hz=100.0, n_samples=2**22, confidence=0.683,
        tau_s=tau, m=np.round(tau * 100).astype(np.int64), deviation=dev,
        lower=dev * (1 - 1 / math.sqrt(edf)), upper=dev * (1 + 1 / math.sqrt(edf)),
        edf=edf * ones, n_terms=(2**22 * ones).astype(np.int64),
        alpha=np.zeros(tau.size, dtype=np.int64), dropped_tau_s=np.empty(0),
    )  # fmt: skip


TRUTH = {"N": 1e-4, "B": 5e-5, "K": 3e-6}
# Each of the five terms dominates somewhere in 0.01..5243 s.
ALL_FIVE = {"Q": 2e-5, "N": 1e-4, "B": 5e-5, "K": 3e-6, "R": 5e-8}


def test_lsq_recovers_the_model_exactly() -> None:
    fit = fit_noise(model_curve(*ALL_FIVE.values()))
    for name, value in ALL_FIVE.items():
        assert fit[name].value == pytest.approx(value, rel=1e-6), name


def test_slopes_read_the_asymptotes_where_the_terms_are_apart() -> None:
    # Only N and K, far apart: the curve runs along each asymptote within a few per cent.
    fit = fit_noise(model_curve(0.0, 1e-4, 0.0, 1e-7, 0.0), method="slopes")
    assert fit["N"].value == pytest.approx(1e-4, rel=0.02)
    assert fit["K"].value == pytest.approx(1e-7, rel=0.1)
    assert fit["Q"].value is None and fit["R"].value is None


def test_floor_and_bias_instability_coefficient() -> None:
    fit = fit_noise(model_curve(0.0, 0.0, 5e-5, 0.0, 0.0), method="lsq")
    assert fit.floor == pytest.approx(5e-5 * FLICKER_FLOOR, rel=1e-9)
    assert fit["B"].value == pytest.approx(5e-5, rel=1e-6)


def test_white_noise_alone_resolves_n_only_and_bounds_the_rest() -> None:
    y = np.random.default_rng(3).normal(0.0, 1e-3, 200_000)
    fit = fit_noise(allan_deviation(y, 100.0))
    n_true = 1e-3 / math.sqrt(100.0)
    assert fit["N"].value == pytest.approx(n_true, rel=0.02)
    for name in ("Q", "B", "K", "R"):
        term = fit[name]
        assert term.value is None and term.reason
        assert term.upper_bound is not None and term.upper_bound > 0
    assert "+1/2 slope" in (fit["K"].reason or "")


def test_an_estimator_outside_the_model_is_refused() -> None:
    y = np.random.default_rng(0).standard_normal(10_000)
    with pytest.raises(InputError, match="IEEE 952 model"):
        fit_noise(allan_deviation(y, 100.0, estimator="modified"))


def _recover(seed: int, hours: float = 4.0) -> dict[str, tuple[float, float] | None]:
    gyro = NoiseModel(
        random_walk=TRUTH["N"], bias_instability=TRUTH["B"], rate_random_walk=TRUTH["K"]
    )
    log = simulate(100.0, hours * 3600.0, gyro=gyro, accel=None, seed=seed)
    assert log.gyro is not None
    fit = fit_noise(allan_deviation(log.gyro.data[:, 0], 100.0))
    out: dict[str, tuple[float, float] | None] = {}
    for name in ("N", "B", "K"):
        t = fit[name]
        out[name] = None if t.value is None or t.sigma is None else (t.value, t.sigma)
    return out


def test_simulate_then_recover_n_b_k_within_their_sigma() -> None:
    # K's +1/2 region starts near 370 s; 4 h gives it three octaves.
    for name, got in _recover(seed=11).items():
        assert got is not None, name
        value, sigma = got
        # 3 sigma covers a correct fit 99.7 % of the time; sigma itself must be informative.
        assert abs(value - TRUTH[name]) < 3 * sigma, (name, value, sigma)
        assert sigma < 0.25 * TRUTH[name], (name, sigma)


@pytest.mark.slow
def test_term_sigma_covers_the_truth_about_68_percent_of_the_time() -> None:
    runs = 24
    hits = {"N": 0, "B": 0, "K": 0}
    for seed in range(runs):
        for name, got in _recover(seed=100 + seed).items():
            # A term the fit does not resolve counts as a miss.
            hits[name] += got is not None and abs(got[0] - TRUTH[name]) < got[1]
    # Binomial(24, 0.683): mean 16.4, sd 2.3; accept 9..22 (beyond 3 sd below, 2.5 above).
    # A sigma half the true one covers 38 % (9.2 of 24); one twice as large covers 95 % (22.9).
    for name, count in hits.items():
        assert 9 <= count <= 22, (name, count, hits)


def _nnls_by_enumeration(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The definition: the least-squares solution of the best feasible support of all."""
    n = a.shape[1]
    best, best_cost = np.zeros(n), float(b @ b)
    for mask in range(1, 1 << n):
        cols = [k for k in range(n) if mask >> k & 1]
        x, *_ = np.linalg.lstsq(a[:, cols], b, rcond=None)
        if np.all(x >= 0):
            r = a[:, cols] @ x - b
            if float(r @ r) < best_cost:
                best_cost, best = float(r @ r), np.zeros(n)
                best[cols] = x
    return best


def test_nnls_equals_enumeration_and_scipy() -> None:
    from scipy.optimize import nnls

    from imuchar.fit.nnls import nnls as _nnls

    rng = np.random.default_rng(9)
    supports = set()
    for _ in range(300):
        a = rng.standard_normal((20, 5)) * rng.uniform(0.1, 10, 5)
        b = rng.standard_normal(20)
        ours, theirs = _nnls(a, b), nnls(a, b)[0]
        np.testing.assert_array_equal(ours, _nnls_by_enumeration(a, b))  # the same solve
        assert np.linalg.norm(a @ ours - b) <= np.linalg.norm(a @ theirs - b) * (1 + 1e-9) + 1e-12
        np.testing.assert_allclose(ours, theirs, atol=1e-8)
        supports.add(tuple(ours > 0))
    assert len(supports) == 32  # every support is met, the empty and the full one among them
