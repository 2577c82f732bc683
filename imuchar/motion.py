"""Whether a "still" record really was still: the stretches where the IMU was moved.

An Allan analysis assumes a still sensor.  People pick the IMU up, turn it to another face,
bump the table.  A move shows on the gyro as a burst of rotation rate and on the
accelerometer as a change of the gravity vector, both far beyond the noise of a second's
mean; a slow drift of the bias (temperature) does not, because each window is compared with
the median of the windows around it.  The still stretches between the moves are what the
analysis uses.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from imuchar.arrays import median
from imuchar.errors import InputError
from imuchar.records import ImuLog, SensorSeries

FloatArray = npt.NDArray[np.float64]

#: The means compared are over windows of this length, s.
WINDOW_S = 1.0
#: A window is compared with the median of this many windows on each side.
NEIGHBOURS = 30
#: A window (or a step between two) is a move beyond this many robust sigmas of the windows'
#: residuals (Gaussian noise passes it with a probability of 1e-23 a window).
MOVE_SIGMAS = 10.0
#: Windows kept off each side of a move, for the settling after it.
PADDING = 1


@dataclass(frozen=True)
class Move:
    """One stretch of motion.

    Attributes
    ----------
    start_s, end_s : float
        From the first sample of the log, s (padded by :data:`PADDING` windows).
    peak_rate : float or None
        The largest departure of a window's mean gyro rate from its neighbours', rad/s (None
        without a gyro).
    tilt_deg : float or None
        The angle between the mean specific force before and after, degrees (None without
        an accelerometer, or at an end of the record).
    """

    start_s: float
    end_s: float
    peak_rate: float | None = None
    tilt_deg: float | None = None


@dataclass(frozen=True)
class Stillness:
    """The moves found in a log and the still stretches between them.

    Attributes
    ----------
    moves : tuple of Move
    still_s : tuple of (float, float)
        The still stretches, s from the first sample, in order.
    duration_s : float
        The record's length, s.
    """

    moves: tuple[Move, ...]
    still_s: tuple[tuple[float, float], ...]
    duration_s: float

    @property
    def moved(self) -> bool:
        """Whether any move was found."""
        return bool(self.moves)

    @property
    def still_duration_s(self) -> float:
        """Total length of the still stretches, s."""
        return sum(b - a for a, b in self.still_s)


def _windows(series: SensorSeries, window_s: float) -> tuple[FloatArray, FloatArray]:
    """The samples as consecutive windows, shape (windows, samples, axes), and each window's
    start time."""
    w = max(1, round(window_s * series.timing.rate_hz))
    n = series.data.shape[0] // w
    data = series.data[: n * w]
    starts = series.time_s[: n * w : w] - series.time_s[0]
    return data.reshape(n, w, data.shape[1]), starts


def _running_median(values: FloatArray, half: int) -> FloatArray:
    """The median of each row and its ``half`` neighbours on each side, for the rows that have
    them (``half`` rows fewer at each end): a window's own median is unbiased on a trend only
    when it is centred."""
    view = np.lib.stride_tricks.sliding_window_view(values, 2 * half + 1, axis=0)
    out: FloatArray = np.partition(view, half, axis=-1)[..., half]
    return out


def _robust_scale(values: FloatArray) -> FloatArray:
    """1.4826 times the median absolute value of each column (mean absolute value if 0)."""
    out = np.empty(values.shape[1])
    for j in range(values.shape[1]):
        col = np.abs(values[:, j])
        mad = median(col)
        out[j] = 1.4826 * mad if mad > 0 else 1.2533 * float(np.mean(col))
    return out


def _moving(means: FloatArray) -> tuple[npt.NDArray[np.bool_], FloatArray]:
    """Windows whose mean departs from its neighbours', or that a step separates; and each
    window's largest departure (in the unit of the samples)."""
    half = min(NEIGHBOURS, (means.shape[0] - 1) // 2)
    residual = np.zeros_like(means)
    residual[half : means.shape[0] - half] = means[half : -half or None] - _running_median(
        means, half
    )  # the ends, without centred neighbours, are left to the steps below
    scale = _robust_scale(residual[half : means.shape[0] - half])
    scale = np.where(scale > 0, scale, np.inf)
    moving = np.any(np.abs(residual) > MOVE_SIGMAS * scale, axis=1)
    step = np.diff(means, axis=0)
    step_scale = _robust_scale(step)
    step_scale = np.where(step_scale > 0, step_scale, np.inf)
    jumps = np.any(np.abs(step) > MOVE_SIGMAS * step_scale, axis=1)
    moving[:-1] |= jumps
    moving[1:] |= jumps
    size: FloatArray = np.linalg.norm(residual, axis=1)
    return moving, size


def find_motion(log: ImuLog, *, window_s: float = WINDOW_S) -> Stillness:
    """The stretches of ``log`` in which the IMU was moved, and the still ones between.

    Parameters
    ----------
    log : ImuLog
    window_s : float
        The length of the windows whose means are compared, s.

    Returns
    -------
    Stillness

    Notes
    -----
    Each sensor's samples are averaged over windows of ``window_s``; a window is moving when
    its mean departs from the median of the :data:`NEIGHBOURS` windows on each side, or from
    the window next to it, by more than :data:`MOVE_SIGMAS` robust sigmas of those
    departures on some axis.  A slow drift (temperature, warm-up) moves the median with it
    and is not a move; a step of the bias (rare, but real sensors have them) is, and is
    reported as one.  A window must move by its median as well as its mean, so that a
    single-sample spike is not a move.  The moving windows of both sensors, padded by
    :data:`PADDING`, make the moves.  Records of fewer than 20 windows are taken as still.
    """
    if not window_s > 0 or not math.isfinite(window_s):
        raise InputError(f"window_s must be a positive number of seconds, got {window_s!r}")
    series = [s for s in log.sensors if s.data.shape[0] > 0]
    duration = max((float(s.time_s[-1] - s.time_s[0]) for s in series), default=0.0)
    whole = Stillness((), ((0.0, duration),), duration)
    spans: list[tuple[float, float]] = []
    peak: dict[int, float] = {}
    for s in series:
        windows, starts = _windows(s, window_s)
        if windows.shape[0] < 20:
            continue
        # np.add.reduceat: 2 ms for an hour at 200 Hz, where windows.mean(axis=1) takes 10
        starts_at = np.arange(0, windows.shape[0] * windows.shape[1], windows.shape[1])
        means = np.add.reduceat(s.data[: starts_at.size * windows.shape[1]], starts_at, axis=0)
        moving, size = _moving(means / windows.shape[1])
        if moving.any():
            # A single-sample spike moves a window's mean but not its median; a move both.
            half = windows.shape[1] // 2
            moving &= _moving(np.partition(windows, half, axis=1)[:, half])[0]
        width = float(starts[1] - starts[0])
        for i in np.flatnonzero(moving):
            at = float(starts[i])
            spans.append((at - PADDING * width, at + (1 + PADDING) * width))
            if s.sensor == "gyro":
                peak[len(spans) - 1] = float(size[i])
    if not spans:
        return whole
    merged: list[list[float]] = []
    rates: list[float | None] = []
    for k in sorted(range(len(spans)), key=lambda k: spans[k]):
        a, b = spans[k]
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
            if k in peak:
                rates[-1] = max(rates[-1] or 0.0, peak[k])
        else:
            merged.append([max(a, 0.0), min(b, duration)])
            rates.append(peak.get(k))
    edges = [0.0, *itertools.chain.from_iterable(merged), duration]
    still = tuple(
        (edges[i], edges[i + 1]) for i in range(0, len(edges), 2) if edges[i + 1] > edges[i]
    )
    moves = tuple(
        Move(a, b, rates[k] if log.gyro is not None else None, _tilt(log.accel, a, b))
        for k, (a, b) in enumerate(merged)
    )
    return Stillness(moves, still, duration)


def _tilt(accel: SensorSeries | None, start_s: float, end_s: float) -> float | None:
    """Angle between the mean specific force over the 10 s before a move and after it."""
    if accel is None:
        return None
    t = accel.time_s - accel.time_s[0]
    before = accel.data[(t >= start_s - 10.0) & (t < start_s)]
    after = accel.data[(t > end_s) & (t <= end_s + 10.0)]
    if before.shape[0] == 0 or after.shape[0] == 0:
        return None
    u, v = before.mean(axis=0), after.mean(axis=0)
    cos = float(u @ v) / max(float(np.linalg.norm(u) * np.linalg.norm(v)), 1e-300)
    return math.degrees(math.acos(min(1.0, max(-1.0, cos))))


def still_pieces(series: SensorSeries, stillness: Stillness) -> list[tuple[int, int]]:
    """The index ranges ``[a, b)`` of ``series`` inside the still stretches."""
    t = series.time_s - series.time_s[0]
    out = []
    for a_s, b_s in stillness.still_s:
        a, b = int(np.searchsorted(t, a_s, "left")), int(np.searchsorted(t, b_s, "right"))
        if b - a >= 3:
            out.append((a, b))
    return out


def window(log: ImuLog, start_s: float | None, end_s: float | None) -> ImuLog:
    """The part of ``log`` between ``start_s`` and ``end_s`` after its first sample.

    Raises
    ------
    InputError
        If the window holds fewer than 3 samples of a sensor.
    """
    if start_s is None and end_s is None:
        return log
    lo = 0.0 if start_s is None else float(start_s)
    hi = math.inf if end_s is None else float(end_s)
    first = min(float(s.time_s[0]) for s in log.sensors)
    out: dict[str, SensorSeries] = {}
    for s in log.sensors:
        t = s.time_s - first
        a, b = int(np.searchsorted(t, lo, "left")), int(np.searchsorted(t, hi, "right"))
        if b - a < 3:
            raise InputError(
                f"the window {lo:g}-{hi:g} s holds {max(b - a, 0)} {s.sensor} samples of a "
                f"{float(t[-1]):.6g} s record; choose a window inside it"
            )
        gaps = tuple(replace(g, index=g.index - a) for g in s.timing.gaps if a < g.index < b)
        timing = replace(
            s.timing, n_samples=b - a, duration_s=float(s.time_s[b - 1] - s.time_s[a]), gaps=gaps
        )
        out[s.sensor] = replace(s, time_s=s.time_s[a:b], data=s.data[a:b], timing=timing)
    return replace(log, gyro=out.get("gyro"), accel=out.get("accel"))


__all__ = ["Move", "Stillness", "find_motion", "still_pieces", "window"]
