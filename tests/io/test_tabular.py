"""Tests of the table -> ImuLog step shared by CSV and Parquet: the file, values and time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from imuchar.cli.names import flag_names
from imuchar.errors import LogError, LogNotFoundError, OptionError
from imuchar.io import ReadOptions, read_log
from tests.io.helpers import AXES, gyro_of, message, samples, stamped, write_csv

# --- time ----------------------------------------------------------------------------------


def test_integer_nanosecond_stamps(tmp_path: Path) -> None:
    ns = 1_700_000_000_000_000_000 + 5_000_000 * np.arange(100, dtype=np.int64)
    ns[10] += 7  # a 7 ns offset survives the conversion to float64 seconds
    frame = pd.DataFrame({"stamp": ns, **{f"gyro_{a}": np.zeros(100) for a in AXES}})
    path = tmp_path / "ns.csv"
    frame.to_csv(path, index=False)
    log = read_log(path)
    assert log.gyro is not None
    assert log.gyro.time_s.dtype == np.float64
    assert log.gyro.timing.rate_hz == pytest.approx(200.0)
    assert log.gyro.time_s[0] == 1.7e9
    expected = ns // 10**9 + (ns % 10**9) / 1e9
    np.testing.assert_array_equal(log.gyro.time_s, expected)
    # the same values named as nanoseconds, and in Parquet as int64 or as timestamps (date-
    # times: seconds from the first, to the nanosecond)
    frame.rename(columns={"stamp": "timestamp_ns"}).to_parquet(tmp_path / "ns.parquet")
    np.testing.assert_array_equal(gyro_of(read_log(tmp_path / "ns.parquet")).time_s, expected)
    frame["stamp"] = pd.to_datetime(ns, unit="ns")
    frame.to_parquet(tmp_path / "ts.parquet")
    since = gyro_of(read_log(tmp_path / "ts.parquet")).time_s
    np.testing.assert_array_equal(since, (ns - ns[0]) / 1e9)
    assert since[10] == 0.050000007


def test_small_integer_stamps_are_seconds_and_time_unit_overrides(tmp_path: Path) -> None:
    rows = np.column_stack([np.arange(30), np.zeros((30, 3))]).astype(np.int64)
    path = write_csv(tmp_path / "log.csv", ["t", "gx", "gy", "gz"], rows)
    assert gyro_of(read_log(path)).timing.rate_hz == 1.0
    assert gyro_of(read_log(path, ReadOptions(time_unit="ms"))).timing.rate_hz == pytest.approx(
        1000.0
    )
    named = write_csv(tmp_path / "ms.csv", ["t_ms", "gx", "gy", "gz"], rows)
    assert gyro_of(read_log(named)).timing.rate_hz == pytest.approx(1000.0)
    with pytest.raises(OptionError, match=r"time_unit='min': not a choice \(one of s, ms, us"):
        read_log(path, ReadOptions(time_unit="min"))  # type: ignore[arg-type]


def test_out_of_order_duplicated_and_gapped_time_in_a_file(tmp_path: Path) -> None:
    t = np.arange(100) / 100.0
    t = np.delete(t, np.arange(60, 70))  # 10 samples missing
    t = np.insert(t, 20, t[20])  # one repeated stamp
    t[[40, 41]] = t[[41, 40]]  # one swap
    rows = np.column_stack([t, np.arange(t.size), np.zeros((t.size, 2))])
    log = read_log(write_csv(tmp_path / "log.csv", ["t", "gx", "gy", "gz"], rows))
    assert log.gyro is not None
    timing = log.gyro.timing
    assert (timing.n_out_of_order, timing.n_duplicates, timing.n_samples) == (1, 1, 90)
    (gap,) = timing.gaps
    assert (gap.index, gap.missing) == (60, 10)
    assert gap.start_s == pytest.approx(0.59)
    assert np.all(np.diff(log.gyro.time_s) > 0)
    # samples follow their stamps: row numbers written as gyro_x, sorted, the repeat dropped
    order = log.gyro.data[:, 0]
    assert order[39:41].tolist() == [41.0, 40.0]
    assert 21.0 not in order
    assert [w.code for w in log.warnings] == ["time.sorted", "time.duplicates", "time.gaps"]
    assert log.warnings[2].fields["missing"] == 10
    assert "10 samples missing" in str(log.warnings[2])


def test_rate_only_file(tmp_path: Path) -> None:
    path = write_csv(tmp_path / "log.csv", ["gx", "gy", "gz"], samples(40)[:, :3])
    log = read_log(path, ReadOptions(rate_hz=50.0))
    assert log.gyro is not None
    np.testing.assert_array_equal(log.gyro.time_s, np.arange(40) / 50.0)
    assert log.gyro.timing.rate_from == "option"
    assert log.gyro.timing.rate_hz == 50.0
    assert log.source.time_source == "rate"


def test_time_column_wins_over_rate(tmp_path: Path) -> None:
    path = write_csv(tmp_path / "log.csv", ["t", "gx", "gy", "gz"], stamped()[:, :4])
    log = read_log(path, ReadOptions(rate_hz=100.0))
    assert log.gyro is not None
    assert log.gyro.timing.rate_from == "timestamps"
    assert log.warnings == ()
    log = read_log(path, ReadOptions(rate_hz=400.0))
    (ignored,) = log.warnings
    assert ignored.code == "options.rate_hz_ignored" and ignored.fields["column"] == "t"
    assert str(ignored) == "rate_hz=400.0 Hz ignored: the time column 't' gives 100 Hz"
    assert ignored.render(flag_names()) == "--rate 400 Hz ignored: the time column 't' gives 100 Hz"


# --- bad input -----------------------------------------------------------------------------


def test_missing_path(tmp_path: Path) -> None:
    path = tmp_path / "nope.csv"
    with pytest.raises(LogNotFoundError, match="no such file") as info:
        read_log(path)
    assert str(path) in message(info)
    assert isinstance(info.value, FileNotFoundError)


def test_header_without_rows(tmp_path: Path) -> None:
    path = tmp_path / "h.csv"
    path.write_text("t,gx,gy,gz\n")
    with pytest.raises(LogError, match="no data rows") as info:
        read_log(path)
    assert str(path) in message(info)


def test_non_numeric_values(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    path.write_text("t,gx,gy,gz\n0,1,2,3\n0.1,1,oops,3\n0.2,1,2,3\n0.3,1,x,3\n")
    with pytest.raises(LogError) as info:
        read_log(path)
    text = message(info)
    assert str(path) in text
    assert "column 'gy' has 2 non-numeric value(s), the first 'oops' at data row 2" in text


@pytest.mark.parametrize(("value", "word"), [("nan", "NaN"), ("inf", "infinite"), ("", "empty")])
def test_nan_inf_and_empty_samples_are_dropped_as_gaps(
    tmp_path: Path, value: str, word: str
) -> None:
    path = tmp_path / "log.csv"
    lines = [f"{k / 10},1,2,3" for k in range(10)]
    lines[3] = f"0.3,1,{value},3"
    lines[7] = f"0.7,{value},2,3"
    path.write_text("t,gx,gy,gz\n" + "\n".join(lines) + "\n")
    log = read_log(path)
    assert log.gyro is not None
    assert log.gyro.data.shape == (8, 3)
    np.testing.assert_array_equal(log.gyro.time_s, [0, 0.1, 0.2, 0.4, 0.5, 0.6, 0.8, 0.9])
    (dropped,) = log.warnings
    assert dropped.code == "rows.not_finite"
    assert (dropped.fields["count"], dropped.fields["row"], dropped.fields["column"]) == (
        2,
        4,
        "gy",
    )
    text = str(dropped)
    assert word in text
    assert "dropped 2 row(s) with" in text and "first at data row 4 (column 'gy')" in text
    # a single missing sample is a period of 2: not a gap at GAP_FACTOR 3, but counted
    assert log.gyro.timing.n_samples == 8


def test_nan_rows_without_a_time_column_leave_gaps(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    rows = ["1,2,3"] * 20
    for k in range(5, 10):
        rows[k] = "nan,2,3"
    path.write_text("gx,gy,gz\n" + "\n".join(rows) + "\n")
    log = read_log(path, ReadOptions(rate_hz=10.0))
    assert log.gyro is not None
    gaps = log.gyro.timing.gaps
    assert len(gaps) == 1 and gaps[0].index == 5 and gaps[0].missing == 5
    assert gaps[0].length_s == pytest.approx(0.6)


def test_a_log_of_nan_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    path.write_text("t,gx,gy,gz\n0,nan,1,1\n0.1,1,nan,1\n0.2,1,1,inf\n")
    with pytest.raises(LogError, match=r"3 of 3 rows have NaN.*nothing is left") as info:
        read_log(path)
    assert str(path) in message(info)


def test_no_time_and_no_rate(tmp_path: Path) -> None:
    path = write_csv(tmp_path / "log.csv", ["gx", "gy", "gz"], np.ones((5, 3)))
    with pytest.raises(LogError, match=r"no time column.*time_column=NAME, or rate_hz=HZ") as info:
        read_log(path)
    assert str(path) in message(info)
    assert "pass --time-column NAME, or --rate HZ if" in info.value.render(flag_names())


@pytest.mark.parametrize("stamps", [[5.0] * 5, [5.0]])
def test_time_that_never_advances(tmp_path: Path, stamps: list[float]) -> None:
    rows = np.column_stack([stamps, np.ones((len(stamps), 3))])
    path = write_csv(tmp_path / "log.csv", ["t", "gx", "gy", "gz"], rows)
    with pytest.raises(LogError, match="time never advances") as info:
        read_log(path)
    assert str(path) in message(info)
