"""Message logs through read_log: topic choice, time, separate sensors, same Allan result."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from imuchar.analysis import analyse_log
from imuchar.cli.main import cli
from imuchar.errors import InputError, LogError
from imuchar.io import ReadOptions, read_log, write_log
from imuchar.records import ImuLog, SensorSeries
from imuchar.simulate import NoiseModel, simulate

GYRO = NoiseModel(random_walk=1e-3, bias=(0.01, -0.02, 0.03))
ACCEL = NoiseModel(random_walk=1e-2)


def _log(rate: float = 100.0, seconds: float = 60.0, seed: int = 0) -> ImuLog:
    return simulate(rate, seconds, gyro=GYRO, accel=ACCEL, seed=seed, t0_s=1.7e9)


def _retimed(log: ImuLog, time_s: np.ndarray) -> ImuLog:
    def move(s: SensorSeries | None) -> SensorSeries | None:
        return None if s is None else dataclasses.replace(s, time_s=time_s)

    return dataclasses.replace(log, gyro=move(log.gyro), accel=move(log.accel))


def test_mcap_round_trip_is_exact(tmp_path: Path) -> None:
    log = _log()
    path = write_log(log, tmp_path / "a.mcap")
    back = read_log(path)
    assert back.source.format == "mcap" and back.source.topic == "/imu/data"
    assert back.source.time_source == "header"
    assert back.gyro is not None and back.accel is not None and log.gyro is not None
    np.testing.assert_array_equal(back.gyro.data, log.gyro.data)
    np.testing.assert_array_equal(back.accel.data, log.accel.data)  # type: ignore[union-attr]
    np.testing.assert_allclose(back.gyro.time_s, log.gyro.time_s, rtol=0, atol=1e-6)
    # Epoch stamps in float64 s are 0.24 us apart: the refined period is still right.
    assert back.gyro.timing.rate_hz == pytest.approx(100.0, rel=1e-8)
    via_log_time = read_log(path, ReadOptions(time="log"))
    assert via_log_time.source.time_source == "log"
    assert via_log_time.gyro is not None
    np.testing.assert_allclose(via_log_time.gyro.time_s - back.gyro.time_s, 1e-3, atol=1e-6)


def test_same_allan_result_through_every_table_and_mcap(tmp_path: Path) -> None:
    log = _log(seconds=120.0)
    results = {}
    for name, fmt, opts in (
        ("a.parquet", None, {}),
        ("a.csv", None, {}),
        ("a.mcap", None, {}),
        ("b.mcap", None, {"encoding": "ros1", "compression": "lz4"}),
        ("a.bag", None, {}),
        ("b.bag", None, {"compression": "bz2"}),
        ("ros2_sqlite", "ros2", {"storage": "sqlite3"}),
        ("ros2_mcap", "ros2", {"storage": "mcap"}),
    ):
        path = write_log(log, tmp_path / name, format=fmt, **opts)
        back = read_log(path)
        assert back.source.format == (fmt or back.source.format)
        results[name] = analyse_log(back)
    ref = results["a.parquet"]
    for name, result in results.items():
        for a, b in zip(ref.channels, result.channels, strict=True):
            # CSV keeps 10 significant digits; the others differ only in how the period is
            # rounded (float s against integer ns stamps), which moves the last bit.
            rtol = 1e-8 if name.endswith(".csv") else 1e-13
            np.testing.assert_allclose(b.curve.deviation, a.curve.deviation, rtol=rtol)
            np.testing.assert_allclose(b.curve.upper, a.curve.upper, rtol=rtol)


def test_separate_gyro_and_accel_topics_at_different_rates(tmp_path: Path) -> None:
    fast, slow = _log(rate=200.0, seed=1), _log(rate=50.0, seed=2)
    mixed = dataclasses.replace(fast, accel=slow.accel)
    path = write_log(mixed, tmp_path / "rs.mcap", gyro_topic="/gyro", accel_topic="/accel")
    with pytest.raises(InputError, match="geometry_msgs/Vector3Stamped") as info:
        read_log(path)
    assert "pass gyro_topic=NAME and/or accel_topic=NAME" in str(info.value)
    said = CliRunner().invoke(cli, ["allan", str(path)]).output
    assert "pass --gyro-topic NAME and/or --accel-topic NAME" in said
    back = read_log(path, ReadOptions(gyro_topic="/gyro", accel_topic="/accel"))
    assert back.gyro is not None and back.accel is not None
    assert back.gyro.timing.rate_hz == pytest.approx(200.0, rel=1e-8)
    assert back.accel.timing.rate_hz == pytest.approx(50.0, rel=1e-8)
    np.testing.assert_array_equal(back.accel.data, slow.accel.data)  # type: ignore[union-attr]
    assert back.source.topic == "gyro=/gyro, accel=/accel"
    only_gyro = read_log(path, ReadOptions(gyro_topic="/gyro"))
    assert only_gyro.accel is None


def test_topic_choice_lists_candidates(tmp_path: Path) -> None:
    log = _log(seconds=10.0)
    path = write_log(log, tmp_path / "two.mcap", gyro_topic="/g", accel_topic="/a")
    with pytest.raises(InputError, match="no topic '/nope'"):
        read_log(path, ReadOptions(gyro_topic="/nope"))
    with pytest.raises(InputError, match="needs sensor_msgs/msg/Imu"):
        read_log(path, ReadOptions(topic="/g"))
    with pytest.raises(InputError, match=r"topic reads one .*; with gyro_topic or accel_topic"):
        read_log(path, ReadOptions(topic="/g", gyro_topic="/g"))
    with pytest.raises(InputError, match="time_column applies to CSV and Parquet"):
        read_log(path, ReadOptions(gyro_topic="/g", accel_topic="/a", time_column="t"))


@pytest.mark.parametrize("suffix", [".mcap", ".bag"])
def test_a_driver_that_logs_deg_s_and_g_is_converted_on_request(
    tmp_path: Path, suffix: str
) -> None:
    """Messages that hold deg/s and g (against the ROS convention), read with --gyro-unit
    deg/s and --accel-unit g, come back in SI: the scale is pi/180 and 9.80665."""
    log = _log(seconds=5.0)
    assert log.gyro is not None and log.accel is not None
    path = write_log(log, tmp_path / f"raw{suffix}")
    back = read_log(path, ReadOptions(gyro_unit="deg/s", accel_unit="g"))
    assert back.gyro is not None and back.accel is not None
    np.testing.assert_allclose(back.gyro.data, log.gyro.data * np.pi / 180.0, rtol=1e-15)
    np.testing.assert_allclose(back.accel.data, log.accel.data * 9.80665, rtol=1e-15)
    milli = read_log(path, ReadOptions(gyro_unit="mrad/s", gyro_scale=2.0, accel_unit="mg"))
    assert milli.gyro is not None and milli.accel is not None
    np.testing.assert_allclose(milli.gyro.data, log.gyro.data * 2e-3, rtol=1e-15)
    np.testing.assert_allclose(milli.accel.data, log.accel.data * 9.80665e-3, rtol=1e-15)
    with pytest.raises(InputError, match=r"gyro_unit='m/s' is not an angular rate"):
        read_log(path, ReadOptions(gyro_unit="m/s"))
    with pytest.raises(InputError, match=r"accel_scale must be a finite number other than 0"):
        read_log(path, ReadOptions(accel_scale=0.0))


def test_messy_stamps_are_sorted_deduplicated_and_gaps_found(tmp_path: Path) -> None:
    log = _log(seconds=20.0)
    assert log.gyro is not None
    t = log.gyro.time_s.copy()
    t[100], t[101] = t[101], t[100]  # one pair out of order
    t[200] = t[199]  # a duplicate
    t[1000:] += 0.5  # a gap of 0.5 s (49 samples missing)
    path = write_log(_retimed(log, t), tmp_path / "messy.mcap")
    back = read_log(path)
    assert back.gyro is not None
    tm = back.gyro.timing
    assert tm.n_out_of_order == 1 and tm.n_duplicates == 1
    assert len(tm.gaps) == 1 and tm.gaps[0].missing == 50  # 0.51 s between two samples
    assert np.all(np.diff(back.gyro.time_s) > 0)
    texts = [str(w) for w in back.warnings]
    assert any("gap" in w for w in texts) and any("sorted" in w for w in texts)
    result = CliRunner().invoke(cli, ["info", str(path)])
    assert result.exit_code == 0, result.output
    assert "1 out of order, 1 duplicated, 1 gap(s)" in result.stdout
    assert "gap of 0.51 s" in result.stdout


def test_cli_allan_and_info_on_mcap(tmp_path: Path) -> None:
    path = write_log(_log(seconds=60.0), tmp_path / "a.mcap")
    result = CliRunner().invoke(cli, ["allan", str(path)])
    assert result.exit_code == 0, result.output
    assert "mcap, 6000 samples at 100 Hz" in result.stdout
    result = CliRunner().invoke(cli, ["info", str(path)])
    assert result.exit_code == 0
    assert "/imu/data" in result.stdout and "sensor_msgs/msg/Imu" in result.stdout
    result = CliRunner().invoke(cli, ["allan", str(path), "--topic", "/missing"])
    assert result.exit_code == 1 and "no topic '/missing'" in result.stderr


def test_a_cut_log_is_read_as_far_as_it_goes_with_a_warning(tmp_path: Path) -> None:
    path = write_log(_log(seconds=120.0), tmp_path / "cut.mcap", chunk_size=1 << 16)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    out = tmp_path / "cut.json"
    result = CliRunner().invoke(cli, ["allan", str(path), "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "imuchar: warning:" in result.stderr and "lost" in result.stderr
    import json

    doc = json.loads(out.read_text())
    assert 4000 < doc["source"]["samples"] < 8000


def _unstamped_imu(store: Any, rng: np.random.Generator) -> bytes:
    """A CDR sensor_msgs/Imu whose header.stamp is zero (as some drivers leave it)."""
    types = store.types
    vec = types["geometry_msgs/msg/Vector3"]
    msg = types["sensor_msgs/msg/Imu"](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="imu"
        ),
        orientation=types["geometry_msgs/msg/Quaternion"](0.0, 0.0, 0.0, 1.0),
        orientation_covariance=np.zeros(9),
        angular_velocity=vec(*rng.normal(0, 1e-3, 3)),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=vec(*rng.normal(0, 1e-2, 3)),
        linear_acceleration_covariance=np.zeros(9),
    )
    return bytes(store.serialize_cdr(msg, "sensor_msgs/msg/Imu"))


def test_header_stamps_all_zero_fall_back_to_log_time(tmp_path: Path) -> None:
    """Some drivers never fill header.stamp: imuchar says so and uses the receive time."""
    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    definition, _ = store.generate_msgdef("sensor_msgs/msg/Imu", ros_version=2)
    rng = np.random.default_rng(8)
    path = tmp_path / "zero.mcap"
    with path.open("wb") as out:
        writer = Writer(out)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("sensor_msgs/msg/Imu", "ros2msg", definition.encode())
        channel = writer.register_channel("/imu", "cdr", schema)
        for k in range(2000):
            t = 1_700_000_000_000_000_000 + k * 5_000_000  # 200 Hz receive times
            data = _unstamped_imu(store, rng)
            writer.add_message(channel, log_time=t, data=data, publish_time=t)
        writer.finish()
    log = read_log(path)
    assert log.source.time_source == "log"
    assert any("every header.stamp is zero" in str(w) for w in log.warnings)
    assert [w.fields["topic"] for w in log.warnings if w.code == "read.stamps_zero"] == ["/imu"]
    assert log.gyro is not None and log.gyro.timing.rate_hz == pytest.approx(200.0)


@pytest.mark.parametrize("suffix", [".mcap", ".bag"])
def test_nan_messages_are_dropped_as_missing_samples(tmp_path: Path, suffix: str) -> None:
    log = _log(seconds=20.0)
    assert log.gyro is not None
    data = log.gyro.data.copy()
    data[300:310, 1] = np.nan
    data[900, 2] = np.inf
    broken = dataclasses.replace(log, gyro=dataclasses.replace(log.gyro, data=data))
    back = read_log(write_log(broken, tmp_path / f"nan{suffix}"))
    assert back.gyro is not None and back.gyro.data.shape == (2000 - 11, 3)
    assert np.isfinite(back.gyro.data).all()
    text = " ".join(str(w) for w in back.warnings)
    assert "read.nonfinite_dropped" in [w.code for w in back.warnings]
    assert "dropped 11 messages with NaN or Inf values (the first is message 300)" in text
    gaps = back.gyro.timing.gaps
    assert [g.index for g in gaps] == [300] and gaps[0].missing == 10


def test_the_time_hint_names_the_option_as_the_caller_spells_it(tmp_path: Path) -> None:
    """Stamps that never advance: the library says time='header', the CLI --time header."""
    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    definition, _ = store.generate_msgdef("sensor_msgs/msg/Imu", ros_version=2)
    rng = np.random.default_rng(11)
    path = tmp_path / "frozen.mcap"
    with path.open("wb") as out:
        writer = Writer(out)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("sensor_msgs/msg/Imu", "ros2msg", definition.encode())
        channel = writer.register_channel("/imu", "cdr", schema)
        for _ in range(100):
            t = 1_700_000_000_000_000_000  # every receive time the same
            writer.add_message(channel, log_time=t, data=_unstamped_imu(store, rng), publish_time=t)
        writer.finish()
    with pytest.raises(LogError, match="time never advances") as info:
        read_log(path, ReadOptions(time="log"))
    assert str(info.value).endswith("; try time='header' (the sensor's stamps)")
    said = CliRunner().invoke(cli, ["allan", str(path), "--time", "log"]).output
    assert "; try --time header (the sensor's stamps)" in said


def test_sqlite3_bag_with_zero_header_stamps_is_read_again_with_its_log_times(
    tmp_path: Path,
) -> None:
    """A ROS 2 sqlite3 bag is first read without its timestamp column (which only the header
    fallback needs); all-zero header stamps make it read again with the log times, once."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    rng = np.random.default_rng(9)
    path = tmp_path / "zero_ros2"
    with Writer(path, version=8) as writer:
        conn = writer.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=store)
        for k in range(3000):
            t = 1_700_000_000_000_000_000 + k * 4_000_000  # 250 Hz receive times
            writer.write(conn, t, _unstamped_imu(store, rng))
    log = read_log(path)
    assert log.source.time_source == "log"
    assert [str(w) for w in log.warnings if w.code == "read.stamps_zero"] == [
        "/imu: every header.stamp is zero; using the log time instead"
    ]
    assert log.gyro is not None and log.gyro.timing.rate_hz == pytest.approx(250.0)
    assert log.gyro.data.shape == (3000, 3)
    direct = read_log(path, ReadOptions(time="log"))
    np.testing.assert_array_equal(direct.gyro.time_s, log.gyro.time_s)  # type: ignore[union-attr]


def test_the_read_again_with_log_times_keeps_what_opening_the_bag_said(tmp_path: Path) -> None:
    """The second read repeats the warnings of the first read, not those of the bag's folder
    (no metadata.yaml), which only opening it says."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    rng = np.random.default_rng(10)
    path = tmp_path / "zero_ros2"
    with Writer(path, version=8) as writer:
        conn = writer.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=store)
        for k in range(3000):
            t = 1_700_000_000_000_000_000 + k * 4_000_000
            writer.write(conn, t, _unstamped_imu(store, rng))
    (path / "metadata.yaml").unlink()
    log = read_log(path)
    assert log.source.time_source == "log"
    assert [w.code for w in log.warnings] == ["damage.metadata_missing", "read.stamps_zero"]


def test_sqlite3_batches_without_log_times_hold_the_same_messages(tmp_path: Path) -> None:
    from imuchar.io.ros2 import Ros2BagContainer

    path = write_log(_log(seconds=60.0), tmp_path / "b", format="ros2")
    container = Ros2BagContainer(path)
    with_times = list(container.batches(["/imu/data"]))
    without = list(container.batches(["/imu/data"], log_times=False))
    assert sum(len(b) for b in with_times) == sum(len(b) for b in without) > 0
    for a, b in zip(with_times, without, strict=True):
        assert a.buffer.tobytes() == b.buffer.tobytes()
        assert not b.log_time_ns.any() and a.log_time_ns.all()
