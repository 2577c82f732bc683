"""``np.median`` and ``np.unique`` for the finite 1-D arrays imuchar gives them, bit for bit,
without the ``numpy.ma`` import that theirs make on first use (their NaN and mask checks):
10-16 ms of every ``imuchar allan`` run, which otherwise never needs ``numpy.ma``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["median", "unique"]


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
