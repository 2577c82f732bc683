"""The message data records inside a decompressed ROS 1 chunk, found with numpy."""

from __future__ import annotations

import struct
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.lib.stride_tricks import as_strided

from imuchar.io.damage import MOST_CHANNELS, Crowded, Damage
from imuchar.io.inflate import salvage
from imuchar.io.ros1.records import (
    COMPRESSIONS,
    CONN,
    MSG,
    U32,
    Chunk,
    Connection,
    parse_connection,
    parse_record,
)

_Int = npt.NDArray[np.int64]
_Bytes = npt.NDArray[np.uint8]


def decompress_chunk(chunk: Chunk) -> tuple[bytes, str | None]:
    buf, problem, _ = inflate_chunk(chunk)
    return buf, problem


def inflate_chunk(chunk: Chunk) -> tuple[bytes, str | None, int]:
    """The decompressed chunk (or its readable prefix), what went wrong, if anything, and the
    bytes it holds: what its data inflates to where that is known (counted past the prefix
    where the size in its header is too small), else the size its header says.

    Within the budget of :mod:`imuchar.io.inflate`: never more than the size its header
    says, and that no more than its stored bytes can honestly hold.

    Raises
    ------
    Damage
        If the compression is unknown, or the header claims more than the budget.
    """
    data, kind = chunk.data, chunk.compression
    if kind not in COMPRESSIONS:
        raise Damage(f"unknown compression {kind[:20]!r}")
    # uncompressed: fewer bytes than its header says may be a cut (counted as lost)
    out, total, stopped = data, max(len(data), chunk.size), None
    if kind != "none":
        out, stopped, total = salvage(kind, data, chunk.size)
    if chunk.problem or (stopped is not None and total <= chunk.size):
        # cut short, or its data does not decompress to its end: of what its header says
        return out, chunk.problem or stopped, max(total, chunk.size)
    if stopped is not None:
        return out, stopped, total  # more than its header says: counted to its end
    if len(out) != chunk.size:
        return out, f"it holds {len(out)} bytes where its header says {chunk.size}", total
    return out, None, total


@dataclass(frozen=True)
class Records:
    """Message data records found in one chunk: connection, time, payload offset and size."""

    conn: _Int
    time_ns: _Int
    offset: _Int
    size: _Int

    def __len__(self) -> int:
        return int(self.conn.size)

    def take(self, keep: npt.NDArray[np.bool_] | _Int) -> Records:
        return Records(self.conn[keep], self.time_ns[keep], self.offset[keep], self.size[keep])

    @staticmethod
    def join(parts: list[Records]) -> Records:
        if not parts:
            empty = np.zeros(0, np.int64)
            return Records(empty, empty, empty, empty)
        if len(parts) == 1:
            return parts[0]
        fields = zip(*((p.conn, p.time_ns, p.offset, p.size) for p in parts), strict=True)
        return Records(*(np.concatenate(f) for f in fields))


def _times(raw: _Bytes) -> _Int:
    """(n, 8) bytes of ROS times (uint32 s, uint32 ns) -> int64 ns."""
    pair = np.ascontiguousarray(raw).view("<u4")
    times: _Int = pair[:, 0].astype(np.int64) * 1_000_000_000 + pair[:, 1]
    return times


def _u32s(raw: _Bytes) -> _Int:
    return np.ascontiguousarray(raw).view("<u4")[:, 0].astype(np.int64)


@dataclass(frozen=True)
class _Layout:
    """Where the fields of a message data record sit, from the record's first byte."""

    width: int  # header length field, header, data length field
    conn_at: int
    time_at: int
    fixed: npt.NDArray[np.intp]  # bytes that every record of a run shares (all but conn, time)
    spans: tuple[tuple[int, int], ...]


def _layout(buf: bytes, p: int, fields: dict[str, tuple[int, int]], width: int) -> _Layout:
    conn, time = fields.get("conn"), fields.get("time")
    if conn is None or time is None or conn[1] - conn[0] != 4 or time[1] - time[0] != 8:
        raise Damage("a message data record lacks its conn or time")
    varying = {*range(conn[0] - p, conn[1] - p), *range(time[0] - p, time[1] - p)}
    fixed = [i for i in range(width) if i not in varying]
    spans, start = [], fixed[0]
    for a, b in zip(fixed, [*fixed[1:], -1], strict=True):
        if b != a + 1:
            spans.append((start, a + 1))
            start = b
    return _Layout(width, conn[0] - p, time[0] - p, np.array(fixed, np.intp), tuple(spans))


def _run(buf: bytes, arr: _Bytes, p: int, length: int, layout: _Layout) -> int:
    """How many records from ``p`` on have the shape of the one at ``p`` (at least 1)."""
    most = (arr.size - p) // length
    q = p + length
    if most < 2 or any(buf[p + a : p + b] != buf[q + a : q + b] for a, b in layout.spans):
        return 1
    ref = arr[p + layout.fixed]
    count, step = 2, 64
    while count < most:
        k = min(step, most - count)
        rows = as_strided(
            arr[p + count * length :], (k, layout.width), (length, 1), writeable=False
        )
        same = (rows[:, layout.fixed] == ref).all(axis=1)
        if not same.all():
            return count + int(np.argmin(same))
        count, step = count + k, min(step * 4, 1 << 16)
    return count


def scan_chunk(buf: bytes, arr: _Bytes) -> tuple[Records, list[Connection], str | None, int]:
    """Every message data record of a chunk, in order; also its connection records.

    Returns the records, the connections, why the scan stopped early (or None) and the bytes
    read.
    """
    n, p = len(buf), 0
    parts: list[Records] = []
    single: list[tuple[int, int, int, int]] = []
    connections: list[Connection] = []
    layouts: dict[tuple[int, ...], _Layout] = {}
    problem = None
    while p < n:
        try:
            fields, op, start, end = parse_record(buf, p, n)
            if op == CONN:
                connections.append(parse_connection(buf[p:start], fields, buf[start:end]))
                if len(connections) > MOST_CHANNELS:
                    raise Crowded(f"a chunk of it has more than {MOST_CHANNELS:,} connections")
            if op != MSG:
                p = end
                continue
            conn_at, time_at = fields.get("conn", (-1, -1)), fields.get("time", (-1, -1))
            key = (start - p, conn_at[0] - p, conn_at[1] - p, time_at[0] - p, time_at[1] - p)
            layout = layouts.get(key) or layouts.setdefault(key, _layout(buf, p, fields, start - p))
        except Damage as exc:
            problem = f"a record inside it does not parse ({exc})"
            break
        k = _run(buf, arr, p, end - p, layout)
        if k == 1:
            conn = U32.unpack_from(buf, p + layout.conn_at)[0]
            sec, nsec = struct.unpack_from("<II", buf, p + layout.time_at)
            single.append((conn, sec * 1_000_000_000 + nsec, start, end - start))
            p = end
            continue
        if single:
            parts.append(Records(*np.array(single, np.int64).reshape(-1, 4).T))
            single = []
        rows = as_strided(arr[p:], (k, layout.width), (end - p, 1), writeable=False)
        first = p + layout.width
        parts.append(
            Records(
                _u32s(rows[:, layout.conn_at : layout.conn_at + 4]),
                _times(rows[:, layout.time_at : layout.time_at + 8]),
                first + (end - p) * np.arange(k, dtype=np.int64),
                np.full(k, end - start, np.int64),
            )
        )
        p += k * (end - p)
    if single:
        parts.append(Records(*np.array(single, np.int64).reshape(-1, 4).T))
    return Records.join(parts), connections, problem, p


def _message_at(buf: bytes, p: int) -> int:
    """The message data record at ``p``, or after the connection records that start there."""
    for _ in range(64):
        _, op, _, end = parse_record(buf, p, len(buf))
        if op == MSG:
            return p
        if op != CONN:
            break
        p = end
    raise Damage("an index offset points at no message data record")


def _message_fields(
    arr: _Bytes, offs: _Int, layout: _Layout, op_at: int
) -> tuple[_Int, _Bytes, _Int, _Int, _Int]:
    """Header length, op, conn, time (ns) and data length of the records at ``offs``."""
    step = offs[1] - offs[0] if offs.size > 1 else layout.width
    if step >= layout.width and (offs.size < 3 or (np.diff(offs) == step).all()):
        rows = as_strided(arr[offs[0] :], (offs.size, layout.width), (step, 1), writeable=False)
    else:  # irregular offsets: gather the record headers
        rows = arr[offs[:, None] + np.arange(layout.width)]
    c, t, w = layout.conn_at, layout.time_at, layout.width
    return (
        _u32s(rows[:, :4]),
        rows[:, op_at],
        _u32s(rows[:, c : c + 4]),
        _times(rows[:, t : t + 8]),
        _u32s(rows[:, w - 4 : w]),
    )


def _records_at_index(
    buf: bytes, arr: _Bytes, index: dict[int, npt.NDArray[np.void]], wanted: Collection[int]
) -> Records:
    """The records of connections ``wanted`` at the offsets the chunk's index data gives."""
    have = [c for c in wanted if c in index]
    if not have:
        return Records.join([])
    offs = np.concatenate([index[c]["offset"] for c in have]).astype(np.int64)
    conns = np.concatenate([np.full(index[c].size, c, np.int64) for c in have])
    if len(have) > 1 or (np.diff(offs) < 0).any():  # C++ rosbag orders its index by time
        order = np.argsort(offs, kind="stable")
        offs, conns = offs[order], conns[order]
    n = arr.size
    if offs.size == 0 or offs.min() < 0 or offs.max() + 8 > n:
        raise Damage("index offsets outside the chunk")
    first = _message_at(buf, int(offs[0]))
    fields, _, start, _ = parse_record(buf, first, n)
    layout = _layout(buf, first, fields, start - first)
    if offs.max() + layout.width > n:
        raise Damage("index offsets outside the chunk")
    op_at = fields["op"][0] - first
    hl, op, conn, times, sizes = _message_fields(arr, offs, layout, op_at)
    bad = np.flatnonzero((hl != layout.width - 8) | (op != MSG))
    for i in bad:  # offsets that point at a connection record before a message
        offs[i] = _message_at(buf, int(offs[i]))
    if bad.size:
        if offs.max() + layout.width > n:
            raise Damage("index offsets outside the chunk")
        hl, op, conn, times, sizes = _message_fields(arr, offs, layout, op_at)
        if (hl != layout.width - 8).any() or (op != MSG).any():
            raise Damage("message data records of two shapes")
    if (conn != conns).any():
        raise Damage("the index data disagrees with the records")
    if (offs + layout.width + sizes > n).any():
        raise Damage("a message runs past the end of its chunk")
    return Records(conns, times, offs + layout.width, sizes)


@dataclass(frozen=True)
class ChunkRead:
    """What one chunk gave: the wanted records, its buffer, and what went wrong."""

    records: Records
    buffer: _Bytes
    problem: str | None
    missing: int  # decompressed bytes that the damage took
    scanned: int  # decompressed bytes read


def read_chunk(chunk: Chunk, ids: Collection[int]) -> ChunkRead:
    """Decompress a chunk and find the message records of connections ``ids`` in it."""
    buf, problem, total = inflate_chunk(chunk)
    arr = np.frombuffer(buf, np.uint8)
    if chunk.index is not None and problem is None:
        try:
            return ChunkRead(_records_at_index(buf, arr, chunk.index, ids), arr, None, 0, len(buf))
        except Damage:
            pass  # the index data and the records disagree: the scan below decides
    records, _, stopped, scanned = scan_chunk(buf, arr)
    records = records.take(np.isin(records.conn, list(ids)))
    problem = problem or stopped
    missing = total - scanned if problem else 0
    return ChunkRead(records, arr, problem, max(missing, 0), scanned)
