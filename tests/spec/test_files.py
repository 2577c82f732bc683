"""Spec files: round trips, refusals, and the worst axis of a hand-made allan JSON."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from imuchar.errors import InputError
from imuchar.spec.files import load_spec, spec_to_json, spec_to_json_text
from imuchar.spec.model import ImuSpec, SensorSpec


def _write(path: Path, doc: Any) -> Path:
    path.write_text(json.dumps(doc) if not isinstance(doc, str) else doc, encoding="utf-8")
    return path


def test_round_trip(tmp_path: Path) -> None:
    spec = ImuSpec(
        gyro=SensorSpec("gyro", Q=1e-6, N=5.8e-5, B=2.2e-5, K=4e-8, R=None, bias=1e-3,
                        upper_bounds=frozenset({"K"})),
        accel=SensorSpec("accel", N=5e-4, B=3e-4),
        rate_hz=200.0, source="command line", notes=("a note",),
    )  # fmt: skip
    path = tmp_path / "spec.json"
    path.write_text(spec_to_json_text(spec), encoding="utf-8")
    back = load_spec(path)
    assert back.gyro == spec.gyro and back.accel == spec.accel
    assert back.rate_hz == 200.0 and back.notes == ("a note",) and back.source == str(path)
    doc = json.loads(path.read_text())
    assert doc["schema"] == "imuchar.spec/1"
    assert set(doc["gyro"]) == set(doc["accel"]) == {
        "Q", "N", "B", "K", "R", "bias", "floor", "floor_tau_s"
    }  # fmt: skip
    assert doc["gyro"]["R"] is None and doc["upper_bounds"] == {"gyro": ["K"], "accel": []}
    assert spec_to_json(spec)["rate_hz"] == 200.0


def _channel(name: str, sensor: str, terms: dict[str, float | None], bounds: dict[str, float]):  # type: ignore[no-untyped-def]
    return {
        "name": name, "sensor": sensor,
        "terms": {k: terms.get(k) for k in "QNBKR"},
        "not_resolved": {k: {"reason": "r", "upper_bound": b} for k, b in bounds.items()},
    }  # fmt: skip


def test_allan_json_takes_the_worst_resolved_axis_else_the_largest_bound(tmp_path: Path) -> None:
    doc = {
        "schema": "imuchar.allan/1",
        "source": {"rate_hz": 100.0},
        "channels": [
            _channel("gyro_x", "gyro", {"N": 1.0e-4, "B": 3e-5}, {"K": 2e-6}),
            _channel("gyro_y", "gyro", {"N": 1.3e-4, "B": 2e-5}, {"K": 5e-6}),
            _channel("gyro_z", "gyro", {"N": 1.1e-4, "B": 4e-5, "K": 1e-6}, {}),
            _channel("accel_x", "accel", {"N": 2e-3}, {"K": 7e-5, "B": 1e-4}),
            _channel("accel_y", "accel", {"N": 3e-3}, {"K": 9e-5, "B": 2e-4}),
            _channel("accel_z", "accel", {"N": 1e-3}, {"K": 8e-5}),
        ],
    }
    for i, tau in enumerate([100.0, 200.0, 300.0]):  # each gyro axis's floor tau
        doc["channels"][i]["terms"]["floor_tau_s"] = tau  # type: ignore[index]
    spec = load_spec(_write(tmp_path / "a.json", doc))
    g, a = spec.gyro, spec.accel
    assert g.floor_tau_s == 300.0  # the floor tau of gyro_z, the axis B was taken from
    assert a.floor_tau_s is None  # B is only a bound there
    # By hand: the largest fitted value per term; K fitted on gyro_z alone wins over the
    # (larger) bounds of x and y, because a resolved value is preferred to a bound.
    assert (g.N, g.B, g.K) == (1.3e-4, 4e-5, 1e-6)
    assert g.upper_bounds == frozenset()
    assert (g.origin("N"), g.origin("B"), g.origin("K")) == ("gyro_y", "gyro_z", "gyro_z")
    # No accelerometer axis resolves K or B: the largest bound, marked.
    assert (a.N, a.K, a.B) == (3e-3, 9e-5, 2e-4)
    assert a.upper_bounds == frozenset({"K", "B"})
    assert a.origin("K") == "accel_y"
    assert a.Q is None and a.R is None and a.bias is None
    assert spec.rate_hz == 100.0
    assert any("upper bounds" in n for n in spec.notes)


@pytest.mark.parametrize(
    ("content", "words"),
    [
        ("{not json", "not JSON"),
        ("[1, 2]", "schema None is neither"),
        ({"schema": "imuchar.truth/1"}, "schema 'imuchar.truth/1' is neither"),
        ({"schema": "imuchar.spec/1", "gyro": {"N": "big"}}, "gyro.N is 'big', not a number"),
        ({"schema": "imuchar.spec/1", "gyro": {"ARW": 1}}, "unknown gyro term(s) ARW"),
        ({"schema": "imuchar.spec/1", "gyro": {"N": -1.0}}, "must be a finite number >= 0"),
        ({"schema": "imuchar.spec/1", "gyro": [1]}, "'gyro' must be an object"),
        ({"schema": "imuchar.spec/1", "upper_bounds": {"gyro": ["X"]}}, "unknown gyro term(s) X"),
        ({"schema": "imuchar.spec/1", "rate_hz": 0}, "a rate must be a number > 0"),
        ({"schema": "imuchar.allan/1", "channels": [3]}, "'channels' must be a list of objects"),
    ],
)
def test_bad_files_are_named_and_explained(tmp_path: Path, content: Any, words: str) -> None:
    path = _write(tmp_path / "bad.json", content)
    with pytest.raises(InputError) as info:
        load_spec(path)
    assert words in str(info.value) and str(path) in str(info.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such file"):
        load_spec(tmp_path / "nope.json")


def test_a_folder_is_not_a_spec(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="is a directory, not a regular file"):
        load_spec(tmp_path)


def test_allan_json_carries_the_measured_floor_of_the_b_axis(tmp_path: Path) -> None:
    """Issue: spec printed 0.664 B as the Allan floor and lost floor_tau_s, so drift --spec of
    the spec and of the allan JSON disagreed.  The spec carries the measured floor and tau of
    the axis B came from, and its JSON gives them back."""
    doc = {
        "schema": "imuchar.allan/1",
        "source": {"rate_hz": 100.0},
        "channels": [
            _channel("gyro_x", "gyro", {"N": 1.0e-4, "B": 3e-5}, {}),
            _channel("gyro_y", "gyro", {"N": 1.1e-4, "B": 9e-5}, {}),  # the worst B
            _channel("accel_x", "accel", {"N": 2e-3, "B": 2e-4}, {}),  # no floor in the curve
        ],
    }
    floors = [(1.4e-5, 80.0), (1.5e-5, 40.0), (None, None)]
    for channel, (floor, tau) in zip(doc["channels"], floors, strict=True):
        channel["terms"].update(floor=floor, floor_tau_s=tau)  # type: ignore[attr-defined]
    spec = load_spec(_write(tmp_path / "r.json", doc))
    g, a = spec.gyro, spec.accel
    assert (g.B, g.allan_floor, g.floor_tau_s) == (9e-5, 1.5e-5, 40.0)
    assert g.origin("floor") == "gyro_y" and g.floor != g.allan_floor  # not 0.664 B
    assert a.allan_floor is None and a.floor_tau_s is None
    path = tmp_path / "spec.json"
    path.write_text(spec_to_json_text(spec), encoding="utf-8")
    written = json.loads(path.read_text())
    assert written["gyro"]["floor"] == 1.5e-5 and written["gyro"]["floor_tau_s"] == 40.0
    back = load_spec(path)
    assert back.gyro == g and back.accel == a


def test_merge_keeps_the_floor_tau_and_the_floor_while_b_stays() -> None:
    from imuchar.spec.datasheet import merge_spec

    base = ImuSpec(gyro=SensorSpec("gyro", N=1e-4, B=9e-5, floor_tau_s=40.0, allan_floor=5e-5))
    kept = merge_spec(base, {("gyro", "N"): 2e-4})
    assert (kept.gyro.floor_tau_s, kept.gyro.allan_floor) == (40.0, 5e-5)
    new_b = merge_spec(base, {("gyro", "B"): 1e-5})
    assert new_b.gyro.floor_tau_s == 40.0 and new_b.gyro.allan_floor is None
    with pytest.raises(InputError, match="Allan floor"):
        SensorSpec("gyro", allan_floor=-1.0)


def test_a_sensor_of_one_axis_is_said_to_stand_for_all(tmp_path: Path) -> None:
    doc = {
        "schema": "imuchar.allan/1",
        "source": {"rate_hz": 100.0},
        "channels": [_channel("gyro_z", "gyro", {"N": 1.0e-4, "B": 3e-5}, {})],
    }
    spec = load_spec(_write(tmp_path / "z.json", doc))
    assert spec.gyro.N == 1.0e-4 and spec.accel.N is None
    assert "gyro: only gyro_z measured; the spec takes it for every axis" in spec.notes
