"""imuchar.psd: the Welch plateau against simulated noise of known N, and scipy itself."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from imuchar.errors import InputError, RecordTooShortError
from imuchar.psd import default_segment_length, find_plateau, noise_spectrum
from imuchar.records import Gap, SensorSeries, Timing
from imuchar.simulate import CONSUMER_ACCEL, CONSUMER_GYRO, NoiseModel, simulate
from imuchar.spectra import log_spectra

RATE = 200.0


def _gyro(model: NoiseModel, duration_s: float = 600.0, seed: int = 0, rate: float = RATE):
    log = simulate(rate, duration_s, gyro=model, accel=None, seed=seed)
    assert log.gyro is not None
    return log.gyro


def test_plateau_of_white_noise_recovers_n() -> None:
    n = 1e-3
    ratios = []
    for seed in range(4):
        s = noise_spectrum(_gyro(NoiseModel(random_walk=n), seed=seed))
        assert s.segment_length == 8192 and s.n_segments == 28
        for p in s.plateaus:
            assert p.found and p.n is not None
            # The whole spectrum is flat: the plateau runs to the Nyquist frequency.
            assert p.f_high_hz == pytest.approx(RATE / 2, rel=0.01) and p.f_low_hz < 1.0
            assert p.psd_two_sided == pytest.approx(p.psd_one_sided / 2)
            ratios.append(p.n / n)
    # About 4000 bins of 53 degrees of freedom each: N to about 0.2 %; 12 axes.
    assert np.all(np.abs(np.array(ratios) - 1) < 0.01)
    assert abs(np.mean(ratios) - 1) < 0.003


@pytest.mark.parametrize("model", [CONSUMER_GYRO, CONSUMER_ACCEL], ids=["gyro", "accel"])
def test_plateau_recovers_n_under_flicker_and_random_walk(model: NoiseModel) -> None:
    s = noise_spectrum(_gyro(model, seed=5))
    for p in s.plateaus:
        assert p.found and p.n is not None
        assert p.n == pytest.approx(model.random_walk, rel=0.015)


def test_plateau_stops_below_an_anti_alias_filter() -> None:
    n = 1e-3
    samples = _gyro(NoiseModel(random_walk=n), seed=2).data
    b, a = scipy.signal.butter(4, 40.0, fs=RATE)
    filtered = scipy.signal.lfilter(b, a, samples, axis=0)
    s = noise_spectrum(filtered, RATE)
    for p in s.plateaus:
        assert p.found and p.n is not None
        assert 20.0 < p.f_high_hz < 40.0
        assert p.n == pytest.approx(n, rel=0.02)


def test_flicker_bias_is_what_the_notes_say() -> None:
    # Flicker B^2 / (2 pi f) two-sided (simulate's law) crosses the white N^2 at f_c.
    n, f_c = 1e-3, 1.0
    b = n * math.sqrt(2 * math.pi * f_c)
    s = noise_spectrum(_gyro(NoiseModel(random_walk=n, bias_instability=b), seed=3))
    for p in s.plateaus:
        assert p.found and p.n is not None
        lo, hi = p.f_low_hz, p.f_high_hz
        predicted = 1 + 0.5 * f_c * math.log(hi / lo) / (hi - lo)
        assert p.n / n == pytest.approx(predicted, abs=0.01)
        assert p.n / n > 1.005  # the bias is real, and positive


def test_no_plateau_in_a_random_walk() -> None:
    s = noise_spectrum(_gyro(NoiseModel(rate_random_walk=1e-3), duration_s=300.0))
    for p in s.plateaus:
        assert not p.found and p.n is None and "no flat stretch" in p.reason
        assert math.isnan(p.psd_one_sided)


def test_constant_channel_has_no_plateau() -> None:
    s = noise_spectrum(np.zeros(4096), 100.0)
    assert not s.plateaus[0].found and "zero" in s.plateaus[0].reason


def test_the_spectrum_is_scipy_welch() -> None:
    y = np.random.default_rng(1).normal(size=(20_000, 2))
    s = noise_spectrum(y, 50.0, segment_length=1024, names=("a", "b"))
    f, p = scipy.signal.welch(y.T, fs=50.0, nperseg=1024)
    np.testing.assert_allclose(s.frequency_hz, f, rtol=1e-15)
    np.testing.assert_allclose(s.psd, p, rtol=1e-12)
    assert s.names == ("a", "b") and s.convention == "one-sided" and s.unit == "SI"
    assert s.n_segments == (20_000 - 1024) // 512 + 1


def test_edf_matches_the_scatter_of_the_bins() -> None:
    # The relative variance of a bin of a white spectrum is 2 / edf.
    y = np.random.default_rng(2).normal(size=200_000)
    s = noise_spectrum(y, 100.0, segment_length=2048)
    bins = s.psd[0, 1:-1]
    measured = 2.0 / np.var(bins / np.mean(bins))
    assert s.edf == pytest.approx(measured, rel=0.1)
    # Welch 1967: 50 % Hann overlap gives about 1.9 degrees of freedom per segment.
    assert s.edf / s.n_segments == pytest.approx(2 / (1 + 2 * 0.1667**2), rel=0.01)


def test_gaps_split_the_welch_segments() -> None:
    n = 1e-3
    data = _gyro(NoiseModel(random_walk=n), duration_s=300.0, seed=4).data
    cut = 25_000
    timing = Timing(RATE, 1 / RATE, data.shape[0], 300.0, gaps=(Gap(cut, cut / RATE, 5.0, 999),))
    series = SensorSeries("gyro", np.arange(data.shape[0]) / RATE, data, timing)
    s = noise_spectrum(series, segment_length=4096)
    # Oracle: scipy on each piece, weighted by its number of segments.
    pieces = [data[:cut], data[cut:]]
    counts = [(len(x) - 4096) // 2048 + 1 for x in pieces]
    spectra = [scipy.signal.welch(x.T, fs=RATE, nperseg=4096)[1] for x in pieces]
    expected = sum(c * p for c, p in zip(counts, spectra, strict=True)) / sum(counts)
    np.testing.assert_allclose(s.psd, expected, rtol=1e-12)
    assert s.n_segments == sum(counts) and s.names == ("gyro_x", "gyro_y", "gyro_z")
    assert all(p.n == pytest.approx(n, rel=0.02) for p in s.plateaus)


@pytest.mark.parametrize(
    ("n", "length"),
    [(120_000, 8192), (360_000, 16384), (10**9, 65536), (1000, 256), (300, 256), (4096, 256)],
)
def test_default_segment_length(n: int, length: int) -> None:
    # The power of two nearest n / 16, within 256..65536.
    assert default_segment_length(n) == length


def test_refusals() -> None:
    with pytest.raises(RecordTooShortError, match="at least 256"):
        default_segment_length(200)
    with pytest.raises(InputError, match="needs rate_hz"):
        noise_spectrum(np.zeros(1000))
    with pytest.raises(InputError, match="NaN"):
        noise_spectrum(np.full(1000, np.nan), 10.0)
    with pytest.raises(InputError, match="shape"):
        noise_spectrum(np.zeros((10, 10, 10)), 10.0)
    with pytest.raises(InputError, match="> 0"):
        noise_spectrum(np.zeros(1000), -1.0)
    with pytest.raises(RecordTooShortError, match="fewer than one Welch segment"):
        noise_spectrum(np.zeros(1000), 10.0, segment_length=2048)
    with pytest.raises(InputError, match="factor > 1"):
        find_plateau(np.arange(10.0), np.ones(10), 10.0, flatness=1.0)


def test_log_spectra_beside_the_allan_fit() -> None:
    log = simulate(100.0, 600.0, gyro=CONSUMER_GYRO, accel=CONSUMER_ACCEL, seed=6)
    result = log_spectra(log)
    assert [s.sensor for s in result.spectra] == ["gyro", "accel"]
    assert result.analysis is not None
    for s in result.spectra:
        truth = CONSUMER_GYRO if s.sensor == "gyro" else CONSUMER_ACCEL
        for name, p in zip(s.names, s.plateaus, strict=True):
            allan = result.allan_n(name)
            assert allan is not None and p.n is not None
            assert p.n == pytest.approx(truth.random_walk, rel=0.02)
            assert allan == pytest.approx(truth.random_walk, rel=0.05)
    assert result.allan_n("gyro_q") is None
    assert log_spectra(log, allan=False).allan_n("gyro_x") is None
