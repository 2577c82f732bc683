"""A simulation written to files: the log and its truth file (``imuchar simulate``).

A :class:`Plan` holds what to simulate, in the library's terms; :meth:`Plan.write` draws the
log with :func:`~imuchar.simulate.core.simulate`, writes it with :func:`imuchar.io.write_log`
and writes beside it the truth file, a JSON document of :data:`TRUTH_SCHEMA` with everything
the simulation used (:func:`~imuchar.simulate.core.truth`).  :func:`temperature_ramp` and
:func:`turns` build a device temperature and the moves from a few numbers.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from imuchar.io import write_log
from imuchar.io.atomic import atomic_output
from imuchar.simulate.core import simulate, truth
from imuchar.simulate.departures import Departures, Move, TemperatureProfile
from imuchar.simulate.noise import NoiseModel
from imuchar.units import STANDARD_GRAVITY

#: The ``schema`` of a truth file.
TRUTH_SCHEMA = "imuchar.truth/1"


@dataclass(frozen=True)
class Plan:
    """What to simulate, the options turned into the library's arguments: rate, Hz; duration,
    s; the seed; gravity on or off; each sensor's model and departures; the device's
    temperature and moves."""

    rate_hz: float
    duration_s: float
    seed: int
    gravity: bool
    models: dict[str, NoiseModel]
    departures: dict[str, Departures]
    temperature: TemperatureProfile | None
    moves: tuple[Move, ...]

    def write(
        self, target: Path, table_format: str, write_options: dict[str, Any], truth_target: Path
    ) -> int:
        """Simulate, write the log to ``target`` and the truth to ``truth_target`` (JSON,
        :data:`TRUTH_SCHEMA`); the number of samples written."""
        log = simulate(
            self.rate_hz,
            self.duration_s,
            gyro=self.models["gyro"],
            accel=self.models["accel"],
            gravity=self.gravity,
            seed=self.seed,
            gyro_departures=self.departures["gyro"],
            accel_departures=self.departures["accel"],
            temperature=self.temperature,
            moves=self.moves,
        )
        write_log(log, target, format=table_format, **write_options)  # type: ignore[arg-type]

        n_samples = log.sensors[0].timing.n_samples
        record = {
            "schema": TRUTH_SCHEMA,
            "rate_hz": self.rate_hz,
            "duration_s": n_samples / self.rate_hz,
            "seed": self.seed,
            "gravity_m_s2": STANDARD_GRAVITY if self.gravity else 0.0,
            **truth(
                self.models["gyro"],
                self.models["accel"],
                gyro_departures=self.departures["gyro"],
                accel_departures=self.departures["accel"],
                temperature=self.temperature,
                moves=self.moves,
            ),
        }
        with atomic_output(truth_target) as tmp:
            tmp.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
        return n_samples


def temperature_ramp(
    degc: tuple[float, ...] | None, sine: tuple[float, ...] | None, duration_s: float
) -> TemperatureProfile | None:
    """The device temperature of ``(FROM,)`` (constant) or ``(FROM, TO)`` (a linear ramp over
    ``duration_s``), degC, with ``sine`` = (amplitude degC, period s) added; ``None`` without
    ``degc``."""
    if degc is None:
        return None
    knots = ((0.0, degc[0]),) if len(degc) == 1 else ((0.0, degc[0]), (duration_s, degc[1]))
    if sine is None:
        return TemperatureProfile(knots)
    return TemperatureProfile(knots, sine_amplitude_degc=sine[0], sine_period_s=sine[1])


def turns(
    times_s: tuple[float, ...] | None, duration_s: float, angle_deg: float
) -> tuple[Move, ...]:
    """Turns of ``angle_deg`` starting at ``times_s`` (in time order), each ``duration_s``
    long, about body x, y, z in turn; none without times."""
    if not times_s:
        return ()
    angle = math.radians(angle_deg)
    axes = ((angle, 0.0, 0.0), (0.0, angle, 0.0), (0.0, 0.0, angle))
    return tuple(
        Move(start, duration_s, axes[index % 3]) for index, start in enumerate(sorted(times_s))
    )
