"""The fit on the Allan curves of real recordings: three IMUs, each still for about two hours.

The curves are imu_utils' (gaowenliang/imu_utils, MIT, Copyright (c) 2018 gaowenliang):
an ADIS16448 (industrial MEMS, with an internal filter that flattens the shortest taus),
a BMI160 (consumer MEMS) and a 3DM-GX4 (industrial AHRS), 92-93 taus each, in SI in each
folder's ``published_curve.csv`` (SOURCE.md says how they were converted).  The raw
recordings are not redistributable here; the curves are.  The checks are the issue's
"done when" rules, each read from the curve itself by code that does not share the fit's:
the measured floor, the -1/2 line read, the ratio of the summed model to the curve.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from imuchar.allan import confidence as ci
from imuchar.allan.deviation import AllanDeviation
from imuchar.fit import FLICKER_FLOOR, NoiseFit, fit_noise

HERE = Path(__file__).parent
SENSORS = {"adis16448": 200.0, "bmi160": 196.4, "gx4": 500.0}
CHANNELS = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")


def _curve(name: str, channel: str) -> AllanDeviation:
    table = pd.read_csv(HERE / f"{name}_standin" / "published_curve.csv", comment="#")
    rate = SENSORS[name]
    tau = table["tau_s"].to_numpy()
    n = int(max(2 * 3600.0, 2.05 * tau[-1]) * rate)  # two hours, or what the last tau needs
    m = np.maximum(np.round(tau * rate).astype(np.int64), 1)
    keep = np.r_[True, np.diff(m) > 0]
    tau, m = tau[keep], m[keep]
    dev = table[channel].to_numpy()[keep]
    alpha = np.zeros(m.size, dtype=np.int64)  # white FM's EDF: imu_utils gives none
    edf = ci.edf("overlapping", alpha, m, n)
    interval = ci.confidence_interval(dev**2, edf, 0.683)
    return AllanDeviation(
        estimator="overlapping", rate_hz=rate, n_samples=n, confidence=0.683, tau_s=tau, m=m,
        deviation=dev, lower=np.sqrt(interval.lower), upper=np.sqrt(interval.upper), edf=edf,
        n_terms=(n - 2 * m + 1).astype(np.int64), alpha=alpha, dropped_tau_s=np.empty(0),
    )  # fmt: skip


def _measured_floor(curve: AllanDeviation) -> float:
    """The minimum of the curve over its reliable part (taus up to a tenth of the record)."""
    reliable = curve.tau_s <= curve.duration_s / 10.0
    return float(curve.deviation[reliable].min())


def _line_read(curve: AllanDeviation) -> float | None:
    """N read off the -1/2 line: the median of dev sqrt(tau) over the longest run of
    consecutive segments whose log-log slope is within 0.05 of -1/2; None unless that run
    spans half a decade of tau (a clean -1/2 region: where the curve only passes through
    slope -1/2, between a steeper start and the floor, the tangent line stands above N)."""
    slope = np.diff(np.log(curve.deviation)) / np.diff(np.log(curve.tau_s))
    good = np.abs(slope + 0.5) <= 0.05
    best: tuple[int, int] = (0, 0)
    start = None
    for i, g in enumerate([*good, False]):
        if g and start is None:
            start = i
        elif not g and start is not None:
            if i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    a, b = best
    if b - a < 1 or curve.tau_s[b] < math.sqrt(10.0) * curve.tau_s[a]:
        return None
    points = np.arange(a, b + 1)
    return float(np.median(curve.deviation[points] * np.sqrt(curve.tau_s[points])))


def _fits() -> list[tuple[str, str, AllanDeviation, NoiseFit]]:
    out = []
    for name in SENSORS:
        for channel in CHANNELS:
            curve = _curve(name, channel)
            out.append((name, channel, curve, fit_noise(curve)))
    return out


FITS = _fits()
IDS = [f"{name}-{channel}" for name, channel, _, _ in FITS]


@pytest.mark.parametrize(("name", "channel", "curve", "fit"), FITS, ids=IDS)
def test_a_reported_b_is_not_above_the_measured_floor(
    name: str, channel: str, curve: AllanDeviation, fit: NoiseFit
) -> None:
    b = fit["B"]
    if b.value is not None:
        assert b.value * FLICKER_FLOOR <= 1.25 * _measured_floor(curve)
    elif b.upper_bound is not None:
        assert b.upper_bound * FLICKER_FLOOR <= 1.25 * _measured_floor(curve) * 1.5


@pytest.mark.parametrize(("name", "channel", "curve", "fit"), FITS, ids=IDS)
def test_the_model_follows_the_curve_or_the_channel_is_flagged(
    name: str, channel: str, curve: AllanDeviation, fit: NoiseFit
) -> None:
    span = (curve.tau_s >= 1.0) & (curve.tau_s <= curve.duration_s / 20.0)
    ratio = fit.model(curve.tau_s[span]) / curve.deviation[span]
    worst = float(np.max(np.maximum(ratio, 1.0 / ratio)))
    if worst > 1.5:
        assert fit.goodness is not None and fit.goodness.misfit
        assert fit.goodness.sigma_inflation > 1.0


@pytest.mark.parametrize(("name", "channel", "curve", "fit"), FITS, ids=IDS)
def test_n_agrees_with_the_half_slope_line_where_the_curve_has_one(
    name: str, channel: str, curve: AllanDeviation, fit: NoiseFit
) -> None:
    line = _line_read(curve)
    n = fit["N"].value
    if line is None or fit.misfit:
        pytest.skip("no clean -1/2 region, or a flagged misfit")
    assert n is not None
    assert n == pytest.approx(line, rel=0.10)


def test_the_adis16448_filter_is_found_and_left_out() -> None:
    # Its curve's first segment has slope -0.23, not -1/2: the internal filter.
    for channel in ("gyro_x", "gyro_y", "gyro_z"):
        curve = _curve("adis16448", channel)
        first = math.log(curve.deviation[1] / curve.deviation[0]) / math.log(2.0)
        assert first > -0.35
        fit = fit_noise(curve)
        assert fit.fit_range is not None and fit.fit_range.band_limit_tau_s is not None
        assert fit.fit_range.tau_min_s > curve.tau_s[1]
        # Fitted with the filtered taus in, B takes what the filter took from N.
        whole = fit_noise(curve, fit_taus=(None, None))
        line = _line_read(curve)
        assert line is not None
        assert abs((fit["N"].value or 0) / line - 1) <= abs((whole["N"].value or 0) / line - 1)
