"""Tests of Parquet reading."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from imuchar.io import read_log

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
        "(column 'gx')" in log.warnings[0]
    )
