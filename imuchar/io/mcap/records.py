"""The records of an MCAP file: opcodes, parsed records, and Message records found in bulk.

Everything here works on bytes already in memory (a decompressed chunk, a block of the file);
:mod:`imuchar.io.mcap.walk` decides what to read and what to do about damage.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from imuchar.io.damage import Damage
from imuchar.io.inflate import budget, inflate, salvage

try:  # ISA-L's CRC-32: 5x zlib's on this machine (10 against 1.9 GB/s), the same values
    from isal.isal_zlib import crc32
except ImportError:  # pragma: no cover - a platform isal has no wheel for
    from zlib import crc32

__all__ = ["MAGIC", "crc32"]

MAGIC = b"\x89MCAP0\r\n"
"""The 8 bytes an MCAP file starts and ends with."""

FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX = 2, 3, 4, 5, 6, 7
CHUNK_INDEX, STATISTICS, DATA_END = 8, 11, 15
RECORD = struct.Struct("<BQ")  # opcode, content length
MESSAGE_HEAD = 22  # channel u16, sequence u32, log time u64, publish time u64
LOG_TIME_AT = 9 + 2 + 4  # from the record start
PAYLOAD_AT = 9 + MESSAGE_HEAD
TAIL = 9 + 20 + len(MAGIC)  # footer record and magic
BLOCK = 8 << 20  # bytes read at a time from the file
_EIGHT = np.arange(8, dtype=np.int64)
KIND = {CHUNK: "chunk", MESSAGE: "message", MESSAGE_INDEX: "message index"}

_U8 = npt.NDArray[np.uint8]
_I64 = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Channel:
    id: int
    schema_id: int
    topic: str
    encoding: str


@dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str
    text: str


@dataclass(frozen=True)
class ChunkIndex:
    offset: int
    length: int  # the whole record, opcode and length included
    start_ns: int
    end_ns: int
    index_offsets: dict[int, int]  # channel id -> file offset of its Message Index record
    stored: int = -1  # compressed bytes of its records, as the index says (-1: not said)
    inflated: int = -1  # uncompressed bytes of its records, as the index says (-1: not said)

    def most_messages(self) -> int:
        """The most Message records the chunk can hold: its uncompressed size (as the index
        says, within the budget of its stored bytes) over the smallest Message record."""
        stored = self.length if self.stored < 0 else min(self.stored, self.length)
        inflated = budget(stored) if self.inflated < 0 else min(self.inflated, budget(stored))
        return inflated // (9 + MESSAGE_HEAD)


@dataclass(frozen=True)
class Statistics:
    message_count: int
    chunk_count: int
    start_ns: int
    end_ns: int
    counts: dict[int, int]


@dataclass
class Summary:
    """What the footer and the summary section say (``ok`` only if they parse and agree)."""

    data_end: int
    footer: bool
    ok: bool = False
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    statistics: Statistics | None = None
    chunks: tuple[ChunkIndex, ...] = ()


@dataclass(frozen=True)
class Group:
    """Message records kept from one chunk (or one run of top-level messages)."""

    position: int
    buffer: _U8
    starts: _I64  # record starts in buffer
    channels: npt.NDArray[np.uint16]
    log_time_ns: _I64
    sizes: _I64  # payload bytes


class Cursor:
    """Little-endian fields of one record, raising :class:`Damage` past its end."""

    __slots__ = ("buf", "end", "pos")

    def __init__(self, buf: memoryview | bytes, pos: int = 0, end: int | None = None) -> None:
        self.buf, self.pos = buf, pos
        self.end = len(buf) if end is None else min(end, len(buf))

    def take(self, n: int) -> memoryview:
        if n < 0 or self.pos + n > self.end:
            raise Damage(f"a field of {n} bytes at {self.pos} runs past the record end")
        view = memoryview(self.buf)[self.pos : self.pos + n]
        self.pos += n
        return view

    def uint(self, width: Literal[2, 4, 8]) -> int:
        return int.from_bytes(self.take(width), "little")

    def text(self) -> str:
        return bytes(self.take(self.uint(4))).decode("utf-8", "replace")

    def pairs(self) -> dict[int, int]:
        """A map of uint16 keys to uint64 values."""
        inner = Cursor(self.take(self.uint(4)))
        out = {}
        while inner.pos < inner.end:
            key = inner.uint(2)
            out[key] = inner.uint(8)
        return out


def u64_at(u8: _U8, at: _I64) -> npt.NDArray[np.uint64]:
    """The little-endian uint64 at each byte offset ``at`` of ``u8``."""
    out: npt.NDArray[np.uint64] = u8[at[:, None] + _EIGHT].view("<u8").reshape(-1)
    return out


def gather_rows(u8: _U8, at: _I64, width: int) -> _U8:
    """The ``width`` bytes from each offset ``at``, shape (n, width): a view if evenly spaced."""
    n = at.size
    if n > 2:
        step = int(at[1] - at[0])
        if step >= width and bool((np.diff(at) == step).all()):
            view: _U8 = np.lib.stride_tricks.as_strided(
                u8[int(at[0]) :], (n, width), (step, 1), writeable=False
            )
            return view
    gathered: _U8 = u8[at[:, None] + np.arange(width)]
    return gathered


def among(values: npt.NDArray[np.uint16], ids: set[int]) -> npt.NDArray[np.bool_]:
    """Which ``values`` are in ``ids`` (one comparison for the usual single id)."""
    mask: npt.NDArray[np.bool_] = (
        values == next(iter(ids)) if len(ids) == 1 else np.isin(values, list(ids))
    )
    return mask


def field_column(rows: _U8, start: int, dtype: str) -> npt.NDArray[Any]:
    """One little-endian field of each row of :func:`gather_rows`."""
    size = np.dtype(dtype).itemsize
    return np.ascontiguousarray(rows[:, start : start + size]).view(dtype)[:, 0]


def parse_schema(c: Cursor) -> Schema:
    sid, name, encoding = c.uint(2), c.text(), c.text()
    return Schema(sid, name, encoding, bytes(c.take(c.uint(4))).decode("utf-8", "replace"))


def parse_channel(c: Cursor) -> Channel:
    cid, schema_id = c.uint(2), c.uint(2)
    return Channel(cid, schema_id, c.text(), c.text())


def parse_chunk_index(c: Cursor) -> ChunkIndex:
    start_ns, end_ns, chunk_offset, length = (c.uint(8) for _ in range(4))
    offsets = c.pairs()
    if c.end - c.pos < 8 + 4:
        return ChunkIndex(chunk_offset, length, start_ns, end_ns, offsets)
    c.take(8)  # message index length
    c.take(c.uint(4))  # compression
    stored, inflated = c.uint(8), c.uint(8)
    return ChunkIndex(chunk_offset, length, start_ns, end_ns, offsets, stored, inflated)


def parse_statistics(c: Cursor) -> Statistics:
    count = c.uint(8)
    c.take(2 + 4 + 4 + 4)  # schema, channel, attachment, metadata counts
    chunks, start_ns, end_ns = c.uint(4), c.uint(8), c.uint(8)
    return Statistics(count, chunks, start_ns, end_ns, c.pairs())


def index_entries(body: memoryview) -> tuple[int, npt.NDArray[np.uint64]]:
    """Channel id and the (log time, offset) rows, shape (n, 2), of a Message Index record."""
    c = Cursor(body)
    channel, length = c.uint(2), c.uint(4)
    rows = np.frombuffer(c.take(length - length % 16), "<u8").reshape(-1, 2)
    return channel, rows


@dataclass(frozen=True)
class RecordWalk:
    messages: _I64  # record starts, file order
    others: list[tuple[int, int, int]]  # opcode, start, content length
    stop: int  # where the walk ended
    problem: str | None  # why it ended before the end, with ``{at}`` for where


def _hint_runs(u8: _U8, hints: _I64, end: int) -> tuple[_I64, _I64, _I64]:
    """Candidate Message starts that check out, their record ends, and the last of each run."""
    cand = hints[(hints >= 0) & (hints <= end - 9)]
    if cand.size > 1 and not bool((cand[1:] > cand[:-1]).all()):
        cand = np.sort(cand)
        cand = cand[np.append(True, cand[1:] != cand[:-1])]
    rows = gather_rows(u8, cand, 9)
    length = field_column(rows, 1, "<u8")
    ok = (rows[:, 0] == MESSAGE) & (length >= MESSAGE_HEAD)
    ok &= length <= (end - 9 - cand).astype(np.uint64)
    cand = cand[ok]
    ends = cand + 9 + length[ok].astype(np.int64)
    last_flags = np.append(ends[:-1] != cand[1:], True)
    run_id = np.cumsum(last_flags) - last_flags
    return cand, ends, np.flatnonzero(last_flags)[run_id]


def _stride_run(u8: _U8, start: int, length: int, end: int, window: int) -> int:
    """How many Message records of content ``length`` follow one another from ``start``."""
    stride = 9 + length
    n = min(window, (end - start) // stride)
    if n <= 0:
        return 0
    at = start + stride * np.arange(n, dtype=np.int64)
    ok = (u8[at] == MESSAGE) & (u64_at(u8, at + 1) == length)
    return n if bool(ok.all()) else int(np.argmin(ok))


def walk_records(
    data: bytes | memoryview, start: int, end: int, hints: _I64 | None, stop_at_other: bool
) -> RecordWalk:
    """Walk the records of ``data[start:end]``, collecting Message starts in bulk.

    Validated runs of hinted candidates (from Message Index records) and runs of records of one
    length are taken in one step each; anything else goes one record at a time.
    """
    u8 = np.frombuffer(data, np.uint8)
    pieces: list[_I64] = []
    singles: list[int] = []
    others: list[tuple[int, int, int]] = []
    cand = ends = last = np.zeros(0, np.int64)
    if hints is not None and hints.size:
        cand, ends, last = _hint_runs(u8, hints, end)
    hinted = bool(cand.size)
    window, cooldown, backoff = 16, 0, 1
    pos, problem = start, None
    while pos < end:
        if hinted and (k := int(np.searchsorted(cand, pos))) < cand.size and cand[k] == pos:
            j = int(last[k])
            if singles:
                pieces.append(np.array(singles, np.int64))
                singles = []
            pieces.append(cand[k : j + 1])
            pos = int(ends[j])
            continue
        if pos + 9 > end:
            problem = "a record header at {at} is cut off"
            break
        opcode, length = RECORD.unpack_from(data, pos)
        if length > end - pos - 9:
            problem = f"the record at {{at}} claims {length} bytes, past the end"
            break
        after = pos + 9 + length
        if opcode != MESSAGE:
            if stop_at_other:
                break
            if opcode not in (SCHEMA, CHANNEL):  # all that a chunk may hold besides messages
                problem = f"a record of opcode {opcode:#04x} at {{at}}, which no chunk holds"
                break
            others.append((opcode, pos, length))
            pos = after
            continue
        if length < MESSAGE_HEAD:
            problem = f"the message at {{at}} is {length} bytes, too short"
            break
        singles.append(pos)
        pos = after
        if hinted:
            continue
        if cooldown:
            cooldown -= 1
            continue
        run = _stride_run(u8, after, length, end, window)
        if run:
            if singles:
                pieces.append(np.array(singles, np.int64))
                singles = []
            pieces.append(after + (9 + length) * np.arange(run, dtype=np.int64))
            pos = after + (9 + length) * run
        window = min(window * 4, 1 << 20) if run == window else window
        if run >= 4:
            backoff = 1
        else:
            cooldown, backoff = backoff, min(2 * backoff, 1024)
    if singles:
        pieces.append(np.array(singles, np.int64))
    messages = np.concatenate(pieces) if pieces else np.zeros(0, np.int64)
    return RecordWalk(messages, others, pos, problem)


def decompress(compression: str, data: memoryview, size: int, cut: bool) -> bytes | memoryview:
    """The records of a chunk; for a chunk cut short (``cut``), as many as can be recovered.

    Within the budget of :mod:`imuchar.io.inflate`: a chunk that claims more than its stored
    bytes can honestly hold, or inflates to more than it claims, is :class:`Damage`.
    """
    if compression == "":
        return data
    if compression not in ("zstd", "lz4"):
        raise Damage(f"it uses compression {compression[:20]!r}, which imuchar does not read")
    if cut:
        return salvage(compression, data, size)[0]
    return inflate(compression, data, size)
