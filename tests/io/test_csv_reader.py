"""Tests of CSV reading: encodings, delimiters, blank and cut lines, unparseable text."""

from __future__ import annotations

from pathlib import Path

import pytest

from imuchar.errors import LogError, LogFormatError
from imuchar.io import read_log
from tests.io.helpers import gyro_of, message

# --- CSV text ------------------------------------------------------------------------------


def test_windows_text_with_bom_and_crlf(tmp_path: Path) -> None:
    path = tmp_path / "win.csv"
    path.write_bytes(b"\xef\xbb\xbft,gx,gy,gz\r\n0,1,2,3\r\n0.5,1,2,3\r\n1.0,1")
    log = read_log(path)
    assert gyro_of(log).timing.n_samples == 2
    assert log.source.time_source == "column:t"
    assert log.warnings == ("dropped the incomplete last line (data row 3)",)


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
    assert log.warnings == ("dropped the incomplete last line (data row 21)",)
    # a number cut short without a final newline is dropped too
    path.write_text("t,gx,gy,gz\n0,1,2,3\n0.1,1,2,3\n0.2,1,2,3\n0.3,1,2,3e")
    log = read_log(path)
    assert log.gyro is not None and log.gyro.timing.n_samples == 3
    assert "incomplete last line" in log.warnings[0]
    # so is a last line that parses but has no final newline: it may be cut inside a number
    # (1.25e-05 cut to 1.25 parses and would be a spike of 10^5 sigma at the end)
    path.write_text("t,gx,gy,gz\n0,1,2,3\n0.1,1,2,3\n0.2,1,2,3\n0.3,1,2,3")
    log = read_log(path)
    assert gyro_of(log).timing.n_samples == 3
    assert "the file does not end with a newline" in log.warnings[0]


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
