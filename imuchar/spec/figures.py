"""Every known term of a spec in every datasheet unit: the figures ``imuchar spec`` shows.

A :class:`Figure` is one term of one sensor in one unit; :func:`white_noise_figures` gives N in
every white-noise form and unit (random walk, noise density and PSD in both conventions, the
per-sample sigma), :func:`sensor_figures` and :func:`spec_figures` every term of a sensor or a
spec.  The units and the conversions between the forms are in :mod:`imuchar.spec.conversions`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from imuchar.records import SENSORS, Sensor
from imuchar.spec.conversions import (
    CONVENTIONS,
    TERM_UNITS,
    WHITE_UNITS,
    Convention,
    Form,
    bias_random_walk,
    density_from_n,
    discrete_random_walk,
    discrete_sigma,
    floor_from_b,
    psd_from_n,
)
from imuchar.spec.model import ImuSpec, SensorSpec

#: What each term is called, per sensor.
TERM_QUANTITY: dict[Sensor, dict[str, str]] = {
    "gyro": {
        "Q": "quantization Q", "N": "angle random walk N", "B": "IEEE B coefficient",
        "floor": "bias instability (Allan floor)", "BRW": "bias random walk BS/sqrt(t)",
        "K": "rate random walk K", "R": "rate ramp R", "bias": "constant bias",
    },
    "accel": {
        "Q": "quantization Q", "N": "velocity random walk N", "B": "IEEE B coefficient",
        "floor": "bias instability (Allan floor)", "BRW": "bias random walk BS/sqrt(t)",
        "K": "accel random walk K", "R": "accel ramp R", "bias": "constant bias",
    },
}  # fmt: skip

#: What the Allan floor measured on a curve is called (``imuchar spec RESULT.json``).
MEASURED_FLOOR = "Allan floor (measured)"
#: And 0.664 B beside it: the flicker part of the fitted model at the floor.
FLICKER_PART = "flicker floor of B"

#: Kalibr's imu.yaml key of each (sensor, term) it takes.
KALIBR_NOTE: dict[tuple[Sensor, str], str] = {
    ("gyro", "N"): "Kalibr gyroscope_noise_density",
    ("gyro", "K"): "Kalibr gyroscope_random_walk",
    ("accel", "N"): "Kalibr accelerometer_noise_density",
    ("accel", "K"): "Kalibr accelerometer_random_walk",
}


@dataclass(frozen=True)
class Figure:
    """One term of one sensor in one unit.

    Attributes
    ----------
    sensor : {"gyro", "accel"}
    term : str
        ``Q``, ``N``, ``B``, ``floor`` (the Allan floor of B), ``BRW``, ``K``, ``R``, ``bias``.
    quantity : str
        What it is called ("angle random walk N", "noise density", "PSD", "per-sample sigma").
    form : str
        ``walk``, ``density``, ``psd``, ``discrete`` (white noise), else ``term``.
    value : float
        In :attr:`unit`.
    unit : str
    convention : str
        ``two-sided``/``one-sided`` for a density or PSD, ``continuous`` for the other
        spectral figures, ``discrete at 200 Hz``, ``over 100 s``, or empty.
    note : str
        Where the figure is used (``Kalibr gyroscope_noise_density``), or empty.
    bound : bool
        The term is an upper bound, not an estimate.
    """

    sensor: Sensor
    term: str
    quantity: str
    form: str
    value: float
    unit: str
    convention: str = ""
    note: str = ""
    bound: bool = False


def white_noise_figures(
    sensor: Sensor, n: float, rate_hz: float | None = None, *, bound: bool = False
) -> tuple[Figure, ...]:
    """N in every unit and form: random walk, noise density and PSD (both conventions),
    and, with a rate, the per-sample sigma.

    Parameters
    ----------
    sensor : {"gyro", "accel"}
    n : float
        N, rad/sqrt(s) or m/s/sqrt(s).
    rate_hz : float or None
        Sampling rate for the per-sample sigma, Hz.
    bound : bool
        Mark every figure as an upper bound.

    Returns
    -------
    tuple of Figure
    """
    units = WHITE_UNITS[sensor]
    quantity = TERM_QUANTITY[sensor]["N"]
    out = [Figure(sensor, "N", quantity, "walk", n * u.per_si, u.label, bound=bound)
           for u in units["walk"]]  # fmt: skip
    spectral: tuple[tuple[Form, str, Callable[[float, Convention], float]], ...] = (
        ("density", "noise density", density_from_n),
        ("psd", "PSD", psd_from_n),
    )
    for form, title, value_of in spectral:
        for convention in CONVENTIONS:
            si = value_of(n, convention)
            for u in units[form]:
                note = ""
                if form == "density" and convention == "two-sided" and u.per_si == 1.0:
                    note = f"{KALIBR_NOTE[(sensor, 'N')]} (continuous)"
                out.append(
                    Figure(sensor, "N", title, form, si * u.per_si, u.label, convention, note,
                           bound)
                )  # fmt: skip
    if rate_hz is not None:
        sigma = discrete_sigma(n, rate_hz)
        for u in units["discrete"]:
            note = f"{KALIBR_NOTE[(sensor, 'N')]} discrete" if u.per_si == 1.0 else ""
            out.append(
                Figure(sensor, "N", "per-sample sigma N sqrt(rate)", "discrete",
                       sigma * u.per_si, u.label, f"discrete at {rate_hz:g} Hz", note, bound)
            )  # fmt: skip
    return tuple(out)


def _term(
    sensor: Sensor, term: str, unit_key: str, si: float, *, convention: str = "",
    note_si: str = "", bound: bool = False, quantity: str | None = None,
) -> list[Figure]:  # fmt: skip
    title = quantity or TERM_QUANTITY[sensor][term]
    return [
        Figure(sensor, term, title, "term", si * u.per_si, u.label, convention,
               note_si if u.per_si == 1.0 else "", bound)
        for u in TERM_UNITS[sensor][unit_key]
    ]  # fmt: skip


def sensor_figures(
    spec: SensorSpec, rate_hz: float | None = None, over_s: float | None = None
) -> tuple[Figure, ...]:
    """Every known term of one sensor in every unit.

    Parameters
    ----------
    spec : SensorSpec
    rate_hz : float or None
        Sampling rate for the discrete (per-sample) figures, Hz.
    over_s : float or None
        Averaging time for the bias random walk ``BS / sqrt(t)``, s (``BS`` is the Allan
        floor of the bias instability).

    Returns
    -------
    tuple of Figure
        In the order Q, N, the measured Allan floor (where the spec has one, with its tau),
        floor and B (and BRW), K, R, bias; unknown terms are left out.
    """
    s = spec.sensor
    bounds = spec.upper_bounds
    out: list[Figure] = []
    if spec.Q is not None:
        out += _term(s, "Q", "Q", spec.Q, bound="Q" in bounds)
    if spec.N is not None:
        out += white_noise_figures(s, spec.N, rate_hz, bound="N" in bounds)
    if spec.allan_floor is not None and spec.floor_tau_s is not None:
        axis = spec.origin("floor")
        where = f"at {spec.floor_tau_s:.3g} s" + (f" ({axis})" if axis else "")
        out += _term(s, "floor", "B", spec.allan_floor, convention=where, quantity=MEASURED_FLOOR)
    if spec.B is not None:
        bound = "B" in bounds
        floor = floor_from_b(spec.B)
        # Beside a measured floor, 0.664 B is only the fitted model's flicker part of it.
        flicker = FLICKER_PART if spec.allan_floor is not None else None
        out += _term(s, "floor", "B", floor, bound=bound, quantity=flicker,
                     convention="0.664 B" if flicker else "")  # fmt: skip
        fitted = "fitted, not floor / 0.664" if flicker else "floor / 0.664"
        out += _term(s, "B", "B", spec.B, convention=fitted, bound=bound)
        if over_s is not None:
            brw = bias_random_walk(floor, over_s)
            out += _term(s, "BRW", "K", brw, convention=f"over {over_s:g} s", bound=bound)
    if spec.K is not None:
        bound = "K" in bounds
        note = f"{KALIBR_NOTE[(s, 'K')]} (continuous)"
        out += _term(s, "K", "K", spec.K, convention="continuous", note_si=note, bound=bound)
        if rate_hz is not None:
            out += _term(
                s, "K", "K_discrete", discrete_random_walk(spec.K, rate_hz),
                convention=f"discrete at {rate_hz:g} Hz",
                note_si=f"{KALIBR_NOTE[(s, 'K')]} discrete", bound=bound,
                quantity="per-sample step K/sqrt(rate)",
            )  # fmt: skip
    if spec.R is not None:
        out += _term(s, "R", "R", spec.R, bound="R" in bounds)
    if spec.bias is not None:
        out += _term(s, "bias", "bias", spec.bias, bound="bias" in bounds)
    return tuple(out)


def spec_figures(spec: ImuSpec, over_s: float | None = None) -> tuple[Figure, ...]:
    """Every known term of both sensors in every unit (:func:`sensor_figures`), gyro first."""
    return tuple(
        f for sensor in SENSORS for f in sensor_figures(spec.sensor(sensor), spec.rate_hz, over_s)
    )
