"""Catalogue, samples: NaN and Inf, stuck channels, saturation, spikes, units that look wrong,
zero-length topics, a single message, logs too short for the shortest useful tau."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from imuchar.records import ImuLog, SensorSeries
from imuchar.units import DEG, STANDARD_GRAVITY
from tests.badinput.helpers import (
    ACCEL,
    GYRO,
    assert_error,
    assert_warned,
    run,
    still_log,
    white_n,
    with_series,
    write_format,
)


def _data(log: ImuLog, sensor: str, change: object) -> ImuLog:
    """``log`` with the samples of one sensor replaced by ``change(data)`` (a copy)."""

    def apply(s: SensorSeries) -> SensorSeries:
        if s.sensor != sensor:
            return s
        return dataclasses.replace(s, data=change(s.data.copy()))  # type: ignore[operator]

    return with_series(log, apply)


def _channels(path: Path, *options: str) -> list[dict[str, object]]:
    out = path.parent / (path.name + ".json")
    result = run("allan", path, "--json", out, *options)
    assert result.code == 0, result.stderr
    channels: list[dict[str, object]] = json.loads(out.read_text())["channels"]
    return channels


def _n(channel: dict[str, object]) -> float:
    terms = channel["terms"]
    assert isinstance(terms, dict)
    return float(terms["N"])


# --- NaN and Inf -----------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("fmt", ["csv", "parquet", "mcap", "bag"])
def test_nan_and_inf_samples_are_dropped_as_missing(tmp_path: Path, fmt: str, bad: float) -> None:
    def poison(d: np.ndarray) -> np.ndarray:
        d[1000:1010, 0] = bad
        return d

    path = write_format(_data(still_log(60.0), "gyro", poison), tmp_path, fmt)
    result = run("allan", path)
    phrase = "dropped 10 messages with NaN or Inf" if fmt in ("mcap", "bag") else "dropped 10 row"
    assert_warned(result, phrase, "missing samples", "1 gap")


@pytest.mark.parametrize("fmt", ["csv", "mcap"])
def test_a_log_of_nan_only_is_one_line(tmp_path: Path, fmt: str) -> None:
    path = write_format(_data(still_log(10.0), "gyro", lambda d: d * np.nan), tmp_path, fmt)
    assert_error(run("allan", path), path, "nothing is left to analyse")


# --- stuck, saturated, spiky channels ----------------------------------------------------------


@pytest.mark.parametrize("fmt", ["parquet", "ros2-sqlite3"])
def test_a_stuck_channel_is_named_and_the_others_are_right(tmp_path: Path, fmt: str) -> None:
    def stuck(d: np.ndarray) -> np.ndarray:
        d[:, 2] = 0.25
        return d

    log = still_log(120.0)
    path = write_format(_data(log, "gyro", stuck), tmp_path, fmt)
    result = run("allan", path)
    assert_warned(result, "gyro_z is constant (0.25 rad/s throughout)", "stuck")
    channels = _channels(path)
    assert channels[2]["terms"] == {k: None for k in ("Q", "N", "B", "K", "R", "floor",
                                                       "floor_tau_s")}  # fmt: skip
    assert log.gyro is not None
    # The other axes: N from the definition of white noise, sigma / sqrt(rate).
    for k in (0, 1):
        assert _n(channels[k]) == pytest.approx(white_n(log.gyro.data[:, k], 100.0), rel=0.05)


def test_a_stuck_channel_at_a_value_not_exact_in_binary(tmp_path: Path) -> None:
    def stuck(d: np.ndarray) -> np.ndarray:
        d[:, 2] = 0.0125
        return d

    path = write_format(_data(still_log(60.0), "gyro", stuck), tmp_path, "parquet")
    assert_warned(run("allan", path), "gyro_z is constant (0.0125 rad/s throughout)")


def test_a_saturated_channel_is_reported(tmp_path: Path) -> None:
    """Knocks that drive the gyro to its range (+-0.3 rad/s) for a few samples each: the
    plateau at the range is named, far outside the noise (0.02 rad/s)."""

    def knock(d: np.ndarray) -> np.ndarray:
        for start in (1000, 3000, 5000):
            d[start : start + 5, 0] = 0.3
            d[start + 5 : start + 8, 0] = -0.3
        return d

    path = write_format(_data(still_log(60.0), "gyro", knock), tmp_path, "csv")
    result = run("allan", path)
    warnings = assert_warned(result, "gyro_x: 15 samples at its maximum 0.3 rad/s", "saturated")
    assert any("9 samples at its minimum -0.3 rad/s" in w for w in warnings)


def test_a_channel_clipped_inside_its_noise_is_reported(tmp_path: Path) -> None:
    def clip(d: np.ndarray) -> np.ndarray:
        d[:, 0] = np.clip(d[:, 0], -0.01, 0.01)  # the noise is 0.02 rad/s
        return d

    path = write_format(_data(still_log(60.0), "gyro", clip), tmp_path, "csv")
    assert_warned(run("allan", path), "gyro_x:", "saturated")


def test_single_spikes_are_reported_and_removed_on_request(tmp_path: Path) -> None:
    log = still_log(120.0)
    assert log.gyro is not None
    at = [2000, 5000, 9000]

    def spike(d: np.ndarray) -> np.ndarray:
        d[at, 1] += 2.0  # 100 sigma
        return d

    path = write_format(_data(log, "gyro", spike), tmp_path, "mcap")
    result = run("allan", path)
    assert_warned(result, "gyro_y: 3 single-sample spikes", "at 20 s, 50 s, 90 s", "--outliers")
    kept = _n(_channels(path)[1])
    removed = _n(_channels(path, "--outliers", "remove")[1])
    truth = white_n(log.gyro.data[:, 1], 100.0)  # the clean samples, by definition
    assert removed == pytest.approx(truth, rel=0.05)
    assert kept > 1.5 * truth
    assert_warned(run("allan", path, "--outliers", "remove"), "replaced each by the mean")


# --- units that look wrong -----------------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["csv", "mcap"])
def test_a_gyro_in_deg_s_is_spotted_and_converted_on_request(tmp_path: Path, fmt: str) -> None:
    """A driver that publishes deg/s on a topic that claims rad/s (a bias of 0.5 deg/s...)."""
    log = still_log(60.0)
    assert log.gyro is not None

    def in_deg(d: np.ndarray) -> np.ndarray:
        return (d + np.array([0.005, -0.003, 0.004])) / DEG

    path = write_format(_data(log, "gyro", in_deg), tmp_path, fmt)
    assert_warned(run("allan", path), "is the log in deg/s? pass --gyro-unit deg/s")
    fixed = run("allan", path, "--gyro-unit", "deg/s")
    assert fixed.code == 0 and "deg/s?" not in fixed.stderr
    n = _n(_channels(path, "--gyro-unit", "deg/s")[0])
    assert n == pytest.approx(white_n(log.gyro.data[:, 0], 100.0), rel=0.05)


@pytest.mark.parametrize("fmt", ["parquet", "bag"])
def test_an_accelerometer_in_g_is_spotted_and_converted(tmp_path: Path, fmt: str) -> None:
    path = write_format(_data(still_log(60.0), "accel", lambda d: d / STANDARD_GRAVITY),
                        tmp_path, fmt)  # fmt: skip
    assert_warned(run("allan", path), "norm 1", "is the log in g? pass --accel-unit g")
    fixed = run("allan", path, "--accel-unit", "g")
    assert fixed.code == 0 and "in g?" not in fixed.stderr


# --- too few samples ---------------------------------------------------------------------------


def _first(log: ImuLog, n: int) -> ImuLog:
    return with_series(log, lambda s: dataclasses.replace(s, time_s=s.time_s[:n], data=s.data[:n]))


@pytest.mark.parametrize("fmt", ["mcap", "mcap-ros1"])
def test_a_zero_length_topic(tmp_path: Path, fmt: str) -> None:
    empty = dataclasses.replace(still_log(1.0), gyro=None, accel=None)
    path = write_format(empty, tmp_path, fmt)
    for command in ("allan", "info"):
        result = run(command, path)
        if command == "allan":
            assert_error(result, path, "topic /imu/data has no messages", "record the IMU")
        else:  # info lists the topic, with its count
            assert result.code == 0 and "/imu/data" in result.stdout
            assert "has no messages" in result.stdout


@pytest.mark.parametrize("fmt", ["csv", "parquet", "mcap", "bag", "ros2-mcap"])
def test_a_single_message(tmp_path: Path, fmt: str) -> None:
    path = write_format(_first(still_log(1.0), 1), tmp_path, fmt)
    phrase = "a single message" if fmt not in ("csv", "parquet") else "a single data row"
    assert_error(run("allan", path), path, phrase, "record for longer")


def test_two_samples_are_too_few_for_any_tau(tmp_path: Path) -> None:
    path = write_format(_first(still_log(1.0), 2), tmp_path, "parquet")
    assert_error(run("allan", path), path, "2 samples are too few", "record for longer")


def test_three_samples_are_too_few_for_a_curve_and_say_how_many_are_needed(tmp_path: Path) -> None:
    """A curve of one tau has no term to show (issue 21: it was an all "not resolved" table
    and exit 0): the log is refused with the length a curve of a few taus needs."""
    path = write_format(_first(still_log(1.0), 3), tmp_path, "csv")
    assert_error(run("allan", path), path, "3 samples are too few", "at least 16 samples",
                 "0.16 s at 100 Hz", "record for longer")  # fmt: skip


def test_the_sample_models_are_what_the_truth_says() -> None:
    """The control case of this module: white noise of N gives sigma = N sqrt(rate)."""
    log = still_log(120.0)
    assert log.gyro is not None and log.accel is not None
    assert white_n(log.gyro.data[:, 0], 100.0) == pytest.approx(GYRO.random_walk, rel=0.03)
    assert white_n(log.accel.data[:, 2], 100.0) == pytest.approx(ACCEL.random_walk, rel=0.03)


def test_samples_scaled_beyond_any_sensor_are_one_line(tmp_path: Path) -> None:
    # A scale of 1e300 makes rates of 1e297: finite, but their squares overflow float64.
    log = write_format(still_log(60.0), tmp_path, "csv")
    line = assert_error(run("allan", log, "--gyro-scale", "1e300"), log.name,
                        "where the sums of squares", "check the unit or the scale")  # fmt: skip
    assert "beyond 1e+100" in line


def test_a_square_wave_at_nyquist_is_analysed_and_called_a_misfit() -> None:
    # +1, -1, +1, ...: its Allan deviation is exactly 0 past the first tau, which gave the
    # fit infinite weights (an SVD that did not converge) and round-off "tones" that counted.
    from imuchar import allan_deviation, fit_noise

    y = np.where(np.arange(40_000) % 2, 1.0, -1.0)
    curve = allan_deviation(y, 100.0)
    assert curve.deviation[0] > 0 and np.all(curve.deviation[1:] == 0)
    fit = fit_noise(curve)
    assert fit.goodness is not None and fit.goodness.misfit
