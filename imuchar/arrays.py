"""``np.median`` and ``np.unique`` for the finite 1-D arrays imuchar gives them, bit for bit,
without the ``numpy.ma`` import that theirs make on first use (their NaN and mask checks):
10-16 ms of every ``imuchar allan`` run, which otherwise never needs ``numpy.ma``; and the
output step (LSB) samples sit on, which ``imuchar info`` and the analysis both read.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["median", "output_step", "unique"]


def median(values: npt.NDArray[Any]) -> float:
    """``float(np.median(values))`` of finite values (NaN is not looked for)."""
    flat = np.ravel(values)
    n = flat.size
    if n == 0:
        return float("nan")
    k = n // 2
    if n % 2:
        return float(np.partition(flat, k)[k])
    low, high = np.partition(flat, [k - 1, k])[k - 1 : k + 1].astype(np.float64)
    return float((low + high) / 2.0)


def unique(values: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """``np.unique(values)``: the sorted distinct values, flattened (NaN is not merged)."""
    flat = np.sort(np.ravel(values))
    if flat.size < 2:
        return flat
    keep = np.empty(flat.size, dtype=bool)
    keep[0] = True
    np.not_equal(flat[1:], flat[:-1], out=keep[1:])
    out: npt.NDArray[Any] = flat[keep]
    return out


def output_step(y: npt.NDArray[np.float64], points: int = 20_000) -> float | None:
    """The step the samples sit on (the LSB times the scale), or None.

    On a strided subsample: the smallest difference between distinct values, refined, if
    every difference is a whole multiple of it (within 1e-3 of a step) and the values span
    at least 3 steps.
    """
    sub = y[:: max(1, y.size // points)]
    values = unique(sub)
    if values.size < 3:
        return None
    gaps = np.diff(values)
    step = float(gaps.min())
    if not step > 0 or (values[-1] - values[0]) < 3 * step:
        return None
    multiples = gaps / step
    whole = np.round(multiples)
    if np.max(np.abs(multiples - whole)) > 1e-3 or np.max(whole) > 1e4:
        return None
    return float(np.sum(gaps) / np.sum(whole))
