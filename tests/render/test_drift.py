"""The renderings: imuchar.drift/1 JSON, CSV and the table, against the prediction."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

from imuchar.drift.predict import QUANTITIES, DriftPrediction, predict_drift
from imuchar.render.drift import SCHEMA, curves_csv, format_table, to_json, to_json_text
from imuchar.spec.model import ImuSpec, SensorSpec


@pytest.fixture(scope="module")
def prediction() -> DriftPrediction:
    spec = ImuSpec(gyro=SensorSpec("gyro", N=1e-3, B=1e-4), accel=SensorSpec("accel", bias=1e-3))
    return predict_drift(spec, duration_s=120.0, runs=50, seed=2, tilt_rad=math.radians(0.1))


def test_json_document(prediction: DriftPrediction) -> None:
    p = prediction
    doc = json.loads(to_json_text(p))
    assert doc["schema"] == SCHEMA == "imuchar.drift/1"
    assert doc["t_s"] == p.t_s.tolist() and doc["checkpoints_s"] == [1, 10, 30, 60, 120]
    assert set(doc["curves"]) == set(QUANTITIES)
    for q in QUANTITIES:
        assert doc["curves"][q]["rms"] == p.curves[q].rms.tolist()
        assert doc["curves"][q]["p95"] == p.curves[q].p95.tolist()
        assert doc["curves"][q]["p05"] == p.curves[q].p05.tolist()
    names = ["tilt", "gyro_N", "gyro_B", "accel_bias"]
    assert list(doc["by_source"]) == names == [s["name"] for s in doc["sources"]]
    assert list(doc["analytic"]) == names == list(doc["shares"])
    assert doc["by_source"]["gyro_N"]["horizontal_m"] == (
        p.by_source["gyro_N"]["horizontal_m"].rms.tolist()
    )
    assert doc["analytic"]["gyro_N"]["vertical_m"] is None
    assert doc["analytic"]["accel_bias"]["vertical_m"] == (
        p.analytic["accel_bias"]["vertical_m"].tolist()  # type: ignore[union-attr]
    )
    assert doc["settings"]["runs"] == 50 and doc["settings"]["seed"] == 2
    assert doc["settings"]["tilt_rad"] == math.radians(0.1)
    assert doc["spec"]["schema"] == "imuchar.spec/1" and doc["spec"]["gyro"]["N"] == 1e-3
    assert doc["dominant"]["horizontal_m"] == p.dominant("horizontal_m")
    assert doc["notes"] == [str(n) for n in p.notes]
    assert to_json(p)["sources"][2]["correlation_time_s"] == p.sources[2].correlation_time_s


def test_csv_round_trip(prediction: DriftPrediction) -> None:
    p = prediction
    rows = list(csv.DictReader(io.StringIO(curves_csv(p))))
    assert len(rows) == p.t_s.size
    np.testing.assert_array_equal([float(r["t_s"]) for r in rows], p.t_s)
    np.testing.assert_array_equal(
        [float(r["horizontal_m_p95"]) for r in rows], p.curves["horizontal_m"].p95
    )
    np.testing.assert_array_equal(
        [float(r["gyro_B_attitude_deg_law"]) for r in rows], p.analytic["gyro_B"]["attitude_deg"]
    )
    assert {r["gyro_N_vertical_m_law"] for r in rows} == {""}
    np.testing.assert_array_equal(
        [float(r["tilt_horizontal_m_share"]) for r in rows], p.shares["tilt"]["horizontal_m"]
    )


def test_table_rows_and_dominant_line(prediction: DriftPrediction) -> None:
    p = prediction
    text = format_table(p)
    lines = text.splitlines()
    rows = {line.split()[0]: line for line in lines if line.split()[:1] in (["1"], ["120"])}
    i = p.index(120.0)
    cells = rows["120"].replace("|", " ").split()
    expected = [f"{getattr(p.curves[q], s)[i]:.3g}" for q in QUANTITIES for s in ("rms", "p95")]
    assert cells[1:] == expected
    assert "initial tilt 0.1 deg about x" in text
    name = p.dominant("horizontal_m")
    assert name is not None
    title = next(s.title for s in p.sources if s.name == name)
    assert f"dominant horizontal error at 120 s: {title}" in text
    assert all(line == line.rstrip() for line in lines)
