"""Replicates of one sensor: the spread of the terms across runs against their stated sigma.

Six one-hour records of one simulated sensor with a real part's departures (a 40 Hz
low-pass at 4x oversampling, a 1.7 Hz tone, an output step an eighth of the ADIS16448's):
the terms of the 18 axes must scatter by no more than twice the sigma they state, the
issue's rule for replicate recordings (no public replicate recordings could be had).
Measured: spread / mean sigma 1.18 for N, 1.04 for B, 0.93 for K (17 of 18 axes resolve K);
the means within 3 % of the truth.
"""

from __future__ import annotations

import numpy as np
import pytest

from imuchar.analysis import analyse_log
from imuchar.simulate import NoiseModel, simulate
from imuchar.simulate.departures import Departures, LowPass, Tone

TRUTH = {"N": 1.7e-4, "B": 1.1e-4, "K": 1.2e-5}


@pytest.mark.slow
def test_the_spread_of_replicates_is_within_twice_the_stated_sigma() -> None:
    gyro = NoiseModel(random_walk=TRUTH["N"], bias_instability=TRUTH["B"],
                      rate_random_walk=TRUTH["K"])  # fmt: skip
    chip = Departures(lowpass=LowPass(40.0, order=2, oversample=4), tones=(Tone(1.7, 1e-4),),
                      lsb=6.98e-4 / 8)  # fmt: skip
    values: dict[str, list[float]] = {k: [] for k in TRUTH}
    sigmas: dict[str, list[float]] = {k: [] for k in TRUTH}
    for seed in range(6):
        log = simulate(200.0, 3600.0, gyro=gyro, accel=None, seed=100 + seed,
                       gyro_departures=chip)  # fmt: skip
        for ch in analyse_log(log).channels:
            assert not ch.fit.misfit, (seed, ch.name)
            for k in TRUTH:
                term = ch.fit[k]
                if term.value is not None and term.sigma is not None:
                    values[k].append(term.value)
                    sigmas[k].append(term.sigma)
    for k in TRUTH:
        assert len(values[k]) >= 12, k  # resolved on most axes
        spread = float(np.std(values[k], ddof=1))
        stated = float(np.mean(sigmas[k]))
        assert spread <= 2.0 * stated, (k, spread, stated)
        assert np.mean(values[k]) == pytest.approx(TRUTH[k], rel=0.15), k
