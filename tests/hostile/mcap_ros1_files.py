"""Crafted MCAP files and ROS 1 bags for the hostile cases, written byte by byte.

The builders write exactly what a case says, lies included: a chunk header that claims a
size, a statistics record that claims a count, an index that points where it likes.  The
messages are honest ``sensor_msgs/Imu`` (a still sensor at 200 Hz) unless a case replaces them.
"""

from __future__ import annotations

import bz2
import struct
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import lz4.frame
import numpy as np
import zstandard

from imuchar.io.decode import STANDARD_MD5
from imuchar.io.messages import IMU
from imuchar.io.streams import MessageStream, cdr_payload, ros1_rows

T0_NS = 1_700_000_000 * 1_000_000_000
STEP_NS = 5_000_000  # 200 Hz


def stream(n: int, seed: int = 0) -> MessageStream:
    rng = np.random.default_rng(seed)
    stamp = T0_NS + STEP_NS * np.arange(n, dtype=np.int64)
    return MessageStream(
        "/imu", IMU, stamp,
        {"angular_velocity": rng.normal(0, 1e-3, (n, 3)),
         "linear_acceleration": rng.normal(0, 1e-2, (n, 3)) + np.array([0, 0, 9.81])},
    )  # fmt: skip


def cdr_messages(n: int, seed: int = 0) -> tuple[list[bytes], np.ndarray]:
    s = stream(n, seed)
    data, size = cdr_payload(s)
    return [data[i * size : (i + 1) * size] for i in range(n)], s.stamp_ns


def ros1_messages(n: int, seed: int = 0) -> tuple[list[bytes], np.ndarray]:
    s = stream(n, seed)
    rows = ros1_rows(s)
    flat = rows.view(np.uint8).reshape(n, rows.dtype.itemsize)
    return [flat[i].tobytes() for i in range(n)], s.stamp_ns


def compress(kind: str, data: bytes) -> bytes:
    if kind in ("", "none"):
        return data
    if kind == "zstd":
        return zstandard.ZstdCompressor(level=3).compress(data)
    if kind == "lz4":
        return bytes(lz4.frame.compress(data))
    if kind == "bz2":
        return bz2.compress(data, 9)
    raise ValueError(kind)


def bomb(kind: str, size: int, declare: bool = True) -> bytes:
    """``size`` zero bytes compressed in pieces (never held whole): a small file that inflates
    to ``size``; with ``declare`` the zstd/lz4 frame states its content size."""
    piece = b"\0" * (1 << 24)
    if kind == "zstd":
        cctx = zstandard.ZstdCompressor(level=1)
        chunker = cctx.chunker(size=size if declare else -1, chunk_size=1 << 24)
        out = []
        for _ in range(size // len(piece)):
            out.extend(chunker.compress(piece))
        out.extend(chunker.compress(b"\0" * (size % len(piece))))
        out.extend(chunker.finish())
        return b"".join(out)
    if kind == "lz4":
        comp = lz4.frame.LZ4FrameCompressor()
        parts = [comp.begin(source_size=size if declare else 0)]
        for _ in range(size // len(piece)):
            parts.append(comp.compress(piece))
        parts.append(comp.compress(b"\0" * (size % len(piece))))
        parts.append(comp.flush())
        return b"".join(parts)
    if kind == "bz2":
        comp2 = bz2.BZ2Compressor(9)
        parts = [comp2.compress(piece) for _ in range(size // len(piece))]
        parts.append(comp2.compress(b"\0" * (size % len(piece))))
        parts.append(comp2.flush())
        return b"".join(parts)
    raise ValueError(kind)


# --------------------------------------------------------------------------------------------
# MCAP


def _s(text: str | bytes) -> bytes:
    raw = text.encode() if isinstance(text, str) else text
    return struct.pack("<I", len(raw)) + raw


def _map(pairs: dict[int, int]) -> bytes:
    body = b"".join(struct.pack("<HQ", k, v) for k, v in pairs.items())
    return struct.pack("<I", len(body)) + body


def record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def schema(sid: int = 1) -> bytes:
    return record(3, struct.pack("<H", sid) + _s("sensor_msgs/msg/Imu") + _s("ros2msg") + _s(""))


def channel(cid: int = 1, topic: str = "/imu", sid: int = 1) -> bytes:
    return record(4, struct.pack("<HH", cid, sid) + _s(topic) + _s("cdr") + _map({}))


def message(cid: int, seq: int, t_ns: int, payload: bytes) -> bytes:
    return record(5, struct.pack("<HIQQ", cid, seq, t_ns, t_ns) + payload)


def messages(n: int, cid: int = 1, seed: int = 0) -> list[bytes]:
    payloads, stamps = cdr_messages(n, seed)
    return [
        message(cid, i, int(t), p) for i, (p, t) in enumerate(zip(payloads, stamps, strict=True))
    ]


@dataclass
class Chunk:
    """A chunk as it goes in the file: what it holds and what its header says."""

    records: bytes
    compression: str = "zstd"
    start_ns: int = T0_NS
    end_ns: int = T0_NS
    data: bytes | None = None  # the stored bytes (default: records compressed)
    size: int | None = None  # the uncompressed size its header claims (default: the truth)
    crc: bool = True

    def body(self) -> bytes:
        data = compress(self.compression, self.records) if self.data is None else self.data
        size = len(self.records) if self.size is None else self.size
        crc = zlib.crc32(self.records) if self.crc and self.data is None else 0
        return (
            struct.pack("<QQQI", self.start_ns, self.end_ns, size, crc)
            + _s(self.compression)
            + struct.pack("<Q", len(data))
            + data
        )


@dataclass
class Mcap:
    """An MCAP file: a header, data records and chunks, and a summary (or not)."""

    data: list[bytes | Chunk] = field(default_factory=list)
    summary: bool = True
    statistics: dict[str, object] | None = None  # fields to override
    chunk_index: dict[str, object] | None = None
    extra_summary: bytes = b""
    channels: Sequence[bytes] = ()

    def build(self) -> bytes:
        out = bytearray(b"\x89MCAP0\r\n")
        out += record(1, _s("ros2") + _s("craft"))
        indexes, n_msgs, chunks = [], 0, 0
        starts: list[int] = []
        for item in self.data:
            if isinstance(item, Chunk):
                at = len(out)
                rec = record(6, item.body())
                out += rec
                chunks += 1
                index = {
                    "start": item.start_ns, "end": item.end_ns, "offset": at,
                    "length": len(rec), "compression": item.compression,
                    "compressed": len(item.data if item.data is not None else
                                      compress(item.compression, item.records)),
                    "uncompressed": len(item.records) if item.size is None else item.size,
                }  # fmt: skip
                index.update(self.chunk_index or {})
                indexes.append(index)
                n_msgs += _count(item.records)
                starts.append(item.start_ns)
            else:
                out += item
                n_msgs += _count(item)
        out += record(15, struct.pack("<I", 0))
        summary_at = len(out)
        if not self.summary:
            return bytes(out + record(2, struct.pack("<QQI", 0, 0, 0)) + b"\x89MCAP0\r\n")
        out += schema()
        out += b"".join(self.channels) or channel()
        for ci in indexes:
            out += record(8, struct.pack("<QQQQ", ci["start"], ci["end"], ci["offset"],
                                         ci["length"]) + _map({}) + struct.pack("<Q", 0)
                          + _s(str(ci["compression"]))
                          + struct.pack("<QQ", ci["compressed"], ci["uncompressed"]))  # fmt: skip
        stats = {"messages": n_msgs, "chunks": chunks, "start": T0_NS, "end": T0_NS,
                 "counts": {1: n_msgs}}  # fmt: skip
        stats.update(self.statistics or {})
        out += record(11, struct.pack("<QHIIII QQ".replace(" ", ""), stats["messages"], 1, 1, 0,
                                      0, stats["chunks"], stats["start"], stats["end"])
                      + _map(stats["counts"]))  # type: ignore[arg-type]  # fmt: skip
        out += self.extra_summary
        out += record(2, struct.pack("<QQI", summary_at, 0, 0))
        return bytes(out + b"\x89MCAP0\r\n")


def _count(records: bytes) -> int:
    n, pos = 0, 0
    while pos + 9 <= len(records):
        op, length = struct.unpack_from("<BQ", records, pos)
        n += op == 5
        pos += 9 + length
    return n


def honest_mcap(n: int = 4000, compression: str = "zstd", per_chunk: int = 1000) -> Mcap:
    msgs = messages(n)
    chunks: list[bytes | Chunk] = []
    for k in range(0, n, per_chunk):
        body = (schema() + channel() if k == 0 else b"") + b"".join(msgs[k : k + per_chunk])
        chunks.append(Chunk(body, compression, T0_NS + k * STEP_NS,
                            T0_NS + (min(n, k + per_chunk) - 1) * STEP_NS))  # fmt: skip
    return Mcap(chunks)


# --------------------------------------------------------------------------------------------
# ROS 1


def _fields(**values: bytes) -> bytes:
    out = b""
    for name, value in values.items():
        item = name.encode() + b"=" + value
        out += struct.pack("<I", len(item)) + item
    return out


def bag_record(header: bytes, data: bytes) -> bytes:
    return struct.pack("<I", len(header)) + header + struct.pack("<I", len(data)) + data


def _time(ns: int) -> bytes:
    return struct.pack("<II", *divmod(ns, 1_000_000_000))


def connection(conn: int = 0, topic: str = "/imu") -> bytes:
    data = _fields(topic=topic.encode(), type=b"sensor_msgs/Imu", md5sum=STANDARD_MD5[IMU].encode(),
                   message_definition=b"")  # fmt: skip
    return bag_record(_fields(op=b"\x07", conn=struct.pack("<I", conn), topic=topic.encode()), data)


def bag_message(conn: int, t_ns: int, payload: bytes) -> bytes:
    return bag_record(_fields(op=b"\x02", conn=struct.pack("<I", conn), time=_time(t_ns)), payload)


@dataclass
class BagChunk:
    records: bytes
    compression: str = "bz2"
    size: int | None = None  # the uncompressed size its header claims
    data: bytes | None = None
    index: dict[int, list[tuple[int, int]]] = field(default_factory=dict)  # conn: (ns, offset)
    start_ns: int = T0_NS
    end_ns: int = T0_NS


def bag_chunk(n: int, first: int = 0, conn: int = 0, with_conn: bool = True,
              compression: str = "bz2", seed: int = 0) -> BagChunk:  # fmt: skip
    payloads, stamps = ros1_messages(first + n, seed)
    body = bytearray(connection(conn) if with_conn else b"")
    entries = []
    for i in range(first, first + n):
        entries.append((int(stamps[i]), len(body)))
        body += bag_message(conn, int(stamps[i]), payloads[i])
    return BagChunk(bytes(body), compression, index={conn: entries},
                    start_ns=int(stamps[first]), end_ns=int(stamps[first + n - 1]))  # fmt: skip


@dataclass
class Bag:
    chunks: list[BagChunk]
    connections: Sequence[bytes] | None = None  # in the index (default: conn 0 on /imu)
    infos: Iterable[bytes] | None = None  # chunk info records (default: one per chunk)
    index: bool = True
    conn_count: int | None = None
    chunk_count: int | None = None

    def build(self) -> bytes:
        out = bytearray(b"#ROSBAG V2.0\n")
        header_at = len(out)
        out += bytes(4096 + 8)  # the bag header, written last
        infos = []
        for chunk in self.chunks:
            at = len(out)
            data = compress(chunk.compression, chunk.records) if chunk.data is None else chunk.data
            size = len(chunk.records) if chunk.size is None else chunk.size
            header = _fields(op=b"\x05", compression=chunk.compression.encode(),
                             size=struct.pack("<I", size))  # fmt: skip
            out += bag_record(header, data)
            counts = {}
            for conn, entries in chunk.index.items():
                rows = b"".join(_time(t) + struct.pack("<I", off) for t, off in entries)
                idx = _fields(op=b"\x04", ver=struct.pack("<I", 1), conn=struct.pack("<I", conn),
                              count=struct.pack("<I", len(entries)))  # fmt: skip
                out += bag_record(idx, rows)
                counts[conn] = len(entries)
            infos.append(chunk_info(at, chunk.start_ns, chunk.end_ns, counts))
        index_pos = len(out) if self.index else 0
        conns = list(self.connections if self.connections is not None else [connection()])
        if self.index:
            out += b"".join(conns)
            infos = list(self.infos) if self.infos is not None else infos
            out += b"".join(infos)
        else:
            infos = []
        header = _fields(op=b"\x03", index_pos=struct.pack("<Q", index_pos),
                         conn_count=struct.pack("<I", len(conns) if self.conn_count is None
                                                else self.conn_count),
                         chunk_count=struct.pack("<I", len(infos) if self.chunk_count is None
                                                 else self.chunk_count))  # fmt: skip
        padded = header + b" " * 0
        rec = struct.pack("<I", len(padded)) + padded
        rest = 4096 + 8 - len(rec) - 4
        rec += struct.pack("<I", rest) + b" " * rest
        out[header_at : header_at + len(rec)] = rec
        return bytes(out)


def chunk_info(pos: int, start_ns: int, end_ns: int, counts: dict[int, int]) -> bytes:
    header = _fields(op=b"\x06", ver=struct.pack("<I", 1), chunk_pos=struct.pack("<Q", pos),
                     start_time=_time(start_ns), end_time=_time(end_ns),
                     count=struct.pack("<I", len(counts)))  # fmt: skip
    return bag_record(header, b"".join(struct.pack("<II", c, n) for c, n in counts.items()))


def honest_bag(n: int = 5000, per_chunk: int = 1000, compression: str = "bz2") -> Bag:
    return Bag([bag_chunk(per_chunk, k, with_conn=k == 0, compression=compression)
                for k in range(0, n, per_chunk)])  # fmt: skip


def zstd_bomb(size: int, declare: bool = True, claim: int | None = None) -> bytes:
    """A zstd frame of RLE blocks of zeros: 4 bytes per 128 KiB, so 4 GiB in 128 kB; the frame
    states ``claim`` (default ``size``) as its content size if ``declare``."""
    out = bytearray(b"\x28\xb5\x2f\xfd") + bytes([0xC0 if declare else 0x00, 7 << 3])
    if declare:
        out += struct.pack("<Q", size if claim is None else claim)
    n, rest = divmod(size, 1 << 17)
    sizes = [1 << 17] * n + ([rest] if rest else [])
    for i, s in enumerate(sizes):
        out += (int(i == len(sizes) - 1) | 2 | s << 3).to_bytes(3, "little") + b"\0"
    return bytes(out)


_BZ2_64MB: list[bytes] = []


def bz2_bomb(size_mb: int) -> bytes:
    """``size_mb`` MiB of zeros as bz2 streams of 64 MiB back to back (80 bytes each)."""
    if not _BZ2_64MB:
        _BZ2_64MB.append(bz2.compress(b"\0" * (64 << 20), 9))
    return _BZ2_64MB[0] * (size_mb // 64)
