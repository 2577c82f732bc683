"""imuchar.arrays against numpy's own median and unique, bit for bit; and the import they spare."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from imuchar.arrays import median, unique

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 10, 1001, 4096])
@pytest.mark.parametrize("kind", ["float", "int", "repeats"])
def test_median_and_unique_are_numpys(n: int, kind: str) -> None:
    rng = np.random.default_rng(n)
    if kind == "float":
        values = rng.standard_normal(n) * 10.0 ** rng.integers(-300, 300)
    elif kind == "int":
        values = rng.integers(-(2**40), 2**40, n)
    else:
        values = rng.integers(0, 3, n).astype(np.float64) / 3.0
    before = values.copy()
    assert median(values) == float(np.median(values))
    assert np.float64(median(values)).tobytes() == np.float64(np.median(values)).tobytes()
    got, want = unique(values), np.unique(values)
    assert got.dtype == want.dtype and got.tobytes() == want.tobytes()
    grid = values.reshape(-1, 1) if n % 2 else values  # any shape is flattened
    assert unique(grid).tobytes() == want.tobytes() and median(grid) == float(np.median(grid))
    assert values.tobytes() == before.tobytes()  # the input is not sorted in place


def test_empty() -> None:
    assert unique(np.zeros(0)).size == 0
    assert np.isnan(median(np.zeros(0)))


def test_imuchar_allan_on_an_mcap_imports_no_numpy_ma() -> None:
    log = REPO / "sample_data" / "still_5min.mcap"
    run = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "imuchar", "allan", str(log), "--jobs", "1"],
        capture_output=True, text=True, check=True, cwd=REPO,
    )  # fmt: skip
    imported = {line.rsplit("|", 1)[-1].strip() for line in run.stderr.splitlines() if "|" in line}
    assert "imuchar.allan.taus" in imported
    assert "numpy.ma" not in imported
