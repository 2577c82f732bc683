"""The shared Kalibr writer, and specs made of datasheet figures."""

from __future__ import annotations

import math

import pytest

from imuchar import __version__
from imuchar.errors import InputError
from imuchar.render.kalibr import KalibrEntry, format_kalibr, spec_kalibr_yaml
from imuchar.spec.datasheet import merge_spec, parse_datasheet
from imuchar.spec.model import ImuSpec, SensorSpec
from imuchar.spec.presets import get_preset

RAD = math.pi / 180.0
FLOOR = math.sqrt(2 * math.log(2) / math.pi)


def _values(text: str) -> dict[str, str]:
    return dict(
        line.split(": ", 1) for line in text.splitlines() if line and not line.startswith("#")
    )


def test_format_kalibr_layout() -> None:
    entries = {
        ("gyro", "N"): KalibrEntry(1.5e-4, "gyro_y"),
        ("gyro", "K"): KalibrEntry(2.5e-6, "gyro_x", resolved=False),
        ("accel", "N"): KalibrEntry(2e-3, "accel_z"),
        ("accel", "K"): KalibrEntry(3e-5, "accel_x"),
    }
    text = format_kalibr(entries, 200.0, "log.mcap", "/imu", how="worst axis")  # type: ignore[arg-type]
    lines = text.splitlines()
    assert lines[0] == f"# Kalibr IMU noise model, made by imuchar {__version__} from log.mcap"
    assert "worst axis" in lines[1]
    assert "# gyroscope_random_walk: rad/s^2/sqrt(Hz), from gyro_x; not resolved" in text
    assert _values(text) == {
        "rostopic": "/imu", "update_rate": "200",
        "gyroscope_noise_density": "1.500000e-04", "gyroscope_random_walk": "2.500000e-06",
        "accelerometer_noise_density": "2.000000e-03", "accelerometer_random_walk": "3.000000e-05",
    }  # fmt: skip
    with pytest.raises(InputError, match="accel K"):
        format_kalibr({k: v for k, v in entries.items() if k != ("accel", "K")}, 200.0, "x")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="rate > 0"):
        format_kalibr(entries, 0.0, "x")  # type: ignore[arg-type]


def test_spec_kalibr_yaml_needs_all_four_and_a_rate() -> None:
    spec = ImuSpec(
        gyro=SensorSpec("gyro", N=1e-4, K=1e-6, upper_bounds=frozenset({"K"})),
        accel=SensorSpec("accel", N=1e-3, K=1e-5),
        rate_hz=100.0, source="preset X",
    )  # fmt: skip
    text = spec_kalibr_yaml(spec)
    assert float(_values(text)["gyroscope_random_walk"]) == 1e-6
    assert "gyroscope_random_walk: rad/s^2/sqrt(Hz), from preset X; not resolved" in text
    with pytest.raises(InputError, match=r"preset MTx has no gyro K, accel K.*give rrw .*kalibr"):
        spec_kalibr_yaml(get_preset("MTx"))
    with pytest.raises(InputError, match=r"no sampling rate.*rate_hz=HZ"):
        spec_kalibr_yaml(ImuSpec(spec.gyro, spec.accel, rate_hz=None))


def test_parse_datasheet_turns_the_floor_into_b() -> None:
    values = parse_datasheet(
        {
            ("gyro", "N"): "0.2 deg/sqrt(h)",
            ("gyro", "floor"): "3 deg/h",
            ("accel", "floor"): "20 ug",
        }
    )
    assert values[("gyro", "N")] == pytest.approx(0.2 * RAD / 60, rel=1e-12)
    assert values[("gyro", "B")] == pytest.approx(3 * RAD / 3600 / FLOOR, rel=1e-12)
    assert values[("accel", "B")] == pytest.approx(20e-6 * 9.80665 / FLOOR, rel=1e-12)
    with pytest.raises(InputError) as info:
        parse_datasheet({("gyro", "N"): "0.2 deg/h"}, {("gyro", "N"): "--arw"})
    assert str(info.value) == (
        "--arw: 0.2 deg/h is a rate; an ARW needs angle/sqrt(time), e.g. 0.2 deg/sqrt(h)"
    )


def test_merge_over_a_base_replaces_terms_and_their_bound_marks() -> None:
    base = ImuSpec(
        gyro=SensorSpec("gyro", N=1e-4, K=2e-6, upper_bounds=frozenset({"K"}),
                        origins=(("N", "gyro_x"), ("K", "gyro_y"))),
        accel=SensorSpec("accel", N=1e-3), rate_hz=100.0, source="a.json",
    )  # fmt: skip
    merged = merge_spec(base, {("gyro", "K"): 5e-7, ("accel", "B"): 1e-4}, rate_hz=200.0)
    assert merged.gyro.K == 5e-7 and merged.gyro.N == 1e-4 and merged.accel.B == 1e-4
    assert merged.gyro.upper_bounds == frozenset() and merged.gyro.origin("K") is None
    assert merged.gyro.origin("N") == "gyro_x"
    assert merged.rate_hz == 200.0 and merged.source == "a.json + command line"
    assert "gyro K, accel B from the command line" in merged.notes
    alone = merge_spec(None, {("gyro", "N"): 1e-4})
    assert alone.source == "command line" and alone.rate_hz is None and alone.notes == ()
    assert merge_spec(base, {}).rate_hz == 100.0
