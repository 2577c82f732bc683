"""The records of a ROS 1 bag file: header fields, connections, chunks and the index.

Without a usable index, :func:`walk_chunks` finds the chunks from the start of the file.  What a
decompressed chunk holds is read by :mod:`imuchar.io.ros1.chunks`.
"""

from __future__ import annotations

import struct
from collections.abc import Collection, Iterator
from dataclasses import dataclass, replace
from typing import BinaryIO, Literal

import numpy as np
import numpy.typing as npt

from imuchar.io.damage import MOST_CHANNELS, Crowded, Damage
from imuchar.io.inflate import budget

__all__ = ["COMPRESSIONS", "MAGIC", "Compression"]

#: The first bytes of every ROS 1 bag of format 2.0.
MAGIC = b"#ROSBAG V2.0\n"
Compression = Literal["none", "bz2", "lz4"]
#: The chunk compressions of the format (lz4 is the LZ4 frame format).
COMPRESSIONS: tuple[Compression, ...] = ("none", "bz2", "lz4")

MSG, BAG, _IDX, _CHUNK, _INFO, CONN = 2, 3, 4, 5, 6, 7
#: The smallest message data record: lengths, and the op, conn and time fields of its header.
SMALLEST_MESSAGE = 4 + (4 + 4) + (4 + 5 + 4) + (4 + 5 + 8) + 4
_MAX_HEADER = 1 << 20  # record headers hold a few short fields; more means damage
_CHUNK_MARK = b"\x04\x00\x00\x00op=\x05"  # the op field of a chunk record header
_SEARCH_BLOCK = 1 << 20
U32 = struct.Struct("<I")
_IDX_DTYPE = np.dtype([("sec", "<u4"), ("nsec", "<u4"), ("offset", "<u4")])
_INFO_DTYPE = np.dtype([("conn", "<u4"), ("count", "<u4")])
_Int = npt.NDArray[np.int64]
_Bytes = npt.NDArray[np.uint8]


# --- record headers -------------------------------------------------------------------------


def _fields(buf: bytes, start: int, end: int) -> dict[str, tuple[int, int]]:
    """Name -> (value start, value end) of the header fields held in ``buf[start:end]``."""
    found: dict[str, tuple[int, int]] = {}
    p = start
    while p < end:
        if p + 4 > end:
            raise Damage("a header field is cut")
        q = p + 4 + U32.unpack_from(buf, p)[0]
        eq = buf.find(b"=", p + 4, q)
        if q > end or eq < 0:
            raise Damage("a header field does not parse")
        found[buf[p + 4 : eq].decode("ascii", "replace")] = (eq + 1, q)
        p = q
    return found


def field_value(buf: bytes, fields: dict[str, tuple[int, int]], name: str, size: int = -1) -> bytes:
    if name not in fields:
        raise Damage(f"a record header lacks its {name!r} field")
    start, end = fields[name]
    if size >= 0 and end - start != size:
        raise Damage(f"the {name!r} field has {end - start} bytes instead of {size}")
    return buf[start:end]


def uint_field(buf: bytes, fields: dict[str, tuple[int, int]], name: str, size: int) -> int:
    return int.from_bytes(field_value(buf, fields, name, size), "little")


def _time(buf: bytes, fields: dict[str, tuple[int, int]], name: str) -> int:
    sec, nsec = struct.unpack("<II", field_value(buf, fields, name, 8))
    return int(sec) * 1_000_000_000 + int(nsec)


def _text(buf: bytes, fields: dict[str, tuple[int, int]], name: str) -> str:
    return field_value(buf, fields, name).decode("utf-8", "replace")


def parse_record(buf: bytes, p: int, n: int) -> tuple[dict[str, tuple[int, int]], int, int, int]:
    """(fields, op, data start, data end) of the record at ``p`` in ``buf[:n]``."""
    if p + 8 > n:
        raise Damage("a record is cut")
    length = U32.unpack_from(buf, p)[0]
    if length > n - p - 8:
        raise Damage("a record header runs past the end")
    fields = _fields(buf, p + 4, p + 4 + length)
    start = p + 8 + length
    size = U32.unpack_from(buf, start - 4)[0]
    if size > n - start:
        raise Damage("a record runs past the end")
    return fields, uint_field(buf, fields, "op", 1), start, start + size


@dataclass(frozen=True)
class Connection:
    """A connection record: one publisher of one topic."""

    conn: int
    topic: str
    msgtype: str
    md5sum: str
    definition: str


def parse_connection(header: bytes, fields: dict[str, tuple[int, int]], data: bytes) -> Connection:
    inner = _fields(data, 0, len(data))
    return Connection(
        conn=uint_field(header, fields, "conn", 4),
        topic=_text(header, fields, "topic"),
        msgtype=_text(data, inner, "type"),
        md5sum=_text(data, inner, "md5sum"),
        definition=_text(data, inner, "message_definition")
        if "message_definition" in inner
        else "",
    )


# --- records of the file --------------------------------------------------------------------


@dataclass(frozen=True)
class FileRecord:
    pos: int
    op: int
    header: bytes
    fields: dict[str, tuple[int, int]]
    data_pos: int
    data_len: int  # what the file holds: less than the header says when the file is cut
    cut: bool

    @property
    def end(self) -> int:
        return self.data_pos + self.data_len


def _read(file: BinaryIO, pos: int, size: int) -> bytes:
    file.seek(pos)
    return file.read(size)


def file_record(file: BinaryIO, size: int, pos: int) -> FileRecord:
    head = _read(file, pos, 4)
    if len(head) < 4:
        raise Damage(f"a record at byte {pos} is cut")
    length = U32.unpack(head)[0]
    if length > min(_MAX_HEADER, size - pos - 8):
        raise Damage(f"the record header at byte {pos} does not parse")
    header = _read(file, pos + 4, length + 4)
    fields = _fields(header, 0, length)
    data_len = U32.unpack_from(header, length)[0]
    data_pos = pos + 8 + length
    cut = data_len > size - data_pos
    op = uint_field(header, fields, "op", 1)
    return FileRecord(pos, op, header, fields, data_pos, min(data_len, size - data_pos), cut)


@dataclass(frozen=True)
class ChunkInfo:
    pos: int
    start_ns: int
    end_ns: int
    counts: dict[int, int]


@dataclass(frozen=True)
class Chunk:
    """A chunk record as read from the file, with the index data records that follow it."""

    pos: int
    end: int  # after its index data records
    compression: str
    size: int  # decompressed size, as its header says
    data: bytes
    problem: str | None  # why its data cannot be trusted whole (cut, or a damaged length)
    index: dict[int, npt.NDArray[np.void]] | None

    def count(self, conns: Collection[int]) -> int | None:
        if self.index is None:
            return None
        return sum(self.index[c].size for c in conns if c in self.index)


def chunk_of(
    file: BinaryIO, size: int, rec: FileRecord, n_index: int = -1, *, with_data: bool = True
) -> Chunk:
    """The chunk of record ``rec`` with its data and the index data records after it."""
    if rec.op != _CHUNK:
        raise Damage(f"no chunk record at byte {rec.pos}")
    compression = _text(rec.header, rec.fields, "compression")
    usize = uint_field(rec.header, rec.fields, "size", 4)
    data = _read(file, rec.data_pos, rec.data_len) if with_data else b""
    index: dict[int, npt.NDArray[np.void]] = {}
    end = rec.end
    while not rec.cut and end < size and len(index) != n_index:
        try:
            idx = file_record(file, size, end)
            if idx.op != _IDX or idx.cut:
                break
            if uint_field(idx.header, idx.fields, "ver", 4) != 1:
                raise Damage("unknown index data version")
            entries = np.frombuffer(_read(file, idx.data_pos, idx.data_len), _IDX_DTYPE)
        except (Damage, ValueError):
            break
        if entries.size != uint_field(idx.header, idx.fields, "count", 4):
            break
        index[uint_field(idx.header, idx.fields, "conn", 4)] = entries
        end = idx.end
    cut = "its data runs past the end of the file" if rec.cut else None
    return Chunk(rec.pos, end, compression, usize, data, cut, index or None)


def index_times(entries: npt.NDArray[np.void]) -> _Int:
    times: _Int = entries["sec"].astype(np.int64) * 1_000_000_000 + entries["nsec"]
    return times


def chunk_at(file: BinaryIO, size: int, info: ChunkInfo) -> Chunk:
    chunk = chunk_of(file, size, file_record(file, size, info.pos), len(info.counts))
    if chunk.index is not None and any(chunk.count((c,)) != n for c, n in info.counts.items()):
        return replace(chunk, index=None)
    return chunk


def _find_chunk(file: BinaryIO, size: int, start: int) -> int | None:
    """Where the first chunk record at or after ``start`` begins (after damage), or None."""
    pos = start
    while pos < size:
        base = max(start, pos - 520)  # a chunk header holds its op field in its first 512 bytes
        block = _read(file, base, pos - base + _SEARCH_BLOCK + 600)
        hit = block.find(_CHUNK_MARK, pos - base)
        while 0 <= hit < pos - base + _SEARCH_BLOCK:
            for r in range(max(0, hit - 512), hit - 3):
                length = U32.unpack_from(block, r)[0]
                if r + 4 + length < hit + 8 or length > 512 or r + 8 + length > len(block):
                    continue
                try:
                    fields = _fields(block, r + 4, r + 4 + length)
                except Damage:
                    continue
                if fields.get("op") == (hit + 7, hit + 8) and "compression" in fields:
                    return base + r
            hit = block.find(_CHUNK_MARK, hit + 1)
        pos += _SEARCH_BLOCK
    return None


@dataclass(frozen=True)
class Skip:
    """Bytes that the sequential parse could not read."""

    start: int
    end: int
    reason: str


def walk_chunks(
    file: BinaryIO, size: int, connections: dict[int, Connection]
) -> Iterator[Chunk | Skip]:
    """The chunks of a bag from the start of the file, without its index; learns connections."""
    pos = len(MAGIC)
    while pos < size:
        try:
            rec = file_record(file, size, pos)
            if rec.op == _CHUNK:
                chunk = chunk_of(file, size, rec)
            elif rec.op == CONN and not rec.cut:
                conn = parse_connection(
                    rec.header, rec.fields, _read(file, rec.data_pos, rec.data_len)
                )
                connections.setdefault(conn.conn, conn)
                if len(connections) > MOST_CHANNELS:
                    raise Crowded(f"it has more than {MOST_CHANNELS:,} connections")
        except Damage as exc:
            found = _find_chunk(file, size, pos + 1)
            yield Skip(pos, size if found is None else found, str(exc))
            pos = size if found is None else found
            continue
        if rec.op != _CHUNK:
            pos = size if rec.cut else rec.end  # a cut index record: no message lost
            continue
        problem = None if chunk.end == size else _problem_at(file, size, chunk.end)
        pos = chunk.end
        if chunk.problem or problem:
            found = _find_chunk(file, size, rec.data_pos)
            pos = size if found is None else found
            if chunk.index is None:
                # no index data after it: a cut file or a damaged length, so its bytes are
                # taken up to the next chunk
                data = _read(file, rec.data_pos, pos - rec.data_pos)
                why = chunk.problem or f"its length does not fit ({problem})"
                chunk = replace(chunk, end=pos, data=data, problem=why)
        yield chunk
        if pos > chunk.end:  # its index data was right, what follows is damaged
            yield Skip(chunk.end, pos, problem or "a record does not parse")


def _problem_at(file: BinaryIO, size: int, pos: int) -> str | None:
    try:
        file_record(file, size, pos)
    except Damage as exc:
        return str(exc)
    return None


def read_index(
    file: BinaryIO, size: int, index_pos: int, conn_count: int, chunk_count: int
) -> tuple[dict[int, Connection], list[ChunkInfo]]:
    """The connection and chunk info records from ``index_pos`` to the end of the file."""
    connections: dict[int, Connection] = {}
    infos: list[ChunkInfo] = []
    pos = index_pos
    while pos < size:
        rec = file_record(file, size, pos)
        if rec.cut:
            raise Damage(f"the index is cut at byte {size}")
        data = _read(file, rec.data_pos, rec.data_len)
        if rec.op == CONN:
            conn = parse_connection(rec.header, rec.fields, data)
            connections[conn.conn] = conn
            if len(connections) > MOST_CHANNELS:
                raise Crowded(f"its index has more than {MOST_CHANNELS:,} connections")
        elif rec.op == _INFO:
            if len(infos) == chunk_count:
                raise Damage(f"it holds more chunk infos than the {chunk_count} chunks counted")
            h, f = rec.header, rec.fields
            counts = np.frombuffer(data, _INFO_DTYPE) if len(data) % 8 == 0 else None
            if (
                uint_field(h, f, "ver", 4) != 1
                or counts is None
                or counts.size != uint_field(h, f, "count", 4)
            ):
                raise Damage(f"the chunk info record at byte {pos} does not parse")
            chunk_pos = uint_field(h, f, "chunk_pos", 8)
            if not len(MAGIC) <= chunk_pos < index_pos:
                raise Damage(f"a chunk info points at byte {chunk_pos}, outside the chunks")
            by_conn = {int(c): int(n) for c, n in zip(counts["conn"], counts["count"], strict=True)}
            infos.append(
                ChunkInfo(chunk_pos, _time(h, f, "start_time"), _time(h, f, "end_time"), by_conn)
            )
        else:
            raise Damage(f"an unexpected record (op {rec.op}) at byte {pos}")
        pos = rec.end
    if len(connections) != conn_count or len(infos) != chunk_count:
        raise Damage(
            f"it holds {len(connections)} of {conn_count} connections and {len(infos)} of "
            f"{chunk_count} chunk infos"
        )
    if any(c not in connections for info in infos for c in info.counts):
        raise Damage("a chunk info names a connection that the index lacks")
    infos.sort(key=lambda i: i.pos)
    for info, after in zip(infos, [*(i.pos for i in infos[1:]), index_pos], strict=True):
        if after == info.pos:
            raise Damage(f"two chunk infos point at the chunk at byte {info.pos}")
        most = budget(after - info.pos) // SMALLEST_MESSAGE
        if sum(info.counts.values()) > most:
            raise Damage(
                f"a chunk info counts {sum(info.counts.values()):,} messages in the chunk at "
                f"byte {info.pos}, which can hold at most {most:,}"
            )
    return connections, infos
