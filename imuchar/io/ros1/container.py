"""The ROS 1 bag reader, :class:`Ros1BagContainer`: topics from the index, batches by chunk."""

from __future__ import annotations

import copy
import os
from collections.abc import Collection, Iterator
from dataclasses import dataclass, replace
from typing import BinaryIO

import numpy as np
import numpy.typing as npt

from imuchar.errors import LogError, LogFormatError
from imuchar.io.damage import MOST_CHANNELS, Crowded, Damage, crowded, in_file
from imuchar.io.files import require_file
from imuchar.io.messages import (
    Container,
    RawBatch,
    TopicInfo,
    even_runs,
    normalise_type,
    part_topics,
)
from imuchar.io.ros1.chunks import Records, decompress_chunk, read_chunk, scan_chunk
from imuchar.io.ros1.records import (
    BAG,
    MAGIC,
    Chunk,
    ChunkInfo,
    Connection,
    Skip,
    chunk_at,
    chunk_of,
    field_value,
    file_record,
    index_times,
    read_index,
    uint_field,
    walk_chunks,
)
from imuchar.notices import Notice, notice

__all__ = ["Ros1BagContainer"]

_Bytes = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class _Summary:
    connections: dict[int, Connection]
    infos: list[ChunkInfo] | None  # None: no usable index, read the chunks one by one
    announced_chunks: int  # chunk_count of the bag header (0 if unknown)
    cut_short: bool  # the header points past the end of the file
    topics: tuple[TopicInfo, ...]
    topic_conns: dict[str, tuple[int, ...]]
    origin_ns: int | None


class Ros1BagContainer:
    """A ROS 1 bag (format 2.0), read chunk by chunk (:class:`imuchar.io.messages.Container`).

    Parameters
    ----------
    path : str or path-like
        The ``.bag`` file.

    Attributes
    ----------
    path : str
    format : str
        ``"ros1"``.
    size_bytes : int
        Size of the file (of the bytes it covers, for a part from :meth:`split`).
    warnings : list of Notice
        One per damage met (a missing or damaged index, a damaged or cut chunk: codes
        ``damage.*``), with the messages or the time span lost.  Filled by :meth:`topics` and
        :meth:`batches`.

    Raises
    ------
    LogNotFoundError
        If the file does not exist.
    LogError
        If it is empty or cannot be read.
    LogFormatError
        If it is not a ROS 1 bag of format 2.0.

    Notes
    -----
    With an intact index, :meth:`topics` reads only the index; :meth:`batches` reads only the
    chunks that hold the topics asked for, each once.  Without a usable index (a recording
    that was never closed, a file cut short, a damaged index) both parse the chunks from the
    start of the file and skip what does not parse.  ROS 1 has no checksums: bytes flipped
    inside message data are not detected here; the decoder sees absurd values.
    """

    format = "ros1"
    skips_log_times = False  # log times come with every message record

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = str(path)
        self.warnings: list[Notice] = []
        self.size_bytes = self._file_bytes = require_file(path).stat().st_size
        with self._open() as file:
            head = file.read(len(MAGIC))
        if head != MAGIC:
            if head.startswith(b"#ROSBAG V"):
                version = head[9:].strip().decode("ascii", "replace")
                raise LogFormatError(
                    f"{self.path}: a ROS bag of version {version}; imuchar reads version 2.0: "
                    "convert it with `rosbag fix` first"
                )
            raise LogFormatError(
                f"{self.path}: not a ROS 1 bag (it starts with {head[:8]!r}, not {MAGIC[:8]!r});"
                " give a .bag file of format 2.0"
            )
        self._cache: _Summary | None = None
        self._part: tuple[int, int] | None = None  # a run of the indexed chunks (see split)
        self._part_topics: tuple[TopicInfo, ...] = ()  # and the part's own counts

    def topics(self) -> tuple[TopicInfo, ...]:
        """Every topic, with counts and first / last log times (ns) from the index.

        Raises
        ------
        LogError
            If the file cannot be read, or nothing of it is readable.
        """
        return self._part_topics or self._summary().topics

    def md5(self, topic: str) -> str | None:
        """The MD5 sum of the message definition of ``topic`` (None for an unknown topic)."""
        conns = self._summary().topic_conns.get(topic, ())
        return self._summary().connections[conns[0]].md5sum if conns else None

    def split(self, n: int, topics: Collection[str]) -> tuple[Container, ...]:
        """The bag as up to ``n`` parts, each a run of the chunks its index lists holding about
        an equal share of the messages of ``topics``
        (:meth:`imuchar.io.messages.Container.split`).

        Only a bag whose index was read without damage is split; any other gives ``(self,)``.
        """
        summary = self._summary()
        infos = summary.infos
        if n < 2 or self._part is not None or infos is None or self.warnings or len(infos) < n:
            return (self,)
        conns = {c: t for t in topics for c in summary.topic_conns.get(t, ())}
        counts = np.array([[info.counts.get(c, 0) for c in conns] for info in infos], np.int64)
        runs = even_runs(counts.reshape(len(infos), len(conns)), n)
        if len(runs) < 2:
            return (self,)
        parts = []
        for a, b in runs:
            part = copy.copy(self)
            part._part = (a, b)
            part.warnings = []
            start = infos[a].pos if a else 0
            part.size_bytes = (infos[b].pos if b < len(infos) else self._file_bytes) - start
            owners = list(conns.values())
            part._part_topics = part_topics(summary.topics, owners, counts[a:b].sum(axis=0))
            parts.append(part)
        return tuple(parts)

    def batches(self, topics: Collection[str], *, log_times: bool = True) -> Iterator[RawBatch]:
        """Raw messages of ``topics``, in file order: one batch per chunk and topic.

        Each batch's ``buffer`` is the decompressed chunk, shared by the batches of that chunk;
        ``log_time_ns`` are the record times of the bag.  Damaged chunks are skipped and
        reported in :attr:`warnings`.

        Raises
        ------
        LogError
            If the file cannot be read, or none of the messages of ``topics`` is readable.
        """
        summary = self._summary()
        wanted = {c: t for t in topics for c in summary.topic_conns.get(t, ())}
        if not wanted:
            return
        read = 0
        try:
            with self._open() as file:
                chunks = self._indexed_chunks(file, summary, wanted)
                if summary.infos is None:
                    chunks = self._walked_chunks(file, summary, wanted)
                for records, buffer, position in chunks:
                    read += len(records)
                    yield from _split(records, buffer, wanted, position)
        except OSError as exc:
            raise LogError(f"{self.path}: cannot read ({exc.strerror or exc}); check it") from exc
        if self._part is None:
            expected = sum(i.count for i in summary.topics if i.topic in set(wanted.values()))
        else:
            expected = sum(info.counts.get(c, 0) for info in self._infos(summary) for c in wanted)
        if read == 0 and expected > 0:
            said = str(self.warnings[-1]).removeprefix(f"{self.path}: ") if self.warnings else ""
            raise LogError(
                f"{self.path}: none of the {expected} messages of {', '.join(sorted(topics))} "
                f"is readable ({said}); the file is too damaged to read: use another copy"
            )

    # -- reading ---------------------------------------------------------------------------

    def _open(self) -> BinaryIO:
        try:
            return open(self.path, "rb")  # closed by the callers' with
        except OSError as exc:
            raise LogError(f"{self.path}: cannot open ({exc.strerror or exc}); check it") from exc

    def _warn(self, said: Notice) -> None:
        line = in_file(self.path, said)
        if line not in self.warnings:
            self.warnings.append(line)

    def _summary(self) -> _Summary:
        if self._cache is None:
            try:
                with self._open() as file:
                    self._cache = self._load(file)
            except Crowded as exc:
                raise crowded(self.path, exc) from None
            except OSError as exc:
                raise LogError(
                    f"{self.path}: cannot read ({exc.strerror or exc}); check it"
                ) from exc
        return self._cache

    def _load(self, file: BinaryIO) -> _Summary:
        size, announced, index_pos, conn_count, cut_short = self._file_bytes, 0, 0, 0, False
        try:
            rec = file_record(file, size, len(MAGIC))
            h, f = rec.header, rec.fields
            if rec.op != BAG:
                raise Damage("the bag header record is missing")
            index_pos, conn_count = (
                uint_field(h, f, "index_pos", 8),
                uint_field(h, f, "conn_count", 4),
            )
            announced = uint_field(h, f, "chunk_count", 4)
            encrypted = "encryptor" in f and field_value(h, f, "encryptor")
        except Damage as exc:
            why = notice("damage.bag_header", "its bag header is damaged ({problem})",
                         problem=str(exc))  # fmt: skip
        else:
            if encrypted:
                raise LogFormatError(f"{self.path}: an encrypted bag; decrypt it with ROS first")
            if index_pos == 0:
                why = notice("damage.index_missing", "it has no index (index_pos is 0: the "
                             "recording was not closed; `rosbag reindex` rebuilds it)")  # fmt: skip
            elif index_pos > size:
                why = notice("damage.truncated", "it is cut short (its index should start at "
                             "byte {index_pos})", index_pos=index_pos)  # fmt: skip
                cut_short = True
            else:
                try:
                    conns, infos = read_index(file, size, index_pos, conn_count, announced)
                    return self._indexed_summary(file, conns, infos)
                except Damage as exc:
                    why = notice("damage.index", "its index is damaged or cut ({problem})",
                                 problem=str(exc))  # fmt: skip
        self._warn(
            Notice(why.template + "; reading its chunks one by one from the start", why.fields,
                   why.code)
        )  # fmt: skip
        summary = self._walked_summary(file)
        return replace(summary, announced_chunks=announced, cut_short=cut_short)

    def _indexed_summary(
        self, file: BinaryIO, conns: dict[int, Connection], infos: list[ChunkInfo]
    ) -> _Summary:
        stats: dict[int, list[int]] = {}
        edges: dict[int, Chunk | None] = {}
        for c in conns:
            holding = [i for i in infos if i.counts.get(c)]
            if not holding:
                continue
            times = []
            for info, pick in ((holding[0], 0), (holding[-1], 1)):
                if info.pos not in edges:
                    try:
                        edges[info.pos] = chunk_of(
                            file,
                            self._file_bytes,
                            file_record(file, self._file_bytes, info.pos),
                            len(info.counts),
                            with_data=False,
                        )
                    except Damage:
                        edges[info.pos] = None
                chunk = edges[info.pos]
                entries = chunk.index.get(c) if chunk is not None and chunk.index else None
                if entries is not None and entries.size:
                    ns = index_times(entries)
                    times.append(int(ns.min() if pick == 0 else ns.max()))
                else:
                    times.append(info.start_ns if pick == 0 else info.end_ns)
            stats[c] = [sum(i.counts[c] for i in holding), *times]
        return self._summarise(conns, stats, infos)

    def _walked_summary(self, file: BinaryIO) -> _Summary:
        conns: dict[int, Connection] = {}
        stats: dict[int, list[int]] = {}
        for decompress_all in (False, True):
            for item in walk_chunks(file, self._file_bytes, conns):
                if isinstance(item, Skip):
                    continue
                if item.index and not decompress_all and all(c in conns for c in item.index):
                    by_conn = {c: index_times(e) for c, e in item.index.items()}
                else:  # learn the connections inside, count the records that parse
                    try:
                        buf, _ = decompress_chunk(item)
                    except Damage:
                        continue
                    records, found, _, _ = scan_chunk(buf, np.frombuffer(buf, np.uint8))
                    conns.update((c.conn, c) for c in found if c.conn not in conns)
                    if len(conns) > MOST_CHANNELS:
                        raise Crowded(f"it has more than {MOST_CHANNELS:,} connections")
                    if decompress_all:
                        continue
                    by_conn = {
                        int(c): records.time_ns[records.conn == c] for c in set(records.conn)
                    }
                for c, times in by_conn.items():
                    if times.size:
                        now = stats.setdefault(c, [0, int(times.min()), int(times.max())])
                        now[:] = [
                            now[0] + times.size,
                            min(now[1], times.min()),
                            max(now[2], times.max()),
                        ]
            if all(c in conns for c in stats):
                break  # else a connection record sits in a chunk read by its index only
        if not conns:
            raise LogError(
                f"{self.path}: a ROS 1 bag of which nothing is readable (no intact chunk or "
                "connection record); the file is too damaged to read: use another copy"
            )
        return self._summarise(conns, stats, None)

    def _summarise(
        self,
        conns: dict[int, Connection],
        stats: dict[int, list[int]],
        infos: list[ChunkInfo] | None,
    ) -> _Summary:
        """The topics from connections and per-connection [count, first ns, last ns]."""
        by_topic: dict[str, list[Connection]] = {}
        for c in sorted(conns):
            by_topic.setdefault(conns[c].topic, []).append(conns[c])
        topics, topic_conns = [], {}
        for topic, group in by_topic.items():
            same = [
                c for c in group if (c.msgtype, c.md5sum) == (group[0].msgtype, group[0].md5sum)
            ]
            if len(same) < len(group):
                self._warn(
                    notice("read.mixed_types", "topic {topic} has connections of other types "
                           "than {msgtype}; only those of {msgtype} are read", topic=topic,
                           msgtype=group[0].msgtype)
                )  # fmt: skip
            have = [stats[c.conn] for c in same if c.conn in stats]
            topic_conns[topic] = tuple(c.conn for c in same)
            topics.append(
                TopicInfo(
                    topic,
                    normalise_type(group[0].msgtype),
                    "ros1",
                    sum(s[0] for s in have),
                    min(s[1] for s in have) if have else None,
                    max(s[2] for s in have) if have else None,
                    group[0].definition,
                )
            )
        orphans = sum(n for c, (n, _, _) in stats.items() if c not in conns)
        if orphans:
            self._warn(
                notice("damage.orphans", "{count} messages belong to connections whose "
                       "connection record is lost; they are skipped", count=orphans)
            )  # fmt: skip
        origin = min((s[1] for s in stats.values()), default=None)
        return _Summary(conns, infos, 0, False, tuple(topics), topic_conns, origin)

    def _infos(self, summary: _Summary) -> list[ChunkInfo]:
        """The chunk infos of the index, or of this part of it."""
        infos = summary.infos or []
        return infos if self._part is None else infos[self._part[0] : self._part[1]]

    def _indexed_chunks(
        self, file: BinaryIO, summary: _Summary, wanted: dict[int, str]
    ) -> Iterator[tuple[Records, _Bytes, int]]:
        """The wanted records of every chunk the index lists (of this part) that holds some."""
        for info in self._infos(summary):
            ids = [c for c in wanted if info.counts.get(c)]
            if not ids:
                continue
            expected = sum(info.counts[c] for c in ids)
            try:
                chunk = chunk_at(file, self._file_bytes, info)
                got = read_chunk(chunk, ids)
            except Damage as exc:
                span = self._span(summary, info.start_ns, info.end_ns)
                self._lost(wanted, info.pos, str(exc), f"{expected} of its {expected}", span)
                continue
            n = len(got.records)
            if n < expected:
                after = int(got.records.time_ns.max()) if n else info.start_ns
                span = self._span(summary, after, info.end_ns)
                said = f"{expected - n} of its {expected}"
                problem = got.problem or "its records disagree with the index"
                self._lost(wanted, info.pos, problem, said, span)
            elif got.problem:
                self._whole(wanted, info.pos, got.problem, n)
            if n:
                yield got.records, got.buffer, chunk.end

    def _walked_chunks(
        self, file: BinaryIO, summary: _Summary, wanted: dict[int, str]
    ) -> Iterator[tuple[Records, _Bytes, int]]:
        """The wanted records of every chunk found from the start of the file."""
        ids, seen, read, read_bytes, inflated, tail_lost = list(wanted), 0, 0, 0, 0, False
        last: int | None = None
        pending: list[Skip] = []
        for item in walk_chunks(file, self._file_bytes, dict(summary.connections)):
            tail_lost = item.end >= self._file_bytes and (
                isinstance(item, Skip) or item.problem is not None
            )
            if isinstance(item, Chunk):
                seen += 1
                try:
                    got = read_chunk(item, ids)
                except Damage as exc:
                    item = Skip(item.pos, item.end, f"a chunk: {exc}")
            if isinstance(item, Skip):
                pending.append(item)
                continue
            records = got.records
            if len(records):
                self._skips(summary, pending, read / max(read_bytes, 1), last, records)
                pending = []
            expected = item.count(ids)
            inflated += got.scanned
            if expected is None:  # estimate from the density of the chunks read so far
                lost = round(got.missing * (read + len(records)) / max(inflated, 1))
                said = f"about {lost}"
            else:
                lost = expected - len(records)
                said = f"{lost} of its {expected}"
            if lost > 0:
                after = int(records.time_ns.max()) if len(records) else last
                problem = got.problem or "its records disagree with its index data"
                self._lost(wanted, item.pos, problem, said, self._span(summary, after))
            elif got.problem:
                self._whole(wanted, item.pos, got.problem, len(records))
            read, read_bytes = read + len(records), read_bytes + item.end - item.pos
            if len(records):
                last = max(last or 0, int(records.time_ns.max()))
                yield records, got.buffer, item.end
        self._skips(summary, pending, read / max(read_bytes, 1), last, None)
        missing = summary.announced_chunks - seen
        if (tail_lost or summary.cut_short) and missing > 0 and seen:
            self._warn(
                notice("damage.chunks_missing", "its header announces {announced} chunks and "
                       "the file holds {seen}: about {lost} more messages lost {span}",
                       announced=summary.announced_chunks, seen=seen,
                       lost=round(missing * read / seen), span=self._span(summary, last))
            )  # fmt: skip

    def _span(self, summary: _Summary, after: int | None, before: int | None = None) -> str:
        """``after 1.250 s into the log`` and the like, from log times in ns."""

        def at(time_ns: int) -> str:
            return f"{(time_ns - (summary.origin_ns or 0)) * 1e-9:.3f} s"

        if after is None:
            return "from the start of the log" if before is None else f"before {at(before)}"
        if before is None:
            return f"after {at(after)} into the log"
        return f"between {at(after)} and {at(before)} into the log"

    def _lost(self, wanted: dict[int, str], pos: int, problem: str, said: str, span: str) -> None:
        """Warn about a damaged chunk: ``said`` messages were lost, ``span`` says when."""
        names = ", ".join(sorted(set(wanted.values())))
        self._warn(
            notice("damage.chunk", "the chunk at byte {at} is damaged ({problem}): {lost} "
                   "messages of {topics} lost {span}", at=pos, problem=problem, lost=said,
                   topics=names, span=span)
        )  # fmt: skip

    def _whole(self, wanted: dict[int, str], pos: int, problem: str, n: int) -> None:
        """Warn about a chunk that lies about itself but whose ``n`` messages were all read."""
        self._warn(
            notice("damage.chunk_read", "the chunk at byte {at} is damaged ({problem}); all its "
                   "{count} messages of {topics} were read", at=pos, problem=problem, count=n,
                   topics=", ".join(sorted(set(wanted.values()))))
        )  # fmt: skip

    def _skips(
        self,
        summary: _Summary,
        skips: list[Skip],
        per_byte: float,
        before: int | None,
        records: Records | None,
    ) -> None:
        """Warn about bytes of the file skipped by the sequential parse."""
        after = None if records is None else int(records.time_ns.min())
        for skip in skips:
            if skip.end >= self._file_bytes:
                self._warn(
                    notice("damage.tail_lost", "the file ends inside a record at byte {at} "
                           "({problem}); what followed it is lost", at=skip.start,
                           problem=skip.reason)
                )  # fmt: skip
                continue
            self._warn(
                notice("damage.skipped", "bytes {at}-{resumed} skipped ({problem}): about {lost} "
                       "messages lost {span}", at=skip.start, resumed=skip.end,
                       problem=skip.reason, lost=round((skip.end - skip.start) * per_byte),
                       span=self._span(summary, before, after))
            )  # fmt: skip


def _split(
    records: Records, buffer: _Bytes, wanted: dict[int, str], position: int
) -> Iterator[RawBatch]:
    """One batch per topic of the wanted records of a chunk."""
    topics = dict.fromkeys(wanted.values())
    for topic in topics:
        part = records
        if len(topics) > 1:
            part = records.take(np.isin(records.conn, [c for c, t in wanted.items() if t == topic]))
        if len(part):
            yield RawBatch(topic, part.time_ns, buffer, part.offset, part.size, position)
