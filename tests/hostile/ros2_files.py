"""Crafted ROS 2 bags for the hostile cases: rosbag2 ``.db3`` files and ``metadata.yaml``
written directly (sqlite3 and text), zstd frames laid out by hand (RLE blocks: a few kB that
inflate to gigabytes, made in microseconds)."""

from __future__ import annotations

import functools
import sqlite3
import struct
from collections.abc import Iterable, Sequence
from pathlib import Path

IMU = "sensor_msgs/msg/Imu"
#: rosbag2's sqlite3 schema (version 3 and later), as the recorder creates it.
SCHEMA = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
    serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
    type_description_hash TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
    timestamp INTEGER NOT NULL, data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
"""
T0_NS = 1_700_000_000_000_000_000


def imu_cdr(k: int, frame: str = "imu") -> bytes:
    """The CDR of a sensor_msgs/msg/Imu message ``k`` of a still IMU at 100 Hz."""
    stamp = T0_NS + k * 10_000_000
    name = frame.encode() + b"\0"
    head = struct.pack("<4sii", b"\0\1\0\0", stamp // 10**9, stamp % 10**9)
    head += struct.pack("<I", len(name)) + name
    head += b"\0" * (-(len(head) - 4) % 8)  # the doubles align to 8 from the CDR start
    gyro = (1e-3 * (k % 7 - 3), -2e-3 + 1e-4 * (k % 5), 5e-4)
    accel = (0.05, -0.08 + 1e-3 * (k % 3), 9.81)
    cov = [0.0] * 9
    return head + struct.pack(
        "<4d9d3d9d3d9d", 0, 0, 0, 1, -1.0, *cov[1:], *gyro, *cov, *accel, *cov
    )


@functools.cache
def imu_rows(n: int) -> tuple[bytes, ...]:
    return tuple(imu_cdr(k) for k in range(n))


def db3(
    path: Path,
    topics: Iterable[tuple[int, str, str]] = ((1, "/imu/data", IMU),),
    rows: Iterable[tuple[int, int, object]] | None = None,
    *,
    schema: str = SCHEMA,
    extra: str = "",
) -> Path:
    """A rosbag2 ``.db3`` at ``path``: ``topics`` (id, name, type) and ``rows`` (topic id,
    log time, data; default 300 Imu messages on topic 1), then the SQL of ``extra``."""
    if rows is None:
        rows = ((1, T0_NS + k * 10_000_000 + 1_000_000, d) for k, d in enumerate(imu_rows(300)))
    con = sqlite3.connect(path)
    with con:
        con.executescript(schema)
        topics, rows = list(topics), list(rows)
        if topics:
            con.executemany("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '', '')", topics)
        if rows:
            con.executemany(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)", rows
            )  # fmt: skip
        if extra:
            con.executescript(extra)
    con.close()
    return path


def metadata(
    folder: Path,
    files: Sequence[str] = ("bag.db3",),
    topics: Iterable[tuple[str, str, object]] = (("/imu/data", IMU, 300),),
    *,
    storage: str = "sqlite3",
    mode: str = "",
    head: str = "",
    tail: str = "",
) -> Path:
    """``folder/metadata.yaml`` as rosbag2 writes it (version 9): ``files`` and ``topics``
    (name, type, message count as written); ``head``/``tail`` are YAML text before and
    inside the mapping's end."""
    lines = [head, "rosbag2_bagfile_information:", "  version: 9",
             f"  storage_identifier: {storage}",
             f"  compression_format: '{'zstd' if mode else ''}'",
             f"  compression_mode: '{mode}'", "  relative_file_paths:"]  # fmt: skip
    lines += [f"  - {name}" for name in files]
    lines.append("  topics_with_message_count:")
    for name, msgtype, count in topics:
        lines += [f"  - message_count: {count}", "    topic_metadata:", f"      name: {name}",
                  f"      type: {msgtype}", "      serialization_format: cdr",
                  "      offered_qos_profiles: ''"]  # fmt: skip
    lines.append(tail)
    path = folder / "metadata.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def bag(
    folder: Path,
    rows: Iterable[tuple[int, int, object]] | None = None,
    *,
    count: object = 300,
    **options: str,
) -> Path:
    """A bag folder ``folder`` of one ``bag.db3`` (see :func:`db3`) and its metadata."""
    folder.mkdir()
    db3(folder / "bag.db3", rows=rows)
    metadata(folder, topics=[("/imu/data", IMU, count)], **options)
    return folder


# -- zstd frames by hand -------------------------------------------------------------------
_MAGIC = b"\x28\xb5\x2f\xfd"
_BLOCK = 1 << 17  # the largest block: 128 KiB


def zstd_rle(size: int, *, declared: int | None = None, byte: int = 0) -> bytes:
    """A zstd frame of ``size`` bytes equal to ``byte``, as RLE blocks (4 bytes a 128 KiB);
    ``declared`` is the content size its header gives (None: none)."""
    window = bytes([(17 - 10) << 3])  # a 128 KiB window
    if declared is None:
        head = _MAGIC + b"\x00" + window
    else:
        head = _MAGIC + b"\xc0" + window + struct.pack("<Q", declared)
    blocks = []
    left = size
    while left > 0:
        n = min(left, _BLOCK)
        left -= n
        header = int(left == 0) | (1 << 1) | (n << 3)  # last?, RLE, size
        blocks.append(header.to_bytes(3, "little") + bytes([byte]))
    if not blocks:
        blocks.append((1 | (0 << 1)).to_bytes(3, "little"))  # an empty raw last block
    return head + b"".join(blocks)
