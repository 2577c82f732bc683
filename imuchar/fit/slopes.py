"""The IEEE 952 slope read: each term the asymptote line of its slope that touches the curve,
read at tau = sqrt(3), 1, -, 3 and sqrt(2) s (``fit_noise(method="slopes")``)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from imuchar.allan.deviation import AllanDeviation
from imuchar.fit.model import (
    FLICKER_FLOOR,
    MIN_EDF,
    READ_TAU_S,
    SLOPE,
    TERM_NAMES,
    NoiseTerm,
    reason,
)


def _local_slope(result: AllanDeviation, i: int) -> float:
    lt, ld = np.log(result.tau_s), np.log(result.deviation)
    j0, j1 = max(i - 1, 0), min(i + 1, lt.size - 1)
    return float((ld[j1] - ld[j0]) / (lt[j1] - lt[j0]))


def slopes(
    result: AllanDeviation,
    bounds: npt.NDArray[np.float64],
    tolerance: float = 0.25,
    min_edf: float = MIN_EDF,
) -> dict[str, NoiseTerm]:
    """The five terms by the slope read; ``bounds`` (per term, SI) for those not resolved."""
    from statistics import NormalDist  # here: its import (fractions) costs 2 ms

    z = NormalDist().inv_cdf(0.5 + result.confidence / 2.0)
    tau, dev = result.tau_s, result.deviation
    rel_sd = (result.upper - result.lower) / (2.0 * z * dev)
    # A line may touch the curve only where the curve is known to better than about 25 %
    # (edf >= 8): the last few points of a record would otherwise "show" any slope.
    usable = result.edf >= min_edf
    if usable.sum() < 2:
        usable[:] = True
    terms: dict[str, NoiseTerm] = {}
    for k, name in enumerate(TERM_NAMES):
        s = SLOPE[name]
        # the line of slope s that touches the curve
        i = int(np.argmin(np.where(usable, dev / tau**s, np.inf)))
        # B sits at the minimum, which is a real floor only away from the ends of the curve;
        # every other term is there only where the curve runs along its slope.
        last = int(np.flatnonzero(usable)[-1])
        ok = 0 < i < last if name == "B" else abs(_local_slope(result, i) - s) <= tolerance
        if not ok:
            terms[name] = NoiseTerm(
                name, None, reason=reason(name, result), upper_bound=float(bounds[k])
            )
            continue
        if name == "B":
            value = float(dev[i]) / FLICKER_FLOOR
        else:
            value = float(dev[i] / tau[i] ** s * READ_TAU_S[name] ** s)
        terms[name] = NoiseTerm(name, value, value * float(rel_sd[i]), float(tau[i]))
    return terms
