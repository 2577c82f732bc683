"""The specification record: IEEE 952 terms of both sensors, SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

from imuchar.errors import InputError
from imuchar.records import Sensor

#: The IEEE 952 terms, then the constant (turn-on) bias.
SpecTerm = Literal["Q", "N", "B", "K", "R", "bias"]
SPEC_TERMS: tuple[SpecTerm, ...] = ("Q", "N", "B", "K", "R", "bias")

#: Allan-deviation floor of flicker (bias-instability) noise per unit of the IEEE B
#: coefficient: floor = B sqrt(2 ln 2 / pi), about 0.664 B (IEEE Std 952-1997, C.1.3).
FLICKER_FLOOR = math.sqrt(2.0 * math.log(2.0) / math.pi)


@dataclass(frozen=True)
class SensorSpec:
    """The noise terms of one sensor (all three axes alike), SI units, ``None`` = unknown.

    Attributes
    ----------
    sensor : {"gyro", "accel"}
    Q : float or None
        Quantization noise coefficient: rad (gyro), m/s (accel).
    N : float or None
        White-noise density (ARW, VRW): rad/s/sqrt(Hz) = rad/sqrt(s), or m/s^2/sqrt(Hz).
    B : float or None
        Bias-instability coefficient (IEEE; the Allan floor is ``FLICKER_FLOOR * B``):
        rad/s or m/s^2.
    K : float or None
        Rate random walk: rad/s^2/sqrt(Hz), or m/s^3/sqrt(Hz).
    R : float or None
        Rate ramp: rad/s^2, or m/s^3.
    bias : float or None
        Constant (turn-on) bias, one sigma per axis: rad/s or m/s^2.
    upper_bounds : frozenset of str
        Terms whose value is an upper bound (the fit did not resolve them), not an estimate.
    origins : tuple of (str, str)
        ``(term, origin)`` pairs saying where a value came from (``("N", "gyro_y")``, the
        axis of an ``imuchar allan`` result); informative only, not compared.
    floor_tau_s : float or None
        The tau of the Allan floor that ``B`` was read at, s (where the source gives it); the
        drift prediction uses it as the bias instability's time scale.
    allan_floor : float or None
        The Allan-deviation floor measured on the curve (the minimum of its reliable part) of
        the axis ``B`` came from, at ``floor_tau_s``: rad/s or m/s^2.  Only an ``imuchar
        allan`` result gives it; it is not :attr:`floor` (``FLICKER_FLOOR * B``, the flicker
        part alone of the fitted model), since white noise and random walks add to the curve
        at the floor and a fit may split them otherwise.
    """

    sensor: Sensor
    Q: float | None = None
    N: float | None = None
    B: float | None = None
    K: float | None = None
    R: float | None = None
    bias: float | None = None
    upper_bounds: frozenset[str] = field(default_factory=frozenset)
    origins: tuple[tuple[str, str], ...] = field(default=(), compare=False)
    floor_tau_s: float | None = None
    allan_floor: float | None = None

    def __post_init__(self) -> None:
        tau = self.floor_tau_s
        if tau is not None and not (math.isfinite(tau) and tau > 0.0):
            raise InputError(f"{self.sensor} floor tau {tau!r} s: it must be a time > 0")
        floor = self.allan_floor
        if floor is not None and not (math.isfinite(floor) and floor >= 0.0):
            raise InputError(f"{self.sensor} Allan floor {floor!r}: it must be a number >= 0")
        for term in SPEC_TERMS:
            value = getattr(self, term)
            if value is not None and not (math.isfinite(value) and value >= 0.0):
                raise InputError(
                    f"{self.sensor} {term} = {value!r}: a noise term must be a finite number >= 0"
                )

    def value(self, term: SpecTerm) -> float | None:
        """The term's SI value, or ``None``."""
        value: float | None = getattr(self, term)
        return value

    def origin(self, term: str) -> str | None:
        """Where the term's value came from (:attr:`origins`), or ``None``."""
        return dict(self.origins).get(term)

    @property
    def floor(self) -> float | None:
        """The Allan-deviation floor that ``B`` gives (``FLICKER_FLOOR * B``), SI; the
        measured one, where known, is :attr:`allan_floor`."""
        return None if self.B is None else FLICKER_FLOOR * self.B

    def with_terms(self, **terms: float | None) -> SensorSpec:
        """A copy with some terms replaced."""
        return replace(self, **terms)  # type: ignore[arg-type]


@dataclass(frozen=True)
class ImuSpec:
    """The noise specification of an IMU.

    Attributes
    ----------
    gyro, accel : SensorSpec
    rate_hz : float or None
        Sampling rate, Hz (needed for discrete per-sample sigmas).
    source : str
        Where it came from: ``preset Xsens MTx``, a file path, ``command line``.
    notes : tuple of str
        What a reader of the figures should know (conventions, caveats of the source).
    """

    gyro: SensorSpec = field(default_factory=lambda: SensorSpec("gyro"))
    accel: SensorSpec = field(default_factory=lambda: SensorSpec("accel"))
    rate_hz: float | None = None
    source: str = "command line"
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.gyro.sensor != "gyro" or self.accel.sensor != "accel":
            raise InputError("ImuSpec needs a gyro SensorSpec and an accel SensorSpec")
        if self.rate_hz is not None and not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise InputError(f"rate {self.rate_hz!r} Hz: a rate must be a number > 0")

    def sensor(self, sensor: Sensor) -> SensorSpec:
        """The spec of one sensor."""
        return self.gyro if sensor == "gyro" else self.accel
