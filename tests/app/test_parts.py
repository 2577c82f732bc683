"""A log read in parts at once (``processes`` > 1, forked copies) is the log read in one piece:
the same samples, stamps, timing, warnings and errors, bit for bit."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from imuchar.app import forked
from imuchar.app.read import read_log
from imuchar.errors import LogError
from imuchar.io import ReadOptions, write_log
from imuchar.io.mcap import McapContainer
from imuchar.records import ImuLog, SensorSeries
from imuchar.simulate import NoiseModel, simulate

pytestmark = pytest.mark.skipif(not forked.can_fork(), reason="forks only on Linux")


@pytest.fixture(autouse=True)
def _small_logs_too(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(forked, "MIN_SAMPLES", 0)  # these logs are small, for speed


@pytest.fixture
def copies(monkeypatch: pytest.MonkeyPatch) -> list[object]:
    """What the copies sent back and was used: a test can tell that parts were really read in
    copies (and not, say, all redone here)."""
    used: list[object] = []
    real = forked._receive

    def receive(copy: object) -> object:
        got = real(copy)  # type: ignore[arg-type]
        if got is not forked._LOST:
            used.append(got)
        return got

    monkeypatch.setattr(forked, "_receive", receive)
    return used


def _log(rate: float = 100.0, seconds: float = 120.0, seed: int = 0) -> ImuLog:
    model = NoiseModel(random_walk=1e-3, bias=(0.01, -0.02, 0.03))
    return simulate(rate, seconds, gyro=model, accel=model, seed=seed, t0_s=1.7e9)


def _retimed(log: ImuLog, time_s: np.ndarray) -> ImuLog:
    def move(s: SensorSeries | None) -> SensorSeries | None:
        return None if s is None else dataclasses.replace(s, time_s=time_s)

    return dataclasses.replace(log, gyro=move(log.gyro), accel=move(log.accel))


def _assert_same(one: ImuLog, many: ImuLog) -> None:
    assert many.source == one.source
    assert many.warnings == one.warnings
    for name in ("gyro", "accel"):
        a, b = getattr(one, name), getattr(many, name)
        assert (a is None) == (b is None)
        if a is not None:
            assert b.data.tobytes() == a.data.tobytes()
            assert b.time_s.tobytes() == a.time_s.tobytes()
            assert b.timing == a.timing and b.columns == a.columns


def _chunks(path: Path) -> list[tuple[int, int]]:
    with path.open("rb") as file:
        summary = make_reader(file).get_summary()
    assert summary is not None
    return [(c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes]


@pytest.mark.parametrize("processes", [2, 3, 7])
def test_parts_give_the_log_of_one_read(
    tmp_path: Path, processes: int, copies: list[object]
) -> None:
    path = write_log(_log(), tmp_path / "log.mcap", chunk_size=1 << 14)
    assert len(_chunks(path)) > 20
    one = read_log(path, processes=1)
    assert copies == []
    _assert_same(one, read_log(path, processes=processes))
    assert len(copies) == processes - 1  # every later part came from a copy


@pytest.mark.parametrize("compression", ["none", "lz4"])
def test_a_ros1_bag_in_parts_is_the_bag_read_in_one_piece(
    tmp_path: Path, compression: str, copies: list[object]
) -> None:
    from imuchar.io.ros1 import Ros1BagContainer

    log = _log()
    assert log.gyro is not None
    t = log.gyro.time_s.copy()
    t[9000] = t[8999]  # a duplicate in the later part
    path = write_log(_retimed(log, t), tmp_path / "log.bag", compression=compression,
                     chunk_bytes=1 << 15)  # fmt: skip
    whole = Ros1BagContainer(path)
    parts = whole.split(3, ["/imu/data"])
    assert len(parts) == 3
    counts = [sum(len(b) for b in p.batches(["/imu/data"])) for p in parts]
    assert sum(counts) == 12_000 and max(counts) < 4_500  # about a third each
    assert [p.topics()[0].count for p in parts] == counts  # each part's own count
    for processes in (2, 3):
        _assert_same(read_log(path, processes=1), read_log(path, processes=processes))
    assert len(copies) == 1 + 2


def test_a_ros2_bag_of_one_mcap_file_in_parts_is_the_bag_read_in_one_piece(
    tmp_path: Path, copies: list[object]
) -> None:
    from imuchar.io.ros2 import Ros2BagContainer

    log = _log(seconds=600.0)  # 60,000 messages: the writer's 1 MB chunks, about 20 of them
    mcap_bag = write_log(log, tmp_path / "bag", format="ros2", storage="mcap")
    parts = Ros2BagContainer(mcap_bag).split(2, ["/imu/data"])
    assert len(parts) == 2
    assert sum(p.topics()[0].count for p in parts) == 60_000
    _assert_same(read_log(mcap_bag, processes=1), read_log(mcap_bag, processes=2))
    assert len(copies) == 1
    sqlite_bag = write_log(_log(), tmp_path / "sqlite", format="ros2", storage="sqlite3")
    assert len(Ros2BagContainer(sqlite_bag).split(2, ["/imu/data"])) == 1  # not cut (yet)


def test_split_cuts_at_chunks_and_the_parts_hold_every_message(tmp_path: Path) -> None:
    path = write_log(_log(), tmp_path / "log.mcap", chunk_size=1 << 14)
    whole = McapContainer(path)
    parts = whole.split(3, ["/imu/data"])
    assert len(parts) == 3 and all(p is not whole for p in parts)
    starts = {offset for offset, _ in _chunks(path)}
    bounds = [p._range or (-1, -1) for p in parts]
    assert bounds[0][0] == 8 and {b[0] for b in bounds[1:]} <= starts  # 8: after the magic
    assert all(a[1] == b[0] for a, b in itertools.pairwise(bounds))
    sizes = [p.size_bytes for p in parts]
    assert max(sizes) < 0.5 * whole.size_bytes  # about a third each

    def messages(c: McapContainer) -> list[tuple[int, bytes]]:
        return [
            (int(b.log_time_ns[i]), b.message(i))
            for b in c.batches(["/imu/data"])
            for i in range(len(b))
        ]

    everything = messages(whole)
    assert len(everything) == 12_000
    assert [m for p in parts for m in messages(p)] == everything
    assert [p.topics()[0].count for p in parts] == [len(messages(p)) for p in parts]
    assert whole.split(1, ["/imu/data"]) == (whole,)
    assert parts[1].split(2, ["/imu/data"]) == (parts[1],)
    assert whole.split(2, ["/no/such/topic"]) == (whole,)


def test_messy_stamps_and_separate_topics_in_parts(tmp_path: Path, copies: list[object]) -> None:
    log = _log()
    assert log.gyro is not None
    t = log.gyro.time_s.copy()
    t[6001], t[6002] = t[6002], t[6001]  # out of order, duplicated, a gap: in the later parts
    t[9000] = t[8999]
    t[10000:] += 0.5
    messy = write_log(_retimed(log, t), tmp_path / "messy.mcap", chunk_size=1 << 14)
    _assert_same(read_log(messy, processes=1), read_log(messy, processes=2))
    fast, slow = _log(rate=200.0, seed=1), _log(rate=50.0, seed=2)
    mixed = dataclasses.replace(fast, accel=slow.accel)
    apart = write_log(mixed, tmp_path / "rs.mcap", gyro_topic="/gyro", accel_topic="/accel",
                      chunk_size=1 << 14)  # fmt: skip
    topics = {"gyro_topic": "/gyro", "accel_topic": "/accel"}
    _assert_same(
        read_log(apart, ReadOptions(**topics), processes=1),
        read_log(apart, ReadOptions(**topics), processes=3),
    )
    _assert_same(
        read_log(messy, ReadOptions(time="log"), processes=1),
        read_log(messy, ReadOptions(time="log"), processes=2),
    )
    assert len(copies) == 1 + 2 + 1


def test_a_damaged_chunk_in_a_later_part_gives_the_same_warning(tmp_path: Path) -> None:
    path = write_log(_log(), tmp_path / "log.mcap", chunk_size=1 << 14)
    chunks = _chunks(path)
    start, length = chunks[len(chunks) * 3 // 4]  # in the second of two parts
    data = bytearray(path.read_bytes())
    data[start + length // 2] ^= 0x01  # caught by the chunk's CRC
    damaged = tmp_path / "crc.mcap"
    damaged.write_bytes(bytes(data))
    one, many = read_log(damaged, processes=1), read_log(damaged, processes=2)
    assert any(f"the chunk at byte {start} failed its CRC" in str(w) for w in one.warnings)
    _assert_same(one, many)


def _imu_mcap(path: Path, n: int = 3000, *, statistics: bool = True, cut: int = -1) -> Path:
    """sensor_msgs/Imu at 200 Hz written by mcap's own writer; message ``cut`` cut short."""
    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    definition, _ = store.generate_msgdef("sensor_msgs/msg/Imu", ros_version=2)
    vec = types["geometry_msgs/msg/Vector3"]
    with path.open("wb") as out:
        writer = Writer(out, chunk_size=1 << 14, use_statistics=statistics)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("sensor_msgs/msg/Imu", "ros2msg", definition.encode())
        channel = writer.register_channel("/imu", "cdr", schema)
        for k in range(n):
            t = 1_700_000_000_000_000_000 + k * 5_000_000
            stamp = types["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)
            msg = types["sensor_msgs/msg/Imu"](
                header=types["std_msgs/msg/Header"](stamp=stamp, frame_id="imu"),
                orientation=types["geometry_msgs/msg/Quaternion"](0.0, 0.0, 0.0, 1.0),
                orientation_covariance=np.zeros(9),
                angular_velocity=vec(1e-3 * k, 0.0, 0.0),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=vec(0.0, 0.0, 9.8),
                linear_acceleration_covariance=np.zeros(9),
            )
            data = bytes(store.serialize_cdr(msg, "sensor_msgs/msg/Imu"))
            if k == cut:  # it then parses neither way
                data = data[:40]
            writer.add_message(channel, log_time=t, data=data, publish_time=t)
        writer.finish()
    return path


def test_an_undecodable_message_in_a_later_part_is_named_by_its_place_in_the_file(
    tmp_path: Path,
) -> None:
    """The error of a later part is raised by a read in one piece, so it counts from the start."""
    path = _imu_mcap(tmp_path / "bad.mcap", cut=2500)
    with pytest.raises(LogError) as one:
        read_log(path, processes=1)
    with pytest.raises(LogError) as many:
        read_log(path, processes=2)
    assert str(many.value) == str(one.value)
    assert "message 2500 on /imu" in str(one.value) and "does not parse" in str(one.value)


def _flip(path: Path, at: int, data: bytes, name: str) -> Path:
    raw = bytearray(path.read_bytes())
    raw[at : at + len(data)] = data
    out = path.with_name(name)
    out.write_bytes(bytes(raw))
    return out


def test_damage_in_a_part_gives_the_warnings_of_a_read_in_one_piece(tmp_path: Path) -> None:
    """A part that meets damage does not know what was read before it: the whole file is then
    read in one piece, so the warnings say what was lost since the last message read."""
    path = _imu_mcap(tmp_path / "log.mcap")
    (part,) = McapContainer(path).split(2, ["/imu"])[1:]
    first = part._range[0] if part._range else -1
    # the compression name's length of the later part's first chunk, made absurd
    body = _flip(path, first + 9 + 28, b"\xff\xff\xff\x7f", "body.mcap")
    crc = _flip(path, first + 100, b"\xff" * 16, "crc.mcap")  # fails the chunk's CRC
    # what a part alone could not say: the last time read before it, the clock of the file
    for damaged, said in ((body, "; messages after 0:07."), (crc, "skipped 48 messages (0:07.")):
        one, many = read_log(damaged, processes=1), read_log(damaged, processes=2)
        assert said in str(one.warnings[0])
        _assert_same(one, many)


def test_an_mcap_without_statistics_is_read_in_one_piece(tmp_path: Path) -> None:
    """Its topics come from a scan of the whole file, which warns of the damage it meets."""
    path = _imu_mcap(tmp_path / "log.mcap", statistics=False)
    whole = McapContainer(path)
    assert whole.split(2, ["/imu"]) == (whole,)
    chunks = _chunks(path)
    start, length = chunks[len(chunks) * 3 // 4]
    damaged = _flip(path, start + length // 2, b"\xff" * 16, "crc.mcap")
    _assert_same(read_log(damaged, processes=1), read_log(damaged, processes=2))


def test_a_ros1_part_with_nothing_readable_gives_the_warnings_of_one_read(
    tmp_path: Path,
) -> None:
    from imuchar.io.ros1 import Ros1BagContainer

    path = write_log(_log(), tmp_path / "log.bag", compression="lz4", chunk_bytes=1 << 15)
    whole = Ros1BagContainer(path)
    later = whole.split(2, ["/imu/data"])[1]
    infos = whole._summary().infos
    assert infos is not None and later._part is not None
    raw = bytearray(path.read_bytes())
    for info in [infos[3], *infos[later._part[0] : later._part[1]]]:
        raw[info.pos + 2000 : info.pos + 2064] = b"\xff" * 64  # inside its lz4 data
    damaged = tmp_path / "damaged.bag"
    damaged.write_bytes(bytes(raw))
    one, many = read_log(damaged, processes=1), read_log(damaged, processes=2)
    assert len(one.warnings) > 10
    _assert_same(one, many)


def test_a_file_without_its_summary_or_with_too_few_messages_is_read_in_one_piece(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write_log(_log(), tmp_path / "log.mcap", chunk_size=1 << 14)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) - 100])  # no footer: no index to cut the file by
    assert len(McapContainer(cut).split(2, ["/imu/data"])) == 1
    _assert_same(read_log(cut, processes=1), read_log(cut, processes=2))
    monkeypatch.setattr(forked, "MIN_SAMPLES", 12_001)  # one more than the log holds
    calls: list[int] = []
    real = McapContainer.split
    monkeypatch.setattr(
        McapContainer, "split", lambda self, n, topics: calls.append(n) or real(self, n, topics)
    )
    read_log(path, processes=2)
    assert calls == []
    monkeypatch.setattr(forked, "MIN_SAMPLES", 5_000)  # each part at least this many
    read_log(path, processes=7)
    assert calls == [2]


def test_ctrl_c_during_a_read_in_parts_says_how_far_and_leaves_no_copy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import os

    from imuchar.errors import ReadInterrupted

    path = write_log(_log(), tmp_path / "log.mcap", chunk_size=1 << 14)
    parent, real = os.getpid(), McapContainer.batches
    pids: list[int] = []
    fork = os.fork

    def counted_fork() -> int:
        pid = fork()
        if pid:
            pids.append(pid)
        return pid

    def batches(self: McapContainer, topics: object, log_times: bool = True) -> object:
        for k, batch in enumerate(real(self, topics, log_times=log_times)):  # type: ignore[arg-type]
            if k == 3 and os.getpid() == parent:
                raise KeyboardInterrupt
            yield batch

    monkeypatch.setattr(McapContainer, "batches", batches)
    monkeypatch.setattr(os, "fork", counted_fork)
    with pytest.raises(ReadInterrupted) as info:
        read_log(path, processes=2)
    assert "of 12,000 messages" in str(info.value)
    assert len(pids) == 1
    with pytest.raises(ChildProcessError):
        os.waitpid(pids[0], os.WNOHANG)  # stopped and reaped
