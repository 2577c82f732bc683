"""Catalogue, CSV text: a missing header, extra columns, comma decimals, quoted numbers, a
partial last line, and the other ways a table of text goes wrong."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from imuchar.io import read_log
from tests.badinput.helpers import assert_error, assert_warned, run, still_log

HEADER = "t,gx,gy,gz,ax,ay,az"


@pytest.fixture(scope="module")
def rows() -> np.ndarray:
    """t (s from 0) and the six axes of a 60 s, 100 Hz log: the truth of every case."""
    log = still_log(60.0)
    assert log.gyro is not None and log.accel is not None
    return np.column_stack([np.arange(6000) / 100.0, log.gyro.data, log.accel.data])


def lines(rows: np.ndarray, sep: str = ",", decimal: str = ".", quote: str = "") -> list[str]:
    text = [sep.join(f"{quote}{v!r}{quote}" for v in row.tolist()) for row in rows]
    return [line.replace(".", decimal) for line in text] if decimal != "." else text


def write(path: Path, header: str | None, body: list[str], end: str = "\n") -> Path:
    text = "\n".join(([header] if header is not None else []) + body) + end
    path.write_text(text, encoding="utf-8")
    return path


def same(path: Path, rows: np.ndarray, n: int = 6000) -> None:
    """The log reads back as the first ``n`` rows of the truth, to the last digit."""
    log = read_log(path)
    assert log.gyro is not None and log.accel is not None
    np.testing.assert_array_equal(log.gyro.data, rows[:n, 1:4])
    np.testing.assert_array_equal(log.accel.data, rows[:n, 4:7])


# --- read, exactly, with or without a word -------------------------------------------------------


@pytest.mark.parametrize(
    ("header", "sep", "decimal", "quote"),
    [
        (HEADER, ",", ".", ""),
        (HEADER.replace(",", ";"), ";", ",", ""),
        (HEADER.replace(",", "\t"), "\t", ",", ""),
        (HEADER, ",", ".", '"'),
        ('"t","gx","gy","gz","ax","ay","az"', ",", ".", ""),
        (HEADER.replace(",", " "), " ", ".", ""),
    ],
    ids=[
        "plain",
        "semicolons-comma-decimals",
        "tabs-comma-decimals",
        "quoted-numbers",
        "quoted-names",
        "spaces",
    ],
)
def test_variants_that_read_exactly(
    tmp_path: Path, rows: np.ndarray, header: str, sep: str, decimal: str, quote: str
) -> None:
    path = write(tmp_path / "log.csv", header, lines(rows, sep, decimal, quote))
    assert_warned(run("allan", path))
    same(path, rows)


@pytest.mark.parametrize("eol", ["\r\n", "\r"], ids=["windows", "old-mac"])
def test_other_line_ends(tmp_path: Path, rows: np.ndarray, eol: str) -> None:
    path = tmp_path / "log.csv"
    path.write_bytes(("\ufeff" + eol.join([HEADER, *lines(rows)]) + eol).encode("utf-8"))
    same(path, rows)


def test_extra_columns_are_ignored(tmp_path: Path, rows: np.ndarray) -> None:
    body = [line + ",25.5,ok" for line in lines(rows)]
    path = write(tmp_path / "log.csv", HEADER + ",temperature,status", body)
    assert_warned(run("allan", path))
    same(path, rows)


@pytest.mark.parametrize(
    ("tail", "end", "warning"),
    [
        ("60.0,0.001,0.00", "", "dropped the incomplete last line (data row 6001)"),
        ("60.0,0.001,0.00", "\n", "dropped the incomplete last line (data row 6001)"),
        ("60.0,1e-05,2e-05,3e-05,0.1,0.2,9.8", "", "the file does not end with a newline"),
    ],
    ids=["cut-mid-row", "cut-mid-row-with-newline", "complete-looking-without-newline"],
)
def test_a_partial_last_line(
    tmp_path: Path, rows: np.ndarray, tail: str, end: str, warning: str
) -> None:
    """A recording cut mid-write: the last line goes, whatever it looks like, with a warning
    (a number cut before its exponent, 1.25e-05 -> 1.25, parses and would be a huge spike)."""
    path = write(tmp_path / "cut.csv", HEADER, [*lines(rows), tail], end=end)
    assert_warned(run("allan", path), warning)
    same(path, rows)


def test_a_blank_line_in_the_middle(tmp_path: Path, rows: np.ndarray) -> None:
    body = lines(rows)
    path = write(tmp_path / "log.csv", HEADER, [*body[:3000], "", "", *body[3000:]])
    same(path, rows)


# --- refused, in one line that says what to do ---------------------------------------------------


@pytest.mark.parametrize(
    ("name", "text", "phrases"),
    [
        ("noheader.csv", None, ("the file has no header", "add one, such as t,gx")),
        (
            "commas.csv",
            "comma-decimals",
            ("data line 1 has 14 fields but the header names 7", "are the decimals commas"),
        ),
        (
            "units.csv",
            "units-row",
            ("data row 1 is text, not numbers", "'rad/s'", "a second header line"),
        ),
        ("bom.csv", "\ufeff\n\n", ("only blank lines",)),
        ("header.csv", HEADER + "\n", ("no data rows after the header",)),
        ("quote.csv", 't,"gx,gy,gz\n0,1,2,3\n', ("cannot read the header line",)),
        ("ragged.csv", "ragged", ("cannot parse as CSV", "every row has the 7 fields")),
        ("words.csv", "words", ("column 'gy' has 1 non-numeric value(s)", "'bad' at data row 11")),
        (
            "columns.csv",
            "a,b,c\n1,2,3\n2,3,4\n",
            ("no gyro or accelerometer columns", "--gyro-columns"),
        ),
    ],
    ids=[
        "missing-header",
        "comma-decimals-and-comma-separator",
        "units-row",
        "bom-only",
        "header-only",
        "unclosed-quote-in-header",
        "ragged-rows",
        "a-word-among-numbers",
        "unknown-column-names",
    ],
)
def test_tables_refused_in_one_line(
    tmp_path: Path, rows: np.ndarray, name: str, text: str | None, phrases: tuple[str, ...]
) -> None:
    path = tmp_path / name
    body = lines(rows[:50])
    if text is None:
        write(path, None, body)
    elif text == "comma-decimals":
        write(path, HEADER, lines(rows[:50], ",", ","))
    elif text == "units-row":
        write(path, HEADER, ["s,rad/s,rad/s,rad/s,m/s^2,m/s^2,m/s^2", *body])
    elif text == "ragged":
        write(path, HEADER, [*body[:20], body[20] + ',"1,2', *body[21:]])
    elif text == "words":
        cells = body[10].split(",")
        cells[2] = "bad"
        write(path, HEADER, [*body[:10], ",".join(cells), *body[11:]])
    else:
        path.write_text(text, encoding="utf-8")
    assert_error(run("allan", path), path, *phrases)


def test_a_units_header_is_read(tmp_path: Path, rows: np.ndarray) -> None:
    """The control case for units: the names say deg/s and g, and the values follow them."""
    deg = rows.copy()
    deg[:, 1:4] *= 180.0 / np.pi
    deg[:, 4:7] /= 9.80665
    header = "t [s],gx [deg/s],gy [deg/s],gz [deg/s],ax [g],ay [g],az [g]"
    path = write(tmp_path / "units.csv", header, lines(deg))
    log = read_log(path)
    assert log.gyro is not None and log.accel is not None
    np.testing.assert_allclose(log.gyro.data, rows[:, 1:4], rtol=1e-12)
    np.testing.assert_allclose(log.accel.data, rows[:, 4:7], rtol=1e-12)
