"""One pass over the data section of an MCAP file, with damage skipped and reported."""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np
import numpy.typing as npt

from imuchar.io.damage import MOST_CHANNELS, Crowded, Damage
from imuchar.io.mcap.records import (
    BLOCK,
    CHANNEL,
    CHUNK,
    DATA_END,
    KIND,
    LOG_TIME_AT,
    MAGIC,
    MESSAGE,
    MESSAGE_HEAD,
    MESSAGE_INDEX,
    PAYLOAD_AT,
    RECORD,
    SCHEMA,
    Channel,
    Cursor,
    Group,
    Schema,
    Summary,
    among,
    crc32,
    decompress,
    field_column,
    gather_rows,
    index_entries,
    parse_channel,
    parse_schema,
    u64_at,
    walk_records,
)
from imuchar.notices import Notice, say

_I64 = npt.NDArray[np.int64]


def _clock(ns: int, t0_ns: int) -> str:
    """``m:ss.s`` (or ``h:mm:ss.s``) of ``ns`` after ``t0_ns``."""
    seconds = max(0.0, (ns - t0_ns) * 1e-9)
    hours, rest = divmod(seconds, 3600.0)
    minutes, sec = divmod(rest, 60.0)
    if hours:
        return f"{int(hours)}:{int(minutes):02d}:{sec:04.1f}"
    return f"{int(minutes)}:{sec:04.1f}"


class FileView:
    """Byte ranges of an open file, read in blocks of :data:`BLOCK` bytes (a range longer than
    a block, a whole chunk, is read as one block).

    The file is read, never mapped into memory: a mapped file that shrinks while it is read
    (cut by another program) ends the process with SIGBUS, where a read gives fewer bytes,
    which the walk reports as damage like any file cut short.
    """

    def __init__(self, file: BinaryIO, size: int) -> None:
        self._file = file
        self.size = size
        self.base = 0
        self.data: bytes | memoryview = b""

    def get(self, pos: int, n: int) -> memoryview:
        """Up to ``n`` bytes at ``pos`` (fewer at the end of the file, or of a file that shrank
        since it was opened)."""
        end = min(pos + n, self.size)
        if not (self.base <= pos and end <= self.base + len(self.data)):
            self._file.seek(pos)
            self.data = self._file.read(max(n, BLOCK))
            self.base = pos
        return memoryview(self.data)[pos - self.base : end - self.base]


@dataclass(frozen=True)
class _Span:
    """``m:ss.s-m:ss.s`` of a chunk, formatted only when a warning needs it."""

    walk: FileWalk
    start_ns: int
    end_ns: int

    def __str__(self) -> str:
        return f"{self.walk.clock(self.start_ns)}-{self.walk.clock(self.end_ns)}"


class FileWalk:
    """One pass over the data section of an MCAP file.

    ``schemas`` and ``channels`` are the container's, completed with the records met in the
    data; ``warn`` takes each line about damage.
    """

    def __init__(
        self,
        summary: Summary,
        topics: set[str] | None,
        *,
        schemas: dict[int, Schema],
        channels: dict[int, Channel],
        warn: Callable[[Notice], None],
    ) -> None:
        self.schemas, self.channels, self.report = schemas, channels, warn
        self.summary = summary
        self.topics = topics
        stats = summary.statistics if summary.ok else None
        self.t0_ns: int | None = stats.start_ns if stats and stats.message_count else None
        self.last_ns: int | None = None
        self.damaged: list[Notice] = []
        self.by_offset = {ci.offset: ci for ci in summary.chunks} if summary.ok else {}

    def warn(self, code: str, template: str, /, **fields: object) -> None:
        """A notice of damage (``code``, ``template`` and its ``fields``) to the container."""
        said = Notice(template, fields, code)
        self.damaged.append(said)
        self.report(said)

    def clock(self, ns: int) -> str:
        return _clock(ns, ns if self.t0_ns is None else self.t0_ns)

    def wanted(self) -> set[int] | None:
        if self.topics is None:
            return None
        return {c.id for c in self.channels.values() if c.topic in self.topics}

    def keep(self, data: bytes | memoryview, starts: _I64, position: int) -> Group | None:
        """The records at ``starts`` of the wanted channels, as a group (None if none)."""
        u8 = np.frombuffer(data, np.uint8)
        if not starts.size:
            return None
        rows = gather_rows(u8, starts, PAYLOAD_AT)
        channels = field_column(rows, 9, "<u2")
        wanted = self.wanted()
        if wanted is not None:
            mask = among(channels, wanted)
            if not mask.any():
                return None
            if not mask.all():
                starts, channels, rows = starts[mask], channels[mask], rows[mask]
        times = field_column(rows, LOG_TIME_AT, "<i8").astype(np.int64)
        sizes = field_column(rows, 1, "<u8").astype(np.int64) - MESSAGE_HEAD
        if self.t0_ns is None:
            self.t0_ns = int(times[0])
        self.last_ns = int(times[-1])
        return Group(position, u8, starts, channels, times, sizes)

    def register(self, data: bytes | memoryview, others: list[tuple[int, int, int]]) -> None:
        """Schema and Channel records met in the data."""
        for opcode, pos, length in others:
            if opcode not in (SCHEMA, CHANNEL):
                continue
            try:
                c = Cursor(data, pos + 9, pos + 9 + length)
                if opcode == SCHEMA:
                    schema = parse_schema(c)
                    self.schemas.setdefault(schema.id, schema)
                else:
                    channel = parse_channel(c)
                    self.channels.setdefault(channel.id, channel)
                    if len(self.channels) > MOST_CHANNELS:
                        raise Crowded(f"it has more than {MOST_CHANNELS:,} channels")
            except Damage as exc:
                self.warn(
                    "damage.record", "a {kind} at byte {at} is damaged ({problem}); skipped it",
                    kind=("schema", "channel")[opcode - SCHEMA], at=pos, problem=str(exc),
                )  # fmt: skip

    def skippable(self, pos: int, length: int) -> bool:
        """Whether the chunk index says this chunk holds only channels that are not wanted."""
        index = self.by_offset.get(pos)
        wanted = self.wanted()
        if index is None or index.length != 9 + length or wanted is None:
            return False
        ids = set(index.index_offsets)
        return bool(ids) and ids <= set(self.channels) and not ids & wanted

    def run(self, view: FileView, part: tuple[int, int] | None = None) -> Iterator[Group]:
        """The groups of the data section, or of the bytes ``part`` (start, stop) of it."""
        pos, end = (len(MAGIC), self.summary.data_end) if part is None else part
        data_end_seen = False
        while pos < end:
            head = view.get(pos, 9)
            if len(head) < 9:
                self.lost_tail(pos, None)
                return
            opcode, length = RECORD.unpack(head)
            if opcode == 0 or length > end - pos - 9:  # opcode 0 is no record (zeros)
                if opcode == CHUNK and not self.summary.footer and self.plausible(view, pos, end):
                    yield from self.cut_chunk(view, pos, end)
                    return
                resumed = self.resync(view, pos + 1, end)
                if resumed is None:
                    self.lost_tail(pos, opcode)
                    return
                problem = (
                    say("the record at byte {at} has opcode 0, which no record has", at=pos)
                    if opcode == 0 else
                    say("the record at byte {at} claims {length} bytes, more than the file "
                        "holds", at=pos, length=length)
                )  # fmt: skip
                self.warn(
                    "damage.skipped", "{problem}; skipped bytes {at}-{resumed}{lost}",
                    problem=problem, at=pos, resumed=resumed, lost=self.between(view, resumed),
                )  # fmt: skip
                pos = resumed
                continue
            if opcode == MESSAGE:
                pos = yield from self.top_level(view, pos, end, length)
            elif opcode == CHUNK:
                pos = yield from self.chunk(view, pos, length, end)
            else:
                if opcode in (SCHEMA, CHANNEL):
                    self.register(view.get(pos, 9 + length), [(opcode, 0, length)])
                data_end_seen = opcode == DATA_END
                pos += 9 + length
                if data_end_seen:
                    break
        if not self.summary.footer and not self.damaged and end == self.summary.data_end:
            if data_end_seen:
                self.warn(
                    "damage.no_footer",
                    "the file has no footer (cut short after its data); all messages read",
                )
            else:
                last = "the start" if self.last_ns is None else self.clock(self.last_ns)
                self.warn(
                    "damage.truncated", "the file ends at byte {at} without its data-end record "
                    "or footer (cut short): messages after {last} may be lost", at=end, last=last,
                )  # fmt: skip

    def lost_tail(self, pos: int, opcode: int | None) -> None:
        """The file ends (or is damaged for good) inside the record at ``pos``."""
        what = "the header of a record" if opcode is None else f"a {KIND.get(opcode, 'record')}"
        where = "is damaged from" if self.summary.footer else "ends inside"
        self.warn("damage.tail_lost", "the file {where} {what} at byte {at}; read nothing after "
                  "it{lost}", where=where, what=what, at=pos, lost=self.since_last())  # fmt: skip

    def cut_chunk(self, view: FileView, pos: int, end: int) -> Iterator[Group]:
        """What can be recovered of a chunk that the end of the file cuts short."""
        group = self.decode_chunk(view.get(pos + 9, end - pos - 9), pos, None, 0, cut=True)
        if group is not None:
            yield group

    def between(self, view: FileView, resumed: int) -> str:
        """``; messages between A and B lost``: the last time read and the first at ``resumed``."""
        opcode = view.get(resumed, 1)[0]
        head = view.get(resumed + (9 if opcode == CHUNK else LOG_TIME_AT), 8)
        if self.last_ns is None or len(head) < 8:
            return self.since_last()
        after = int.from_bytes(head, "little")
        return f"; messages between {self.clock(self.last_ns)} and {self.clock(after)} lost"

    def since_last(self) -> str:
        return "" if self.last_ns is None else f"; messages after {self.clock(self.last_ns)} lost"

    def top_level(
        self, view: FileView, pos: int, end: int, length: int
    ) -> Generator[Group, None, int]:
        """Messages outside chunks, as many in a row as the current block holds."""
        view.get(pos, 9 + length)
        data, base = view.data, view.base
        walk = walk_records(data, pos - base, min(len(data), end - base), None, True)
        if base + walk.stop == pos:  # its length is wrong: go on where records make sense
            problem = str(walk.problem).format(at=f"byte {pos}")
            resumed = self.resync(view, pos + 1, end)
            if resumed is None:
                self.warn("damage.tail_lost", "{problem}; read nothing after it{lost}",
                          problem=problem, lost=self.since_last())  # fmt: skip
                return end
            self.warn("damage.skipped", "{problem}; skipped bytes {at}-{resumed}{lost}",
                      problem=problem, at=pos, resumed=resumed,
                      lost=self.between(view, resumed))  # fmt: skip
            return resumed
        group = self.keep(data, walk.messages, base + walk.stop)
        if group is not None:
            yield group
        return base + walk.stop

    def chunk(self, view: FileView, pos: int, length: int, end: int) -> Generator[Group, None, int]:
        """One chunk and the Message Index records after it; returns where the next record is."""
        after = pos + 9 + length
        if self.skippable(pos, length):
            return after
        body = view.get(pos + 9, length)
        hints, listed = [], 0
        while after + 9 <= end:
            opcode, size = RECORD.unpack(view.get(after, 9))
            if opcode != MESSAGE_INDEX or size > end - after - 9:
                break
            try:
                _, rows = index_entries(view.get(after + 9, size))
                hints.append(rows[:, 1].astype(np.int64))
                listed += rows.shape[0]
            except Damage:
                pass
            after += 9 + size
        group = self.decode_chunk(body, pos, np.concatenate(hints) if hints else None, listed)
        if group is not None:
            yield group
        return after

    def decode_chunk(
        self, body: memoryview, pos: int, hints: _I64 | None, listed: int, cut: bool = False
    ) -> Group | None:
        position = pos + 9 + len(body)
        try:
            c = Cursor(body)
            start_ns, end_ns, size, crc = c.uint(8), c.uint(8), c.uint(8), c.uint(4)
            compression = c.text()
            stored = c.uint(8)
            raw = c.take(min(stored, c.end - c.pos) if cut else stored)
        except Damage as exc:
            self.warn("damage.chunk", "the chunk at byte {at} is damaged ({problem}); skipped "
                      "it{lost}", at=pos, problem=str(exc), lost=self.since_last())  # fmt: skip
            return None
        if self.t0_ns is None:
            self.t0_ns = start_ns
        span = _Span(self, start_ns, end_ns)
        lost = f"{listed} messages" if listed else "its messages"
        try:
            records = decompress(compression, raw, size, cut)
        except Damage as exc:
            self.warn("damage.chunk_unreadable", "the chunk at byte {at} is unreadable: "
                      "{problem}; skipped {lost} ({span})", at=pos, problem=str(exc), lost=lost,
                      span=str(span))  # fmt: skip
            return None
        if not cut and len(records) != size:
            self.warn(
                "damage.chunk_size", "the chunk at byte {at} holds {got} bytes, not the {size} "
                "its header says; skipped {lost} ({span})", at=pos, got=len(records), size=size,
                lost=lost, span=str(span),
            )  # fmt: skip
            return None
        if crc and not cut and crc32(records) != crc:
            self.warn("damage.chunk_crc", "the chunk at byte {at} failed its CRC; skipped {lost} "
                      "({span})", at=pos, lost=lost, span=str(span))  # fmt: skip
            return None
        walk = walk_records(records, 0, len(records), hints, False)
        self.register(records, walk.others)
        group = self.keep(records, walk.messages, position)
        if cut:
            kept = walk.messages.size
            tail = (end_ns - (self.last_ns if kept and self.last_ns else start_ns)) * 1e-9
            self.warn(
                "damage.truncated", "the file ends inside the chunk at byte {at} ({span}): kept "
                "{kept} of its messages, the last {tail_s:.1f} s were lost", at=pos,
                span=str(span), kept=kept, tail_s=tail,
            )  # fmt: skip
        elif walk.problem is not None:
            self.warn(
                "damage.chunk_inside", "the chunk at byte {at} is damaged inside ({problem}); "
                "kept the {kept} messages before it ({span})", at=pos,
                problem=walk.problem.format(at=f"byte {walk.stop} of its records"),
                kept=walk.messages.size, span=str(span),
            )  # fmt: skip
        return group

    def resync(self, view: FileView, start: int, end: int) -> int | None:
        """The next byte from ``start`` where a chunk (or a run of messages) plainly begins."""
        later = [ci.offset for ci in self.summary.chunks if ci.offset >= start]
        if self.summary.ok and later:
            return min(later)
        pos = start
        while pos < end - 9:
            block = view.get(pos, BLOCK + 64)
            u8 = np.frombuffer(block, np.uint8)
            limit = max(0, len(u8) - 64)
            cand = np.flatnonzero((u8[:limit] == CHUNK) | (u8[:limit] == MESSAGE))
            if cand.size:
                length = u64_at(u8, cand + 1)
                room = (end - 9 - pos - cand).astype(np.uint64)
                fits = (length >= MESSAGE_HEAD) & (length <= room)
                for k in cand[fits].tolist():
                    if self.plausible(view, pos + k, end):
                        return pos + int(k)
            if limit == 0:
                break
            pos += limit
        return None

    def plausible(self, view: FileView, pos: int, end: int) -> bool:
        """Whether a chunk, or three messages of known channels in a row, start at ``pos``."""
        opcode, length = RECORD.unpack(view.get(pos, 9))
        if opcode == CHUNK:
            c = Cursor(view.get(pos + 9, 64))
            try:
                c.take(28)
                compression = bytes(c.take(c.uint(4))).decode("latin-1")
                return compression in ("", "lz4", "zstd") and c.uint(8) == length - c.pos
            except Damage:
                return False
        for _ in range(3):
            if pos + 9 > end:
                return False
            head = view.get(pos, 11)
            opcode, length = RECORD.unpack_from(head)
            channel = int.from_bytes(head[9:11], "little")
            if opcode != MESSAGE or length < MESSAGE_HEAD or length > end - pos - 9:
                return False
            if channel not in self.channels:
                return False
            pos += 9 + length
        return True
