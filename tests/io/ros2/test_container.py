"""ROS 2 bag folders: reading (sqlite3 queried here, MCAP delegated) and writing with rosbags."""

from __future__ import annotations

import importlib.util
import shutil
import sqlite3
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.typesys import Stores, get_typestore
from ruamel.yaml import YAML

from imuchar.errors import InputError, LogError, LogFormatError, LogNotFoundError, OutputError
from imuchar.io.messages import IMU, VECTOR3_STAMPED, Container, RawBatch
from imuchar.io.ros2 import Ros2BagContainer, write_ros2_bag
from imuchar.records import ImuLog
from imuchar.simulate import NoiseModel, simulate
from tests.io.helpers import message

TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
HAS_MCAP = importlib.util.find_spec("imuchar.io.mcap") is not None
STORAGES = [
    "sqlite3",
    pytest.param(
        "mcap",
        marks=pytest.mark.skipif(not HAS_MCAP, reason="imuchar.io.mcap not written yet"),
    ),
]
SPLIT: dict[str, Any] = {"gyro_topic": "/imu/gyro", "accel_topic": "/imu/accel"}


def make_log(n: int = 400, rate_hz: float = 100.0, t0_s: float = 1.7e9, seed: int = 0) -> ImuLog:
    return simulate(
        rate_hz,
        n / rate_hz,
        gyro=NoiseModel(random_walk=1e-3),
        accel=NoiseModel(random_walk=1e-2),
        seed=seed,
        t0_s=t0_s,
    )


def raw_reference(bag: Path, topic: str) -> list[tuple[int, bytes]]:
    """(log time, bytes) of every message of ``topic``, by rosbags' raw reader."""
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [(t, bytes(d)) for _, t, d in reader.messages(connections)]


def collect(batches: Iterable[RawBatch]) -> dict[str, list[tuple[int, bytes]]]:
    got: dict[str, list[tuple[int, bytes]]] = {}
    for batch in batches:
        assert batch.log_time_ns.dtype == np.int64 and batch.buffer.dtype == np.uint8
        assert batch.offsets.dtype == np.int64 and batch.sizes.dtype == np.int64
        got.setdefault(batch.topic, []).extend(
            (int(batch.log_time_ns[i]), batch.message(i)) for i in range(len(batch))
        )
    return got


def with_extra_topic(tmp_path: Path, log: ImuLog, storage: str = "sqlite3") -> Path:
    """A bag with /imu/data and an unrelated std_msgs/String topic, interleaved."""
    bag = tmp_path / f"extra_{storage}"
    plain = write_ros2_bag(log, tmp_path / f"plain_{storage}", storage=storage)  # type: ignore[arg-type]
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    text = TYPESTORE.serialize_cdr(
        TYPESTORE.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"
    )
    with Writer(bag, version=9, storage_plugin=plugin) as writer:
        imu = writer.add_connection("/imu/data", IMU, typestore=TYPESTORE)
        other = writer.add_connection("/status", "std_msgs/msg/String", typestore=TYPESTORE)
        for k, (stamp, data) in enumerate(raw_reference(plain, "/imu/data")):
            if k % 3 == 0:
                writer.write(other, stamp - 1, text)
            writer.write(imu, stamp, data)
    return bag


def cut(bag: Path, size: int) -> None:
    """Cut the bag's .db3 to its first ``size`` bytes."""
    (db,) = bag.glob("*.db3")
    db.write_bytes(db.read_bytes()[:size])


# -- the writer ----------------------------------------------------------------------------
def test_payloads_are_rosbags_cdr_and_carry_the_samples(tmp_path: Path) -> None:
    log = make_log(50)
    bag = write_ros2_bag(log, tmp_path / "bag")
    assert log.gyro is not None and log.accel is not None
    messages = raw_reference(bag, "/imu/data")
    assert len(messages) == 50
    for i, (log_time, data) in enumerate(messages):
        msg: Any = TYPESTORE.deserialize_cdr(data, IMU)
        assert TYPESTORE.serialize_cdr(msg, IMU) == data
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        assert stamp == round(log.gyro.time_s[i] * 1e9)
        assert log_time == stamp + 1_000_000
        assert msg.header.frame_id == "imu"
        assert msg.orientation_covariance[0] == -1.0
        v, a = msg.angular_velocity, msg.linear_acceleration
        assert [v.x, v.y, v.z] == log.gyro.data[i].tolist()
        assert [a.x, a.y, a.z] == log.accel.data[i].tolist()


def test_split_topics_are_vector3_stamped(tmp_path: Path) -> None:
    log = make_log(30)
    bag = write_ros2_bag(log, tmp_path / "bag", **SPLIT)
    assert log.accel is not None
    for i, (_, data) in enumerate(raw_reference(bag, "/imu/accel")):
        msg: Any = TYPESTORE.deserialize_cdr(data, VECTOR3_STAMPED)
        assert TYPESTORE.serialize_cdr(msg, VECTOR3_STAMPED) == data
        assert [msg.vector.x, msg.vector.y, msg.vector.z] == log.accel.data[i].tolist()


def test_a_missing_sensor_is_marked_unknown(tmp_path: Path) -> None:
    log = simulate(100.0, 0.5, gyro=NoiseModel(random_walk=1e-3), seed=1)
    bag = write_ros2_bag(log, tmp_path / "bag", storage="sqlite3")
    msg: Any = TYPESTORE.deserialize_cdr(raw_reference(bag, "/imu/data")[0][1], IMU)
    assert msg.linear_acceleration_covariance[0] == -1.0 and msg.linear_acceleration.z == 0.0


def test_writer_refuses_an_existing_target_and_leaves_nothing(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    with pytest.raises(OutputError, match="exists") as info:
        write_ros2_bag(make_log(10), tmp_path / "bag")
    message(info)
    with pytest.raises(OutputError, match="does not exist"):
        write_ros2_bag(make_log(10), tmp_path / "no" / "bag")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]


def test_an_interrupted_write_leaves_no_folder(tmp_path: Path, monkeypatch: Any) -> None:
    calls = {"n": 0}
    original = Writer.write

    def interrupt(self: Writer, *args: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 20:
            raise KeyboardInterrupt
        original(self, *args)

    monkeypatch.setattr(Writer, "write", interrupt)
    with pytest.raises(KeyboardInterrupt):
        write_ros2_bag(make_log(100), tmp_path / "bag")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("options", "pattern"),
    [
        ({"storage": "bag"}, r"storage='bag': not a choice \(one of sqlite3, mcap\)"),
        ({"gyro_topic": "/g"}, "accel_topic"),
        ({"gyro_topic": "/g", "accel_topic": "/g"}, "the same"),
    ],
)
def test_writer_options_are_checked(tmp_path: Path, options: dict[str, Any], pattern: str) -> None:
    with pytest.raises(InputError, match=pattern) as info:
        write_ros2_bag(make_log(10), tmp_path / "bag", **options)
    message(info)
    assert list(tmp_path.iterdir()) == []


def test_writer_refuses_times_it_cannot_store(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="before 2038"):
        write_ros2_bag(make_log(10, t0_s=-1.0), tmp_path / "bag")
    gyro_only = simulate(100.0, 0.2, gyro=NoiseModel(random_walk=1e-3), seed=0)
    other = simulate(50.0, 0.2, accel=NoiseModel(random_walk=1e-3), seed=0)
    mixed = ImuLog(gyro_only.source, gyro_only.gyro, other.accel)
    with pytest.raises(InputError, match="different time axes"):
        write_ros2_bag(mixed, tmp_path / "bag")
    write_ros2_bag(mixed, tmp_path / "bag", **SPLIT)  # each sensor on its own time axis


# -- reading what the writer wrote ---------------------------------------------------------
@pytest.mark.parametrize("storage", STORAGES)
@pytest.mark.parametrize("split", [False, True])
def test_batches_equal_rosbags_raw_reader(tmp_path: Path, storage: str, split: bool) -> None:
    log = make_log(300)
    bag = write_ros2_bag(log, tmp_path / "bag", storage=storage, **(SPLIT if split else {}))  # type: ignore[arg-type]
    container: Container = Ros2BagContainer(bag, page_rows=64)
    topics = ["/imu/gyro", "/imu/accel"] if split else ["/imu/data"]
    for topic in topics:  # one topic asked for at a time, of several when split
        assert collect(container.batches([topic])) == {topic: raw_reference(bag, topic)}
    both = collect(container.batches(topics))
    assert both == {t: raw_reference(bag, t) for t in topics}
    infos = {t.topic: t for t in container.topics()}
    assert sorted(infos) == sorted(topics)
    for topic in topics:
        info = infos[topic]
        stamps = [t for t, _ in both[topic]]
        assert (info.count, info.first_ns, info.last_ns) == (300, stamps[0], stamps[-1])
        assert info.encoding == "cdr" and info.msgtype == (VECTOR3_STAMPED if split else IMU)
        assert info.definition and "float64 x" in info.definition
    assert container.format == "ros2" and container.warnings == []
    assert container.size_bytes == sum(
        f.stat().st_size for f in bag.iterdir() if f.suffix != ".yaml"
    )


@pytest.mark.parametrize("storage", STORAGES)
def test_only_the_topic_asked_for_is_read(tmp_path: Path, storage: str) -> None:
    bag = with_extra_topic(tmp_path, make_log(200), storage)
    container = Ros2BagContainer(bag, page_rows=50)
    assert {t.topic: t.count for t in container.topics()} == {"/imu/data": 200, "/status": 67}
    assert collect(container.batches(["/imu/data"])) == {
        "/imu/data": raw_reference(bag, "/imu/data")
    }
    assert collect(container.batches(["/nothing"])) == {}


def test_batches_of_a_page_share_its_buffer_and_positions_grow(tmp_path: Path) -> None:
    bag = with_extra_topic(tmp_path, make_log(200))
    container = Ros2BagContainer(bag, page_rows=40)
    batches = list(container.batches(["/imu/data", "/status"]))
    assert len(batches) > 2
    assert batches[0].buffer is batches[1].buffer and batches[0].topic != batches[1].topic
    positions = [b.position for b in batches]
    assert positions == sorted(positions) and 0 < positions[-1] <= container.size_bytes


def test_a_split_bag_is_read_file_by_file(tmp_path: Path) -> None:
    first, second = make_log(150, seed=1), make_log(120, t0_s=1.7e9 + 10.0, seed=2)
    parts = [write_ros2_bag(log, tmp_path / f"part{k}") for k, log in enumerate((first, second))]
    bag = tmp_path / "split"
    bag.mkdir()
    yaml = YAML(typ="safe")
    infos = [yaml.load((p / "metadata.yaml").read_text()) for p in parts]
    for k, part in enumerate(parts):
        shutil.move(part / f"part{k}.db3", bag / f"split_{k}.db3")
    meta = infos[0]
    info = meta["rosbag2_bagfile_information"]
    info["relative_file_paths"] = ["split_0.db3", "split_1.db3"]
    info["files"] = [dict(f["rosbag2_bagfile_information"]["files"][0], path=f"split_{k}.db3")
                     for k, f in enumerate(infos)]  # fmt: skip
    info["message_count"] = 270
    info["topics_with_message_count"][0]["message_count"] = 270
    with (bag / "metadata.yaml").open("w") as file:
        yaml.dump(meta, file)
    container = Ros2BagContainer(bag, page_rows=100)
    got = collect(container.batches(["/imu/data"]))["/imu/data"]
    assert got == raw_reference(bag, "/imu/data") and len(got) == 270
    (info,) = container.topics()
    assert (info.count, info.first_ns, info.last_ns) == (270, got[0][0], got[-1][0])


@pytest.mark.parametrize(
    "mode", [CompressionMode.FILE, CompressionMode.MESSAGE], ids=["file", "message"]
)
def test_zstd_compressed_bags(tmp_path: Path, mode: CompressionMode) -> None:
    plain = write_ros2_bag(make_log(100), tmp_path / "plain")
    bag = tmp_path / "zstd"
    writer = Writer(bag, version=9)
    writer.set_compression(mode, CompressionFormat.ZSTD)
    with writer:
        conn = writer.add_connection("/imu/data", IMU, typestore=TYPESTORE)
        for stamp, data in raw_reference(plain, "/imu/data"):
            writer.write(conn, stamp, data)
    container = Ros2BagContainer(bag, page_rows=30)
    assert collect(container.batches(["/imu/data"])) == {
        "/imu/data": raw_reference(plain, "/imu/data")
    }
    assert container.topics()[0].count == 100
    container.close()


# -- other ways in -------------------------------------------------------------------------
def test_the_metadata_file_or_a_lone_db3_can_be_given(tmp_path: Path) -> None:
    bag = write_ros2_bag(make_log(80), tmp_path / "bag")
    expected = {"/imu/data": raw_reference(bag, "/imu/data")}
    for target in (bag / "metadata.yaml", bag / "bag.db3"):
        container = Ros2BagContainer(target)
        assert collect(container.batches(["/imu/data"])) == expected
        assert container.topics()[0].count == 80 and container.warnings == []


def test_a_folder_without_metadata_is_read_from_its_db3(tmp_path: Path) -> None:
    bag = with_extra_topic(tmp_path, make_log(120))
    expected = raw_reference(bag, "/imu/data")
    (bag / "metadata.yaml").unlink()
    container = Ros2BagContainer(bag)
    assert "no metadata.yaml" in str(container.warnings[0])
    assert container.warnings[0].code == "damage.metadata_missing"
    counts = {t.topic: (t.count, t.msgtype) for t in container.topics()}
    assert counts == {"/imu/data": (120, IMU), "/status": (40, "std_msgs/msg/String")}
    assert collect(container.batches(["/imu/data"])) == {"/imu/data": expected}


def test_unreadable_metadata_falls_back_to_the_db3(tmp_path: Path) -> None:
    bag = write_ros2_bag(make_log(40), tmp_path / "bag")
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    container = Ros2BagContainer(bag)
    said = str(container.warnings[0])
    assert "not valid YAML" in said and "\n" not in said
    assert container.warnings[0].code == "damage.metadata"
    assert container.topics()[0].count == 40
    (bag / "bag.db3").unlink()
    with pytest.raises(LogError, match="not valid YAML") as info:
        Ros2BagContainer(bag)
    message(info)


def test_a_listed_file_that_is_missing(tmp_path: Path) -> None:
    bag = write_ros2_bag(make_log(40), tmp_path / "bag")
    (bag / "bag.db3").rename(bag / "elsewhere.db3")
    with pytest.raises(LogError, match=r"bag.db3") as info:
        Ros2BagContainer(bag)
    message(info)


def test_a_write_ahead_log_beside_the_db3_is_read_without_touching_the_bag(
    tmp_path: Path,
) -> None:
    bag = write_ros2_bag(make_log(100), tmp_path / "bag")
    (bag / "metadata.yaml").unlink()
    live = tmp_path / "live.db3"
    shutil.copy(bag / "bag.db3", live)
    con = sqlite3.connect(live)
    con.execute("PRAGMA journal_mode = WAL")
    con.execute("PRAGMA wal_autocheckpoint = 0")
    con.execute(
        "INSERT INTO messages (topic_id, timestamp, data) "
        "SELECT topic_id, timestamp + 10000000000, data FROM messages"
    )
    con.commit()
    shutil.copy(live, bag / "bag.db3")  # as a recorder that died leaves them
    shutil.copy(tmp_path / "live.db3-wal", bag / "bag.db3-wal")
    con.close()
    container = Ros2BagContainer(bag)
    assert container.topics()[0].count == 200
    assert len(collect(container.batches(["/imu/data"]))["/imu/data"]) == 200
    assert any("write-ahead log" in str(line) for line in container.warnings)
    assert "read.wal" in [line.code for line in container.warnings]
    assert sorted(p.name for p in bag.iterdir()) == ["bag.db3", "bag.db3-wal"]
    container.close()


# -- damage --------------------------------------------------------------------------------
@pytest.mark.parametrize("keep_metadata", [True, False])
@pytest.mark.parametrize("where", ["half", "page", "page+1000"])
def test_a_db3_cut_at_half_gives_its_prefix(
    tmp_path: Path, keep_metadata: bool, where: str
) -> None:
    bag = with_extra_topic(tmp_path, make_log(2000))
    expected = raw_reference(bag, "/imu/data")
    (db,) = bag.glob("*.db3")
    half = db.stat().st_size // 2
    page = half - half % 4096
    cut(bag, {"half": half, "page": page, "page+1000": page + 1000}[where])
    if not keep_metadata:
        (bag / "metadata.yaml").unlink()
    container = Ros2BagContainer(bag, page_rows=500)
    container.topics()
    got = collect(container.batches(["/imu/data"]))["/imu/data"]
    assert 0.3 * len(expected) < len(got) < 0.7 * len(expected)
    assert got == expected[: len(got)]
    text = " | ".join(str(w) for w in container.warnings)
    assert "cut short" in text and "malformed" in text and "the rest of the file is lost" in text
    if keep_metadata:
        assert f"read {len(got)} of the 2000 messages" in text
    else:
        assert "unknown without metadata.yaml" in text
    assert all("\n" not in str(line) for line in container.warnings)
    codes = {w.code for w in container.warnings}
    assert {"damage.truncated", "damage.file", "damage.messages_lost"} <= codes


@pytest.mark.skipif(not HAS_MCAP, reason="imuchar.io.mcap not written yet")
def test_an_mcap_cut_at_half_gives_its_prefix_through_the_delegate(tmp_path: Path) -> None:
    bag = write_ros2_bag(make_log(2000), tmp_path / "bag", storage="mcap")
    expected = raw_reference(bag, "/imu/data")
    mcap = bag / "bag.mcap"
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    container = Ros2BagContainer(bag)
    got = collect(container.batches(["/imu/data"]))["/imu/data"]
    assert 0 < len(got) < len(expected) and got == expected[: len(got)]
    texts = [str(line) for line in container.warnings]
    assert any("bag.mcap" in line for line in texts)
    assert any(f"read {len(got)} of the 2000 messages" in line for line in texts)


@pytest.mark.parametrize("keep_metadata", [True, False])
def test_a_db3_with_nothing_left_is_one_log_error(tmp_path: Path, keep_metadata: bool) -> None:
    bag = write_ros2_bag(make_log(2000), tmp_path / "bag")
    cut(bag, size=8192)
    if not keep_metadata:
        (bag / "metadata.yaml").unlink()
    with pytest.raises(LogError, match=r"bag.db3") as info:
        container = Ros2BagContainer(bag)
        container.topics()
        list(container.batches(["/imu/data"]))
    message(info)


def test_a_db3_that_is_not_a_database(tmp_path: Path) -> None:
    (tmp_path / "noise.db3").write_bytes(np.random.default_rng(0).bytes(20000))
    with pytest.raises(LogError, match=r"noise.db3") as info:
        Ros2BagContainer(tmp_path / "noise.db3").topics()
    message(info)
    other = tmp_path / "other.db3"
    other.write_bytes(b"")
    with sqlite3.connect(other) as con:
        con.execute("CREATE TABLE t (x)")
    con.close()
    with pytest.raises(LogFormatError, match="without the rosbag2 tables"):
        Ros2BagContainer(other).topics()


# -- not a bag -----------------------------------------------------------------------------
def test_an_empty_folder_is_not_a_bag(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match=r"not a ROS 2 bag.*metadata.yaml.*empty") as info:
        Ros2BagContainer(tmp_path)
    message(info)


def test_a_folder_of_other_files_is_not_a_bag(tmp_path: Path) -> None:
    for name in ("notes.txt", "data.csv", "a.parquet", "b.json", "c.bin"):
        (tmp_path / name).write_text("x")
    with pytest.raises(
        LogFormatError, match=r"it holds a.parquet, b.json, c.bin, data.csv and 1 more"
    ):
        Ros2BagContainer(tmp_path)
    with pytest.raises(LogFormatError, match="not a ROS 2 bag"):
        Ros2BagContainer(tmp_path / "notes.txt")


def test_the_parent_of_a_bag_names_the_bag(tmp_path: Path) -> None:
    write_ros2_bag(make_log(10), tmp_path / "bag")
    with pytest.raises(LogFormatError, match=r"pass .*bag"):
        Ros2BagContainer(tmp_path)


def test_a_missing_path(tmp_path: Path) -> None:
    with pytest.raises(LogNotFoundError):
        Ros2BagContainer(tmp_path / "nowhere")


def test_metadata_of_something_else(tmp_path: Path) -> None:
    (tmp_path / "metadata.yaml").write_text("name: not a bag\n")
    with pytest.raises(LogError, match="rosbag2_bagfile_information"):
        Ros2BagContainer(tmp_path)


# -- budgets (issue 21) --------------------------------------------------------------------
def test_a_query_past_its_step_budget_is_damage(tmp_path: Path, monkeypatch: Any) -> None:
    from imuchar.io.ros2 import sqlite

    bag = write_ros2_bag(make_log(2000), tmp_path / "bag")
    monkeypatch.setattr(sqlite, "MIN_STEPS", 1)
    monkeypatch.setattr(sqlite, "STEPS_PER_BYTE", 0)
    container = Ros2BagContainer(bag)
    with pytest.raises(LogError, match="steps, more than a rosbag2 file of this size can need"):
        collect(container.batches(["/imu/data"]))


@pytest.mark.parametrize("interrupt", [False, True], ids=["read", "ctrl-c"])
def test_a_file_compressed_bag_leaves_no_scratch(
    tmp_path: Path, monkeypatch: Any, interrupt: bool
) -> None:
    plain = write_ros2_bag(make_log(100), tmp_path / "plain")
    bag = tmp_path / "zstd"
    writer = Writer(bag, version=9)
    writer.set_compression(CompressionMode.FILE, CompressionFormat.ZSTD)
    with writer:
        conn = writer.add_connection("/imu/data", IMU, typestore=TYPESTORE)
        for stamp, data in raw_reference(plain, "/imu/data"):
            writer.write(conn, stamp, data)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr("tempfile.tempdir", str(scratch))
    container = Ros2BagContainer(bag, page_rows=30)
    batches = container.batches(["/imu/data"])
    next(batches)
    assert not list(scratch.iterdir())  # the copy has no name once sqlite holds it open
    if interrupt:
        with pytest.raises(KeyboardInterrupt):
            batches.throw(KeyboardInterrupt())
    else:
        collect(batches)
    container.close()
    assert not list(scratch.iterdir())
