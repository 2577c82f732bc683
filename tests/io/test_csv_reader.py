"""Tests of CSV reading: encodings, delimiters, blank and cut lines, unparseable text."""

from __future__ import annotations

from pathlib import Path

import pytest

from imuchar.errors import LogError, LogFormatError
from imuchar.io import ReadOptions, read_log
from tests.io.helpers import gyro_of, message

# --- CSV text ------------------------------------------------------------------------------


def test_windows_text_with_bom_and_crlf(tmp_path: Path) -> None:
    path = tmp_path / "win.csv"
    path.write_bytes(b"\xef\xbb\xbft,gx,gy,gz\r\n0,1,2,3\r\n0.5,1,2,3\r\n1.0,1")
    log = read_log(path)
    assert gyro_of(log).timing.n_samples == 2
    assert log.source.time_source == "column:t"
    assert [(w.code, w.fields["row"], str(w)) for w in log.warnings] == [
        ("rows.last_line_incomplete", 3, "dropped the incomplete last line (data row 3)")
    ]


@pytest.mark.parametrize("content", ["", "\n\n  \n"])
def test_empty_file(tmp_path: Path, content: str) -> None:
    path = tmp_path / "empty.csv"
    path.write_text(content)
    with pytest.raises(LogError) as info:
        read_log(path)
    assert str(path) in message(info)


def test_partial_last_line_is_dropped_with_a_warning(tmp_path: Path) -> None:
    ns = [1_700_000_000_000_000_000 + 10_000_000 * k for k in range(20)]
    text = "t,gx,gy,gz\n" + "".join(f"{k},0.1,0.2,0.3\n" for k in ns) + "1700000000200000000,0.1"
    path = tmp_path / "cut.csv"
    path.write_text(text)
    log = read_log(path)
    assert log.gyro is not None
    assert log.gyro.timing.n_samples == 20
    assert log.gyro.time_s[-1] == 1700000000.19  # still integer ns, converted exactly
    assert [str(w) for w in log.warnings] == ["dropped the incomplete last line (data row 21)"]
    # a number cut short without a final newline is dropped too
    path.write_text("t,gx,gy,gz\n0,1,2,3\n0.1,1,2,3\n0.2,1,2,3\n0.3,1,2,3e")
    log = read_log(path)
    assert log.gyro is not None and log.gyro.timing.n_samples == 3
    assert log.warnings[0].code == "rows.last_line_incomplete"
    assert "incomplete last line" in str(log.warnings[0])
    # so is a last line that parses but has no final newline: it may be cut inside a number
    # (1.25e-05 cut to 1.25 parses and would be a spike of 10^5 sigma at the end)
    path.write_text("t,gx,gy,gz\n0,1,2,3\n0.1,1,2,3\n0.2,1,2,3\n0.3,1,2,3")
    log = read_log(path)
    assert gyro_of(log).timing.n_samples == 3
    assert log.warnings[0].code == "rows.last_line_unterminated"
    assert "the file does not end with a newline" in str(log.warnings[0])


def test_other_delimiters(tmp_path: Path) -> None:
    for sep in ("\t", ";", " "):
        path = tmp_path / "log.txt"
        path.write_text(f"t{sep}gx{sep}gy{sep}gz\n0{sep}1{sep}2{sep}3\n0.5{sep}1{sep}2{sep}3\n")
        log = read_log(path)
        assert log.gyro is not None and log.gyro.timing.rate_hz == 2.0


def test_csv_that_does_not_parse(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    path.write_text('t,gx,gy,gz\n0,1,2,3\n0.1,"1,2,3\n0.2,1,2,3\n')
    with pytest.raises(LogFormatError, match="cannot parse as CSV") as info:
        read_log(path)
    assert str(path) in message(info)


# --- ISO 8601 date-time stamps ----------------------------------------------------------------


def _iso_log(path: Path, stamps: list[str]) -> Path:
    lines = ["time,gx,gy,gz"] + [f"{s},{0.001 * k},0.002,0.003" for k, s in enumerate(stamps)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(
    "form",
    [
        "2024-03-01T12:00:{s:06.3f}Z",
        "2024-03-01T12:00:{s:06.3f}",
        "2024-03-01 12:00:{s:06.3f}",
        "2024-03-01T13:00:{s:06.3f}+01:00",
        "2024-03-01T12:00:{s:09.6f}+0000",
    ],
)
def test_iso_8601_stamps_are_seconds_from_the_first(tmp_path: Path, form: str) -> None:
    stamps = [form.format(s=0.005 * k) for k in range(200)]
    log = read_log(_iso_log(tmp_path / "iso.csv", stamps))
    gyro = gyro_of(log)
    assert gyro.time_s[0] == 0.0 and gyro.time_s[-1] == pytest.approx(0.995, abs=1e-12)
    assert gyro.timing.rate_hz == pytest.approx(200.0, rel=1e-9)
    assert log.source.time_source == "column:time"
    # --rate beside them is only checked, as for numeric stamps
    again = read_log(tmp_path / "iso.csv", ReadOptions(rate_hz=200.0))
    assert gyro_of(again).timing.rate_hz == pytest.approx(200.0, rel=1e-9)


def test_iso_stamps_get_the_usual_timing_checks(tmp_path: Path) -> None:
    seconds = [0.01 * k for k in range(300)]
    seconds[10], seconds[11] = seconds[11], seconds[10]  # out of order
    seconds[20] = seconds[19]  # repeated
    del seconds[100:150]  # a gap of 50 samples
    stamps = [  # across midnight
        f"2024-03-01T23:59:{58 + s:09.6f}Z" if s < 2 else f"2024-03-02T00:00:{s - 2:09.6f}Z"
        for s in seconds
    ]
    log = read_log(_iso_log(tmp_path / "iso.csv", stamps))
    timing = gyro_of(log).timing
    assert timing.n_out_of_order == 1 and timing.n_duplicates == 1
    assert len(timing.gaps) == 1 and timing.gaps[0].missing == 50
    assert gyro_of(log).time_s[-1] == pytest.approx(2.99, abs=1e-9)
    text = " ".join(map(str, log.warnings))
    assert "sorted the samples by time" in text and "1 gap in the time stamps" in text


def test_a_stamp_that_is_not_iso_8601_is_named(tmp_path: Path) -> None:
    stamps = [f"2024-03-01T12:00:{0.01 * k:06.3f}Z" for k in range(50)]
    stamps[7] = "yesterday"
    path = _iso_log(tmp_path / "iso.csv", stamps)
    with pytest.raises(LogError) as info:
        read_log(path)
    text = message(info)
    assert str(path) in text and "'yesterday' at data row 8" in text and "ISO 8601" in text


def test_a_datetime_column_is_found_by_its_name(tmp_path: Path) -> None:
    path = tmp_path / "dt.csv"
    rows = [f"2024-03-01 12:00:{0.02 * k:06.3f},0.1,0.2,0.3" for k in range(100)]
    path.write_text("\n".join(["datetime,gx,gy,gz", *rows]) + "\n")
    log = read_log(path)
    assert log.source.time_source == "column:datetime"
    assert gyro_of(log).timing.rate_hz == pytest.approx(50.0, rel=1e-9)
