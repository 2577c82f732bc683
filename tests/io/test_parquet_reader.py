"""Tests of Parquet reading."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from imuchar.io import read_log
from imuchar.io.tabular import _block_of

# --- Parquet -------------------------------------------------------------------------------


def test_nulls_in_parquet_are_nan(tmp_path: Path) -> None:
    path = tmp_path / "log.parquet"
    table = pa.table(
        {"t": [0.0, 0.1, 0.2], "gx": [1.0, None, 2.0], "gy": [0.0] * 3, "gz": [0.0] * 3}
    )
    pq.write_table(table, path)
    log = read_log(path)
    assert log.gyro is not None and log.gyro.data.shape == (2, 3)
    assert (
        "dropped 1 row(s) with NaN, empty or infinite values, the first at data row 2 "
        "(column 'gx')" in str(log.warnings[0])
    )
    assert log.warnings[0].code == "rows.not_finite" and log.warnings[0].fields["column"] == "gx"


def _write(path: Path, columns: dict[str, object], row_group_size: int = 1000) -> None:
    pq.write_table(pa.table(columns), path, row_group_size=row_group_size)


def test_sensor_columns_are_read_in_place_and_equal_the_file(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    n = 4500  # several row groups, the last one short
    t = np.arange(n) / 200.0
    cols = {f"{s}_{a}": rng.normal(size=n) for s in ("gyro", "accel") for a in "xyz"}
    cols["gyro_y"] = rng.integers(-5, 5, n)  # an integer column goes in as float64
    path = tmp_path / "log.parquet"
    _write(path, {"t": t, **cols})
    log = read_log(path)
    assert log.gyro is not None and log.accel is not None
    expected = np.column_stack([cols["gyro_x"], cols["gyro_y"], cols["gyro_z"]])
    assert log.gyro.data.tobytes() == expected.astype(np.float64).tobytes()
    assert log.gyro.data.flags.c_contiguous and log.gyro.data.flags.writeable
    assert (
        log.accel.data.tobytes() == np.column_stack([cols[f"accel_{a}"] for a in "xyz"]).tobytes()
    )
    assert log.gyro.time_s.tobytes() == t.tobytes()
    assert log.gyro.timing.rate_hz == pytest.approx(200.0)


def test_rows_dropped_from_columns_read_in_place(tmp_path: Path) -> None:
    n = 3000
    t = np.arange(n) / 100.0
    gx = np.linspace(0.0, 1.0, n)
    gx[[10, 2000]] = np.nan
    path = tmp_path / "log.parquet"
    _write(path, {"t": t, "gx": gx, "gy": -gx, "gz": 2.0 * gx})
    log = read_log(path)
    assert log.gyro is not None and log.gyro.data.shape == (n - 2, 3)
    keep = np.isfinite(gx)
    np.testing.assert_array_equal(log.gyro.data[:, 1], -gx[keep])
    np.testing.assert_array_equal(log.gyro.time_s, t[keep])


def test_block_of_takes_only_the_columns_of_one_array_in_order() -> None:
    block = np.empty((4, 3))  # owns its memory, as a reader's array does
    block[:] = np.arange(12.0).reshape(4, 3)
    views = {"a": block[:, 0], "b": block[:, 1], "c": block[:, 2]}
    assert _block_of(views, ("a", "b", "c"), 4) is block
    assert _block_of(views, ("b", "a", "c"), 4) is None  # out of order
    assert _block_of(views, ("a", "b", "c"), 5) is None  # not the table's length
    assert _block_of({"a": block[:, 0].copy(), "b": block[:, 1], "c": block[:, 2]},
                     ("a", "b", "c"), 4) is None  # fmt: skip


@pytest.mark.parametrize("zone", [None, "UTC", "Europe/Berlin"])
@pytest.mark.parametrize("unit", ["ns", "us", "ms"])
def test_datetime64_columns_are_seconds_from_the_first(
    tmp_path: Path, zone: str | None, unit: str
) -> None:
    import pandas as pd

    n = 500
    stamps = pd.Timestamp("2024-03-01T12:00:00") + pd.to_timedelta(np.arange(n) * 5, unit="ms")
    if zone is not None:
        stamps = stamps.tz_localize(zone)
    frame = pd.DataFrame({"t": stamps.as_unit(unit), "gx": np.arange(n) * 1e-3})
    frame.to_parquet(tmp_path / "dt.parquet")
    log = read_log(tmp_path / "dt.parquet")
    assert log.gyro is not None
    np.testing.assert_allclose(log.gyro.time_s, np.arange(n) * 0.005, rtol=0, atol=1e-12)
    assert log.gyro.timing.rate_hz == pytest.approx(200.0, rel=1e-12)
    assert log.gyro.channel_names == ("gyro_x",)


def test_iso_text_in_parquet_is_read_as_in_csv(tmp_path: Path) -> None:
    stamps = [f"2024-03-01T12:00:{0.01 * k:06.3f}Z" for k in range(100)]
    _write(tmp_path / "iso.parquet", {"t": pa.array(stamps), "gz": pa.array(np.ones(100))})
    log = read_log(tmp_path / "iso.parquet")
    assert log.gyro is not None and log.gyro.channel_names == ("gyro_z",)
    assert log.gyro.timing.rate_hz == pytest.approx(100.0, rel=1e-9)
