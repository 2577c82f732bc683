"""A spec from datasheet figures (text with units), alone or over a preset or a spec file."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

from imuchar.errors import InputError
from imuchar.notices import Option, prefixed
from imuchar.records import SENSORS, Sensor
from imuchar.spec.conversions import b_from_floor
from imuchar.spec.model import ImuSpec, SensorSpec, SpecTerm
from imuchar.spec.quantities import Kind, parse_quantity

#: A datasheet figure: an IEEE 952 term, except that the bias instability is given as what
#: datasheets quote, the Allan floor (``"floor"``; the spec keeps ``B = floor / 0.664``).
DatasheetTerm = Literal["Q", "N", "floor", "K", "R", "bias"]


def parse_datasheet(
    texts: Mapping[tuple[Sensor, DatasheetTerm], str],
    names: Mapping[tuple[Sensor, DatasheetTerm], str] | None = None,
) -> dict[tuple[Sensor, SpecTerm], float]:
    """SI terms from datasheet figures.

    Parameters
    ----------
    texts : mapping
        ``(sensor, term) -> "0.2 deg/sqrt(h)"``; a ``"floor"`` is the bias stability (the
        Allan floor), turned into the IEEE coefficient ``B = floor / 0.664``.
    names : mapping, optional
        The keyword of the option each figure came from, to start its error message
        (``arw``; the CLI spells it as its flag).

    Returns
    -------
    dict
        ``(sensor, term) -> value`` in SI (the units of :class:`SensorSpec`).

    Raises
    ------
    InputError
        If a figure is not a quantity of the right dimension, e.g. "arw: 0.2 deg/h is a
        rate; an ARW needs angle/sqrt(time), e.g. 0.2 deg/sqrt(h)".
    """
    out: dict[tuple[Sensor, SpecTerm], float] = {}
    for (sensor, term), text in texts.items():
        kind: Kind = "B" if term == "floor" else term
        try:
            value = parse_quantity(text, kind, sensor)
        except InputError as exc:
            name = (names or {}).get((sensor, term))
            if name is None:
                raise
            raise InputError(prefixed(Option(name), exc.message)) from exc
        if term == "floor":
            out[(sensor, "B")] = b_from_floor(value)
        else:
            out[(sensor, term)] = value
    return out


def merge_spec(
    base: ImuSpec | None,
    values: Mapping[tuple[Sensor, SpecTerm], float],
    *,
    rate_hz: float | None = None,
    source: str = "command line",
) -> ImuSpec:
    """A spec of ``values`` over ``base`` (each value replaces the base's term).

    Parameters
    ----------
    base : ImuSpec or None
        A preset or a spec file; ``None`` for figures alone.
    values : mapping
        ``(sensor, term) -> value``, SI.
    rate_hz : float or None
        Replaces the base's rate when given.
    source : str
        What the values are, for :attr:`ImuSpec.source` and its notes.

    Returns
    -------
    ImuSpec
        A replaced term loses its upper-bound mark and its origin; the notes say which terms
        the values replaced.  The floor tau is kept; the measured Allan floor only while B is
        the base's.
    """
    start = base or ImuSpec(source=source)
    sensors: dict[Sensor, SensorSpec] = {}
    for sensor in SENSORS:
        old = start.sensor(sensor)
        mine = {term: v for (s, term), v in values.items() if s == sensor}
        dropped = set(mine) | ({"floor"} if "B" in mine else set())
        sensors[sensor] = SensorSpec(
            sensor,
            **{t: mine.get(t, old.value(t)) for t in ("Q", "N", "B", "K", "R", "bias")},
            upper_bounds=old.upper_bounds - set(mine),
            origins=tuple((t, o) for t, o in old.origins if t not in dropped),
            floor_tau_s=old.floor_tau_s,
            allan_floor=None if "B" in mine else old.allan_floor,
        )
    notes = start.notes
    if base is not None and values:
        replaced = ", ".join(f"{s} {t}" for s, t in values)
        notes = (*notes, f"{replaced} from the {source}")
    return ImuSpec(
        gyro=sensors["gyro"],
        accel=sensors["accel"],
        rate_hz=start.rate_hz if rate_hz is None else rate_hz,
        source=start.source if base is None or not values else f"{base.source} + {source}",
        notes=notes,
    )
