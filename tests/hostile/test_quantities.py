"""Options that are text: a quantity is a number and a unit, never an expression to evaluate,
and its length is bounded before it is parsed."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.hostile.harness import run

CASES = [
    ["spec", "--arw", "2**1000**1000 deg/sqrt(h)"],
    ["spec", "--arw", "9" * 100_000 + " deg/sqrt(h)"],
    ["spec", "--arw", "0.2 " + "deg*" * 20_000 + "deg/sqrt(h)"],
    ["drift", "--arw", "(((((((((((((((((((((0.2))))))))))))))))))))) deg/sqrt(h)"],
    ["drift", "--tilt", "1e308 deg**1e308"],
    ["spec", "--from-psd", "1e-3 " + "(" * 5000 + "deg/h" + ")" * 5000 + "^2/Hz"],
]


@pytest.mark.parametrize("args", CASES, ids=lambda a: f"{a[0]}{a[1]}{len(a[2])}")
def test_a_quantity_is_parsed_within_bounds(args: list[str], tmp_path: Path) -> None:
    result = run(args, tmp_path)
    assert result.code == 2
