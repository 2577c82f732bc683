"""Spec files: ``imuchar.spec/1`` documents, and reading ``imuchar.allan/1`` results as specs.

``imuchar.spec/1``::

    {"schema": "imuchar.spec/1", "rate_hz": 200.0, "source": "...",
     "gyro": {"Q": ..., "N": ..., "B": ..., "K": ..., "R": ..., "bias": ...,
             "floor": ..., "floor_tau_s": ...},
     "accel": {...}, "upper_bounds": {"gyro": ["K"], "accel": []}, "notes": [...]}

SI units, ``null`` for unknown; the terms mean what they mean in an ``imuchar.allan/1`` document:
``floor`` and ``floor_tau_s`` are the Allan floor measured on the curve of the axis ``B`` came
from, and its tau (not ``0.664 B``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from imuchar.errors import InputError
from imuchar.records import SENSORS, Sensor
from imuchar.spec.model import SPEC_TERMS, ImuSpec, SensorSpec

SCHEMA = "imuchar.spec/1"
ALLAN_SCHEMA = "imuchar.allan/1"


def _num(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def spec_to_json(spec: ImuSpec) -> dict[str, object]:
    """The ``imuchar.spec/1`` document of a spec."""
    doc: dict[str, Any] = {"schema": SCHEMA, "rate_hz": spec.rate_hz, "source": spec.source}
    for sensor in SENSORS:
        s = spec.sensor(sensor)
        doc[sensor] = {term: _num(s.value(term)) for term in SPEC_TERMS}
        doc[sensor]["floor"] = _num(s.allan_floor)
        doc[sensor]["floor_tau_s"] = _num(s.floor_tau_s)
    doc["upper_bounds"] = {s: sorted(spec.sensor(s).upper_bounds) for s in SENSORS}
    doc["notes"] = list(spec.notes)
    return doc


def spec_to_json_text(spec: ImuSpec) -> str:
    """:func:`spec_to_json` as text."""
    return json.dumps(spec_to_json(spec), indent=1, allow_nan=False) + "\n"


def _value(path: str, where: str, value: Any) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{path}: {where} is {value!r}, not a number; rewrite it or remove it")
    return float(value)


def _from_spec(path: str, doc: dict[str, Any]) -> ImuSpec:
    sensors: dict[Sensor, SensorSpec] = {}
    bounds = doc.get("upper_bounds") or {}
    if not isinstance(bounds, dict):
        raise InputError(f'{path}: \'upper_bounds\' must be an object, e.g. {{"gyro": ["K"]}}')
    for sensor in SENSORS:
        part = doc.get(sensor) or {}
        if not isinstance(part, dict):
            raise InputError(f"{path}: '{sensor}' must be an object of terms")
        unknown = set(part) - set(SPEC_TERMS) - {"floor_tau_s", "floor"}
        bounded = bounds.get(sensor) or []
        if not isinstance(bounded, list):
            raise InputError(f"{path}: upper_bounds.{sensor} must be a list of terms")
        unknown |= {str(t) for t in bounded} - set(SPEC_TERMS)
        if unknown:
            raise InputError(
                f"{path}: unknown {sensor} term(s) {', '.join(sorted(unknown))}; "
                f"the terms are {', '.join(SPEC_TERMS)}"
            )
        terms = {t: _value(path, f"{sensor}.{t}", part.get(t)) for t in SPEC_TERMS}
        try:
            sensors[sensor] = SensorSpec(
                sensor, upper_bounds=frozenset(str(t) for t in bounded), origins=(),
                floor_tau_s=_value(path, f"{sensor}.floor_tau_s", part.get("floor_tau_s")),
                allan_floor=_value(path, f"{sensor}.floor", part.get("floor")),
                **terms,
            )  # fmt: skip
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from exc
    rate = _value(path, "rate_hz", doc.get("rate_hz"))
    notes = doc.get("notes") or []
    try:
        return ImuSpec(
            gyro=sensors["gyro"], accel=sensors["accel"], rate_hz=rate, source=path,
            notes=tuple(str(n) for n in (notes if isinstance(notes, list) else [notes])),
        )  # fmt: skip
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from exc


def _from_allan(path: str, doc: dict[str, Any]) -> ImuSpec:
    """Each sensor's worst resolved axis per term; the largest bound where no axis resolves it."""
    channels = doc.get("channels") or []
    if not isinstance(channels, list) or not all(isinstance(c, dict) for c in channels):
        raise InputError(f"{path}: 'channels' must be a list of objects, as imuchar allan writes")
    sensors: dict[Sensor, SensorSpec] = {}
    notes: list[str] = []
    for sensor in SENSORS:
        mine = [c for c in channels if c.get("sensor") == sensor]
        sensors[sensor], said = _allan_sensor(path, sensor, mine)
        notes += said
    source = doc.get("source") or {}
    rate = source.get("rate_hz") if isinstance(source, dict) else None
    try:
        return ImuSpec(
            gyro=sensors["gyro"], accel=sensors["accel"],
            rate_hz=_value(path, "source.rate_hz", rate), source=path,
            notes=("worst axis of each sensor, from imuchar allan", *notes),
        )  # fmt: skip
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from exc


def _allan_sensor(
    path: str, sensor: Sensor, mine: list[dict[str, Any]]
) -> tuple[SensorSpec, list[str]]:
    """The spec of ``sensor`` from its channels ``mine`` of an ``imuchar.allan/1`` document
    (:func:`_worst`, with the floor measured on the axis B came from), and the notes on it
    (its upper bounds, the axes measured when not all three were)."""
    terms, bounded, origins = _worst(path, sensor, mine)
    # The measured floor and its tau, of the axis B came from (the worst), as the drift
    # takes B from that axis: the floor of another axis would not match its B.
    b_axis = dict(origins).get("B")
    floor_tau = floor = None
    if b_axis is not None and "B" not in bounded:
        chosen: dict[str, Any] = next((c for c in mine if str(c.get("name")) == b_axis), {})
        measured = chosen.get("terms") or {}
        floor_tau = _value(path, f"{b_axis} floor_tau_s", measured.get("floor_tau_s"))
        floor = _value(path, f"{b_axis} floor", measured.get("floor"))
        if floor is not None:
            origins.append(("floor", b_axis))
    try:
        spec = SensorSpec(
            sensor, upper_bounds=frozenset(bounded), origins=tuple(origins),
            floor_tau_s=floor_tau, allan_floor=floor, **terms,
        )  # fmt: skip
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from exc
    notes: list[str] = []
    if bounded:
        notes.append(f"{sensor} {', '.join(sorted(bounded))}: upper bounds (not resolved)")
    if 0 < len(mine) < 3:
        names = ", ".join(str(c.get("name", sensor)) for c in mine)
        notes.append(f"{sensor}: only {names} measured; the spec takes it for every axis")
    return spec, notes


def _worst(
    path: str, sensor: Sensor, mine: list[dict[str, Any]]
) -> tuple[dict[str, float | None], set[str], list[tuple[str, str]]]:
    """Each of Q, N, B, K, R of ``sensor`` on its worst axis among ``mine``: the largest fitted
    value, else the largest upper bound (the term then in the set of bounds), else ``None``;
    and the (term, axis name) each came from."""
    terms: dict[str, float | None] = {}
    bounded: set[str] = set()
    origins: list[tuple[str, str]] = []
    for term in ("Q", "N", "B", "K", "R"):
        where = f"{sensor} {term}"
        fitted = [
            (v, str(c.get("name", sensor))) for c in mine
            if (v := _value(path, where, (c.get("terms") or {}).get(term))) is not None
        ]  # fmt: skip
        if not fitted:
            fitted = [
                (b, str(c.get("name", sensor))) for c in mine
                if (b := _value(path, where, _bound(c, term))) is not None
            ]  # fmt: skip
            if fitted:
                bounded.add(term)
        if fitted:
            value, name = max(fitted, key=lambda f: f[0])
            terms[term] = value
            origins.append((term, name))
        else:
            terms[term] = None
    return terms, bounded, origins


def _bound(channel: dict[str, Any], term: str) -> Any:
    entry = (channel.get("not_resolved") or {}).get(term) or {}
    return entry.get("upper_bound") if isinstance(entry, dict) else None


def load_spec(path: str | Path) -> ImuSpec:
    """A spec from an ``imuchar.spec/1`` or ``imuchar.allan/1`` JSON file.

    Raises
    ------
    InputError
        If the file is missing, is not JSON, or has another schema.
    """
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{name}: no such file; give the JSON of imuchar spec or allan") from None
    except OSError as exc:
        raise InputError(f"{name}: cannot read it ({exc.strerror})") from exc
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(
            f"{name}: not JSON ({exc}); give the JSON file that imuchar spec or imuchar allan wrote"
        ) from exc
    schema = doc.get("schema") if isinstance(doc, dict) else None
    if schema == SCHEMA:
        return _from_spec(name, doc)
    if schema == ALLAN_SCHEMA:
        return _from_allan(name, doc)
    raise InputError(
        f"{name}: schema {schema!r} is neither {SCHEMA} nor {ALLAN_SCHEMA}; give the JSON file "
        "that imuchar spec or imuchar allan wrote"
    )
