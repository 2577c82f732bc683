"""Catalogue, time stamps: out of order, duplicated, a clock that jumps back, gaps of every
size, two rates in one topic, stamps that are all zero."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from imuchar.records import ImuLog, SensorSeries
from tests.badinput.helpers import (
    EPOCH_S,
    assert_error,
    assert_warned,
    run,
    still_log,
    table,
    white_n,
    with_series,
    write_format,
)


def _retimed(log: ImuLog, order: np.ndarray, time_s: np.ndarray | None = None) -> ImuLog:
    """The samples in the order ``order`` (rows of the log), with ``time_s`` or their own."""

    def apply(s: SensorSeries) -> SensorSeries:
        t = s.time_s[order] if time_s is None else time_s
        return dataclasses.replace(s, time_s=t, data=s.data[order])

    return with_series(log, apply)


def _json(path: Path, *options: str) -> dict[str, object]:
    out = path.parent / (path.name + ".json")
    result = run("allan", path, "--json", out, *options)
    assert result.code == 0, result.stderr
    doc: dict[str, object] = json.loads(out.read_text())
    return doc


def _curves(doc: dict[str, object]) -> list[list[float]]:
    channels = doc["channels"]
    assert isinstance(channels, list)
    return [c["adev"] for c in channels]


@pytest.fixture(scope="module")
def truth() -> ImuLog:
    return still_log(60.0)


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory, truth: ImuLog) -> dict[str, dict[str, object]]:
    """The allan JSON of the clean log, per format."""
    folder = tmp_path_factory.mktemp("clean")
    return {fmt: _json(write_format(truth, folder, fmt)) for fmt in ("csv", "mcap")}


@pytest.mark.parametrize("fmt", ["csv", "mcap"])
def test_stamps_out_of_order_are_sorted_back(
    tmp_path: Path, truth: ImuLog, clean: dict[str, dict[str, object]], fmt: str
) -> None:
    """Pairs recorded in swapped order (a driver's queue): sorted, the curves are the clean
    log's, exactly."""
    order = np.arange(6000).reshape(-1, 2)[:, ::-1].ravel()
    order[:1000] = np.arange(1000)  # only part of the log
    path = write_format(_retimed(truth, order), tmp_path, fmt)
    assert_warned(run("allan", path), "sorted the samples by time: 2500 time stamps went back")
    assert _curves(_json(path)) == _curves(clean[fmt])


@pytest.mark.parametrize("fmt", ["csv", "mcap"])
def test_duplicated_stamps_are_dropped(
    tmp_path: Path, truth: ImuLog, clean: dict[str, dict[str, object]], fmt: str
) -> None:
    """Every 10th message sent twice (a reconnecting driver): the copies go, the curves are
    the clean log's, exactly."""
    order = np.sort(np.concatenate([np.arange(6000), np.arange(0, 6000, 10)]), kind="stable")
    path = write_format(_retimed(truth, order), tmp_path, fmt)
    assert_warned(run("allan", path), "dropped 600 samples that repeated the time stamp")
    assert _curves(_json(path)) == _curves(clean[fmt])


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_clock_that_jumps_back_gives_two_segments(
    tmp_path: Path, truth: ImuLog, fmt: str
) -> None:
    """The clock is reset 40 s in, back by 25 s; the recording went on.  Sorting would
    interleave two stretches of time; imuchar keeps them as two segments."""
    t = EPOCH_S + np.arange(6000) / 100.0
    t[4000:] -= 25.0
    path = write_format(_retimed(truth, np.arange(6000), t), tmp_path, fmt)
    result = run("allan", path)
    assert_warned(result, "time jumps back by 24.99 s between samples 3999 and 4000",
                  "separate segment", "pool the 2 contiguous segments")  # fmt: skip
    doc = _json(path)
    source = doc["source"]
    assert isinstance(source, dict) and source["samples"] == 6000
    channels = doc["channels"]
    assert isinstance(channels, list) and truth.gyro is not None
    n = channels[0]["terms"]["N"]
    assert n == pytest.approx(white_n(truth.gyro.data[:, 0], 100.0), rel=0.05)


@pytest.mark.parametrize("fmt", ["parquet", "ros2-sqlite3"])
def test_gaps_of_every_size(tmp_path: Path, fmt: str) -> None:
    """Gaps of 4 periods, of 100 and of an hour: each found, the segments pooled, N right."""
    log = still_log(120.0)
    assert log.gyro is not None
    keep = np.ones(12_000, dtype=bool)
    keep[3000:3003] = False
    keep[6000:6099] = False
    t = log.gyro.time_s.copy()
    t[9000:] += 3600.0
    path = write_format(_retimed(log, np.flatnonzero(keep), t[keep]), tmp_path, fmt)
    result = run("allan", path)
    assert_warned(result, "3 gaps in the time stamps", "the longest is 3600.01 s",
                  "pool the 4 contiguous segments")  # fmt: skip
    doc = _json(path)
    channels = doc["channels"]
    assert isinstance(channels, list)
    truth_n = white_n(log.gyro.data[keep, 0], 100.0)
    assert channels[0]["terms"]["N"] == pytest.approx(truth_n, rel=0.05)
    longest = _json(path, "--gaps", "longest")["channels"]
    assert isinstance(longest, list) and longest[0]["n_terms"][0] == 12_000 - 9000 - 1


def test_two_rates_in_one_topic(tmp_path: Path, truth: ImuLog) -> None:
    """The driver switched from 100 Hz to 200 Hz halfway: said, with where."""
    t = EPOCH_S + np.concatenate([np.arange(3000) / 100.0, 30.0 + np.arange(3000) / 200.0])
    path = write_format(_retimed(truth, np.arange(6000), t), tmp_path, "mcap")
    assert_warned(run("allan", path), "the sample rate changes within the log, from 100 Hz "
                  "to 200", "analyse the parts apart")  # fmt: skip


def test_two_sensors_interleaved_on_one_topic(tmp_path: Path, truth: ImuLog) -> None:
    """Two publishers, at 100 Hz and 50 Hz, on one topic: the stamps are irregular."""
    t = EPOCH_S + np.sort(np.concatenate([np.arange(4000) / 100.0, 0.0037 + np.arange(2000) / 50]))
    path = write_format(_retimed(truth, np.arange(6000), t), tmp_path, "bag")
    assert_warned(run("allan", path), "the stamps are irregular", "may be wrong")


def test_time_stamps_all_zero_in_a_table(tmp_path: Path, truth: ImuLog) -> None:
    path = write_format(_retimed(truth, np.arange(6000), np.zeros(6000)), tmp_path, "csv")
    assert_error(run("allan", path), path, "time never advances", "all 6000 stamps equal 0.0",
                 "--time-column")  # fmt: skip


def test_message_stamps_that_never_change(tmp_path: Path, truth: ImuLog) -> None:
    """Every header stamp zero, and so (as this writer makes them) every log time equal: the
    fallback to the log time cannot help, and the message says why."""
    path = write_format(_retimed(truth, np.arange(6000), np.zeros(6000)), tmp_path, "mcap")
    assert_error(run("allan", path), path, "time never advances", "all 6000 stamps equal",
                 "every header.stamp is zero: the log holds no usable time")  # fmt: skip


def test_a_nan_time_stamp_drops_its_row(tmp_path: Path, truth: ImuLog) -> None:
    assert truth.gyro is not None
    t = np.arange(6000) / 100.0
    t[100] = np.nan
    rows = np.column_stack([t, truth.gyro.data])
    path = table(tmp_path / "nan_t.csv", "t,gx,gy,gz", rows)
    assert_warned(run("allan", path), "dropped 1 row(s) with NaN", "data row 101 (column 't')")
