"""McapContainer against mcap's own reader, on files from write_mcap and from mcap's writer."""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType, IndexType, Writer
from rosbags.typesys import Stores, get_typestore

import imuchar.io.mcap.walk as walk
from imuchar.errors import (
    ImucharError,
    InputError,
    LogError,
    LogFormatError,
    LogNotFoundError,
    OutputError,
)
from imuchar.io.mcap import MAGIC, Compression, McapContainer, write_mcap
from imuchar.io.messages import MessageEncoding
from imuchar.records import ImuLog, LogSource, SensorSeries
from imuchar.simulate import NoiseModel, simulate
from tests.io.helpers import message

Message = tuple[str, int, bytes]
T0_NS = 1_700_000_000_000_000_000


def _log(duration_s: float = 10.0, t0_s: float = 1_700_000_000.0) -> ImuLog:
    return simulate(
        200.0,
        duration_s,
        gyro=NoiseModel(random_walk=1e-3),
        accel=NoiseModel(random_walk=1e-2),
        seed=0,
        t0_s=t0_s,
    )


def _reference(path: Path, topics: list[str] | None = None, seeking: bool = True) -> list[Message]:
    """What mcap's own reader returns: (topic, log time, payload) in file order."""
    with path.open("rb") as file:
        reader = make_reader(file) if seeking else NonSeekingReader(file)
        return [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(topics=topics)]


def _ours(container: McapContainer, topics: list[str]) -> list[Message]:
    out: list[Message] = []
    for batch in container.batches(topics):
        assert batch.buffer.dtype == np.uint8 and batch.log_time_ns.dtype == np.int64
        assert batch.offsets.dtype == np.int64 and batch.sizes.dtype == np.int64
        assert 0 < batch.position <= container.size_bytes
        out.extend(
            (batch.topic, int(batch.log_time_ns[i]), batch.message(i)) for i in range(len(batch))
        )
    return out


def _mcap_file(
    path: Path,
    *,
    compression: CompressionType = CompressionType.ZSTD,
    chunk_size: int = 4096,
    index_types: IndexType = IndexType.ALL,
    use_chunking: bool = True,
    repeat: bool = True,
    n: int = 600,
    grouped: bool = False,
) -> Path:
    """Three channels written by mcap's writer: fixed-size /imu, random-size /other, json /third.

    ``grouped`` writes all /imu messages first, so that chunks hold one channel each.
    """
    rng = np.random.default_rng(7)
    with path.open("wb") as file:
        writer = Writer(
            file,
            chunk_size=chunk_size,
            compression=compression,
            index_types=index_types,
            use_chunking=use_chunking,
            repeat_channels=repeat,
            repeat_schemas=repeat,
        )
        writer.start(profile="ros2", library="test")
        imu_schema = writer.register_schema("sensor_msgs/msg/Imu", "ros2msg", b"# imu")
        text_schema = writer.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        imu = writer.register_channel("/imu", "cdr", imu_schema)
        other = writer.register_channel("/other", "cdr", text_schema)
        third = writer.register_channel("/third", "json", 0)
        order = (
            [(0, i) for i in range(n)] + [(1, i) for i in range(n)]
            if grouped
            else [(k, i) for i in range(n) for k in (0, 1)]
        )
        for kind, i in order:
            t = T0_NS + i * 5_000_000
            if kind == 0:
                writer.add_message(imu, t, rng.bytes(316), t, i)
            elif i % 3 == 0:
                writer.add_message(other, t + 1, rng.bytes(int(rng.integers(0, 200))), t + 1)
            elif i % 7 == 0:
                writer.add_message(third, t + 2, b'{"i": %d}' % i, t + 2)
        writer.finish()  # type: ignore[no-untyped-call]
    return path


def _chunk_offsets(path: Path) -> list[tuple[int, int]]:
    """(start, length) of each chunk record, from mcap's summary."""
    with path.open("rb") as file:
        summary = make_reader(file).get_summary()
    assert summary is not None
    return [(ci.chunk_start_offset, ci.chunk_length) for ci in summary.chunk_indexes]


def _summary_start(data: bytes) -> int:
    return int(struct.unpack_from("<Q", data, len(data) - 8 - 20)[0])


def _without_summary(data: bytes) -> bytes:
    """The same file with its summary dropped: data section, a footer saying none, magic."""
    footer = struct.pack("<BQQQI", 2, 20, 0, 0, 0)
    return data[: _summary_start(data)] + footer + MAGIC


def _is_prefix(got: list[Message], full: list[Message]) -> bool:
    return got == full[: len(got)]


def _is_subsequence(got: list[Message], full: list[Message]) -> bool:
    it: Iterator[Message] = iter(full)
    return all(any(g == f for f in it) for g in got)


# -- files written by write_mcap -----------------------------------------------------------


@pytest.mark.parametrize("chunk_size", [4096, 65536, 1 << 20])
@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
@pytest.mark.parametrize("encoding", ["cdr", "ros1"])
def test_write_mcap_read_back_as_mcap_reads_it(
    tmp_path: Path, encoding: MessageEncoding, compression: Compression, chunk_size: int
) -> None:
    log = _log(4.0)
    path = write_mcap(
        log,
        tmp_path / "imu.mcap",
        encoding=encoding,
        compression=compression,
        chunk_size=chunk_size,
    )
    container = McapContainer(path)
    assert _ours(container, ["/imu/data"]) == _reference(path)
    (info,) = container.topics()
    assert log.gyro is not None
    stamps = np.round(log.gyro.time_s * 1e9).astype(np.int64) + 1_000_000
    assert (info.topic, info.msgtype, info.encoding) == (
        "/imu/data",
        "sensor_msgs/msg/Imu",
        encoding,
    )
    assert (info.count, info.first_ns, info.last_ns) == (stamps.size, stamps[0], stamps[-1])
    assert info.rate_hz == pytest.approx(200.0)
    assert info.definition is not None and info.definition.startswith("std_msgs/Header header\n")
    assert container.warnings == []


@pytest.mark.parametrize("encoding", ["cdr", "ros1"])
def test_write_mcap_messages_and_schemas(tmp_path: Path, encoding: MessageEncoding) -> None:
    log = _log(1.0)
    path = write_mcap(log, tmp_path / "imu.mcap", encoding=encoding)
    ros1 = encoding == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    with path.open("rb") as file:
        reader = make_reader(file)
        assert reader.get_header().profile == ("ros1" if ros1 else "ros2")
        messages = list(reader.iter_messages())
    schema = messages[0][0]
    assert schema is not None
    assert (schema.name, schema.encoding) == (
        ("sensor_msgs/Imu", "ros1msg") if ros1 else ("sensor_msgs/msg/Imu", "ros2msg")
    )
    expected = store.generate_msgdef("sensor_msgs/msg/Imu", ros_version=1 if ros1 else 2)[0]
    assert schema.data.decode() == expected
    decode = store.deserialize_ros1 if ros1 else store.deserialize_cdr
    assert log.gyro is not None and log.accel is not None
    for i, (_, _, raw) in enumerate(messages):
        msg: Any = decode(raw.data, "sensor_msgs/msg/Imu")
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        assert stamp_ns == round(log.gyro.time_s[i] * 1e9)
        assert raw.log_time == stamp_ns + 1_000_000
        assert msg.header.frame_id == "imu" and msg.orientation_covariance[0] == -1.0
        av, la = msg.angular_velocity, msg.linear_acceleration
        assert [av.x, av.y, av.z] == log.gyro.data[i].tolist()
        assert [la.x, la.y, la.z] == log.accel.data[i].tolist()


def test_write_mcap_two_vector3_topics_read_one(tmp_path: Path) -> None:
    log = _log(2.0)
    path = write_mcap(log, tmp_path / "v.mcap", gyro_topic="/gyro", accel_topic="/accel")
    container = McapContainer(path)
    assert _ours(container, ["/accel"]) == _reference(path, ["/accel"])
    infos = {i.topic: i for i in container.topics()}
    assert infos["/gyro"].msgtype == infos["/accel"].msgtype == "geometry_msgs/msg/Vector3Stamped"
    assert infos["/gyro"].count == infos["/accel"].count == 400


def test_write_mcap_refuses_what_it_cannot_write(tmp_path: Path) -> None:
    log = _log(1.0)
    assert log.gyro is not None and log.accel is not None
    shifted = SensorSeries("accel", log.accel.time_s + 0.001, log.accel.data, log.accel.timing)
    split = ImuLog(LogSource("memory", "csv"), log.gyro, shifted)
    with pytest.raises(InputError, match="pass gyro_topic=NAME and accel_topic=NAME") as info:
        write_mcap(split, tmp_path / "a.mcap")
    message(info)
    with pytest.raises(InputError, match="accel_topic="):
        write_mcap(log, tmp_path / "a.mcap", gyro_topic="/gyro")
    with pytest.raises(InputError, match="compression"):
        write_mcap(log, tmp_path / "a.mcap", compression="bz2")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="epoch"):
        write_mcap(_log(1.0, t0_s=-5.0), tmp_path / "a.mcap")
    with pytest.raises(OutputError):
        write_mcap(log, tmp_path / "missing" / "a.mcap")
    assert not list(tmp_path.iterdir())


# -- files written by mcap's writer --------------------------------------------------------


@pytest.mark.parametrize("chunk_size", [512, 4096, 1 << 20])
@pytest.mark.parametrize(
    "compression", [CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE]
)
def test_mcap_writer_files_one_topic_of_three(
    tmp_path: Path, compression: CompressionType, chunk_size: int
) -> None:
    path = _mcap_file(tmp_path / "m.mcap", compression=compression, chunk_size=chunk_size)
    container = McapContainer(path)
    for topics in (["/imu"], ["/other"], ["/third", "/imu"]):
        got = _ours(container, topics)
        expected = _reference(path, topics)
        assert sorted(got, key=lambda m: m[1]) == expected  # per chunk, one batch per topic
    infos = {i.topic: i for i in container.topics()}
    everything = _reference(path)
    for topic, info in infos.items():
        times = [t for name, t, _ in everything if name == topic]
        assert (info.count, info.first_ns, info.last_ns) == (len(times), times[0], times[-1])
    assert infos["/third"].msgtype == "" and infos["/third"].encoding == "json"
    assert container.warnings == []


@pytest.mark.parametrize(
    "options",
    [
        {"index_types": IndexType.NONE},
        {"index_types": IndexType.CHUNK},
        {"use_chunking": False},
        {"repeat": False},
        {"grouped": True, "chunk_size": 2048},
    ],
    ids=["unindexed", "no-message-index", "unchunked", "no-repeated-channels", "one-per-chunk"],
)
def test_mcap_writer_variants(tmp_path: Path, options: dict[str, object]) -> None:
    path = _mcap_file(tmp_path / "m.mcap", **options)  # type: ignore[arg-type]
    expected = _reference(path, seeking=False)
    container = McapContainer(path)
    got = _ours(container, ["/imu", "/other", "/third"])
    assert sorted(got, key=lambda m: (m[1], m[0])) == sorted(expected, key=lambda m: (m[1], m[0]))
    assert _ours(container, ["/imu"]) == [m for m in expected if m[0] == "/imu"]
    counts = {i.topic: i.count for i in McapContainer(path).topics()}
    assert counts == {t: sum(m[0] == t for m in expected) for t in ("/imu", "/other", "/third")}
    assert container.warnings == []


def test_chunks_of_other_topics_are_not_decompressed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _mcap_file(tmp_path / "m.mcap", grouped=True, chunk_size=2048)
    calls = []
    original = walk.decompress

    def counting(*args: object) -> object:
        calls.append(args)
        return original(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(walk, "decompress", counting)
    assert _ours(McapContainer(path), ["/other"]) == _reference(path, ["/other"])
    assert 0 < len(calls) < len(_chunk_offsets(path)) / 4  # /imu fills the other chunks


def test_no_summary_section(tmp_path: Path) -> None:
    full = _mcap_file(tmp_path / "m.mcap")
    bare = tmp_path / "bare.mcap"
    bare.write_bytes(_without_summary(full.read_bytes()))
    container = McapContainer(bare)
    assert _ours(container, ["/imu"]) == _reference(full, ["/imu"])
    counts = {i.topic: i.count for i in container.topics()}
    assert counts == {i.topic: i.count for i in McapContainer(full).topics()}
    assert container.warnings == []


# -- damaged files -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Message]]:
    path = write_mcap(_log(), tmp_path_factory.mktemp("mcap") / "imu.mcap", chunk_size=8192)
    return path, [m for m in _reference(path)]


def _cut_points(path: Path) -> list[int]:
    data = path.read_bytes()
    size, chunks = len(data), _chunk_offsets(path)
    start, _ = chunks[len(chunks) // 2]
    return [
        *(int(size * f) for f in (0.1, 0.5, 0.9)),
        _summary_start(data) + 3,  # inside the summary
        size - 20,  # inside the footer
        start + 9 + 12,  # inside a chunk header
        start + 4,  # inside a chunk's record header
        chunks[1][0],  # between two records
        len(MAGIC) + 5,  # inside the header record
    ]


def test_cut_short_files_keep_the_intact_prefix(
    tmp_path: Path, written: tuple[Path, list[Message]]
) -> None:
    path, full = written
    chunks = _chunk_offsets(path)
    with path.open("rb") as file:
        summary = make_reader(file).get_summary()
    assert summary is not None
    spans = [(ci.message_start_time, ci.message_end_time) for ci in summary.chunk_indexes]
    for cut in _cut_points(path):
        short = tmp_path / f"cut{cut}.mcap"
        short.write_bytes(path.read_bytes()[:cut])
        container = McapContainer(short)
        try:
            got = _ours(container, ["/imu/data"])
        except LogError:
            assert cut < 200, cut  # only a file cut inside its header has nothing readable
            continue
        assert _is_prefix(got, full), cut
        (said,) = container.warnings
        warning = str(said)
        assert said.code in ("damage.truncated", "damage.tail_lost", "damage.no_footer")
        assert warning.startswith(f"{short.name}: the file ")
        assert "cut short" in warning or "ends inside" in warning, warning
        if cut >= _summary_start(path.read_bytes()):
            assert got == full and "all messages read" in warning
        whole = [(s, e) for (o, n), (s, e) in zip(chunks, spans, strict=True) if o + n <= cut]
        assert len(got) >= sum(1 for m in full if any(s <= m[1] <= e for s, e in whole)), cut
        (info,) = McapContainer(short).topics()
        assert info.count == len(got)


def test_file_ending_inside_a_chunk_says_how_much_was_lost(
    tmp_path: Path, written: tuple[Path, list[Message]]
) -> None:
    path, full = written
    start, length = _chunk_offsets(path)[10]
    short = tmp_path / "short.mcap"
    short.write_bytes(path.read_bytes()[: start + length // 2])
    container = McapContainer(short)
    got = _ours(container, ["/imu/data"])
    assert _is_prefix(got, full) and len(got) >= 10 * 20
    (said,) = container.warnings
    warning = str(said)
    assert said.code == "damage.truncated" and said.fields["at"] == start
    assert f"ends inside the chunk at byte {start}" in warning and "s were lost" in warning


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, bytes, list[Message]]:
    path = write_mcap(_log(2.0), tmp_path_factory.mktemp("small") / "imu.mcap", chunk_size=4096)
    return path, path.read_bytes(), _reference(path)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(fraction=st.floats(0.0, 1.0))
def test_any_cut_point_yields_a_prefix_or_an_imuchar_error(
    small: tuple[Path, bytes, list[Message]], fraction: float
) -> None:
    path, data, full = small
    short = path.with_name("short.mcap")
    short.write_bytes(data[: int(len(data) * fraction)])
    try:
        container = McapContainer(short)
        got = _ours(container, ["/imu/data"])
        container.topics()
    except ImucharError:
        return
    assert _is_prefix(got, full)


def test_a_flipped_byte_in_a_zstd_chunk_is_caught_by_its_crc(
    tmp_path: Path, written: tuple[Path, list[Message]]
) -> None:
    path, full = written
    start, length = _chunk_offsets(path)[5]
    data = bytearray(path.read_bytes())
    data[start + length // 2] ^= 0x01
    damaged = tmp_path / "flipped.mcap"
    damaged.write_bytes(bytes(data))
    container = McapContainer(damaged)
    got = _ours(container, ["/imu/data"])
    with path.open("rb") as file:
        summary = make_reader(file).get_summary()
    assert summary is not None
    lost = summary.chunk_indexes[5]
    kept = [m for m in full if not lost.message_start_time <= m[1] <= lost.message_end_time]
    assert got == kept and len(kept) < len(full)
    (said,) = container.warnings
    warning = str(said)
    assert said.code == "damage.chunk_crc" and said.fields["file"] == "flipped.mcap"
    assert warning.startswith(f"flipped.mcap: the chunk at byte {start} failed its CRC")
    assert f"skipped {len(full) - len(kept)} messages" in warning


@settings(max_examples=60, deadline=None, derandomize=True)
@given(at=st.floats(0.0, 1.0), value=st.integers(1, 255))
def test_any_flipped_byte_keeps_only_real_messages(
    small: tuple[Path, bytes, list[Message]], at: float, value: int
) -> None:
    path, data, full = small
    flipped = bytearray(data)
    flipped[int(at * (len(data) - 1))] ^= value
    damaged = path.with_name("flipped.mcap")
    damaged.write_bytes(bytes(flipped))
    try:
        got = _ours(McapContainer(damaged), ["/imu/data"])
    except ImucharError:
        return
    assert _is_subsequence(got, full)


@pytest.mark.parametrize("footer", [True, False], ids=["with-summary", "cut-short"])
def test_absurd_record_length_skips_to_the_next_chunk(
    tmp_path: Path, written: tuple[Path, list[Message]], footer: bool
) -> None:
    path, full = written
    data = bytearray(path.read_bytes())
    chunks = _chunk_offsets(path)
    start, _ = chunks[3]
    data[start + 1 : start + 9] = struct.pack("<Q", 1 << 60)
    damaged = tmp_path / "absurd.mcap"
    damaged.write_bytes(bytes(data if footer else data[: _summary_start(bytes(data))]))
    container = McapContainer(damaged)
    got = _ours(container, ["/imu/data"])
    assert _is_subsequence(got, full) and len(full) - 30 <= len(got) < len(full)
    texts = [str(w) for w in container.warnings]
    assert any(f"the record at byte {start} claims {1 << 60} bytes" in w for w in texts)
    assert any(f"skipped bytes {start}-{chunks[4][0]}" in w for w in texts)
    assert "damage.skipped" in [w.code for w in container.warnings]


def test_damaged_summary_is_read_linearly(
    tmp_path: Path, written: tuple[Path, list[Message]]
) -> None:
    path, full = written
    data = bytearray(path.read_bytes())
    data[_summary_start(bytes(data)) + 40] ^= 0xFF
    damaged = tmp_path / "summary.mcap"
    damaged.write_bytes(bytes(data))
    container = McapContainer(damaged)
    assert container.topics()[0].count == len(full)
    assert _ours(container, ["/imu/data"]) == full
    assert [str(w) for w in container.warnings] == [
        "summary.mcap: the summary section failed its CRC; read the file linearly instead"
    ]
    assert [w.code for w in container.warnings] == ["damage.summary_crc"]


@settings(max_examples=40, deadline=None, derandomize=True)
@given(at=st.floats(0.0, 1.0), value=st.integers(1, 255))
def test_any_flipped_byte_in_an_unchunked_file_ends(
    unchunked: tuple[Path, bytes, list[Message]], at: float, value: int
) -> None:
    path, data, full = unchunked
    flipped = bytearray(data)
    flipped[int(at * (len(data) - 1))] ^= value
    damaged = path.with_name("flipped.mcap")
    damaged.write_bytes(bytes(flipped))
    try:
        got = _ours(McapContainer(damaged), ["/imu", "/other"])
    except ImucharError:
        return
    assert len(got) <= len(full)  # no CRC outside chunks: bytes may change, not the count


@pytest.fixture(scope="module")
def unchunked(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, bytes, list[Message]]:
    path = _mcap_file(tmp_path_factory.mktemp("flat") / "flat.mcap", use_chunking=False, n=200)
    return path, path.read_bytes(), _reference(path, ["/imu", "/other"])


def test_too_short_top_level_message_is_skipped(
    tmp_path: Path, unchunked: tuple[Path, bytes, list[Message]]
) -> None:
    _, data, full = unchunked
    damaged = bytearray(data)
    at = data.index(b"\x05" + struct.pack("<Q", 22 + 316), 200)  # an /imu message record
    damaged[at + 1 : at + 9] = struct.pack("<Q", 5)
    short = tmp_path / "short.mcap"
    short.write_bytes(bytes(damaged))
    container = McapContainer(short)
    got = _ours(container, ["/imu"])
    expected = [m for m in full if m[0] == "/imu"]
    assert got == expected[1:]  # the damaged one is the first
    assert _ours(container, ["/other"]) == [m for m in full if m[0] == "/other"]
    (said,) = container.warnings
    assert said.code == "damage.skipped"
    assert str(said).startswith(f"short.mcap: the message at byte {at} is 5 bytes, too short")


def test_top_level_messages_cut_short(tmp_path: Path) -> None:
    path = _mcap_file(tmp_path / "flat.mcap", use_chunking=False)
    full = _reference(path, ["/imu"])
    short = tmp_path / "short.mcap"
    short.write_bytes(path.read_bytes()[: path.stat().st_size // 2 + 5])
    container = McapContainer(short)
    got = _ours(container, ["/imu"])
    assert _is_prefix(got, full) and len(got) > 0.4 * len(full)
    assert container.warnings and "ends inside a message" in str(container.warnings[0])
    assert container.warnings[0].code == "damage.tail_lost"


# -- not MCAP ------------------------------------------------------------------------------


def test_not_an_mcap_file(tmp_path: Path) -> None:
    noise = tmp_path / "noise.mcap"
    noise.write_bytes(np.random.default_rng(3).bytes(5000))
    with pytest.raises(LogFormatError, match=r"noise\.mcap: not an MCAP file") as info:
        McapContainer(noise).topics()
    message(info)
    with pytest.raises(LogFormatError):
        list(McapContainer(noise).batches(["/imu"]))
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(LogError, match="empty"):
        McapContainer(empty)
    with pytest.raises(LogNotFoundError):
        McapContainer(tmp_path / "none.mcap")


def test_magic_then_garbage_has_nothing_readable(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(MAGIC + np.random.default_rng(4).bytes(20000))
    with pytest.raises(LogError, match=r"junk\.mcap: nothing in this MCAP file") as info:
        McapContainer(junk).topics()
    message(info)
