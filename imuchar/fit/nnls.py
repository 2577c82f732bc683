"""Non-negative least squares for the few columns of the IEEE 952 model."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def nnls(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Non-negative least squares, min |a x - b| with x >= 0, for a few columns.

    Lawson and Hanson's active-set method (Solving Least Squares Problems, 1974, ch. 23):
    columns join the support while the gradient favours them, and leave it when their
    coefficient would turn negative.  The result is the least-squares solution on the final
    support, computed as such, so it is what enumerating every support gives, with 3-6 solves
    where enumeration takes 31 (tests/test_fit.py checks both, and ``scipy.optimize.nnls``).
    Cheaper here than importing scipy.optimize (a quarter of a second).
    """
    m, n = a.shape
    x = np.zeros(n)
    support = np.zeros(n, dtype=bool)
    tol = 10.0 * np.finfo(float).eps * float(np.abs(a).sum(axis=0).max(initial=0.0)) * max(m, n)
    for _ in range(3 * n):
        gradient = a.T @ (b - a @ x)
        free = ~support & (gradient > tol)
        if not free.any():
            break
        support[int(np.argmax(np.where(free, gradient, -np.inf)))] = True
        while True:
            cols = np.flatnonzero(support)
            z, *_ = np.linalg.lstsq(a[:, cols], b, rcond=None)
            if np.all(z > 0):
                x = np.zeros(n)
                x[cols] = z
                break
            # Step from x towards z as far as every coefficient stays >= 0, then let go of
            # the columns that reached 0.
            current = x[cols]
            falls = z <= 0
            gap = current[falls] - z[falls]  # >= 0; 0 only where both are 0
            step = float(np.min(np.divide(current[falls], gap, out=np.zeros(gap.size),
                                          where=gap > 0)))  # fmt: skip
            x[cols] = current + step * (z - current)
            support[cols[x[cols] <= tol]] = False
            x[~support] = 0.0
            if not support.any():
                break
    return x
