"""Band limit, tones, output step, warm-up and spectral N, by simulate-then-recover.

The simulator draws each departure with code the detector does not share (scipy.signal's
Butterworth filter, sinusoids, rounding, an exponential): the truth is its parameters.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from imuchar.allan.deviation import allan_deviation
from imuchar.analysis import ChannelAnalysis, analyse_log
from imuchar.departures import find_departures
from imuchar.findings import departure_warnings
from imuchar.fit import fit_noise
from imuchar.fit.tones import Tone
from imuchar.output_step import output_step
from imuchar.render.allan import kalibr_yaml
from imuchar.simulate import CONSUMER_ACCEL, CONSUMER_GYRO, NoiseModel, simulate
from imuchar.simulate.departures import Departures, LowPass, Warmup
from imuchar.simulate.departures import Tone as SimTone

RATE = 200.0
GYRO = NoiseModel(random_walk=1e-4, bias_instability=3e-5)


def _axis(departures: Departures | None, seed: int = 4, hours: float = 1.0) -> np.ndarray:
    log = simulate(RATE, hours * 3600.0, gyro=GYRO, accel=None, seed=seed,
                   gyro_departures=departures)  # fmt: skip
    assert log.gyro is not None
    return np.ascontiguousarray(log.gyro.data[:, 0])


@pytest.mark.parametrize(("cutoff", "order"), [(30.0, 4), (5.0, 2), (60.0, 2)])
def test_the_band_limit_is_the_filters_cutoff(cutoff: float, order: int) -> None:
    dep = find_departures(_axis(Departures(lowpass=LowPass(cutoff, order=order))), RATE)
    assert dep.band_limit_hz == pytest.approx(cutoff, rel=0.1)


def test_plain_logs_show_no_departures() -> None:
    # 12 channels of the IEEE model with flicker and rate random walk: no line, no band
    # limit, no step, no warm-up (each detector's false-alarm rate is far below 1 in 12).
    for seed in range(2):
        log = simulate(RATE, 3600.0, gyro=CONSUMER_GYRO, accel=CONSUMER_ACCEL, seed=seed)
        for ch in analyse_log(log).channels:
            dep = ch.departures
            assert dep is not None
            assert dep.tones == () and dep.band_limit_hz is None, (seed, ch.name)
            assert dep.lsb is None and dep.warmup is None, (seed, ch.name)
            truth = (CONSUMER_GYRO if ch.sensor == "gyro" else CONSUMER_ACCEL).random_walk
            assert dep.psd_n is not None and dep.psd_n_sigma is not None
            # The plateau sits a little above N where flicker reaches into its band.
            assert abs(dep.psd_n - truth) < 3 * dep.psd_n_sigma + 0.03 * truth


def test_tones_are_found_with_their_frequency_and_amplitude() -> None:
    made = (SimTone(10.0, 3e-4), SimTone(0.57, 2e-4), SimTone(1.7, 1.5e-4))
    dep = find_departures(_axis(Departures(tones=made)), RATE)
    assert len(dep.tones) == 3
    for tone in made:
        found = min(dep.tones, key=lambda t: abs(t.frequency_hz - tone.frequency_hz))
        assert found.frequency_hz == pytest.approx(tone.frequency_hz, abs=0.05)
        assert found.amplitude == pytest.approx(tone.amplitude[0], rel=0.1)


def test_tones_modelled_in_the_fit_give_back_n_and_b() -> None:
    made = (SimTone(0.57, 2e-3), SimTone(10.0, 3e-3))  # larger than the white noise
    y = _axis(Departures(tones=made), hours=2.0)
    curve = allan_deviation(y, RATE)
    found = find_departures(y, RATE).tones
    fit = fit_noise(curve, tones=found)
    assert fit["N"].value == pytest.approx(GYRO.random_walk, rel=0.02)
    b = fit["B"].value
    assert b is not None and b == pytest.approx(GYRO.bias_instability, rel=0.25)
    assert fit.goodness is not None and not fit.goodness.misfit
    # The model includes the tones: a sinusoid's Allan variance is A^2 sin^4(x)/x^2.
    one = Tone(1.0, 2.0)
    assert float(one.allan_variance(np.array([0.5]))[0]) == pytest.approx(4.0 / (math.pi / 2) ** 2)
    without = fit_noise(curve)
    assert without["N"].value is None or without.misfit


def test_the_output_step_is_read_off_the_samples() -> None:
    y = _axis(Departures(lsb=5e-4))
    assert output_step(y) == pytest.approx(5e-4, rel=1e-9)
    assert output_step(np.random.default_rng(0).standard_normal(10_000)) is None
    assert output_step(np.zeros(100)) is None


def _warm(amplitude: float) -> ChannelAnalysis:
    d = Departures(warmup=Warmup(amplitude, 120.0))
    log = simulate(RATE, 3600.0, gyro=GYRO, accel=None, seed=4, gyro_departures=d)
    return analyse_log(log).channels[0]


def test_a_warm_up_is_found_and_a_small_one_is_not() -> None:
    ch = _warm(0.003)
    assert ch.departures is not None and ch.departures.warmup is not None
    assert ch.departures.warmup.amplitude == pytest.approx(0.003, rel=0.15)
    assert ch.departures.warmup.tau_s == pytest.approx(120.0, rel=0.3)
    small = _warm(1e-5).departures
    assert small is not None and small.warmup is None


def test_a_low_passed_log_never_gets_an_n_below_its_white_level() -> None:
    # A phone-like gyro: 2 Hz low-pass at 200 Hz, 20 minutes.  Whatever the curve resolves,
    # an N bound below the spectrum's plateau is dropped, and imu.yaml holds at least it.
    d = Departures(lowpass=LowPass(2.0, order=2))
    log = simulate(RATE, 1200.0, gyro=GYRO, accel=CONSUMER_ACCEL, seed=5, gyro_departures=d,
                   accel_departures=d)  # fmt: skip
    analysis = analyse_log(log)
    plateaus = 0
    for ch in analysis.channels:
        n, dep = ch.fit["N"], ch.departures
        assert dep is not None
        if dep.psd_n is None:
            continue  # no half decade of flat spectrum under the 2 Hz corner
        plateaus += 1
        floor = dep.psd_n - 3 * (dep.psd_n_sigma or 0.0)
        assert (n.value or n.upper_bound or math.inf) >= 0.9 * floor, ch.name
    assert plateaus >= 4
    text = kalibr_yaml(analysis)
    written = float(text.split("\ngyroscope_noise_density:")[1].split()[0])
    gyro_white = max(ch.departures.psd_n for ch in analysis.sensor_channels("gyro")
                     if ch.departures and ch.departures.psd_n)  # fmt: skip
    assert written >= 0.9 * gyro_white


def test_an_allan_n_the_spectrum_disagrees_with_is_a_warning() -> None:
    log = simulate(RATE, 1800.0, gyro=GYRO, accel=None, seed=6)
    ch = analyse_log(log).channels[0]
    assert not departure_warnings([ch])
    dep = ch.departures
    assert dep is not None and dep.psd_n is not None
    off = replace(ch, departures=replace(dep, psd_n=1.3 * dep.psd_n))
    (warning,) = departure_warnings([off])
    assert "gyro_x: N from the Allan curve" in str(warning) and "differ by -23 %" in str(warning)
    assert warning.code == "departure.n_differs" and warning.channel == "gyro_x"
