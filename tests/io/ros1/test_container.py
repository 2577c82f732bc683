"""Tests of imuchar.io.ros1: the chunk-level ROS 1 bag reader and the bag writer.

Every bag is written here, with imuchar's writer (rosbags' Writer underneath), with rosbags'
Writer directly, or byte by byte in the layout of the C++ rosbag writer; payloads and times are
checked against rosbags' own raw reader on the same file.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag1 import Reader, Writer
from rosbags.typesys import Stores, get_typestore

from imuchar.errors import ImucharError, InputError, LogError, LogFormatError, LogNotFoundError
from imuchar.io.messages import IMU, VECTOR3_STAMPED, Container
from imuchar.io.ros1 import COMPRESSIONS, Compression, Ros1BagContainer, write_ros1_bag
from imuchar.records import ImuLog
from imuchar.simulate import NoiseModel, simulate

STORE = get_typestore(Stores.ROS1_NOETIC)
IMU_MD5 = "6a62c6daae103f4ff57a132d6f95cec2"
T0_S = 1.7e9
Message = tuple[str, int, bytes]


@pytest.fixture(scope="module")
def log() -> ImuLog:
    """2,000 samples at 200 Hz (10 s), with noise, starting at an epoch time."""
    return simulate(
        200.0,
        10.0,
        gyro=NoiseModel(random_walk=1e-3),
        accel=NoiseModel(random_walk=1e-2),
        seed=0,
        t0_s=T0_S,
    )


@pytest.fixture(scope="module")
def bags(log: ImuLog, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One /imu/data bag per compression, in chunks of about 20 kB (about 25 chunks)."""
    folder = tmp_path_factory.mktemp("bags")
    return {
        c: write_ros1_bag(log, folder / f"{c}.bag", compression=c, chunk_bytes=20_000)
        for c in COMPRESSIONS
    }


def ours(path: Path, topics: list[str] | None = None) -> tuple[list[Message], Ros1BagContainer]:
    bag = Ros1BagContainer(path)
    names = topics if topics is not None else [t.topic for t in bag.topics()]
    found = [
        (b.topic, int(b.log_time_ns[i]), b.message(i))
        for b in bag.batches(names)
        for i in range(len(b))
    ]
    return found, bag


def theirs(path: Path, topics: list[str] | None = None) -> list[Message]:
    with Reader(path) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        return [(c.topic, t, bytes(d)) for c, t, d in reader.messages(connections=conns)]


def by_topic(messages: list[Message]) -> dict[str, list[Message]]:
    out: dict[str, list[Message]] = {}
    for m in messages:
        out.setdefault(m[0], []).append(m)
    return out


def header_fields(data: bytes, name: bytes) -> int:
    """Where the value of the first header field ``name`` starts in the file."""
    return data.index(name + b"=") + len(name) + 1


def chunk_positions(path: Path) -> list[int]:
    with Reader(path) as reader:
        return [c.pos for c in reader.chunk_infos]


def is_prefix(part: list[Message], whole: list[Message]) -> bool:
    return part == whole[: len(part)]


# --- round trips against rosbags -------------------------------------------------------------


@pytest.mark.parametrize("compression", ["none", "lz4", "bz2"])
@pytest.mark.parametrize("chunk_bytes", [1_000, 50_000, 1 << 20])
def test_payloads_and_times_equal_rosbags_raw_reader(
    log: ImuLog, tmp_path: Path, compression: Compression, chunk_bytes: int
) -> None:
    path = write_ros1_bag(log, tmp_path / "a.bag", compression=compression, chunk_bytes=chunk_bytes)
    found, bag = ours(path)
    expected = theirs(path)
    assert len(expected) == 2000
    assert found == expected
    assert bag.warnings == []
    batches = list(bag.batches(["/imu/data"]))
    assert len(batches) == len(chunk_positions(path))  # one batch per chunk
    assert all(b.buffer.dtype == np.uint8 and b.offsets.dtype == np.int64 for b in batches)
    assert [b.position for b in batches] == sorted(b.position for b in batches)


def test_topics_from_the_index(bags: dict[str, Path]) -> None:
    for path in bags.values():
        bag: Container = Ros1BagContainer(path)  # mypy checks the protocol
        assert isinstance(bag, Ros1BagContainer)
        (info,) = bag.topics()
        times = [t for _, t, _ in theirs(path)]
        assert (info.topic, info.msgtype, info.encoding) == ("/imu/data", IMU, "ros1")
        assert (info.count, info.first_ns, info.last_ns) == (2000, min(times), max(times))
        assert info.definition is not None and info.definition.startswith("std_msgs/Header header")
        assert bag.md5("/imu/data") == IMU_MD5
        assert bag.md5("/nothing") is None
        assert info.rate_hz == pytest.approx(200.0, rel=1e-6)
        assert bag.format == "ros1" and bag.size_bytes == path.stat().st_size


def test_written_messages_decode_to_the_log(bags: dict[str, Path], log: ImuLog) -> None:
    assert log.gyro is not None and log.accel is not None
    found, _ = ours(bags["lz4"])
    for i in (0, 1, 1234, 1999):
        _, time_ns, raw = found[i]
        msg: Any = STORE.deserialize_ros1(raw, IMU)
        stamp_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert stamp_ns == round(log.gyro.time_s[i] * 1e9)
        assert time_ns == stamp_ns + 1_000_000  # record time: the stamp plus 1 ms
        assert (msg.header.seq, msg.header.frame_id) == (i, "imu")
        assert msg.orientation_covariance[0] == -1.0
        gyro = msg.angular_velocity
        accel = msg.linear_acceleration
        assert [gyro.x, gyro.y, gyro.z] == log.gyro.data[i].tolist()
        assert [accel.x, accel.y, accel.z] == log.accel.data[i].tolist()


def test_one_of_several_topics(log: ImuLog, tmp_path: Path) -> None:
    path = write_ros1_bag(
        log,
        tmp_path / "v.bag",
        compression="lz4",
        gyro_topic="/gyro",
        accel_topic="/accel",
        chunk_bytes=8_000,
    )
    bag = Ros1BagContainer(path)
    assert {(t.topic, t.msgtype, t.count) for t in bag.topics()} == {
        ("/gyro", VECTOR3_STAMPED, 2000),
        ("/accel", VECTOR3_STAMPED, 2000),
    }
    only, _ = ours(path, ["/accel"])
    assert only == theirs(path, ["/accel"])
    both, _ = ours(path, ["/gyro", "/accel"])
    assert by_topic(both) == by_topic(theirs(path))
    assert list(bag.batches(["/absent"])) == []


def test_two_connections_on_one_topic_and_an_irregular_other_topic(tmp_path: Path) -> None:
    """Interleaved records of three sizes: the scan and the index path must agree with rosbags."""
    path = tmp_path / "mixed.bag"
    imu = bytes(315)
    with Writer(path) as writer:
        writer.chunk_threshold = 6_000
        a = writer.add_connection("/imu/data", IMU, typestore=STORE, callerid="/a")
        b = writer.add_connection("/imu/data", IMU, typestore=STORE, callerid="/b")
        text = writer.add_connection("/log", "std_msgs/msg/String", typestore=STORE)
        rng = np.random.default_rng(3)
        for i in range(600):
            t = int(T0_S * 1e9) + i * 5_000_000
            writer.write(a if i % 3 else b, t, imu[:-8] + struct.pack("<q", i))
            if rng.random() < 0.5:
                words = b"x" * int(rng.integers(0, 40))
                writer.write(text, t + 1, struct.pack("<I", len(words)) + words)
    found, bag = ours(path, ["/imu/data"])
    assert found == theirs(path, ["/imu/data"])
    assert [t.count for t in bag.topics() if t.topic == "/imu/data"] == [600]
    assert bag.warnings == []
    # the same without the index: the chunks are scanned record by record
    data = bytearray(path.read_bytes())
    at = header_fields(bytes(data), b"index_pos")
    data[at : at + 8] = bytes(8)
    blind = tmp_path / "blind.bag"
    blind.write_bytes(bytes(data))
    found_blind, bag_blind = ours(blind, ["/imu/data", "/log"])
    assert by_topic(found_blind) == by_topic(theirs(path))
    assert len(bag_blind.warnings) == 1 and "no index" in str(bag_blind.warnings[0])
    assert bag_blind.warnings[0].code == "damage.index_missing"


# --- a bag in the layout of the C++ writer ---------------------------------------------------


def _u32(value: int) -> bytes:
    return struct.pack("<I", value)


def _header(fields: dict[str, bytes]) -> bytes:
    """A record header with its fields sorted by name, as the C++ writer's std::map does."""
    body = b"".join(
        _u32(len(k) + 1 + len(v)) + k.encode() + b"=" + v for k, v in sorted(fields.items())
    )
    return _u32(len(body)) + body


def _record(data: bytes, **fields: bytes) -> bytes:
    return _header(fields) + _u32(len(data)) + data


def _time(ns: int) -> bytes:
    return struct.pack("<II", ns // 10**9, ns % 10**9)


def _cpp_bag(path: Path, messages: list[tuple[int, int, bytes]], per_chunk: int) -> None:
    """Connections 0 (/imu/data, Imu) and 1 (/text, String) in chunks of ``per_chunk`` messages.

    The index offset of the first message of connection 1 points at its connection record,
    as some writers do (rosbags' reader skips such records too).
    """
    conns = {
        0: ("/imu/data", "sensor_msgs/Imu", *STORE.generate_msgdef(IMU)),
        1: ("/text", "std_msgs/String", *STORE.generate_msgdef("std_msgs/msg/String")),
    }

    def connection(c: int) -> bytes:
        topic, kind, definition, digest = (x.encode() for x in conns[c])
        inner = {"topic": topic, "type": kind, "md5sum": digest, "message_definition": definition}
        return _record(_header(inner)[4:], op=b"\x07", conn=_u32(c), topic=topic)

    out, infos, seen = bytearray(b"#ROSBAG V2.0\n" + bytes(4096)), [], set()
    for start in range(0, len(messages), per_chunk):
        body, index = bytearray(), dict[int, list[bytes]]()
        part = messages[start : start + per_chunk]
        for c, t, payload in part:
            offset = len(body)
            if c not in seen:
                seen.add(c)
                body += connection(c)
                offset = offset if c == 1 else len(body)
            index.setdefault(c, []).append(_time(t) + _u32(offset))
            body += _record(payload, op=b"\x02", conn=_u32(c), time=_time(t))
        pos = len(out)
        out += _record(bytes(body), op=b"\x05", compression=b"none", size=_u32(len(body)))
        for c, entries in index.items():
            entry = b"".join(entries)
            out += _record(entry, op=b"\x04", ver=_u32(1), conn=_u32(c), count=_u32(len(entries)))
        counts = b"".join(_u32(c) + _u32(len(e)) for c, e in index.items())
        infos.append(
            _record(
                counts,
                op=b"\x06",
                ver=_u32(1),
                chunk_pos=struct.pack("<Q", pos),
                start_time=_time(part[0][1]),
                end_time=_time(part[-1][1]),
                count=_u32(len(index)),
            )
        )
    index_pos = struct.pack("<Q", len(out))
    out += b"".join(connection(c) for c in sorted(conns)) + b"".join(infos)
    head = _header(
        {
            "op": b"\x03",
            "index_pos": index_pos,
            "conn_count": _u32(2),
            "chunk_count": _u32(len(infos)),
        }
    )
    pad = 4096 - len(head) - 4
    out[13 : 13 + 4096] = head + _u32(pad) + b" " * pad
    path.write_bytes(bytes(out))


def test_bag_in_the_cpp_layout(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    messages = []
    for i in range(300):
        t = int(T0_S * 1e9) + i * 5_000_000
        messages.append((0, t, rng.bytes(315)))
        if i % 7 == 3:
            words = b"y" * int(rng.integers(0, 30))
            messages.append((1, t + 7, struct.pack("<I", len(words)) + words))
    path = tmp_path / "cpp.bag"
    _cpp_bag(path, messages, per_chunk=40)
    for topics in (["/imu/data"], ["/text"], ["/imu/data", "/text"]):
        found, bag = ours(path, topics)
        assert by_topic(found) == by_topic(theirs(path, topics))
        assert bag.warnings == []
    assert {t.topic: t.msgtype for t in bag.topics()} == {
        "/imu/data": IMU,
        "/text": "std_msgs/msg/String",
    }
    assert bag.md5("/imu/data") == IMU_MD5


# --- damaged files ---------------------------------------------------------------------------


@pytest.mark.parametrize("compression", ["none", "lz4", "bz2"])
@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.9])
def test_cut_short_gives_the_intact_prefix(
    bags: dict[str, Path], tmp_path: Path, compression: str, fraction: float
) -> None:
    path = bags[compression]
    data = path.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: int(len(data) * fraction)])
    whole = theirs(path)
    found, bag = ours(cut)
    assert is_prefix(found, whole)
    intact = sum(p < len(data) * fraction - 25_000 for p in chunk_positions(path)) - 1
    assert len(found) >= intact * 2000 // len(chunk_positions(path))  # every whole chunk
    assert len(found) < len(whole)
    assert bag.warnings and "cut short" in str(bag.warnings[0])
    assert bag.warnings[0].code == "damage.truncated"
    assert "messages lost after" in str(bag.warnings[-1])
    assert bag.topics()[0].count == len(found)


@pytest.mark.parametrize("compression", ["none", "lz4"])
def test_many_cut_points(bags: dict[str, Path], tmp_path: Path, compression: str) -> None:
    path = bags[compression]
    data = path.read_bytes()
    whole = theirs(path)
    rng = np.random.default_rng(6)
    cuts = [*np.linspace(14, len(data) - 1, 25).astype(int), *rng.integers(14, len(data), 25)]
    for cut_at in cuts:
        cut = tmp_path / "cut.bag"
        cut.write_bytes(data[:cut_at])
        try:
            found, _ = ours(cut)
        except ImucharError:
            assert cut_at < 30_000  # only when nothing at all is readable
            continue
        assert is_prefix(found, whole)


def test_cut_inside_the_index_or_a_chunk_header(bags: dict[str, Path], tmp_path: Path) -> None:
    path = bags["lz4"]
    data = path.read_bytes()
    whole = theirs(path)
    index_pos = struct.unpack_from("<Q", data, header_fields(data, b"index_pos"))[0]
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: index_pos + 150])  # inside the index: every chunk is there
    found, bag = ours(cut)
    assert found == whole
    assert len(bag.warnings) == 1 and "index is damaged or cut" in str(bag.warnings[0])
    third = chunk_positions(path)[2]
    cut.write_bytes(data[: third + 20])  # inside the header of the third chunk
    found, bag = ours(cut)
    first_two = [m for m in whole if m[1] <= max(t for _, t, _ in found)]
    assert found == first_two and len(found) > 100
    texts = [str(w) for w in bag.warnings]
    assert any("ends inside a record" in w for w in texts)
    assert any("messages lost after" in w for w in texts)


def test_bag_without_index(bags: dict[str, Path], tmp_path: Path) -> None:
    for compression in ("none", "bz2"):
        path = bags[compression]
        data = bytearray(path.read_bytes())
        index_pos = struct.unpack_from("<Q", data, header_fields(bytes(data), b"index_pos"))[0]
        at = header_fields(bytes(data), b"index_pos")
        data[at : at + 8] = bytes(8)  # never closed: index_pos 0, never reindexed
        blind = tmp_path / "blind.bag"
        blind.write_bytes(bytes(data))
        found, bag = ours(blind)
        assert found == theirs(path)
        assert bag.topics()[0].count == 2000
        assert len(bag.warnings) == 1 and "no index" in str(bag.warnings[0])
        blind.write_bytes(bytes(data[:index_pos]))  # and without the index records at all
        found, bag = ours(blind)
        assert found == theirs(path)


@pytest.mark.parametrize("compression", ["none", "lz4"])
def test_flipped_chunk_header(bags: dict[str, Path], tmp_path: Path, compression: str) -> None:
    path = bags[compression]
    data = bytearray(path.read_bytes())
    whole = theirs(path)
    positions = chunk_positions(path)
    with Reader(path) as reader:
        info = reader.chunk_infos[5]
    lost = sum(info.connection_counts.values())
    kept = [m for m in whole if not info.start_time <= m[1] < info.end_time]
    data[positions[5] + 6] ^= 0xFF  # a field length inside the chunk header
    flipped = tmp_path / "flip.bag"
    flipped.write_bytes(bytes(data))
    found, bag = ours(flipped)
    assert found == kept
    assert len(bag.warnings) == 1
    assert f"chunk at byte {positions[5]} is damaged" in str(bag.warnings[0])
    assert f"{lost} of its {lost} messages of /imu/data lost between" in str(bag.warnings[0])
    assert bag.warnings[0].code == "damage.chunk" and bag.warnings[0].fields["at"] == positions[5]
    # without the index, the sequential parse finds the next chunk after the damage
    at = header_fields(bytes(data), b"index_pos")
    data[at : at + 8] = bytes(8)
    flipped.write_bytes(bytes(data))
    found, bag = ours(flipped)
    assert found == kept
    assert any(f"bytes {positions[5]}-{positions[6]} skipped" in str(w) for w in bag.warnings)


@pytest.mark.parametrize("compression", ["none", "lz4"])
def test_damaged_chunk_length_without_index(
    bags: dict[str, Path], tmp_path: Path, compression: str
) -> None:
    """A wrong data length: the chunk's bytes are taken up to the next chunk found."""
    path = bags[compression]
    data = bytearray(path.read_bytes())
    at = header_fields(bytes(data), b"index_pos")
    data[at : at + 8] = bytes(8)
    pos = chunk_positions(path)[4]
    length_at = pos + 4 + struct.unpack_from("<I", data, pos)[0]
    damaged = tmp_path / "damaged.bag"
    for length in (100, 0x7FFF_FFFF, struct.unpack_from("<I", data, length_at)[0] + 3000):
        data[length_at : length_at + 4] = struct.pack("<I", length)
        damaged.write_bytes(bytes(data))
        found, _ = ours(damaged)
        assert found == theirs(path)


def test_damaged_compressed_data_skips_that_chunk(bags: dict[str, Path], tmp_path: Path) -> None:
    path = bags["bz2"]
    data = bytearray(path.read_bytes())
    positions = chunk_positions(path)
    data[positions[3] + 200 : positions[3] + 264] = bytes(64)
    damaged = tmp_path / "damaged.bag"
    damaged.write_bytes(bytes(data))
    found, bag = ours(damaged)
    whole = theirs(path)
    assert set(found) < set(whole) and len(found) >= len(whole) - 2 * 2000 // len(positions)
    assert len(bag.warnings) == 1 and "bz2 data does not decompress" in str(bag.warnings[0])


def test_random_damage_raises_only_imuchar_errors(bags: dict[str, Path], tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    case = tmp_path / "case.bag"
    for compression, path in bags.items():
        data = path.read_bytes()
        for i in range(30 if compression != "bz2" else 8):
            blob = bytearray(data)
            at = int(rng.integers(0, len(blob)))
            blob[at : at + int(rng.integers(1, 64))] = rng.bytes(64)[: len(blob[at : at + 64])]
            if i % 2:
                blob = blob[: int(rng.integers(at, len(blob) + 1))]
            case.write_bytes(bytes(blob))
            try:
                ours(case)
            except ImucharError:
                pass


def test_nothing_readable(bags: dict[str, Path], tmp_path: Path) -> None:
    path = bags["lz4"]
    data = bytearray(path.read_bytes())
    for pos in chunk_positions(path):
        data[pos + 6] ^= 0xFF
    broken = tmp_path / "broken.bag"
    broken.write_bytes(bytes(data))
    with pytest.raises(LogError, match=r"broken\.bag: none of the 2000 messages of /imu/data"):
        ours(broken)
    broken.write_bytes(data[:4200])  # a bag header, then nothing
    with pytest.raises(LogError, match=r"broken\.bag: a ROS 1 bag of which nothing is readable"):
        Ros1BagContainer(broken).topics()


def test_not_a_bag(tmp_path: Path) -> None:
    path = tmp_path / "x.bag"
    path.write_bytes(np.random.default_rng(8).bytes(5000))
    with pytest.raises(LogFormatError, match=r"x\.bag: not a ROS 1 bag"):
        Ros1BagContainer(path)
    path.write_bytes(b"#ROSBAG V1.2\n" + bytes(100))
    with pytest.raises(LogFormatError, match=r"x\.bag: a ROS bag of version 1\.2"):
        Ros1BagContainer(path)
    path.write_bytes(b"")
    with pytest.raises(LogError, match=r"x\.bag: the file is empty"):
        Ros1BagContainer(path)
    with pytest.raises(LogNotFoundError, match="no such file"):
        Ros1BagContainer(tmp_path / "absent.bag")


# --- the writer ------------------------------------------------------------------------------


def test_writer_refuses_what_does_not_fit(log: ImuLog, tmp_path: Path) -> None:
    out = tmp_path / "w.bag"
    with pytest.raises(InputError, match="compression"):
        write_ros1_bag(log, out, compression="zstd")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="both gyro_topic and accel_topic"):
        write_ros1_bag(log, out, gyro_topic="/g")
    shifted = simulate(100.0, 1.0, gyro=NoiseModel(random_walk=1e-3), seed=1, t0_s=-5.0)
    with pytest.raises(InputError, match="do not fit ROS 1 time"):
        write_ros1_bag(shifted, out)
    assert not out.exists()


def test_writer_overwrites_atomically_and_keeps_rates_apart(log: ImuLog, tmp_path: Path) -> None:
    out = tmp_path / "w.bag"
    out.write_bytes(b"old")
    write_ros1_bag(log, out)
    assert Ros1BagContainer(out).topics()[0].count == 2000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.bag"]
    gyro_only = simulate(400.0, 1.0, gyro=NoiseModel(random_walk=1e-3), seed=2, t0_s=T0_S)
    write_ros1_bag(gyro_only, out, compression="bz2")
    found, _ = ours(out)
    msg: Any = STORE.deserialize_ros1(found[0][2], IMU)
    assert msg.linear_acceleration_covariance[0] == -1.0  # no accelerometer in the log
    assert len(found) == 400
