"""What a message container (MCAP file, ROS 1 bag, ROS 2 bag) hands to the decoders.

A container reader lists its topics (:class:`TopicInfo`) and yields the raw messages of the
topics asked for, one chunk at a time (:class:`RawBatch`), so that the caller decodes each batch
straight into preallocated arrays and the whole file is never held in memory.  The decoders in
:mod:`imuchar.io.decode` turn batches into numbers.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Collection, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol, TypeVar

import numpy as np
import numpy.typing as npt

from imuchar.notices import Notice

#: Message encodings: ROS 2 CDR (``cdr``, as MCAP's ``cdr`` and rosbag2 store it) or ROS 1.
MessageEncoding = Literal["cdr", "ros1"]

IMU = "sensor_msgs/msg/Imu"
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
#: The message types imuchar reads.
IMU_TYPES = (IMU, VECTOR3_STAMPED)


def normalise_type(name: str) -> str:
    """``sensor_msgs/Imu`` (ROS 1, MCAP ros1 schemas) -> ``sensor_msgs/msg/Imu`` (ROS 2)."""
    parts = name.strip().split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return name.strip()


_T = TypeVar("_T")


class Parallel(Protocol):
    """What runs the parts of a read at once (:mod:`imuchar.app.forked` is one): pieces of
    work run together, results in order, and arrays in memory they all share."""

    MIN_SAMPLES: int

    def in_parallel(self, pieces: Sequence[Callable[[], _T]]) -> list[_T]: ...

    def shared_empty(self, shape: Any, dtype: Any) -> npt.NDArray[Any]: ...


@dataclass(frozen=True)
class Parts:
    """Read a file in up to ``count`` parts at once, run by ``runner``."""

    count: int
    runner: Parallel


#: A progress display for a read: given the file and its size in bytes, a callback that takes
#: the bytes read so far, and ``close()`` at the end (``imuchar.app.progress`` has a bar).
class Progress(Protocol):
    def __call__(self, position: int) -> None: ...

    def close(self) -> None: ...


ProgressFactory = Callable[[str, int], Progress]


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a container.

    Attributes
    ----------
    topic : str
    msgtype : str
        Normalised type name (:func:`normalise_type`), e.g. ``sensor_msgs/msg/Imu``.
    encoding : str
        ``cdr``, ``ros1``, or whatever else the file says (then only listed, never decoded).
    count : int
        Number of messages, from the file's index or statistics; -1 when unknown.
    first_ns, last_ns : int or None
        Log (receive) time of the first and last message, ns since the epoch, when known.
    definition : str or None
        The message definition the file embeds (ros2msg / ros1msg text), when it has one.
    """

    topic: str
    msgtype: str
    encoding: str
    count: int = -1
    first_ns: int | None = None
    last_ns: int | None = None
    definition: str | None = None

    @property
    def rate_hz(self) -> float | None:
        """Mean message rate from the count and the time span, Hz (None if unknown)."""
        if self.count < 2 or self.first_ns is None or self.last_ns is None:
            return None
        span = (self.last_ns - self.first_ns) * 1e-9
        return (self.count - 1) / span if span > 0 else None


@dataclass(frozen=True)
class RawBatch:
    """Raw messages of one topic from one chunk of a container.

    Attributes
    ----------
    topic : str
    log_time_ns : ndarray of int64, shape (n,)
        Log (receive) time of each message, ns since the epoch.
    buffer : ndarray of uint8, shape (b,)
        Bytes that hold the serialized messages (a decompressed chunk, or their concatenation).
    offsets : ndarray of int64, shape (n,)
        Where each message starts in ``buffer``.
    sizes : ndarray of int64, shape (n,)
        Length of each message in bytes.
    position : int
        How far into the file the reader has got, bytes (for a progress bar).
    """

    topic: str
    log_time_ns: npt.NDArray[np.int64]
    buffer: npt.NDArray[np.uint8]
    offsets: npt.NDArray[np.int64]
    sizes: npt.NDArray[np.int64]
    position: int = 0

    def __len__(self) -> int:
        return int(self.offsets.size)

    def message(self, i: int) -> bytes:
        """The bytes of message ``i`` (for the generic, per-message decoder)."""
        start = int(self.offsets[i])
        return self.buffer[start : start + int(self.sizes[i])].tobytes()


class Container(Protocol):
    """A file of messages that imuchar can read chunk by chunk.

    Attributes
    ----------
    path : str
    format : str
        ``mcap``, ``ros1`` or ``ros2`` (as in :attr:`imuchar.records.LogSource.format`).
    size_bytes : int
        Size of the file(s), for a progress bar.
    warnings : list of Notice
        One each about damage met so far (a chunk that failed its CRC and was skipped, a file
        cut short: what was lost, in messages or in time; codes ``damage.*``) and what else
        the reader noted.  Filled while reading.
    skips_log_times : bool
        Whether ``batches(..., log_times=False)`` leaves the log times zero.
    """

    path: str
    format: str
    size_bytes: int
    warnings: list[Notice]
    skips_log_times: bool

    def topics(self) -> tuple[TopicInfo, ...]:
        """Every topic, with counts where the file's index gives them."""
        ...

    def batches(self, topics: Collection[str], *, log_times: bool = True) -> Iterator[RawBatch]:
        """Raw messages of ``topics``, in file order, one batch per chunk and topic.

        With ``log_times=False`` a container whose log times cost a read of their own (a ROS 2
        sqlite3 bag: 30 % of its read) may leave ``log_time_ns`` zero; it says so with
        :attr:`skips_log_times`.
        """
        ...

    def md5(self, topic: str) -> str | None:
        """The ROS 1 MD5 sum of the message definition of ``topic``, where the container gives
        one (a ROS 1 bag's connection header); else None.  :func:`imuchar.io.decode.decode`
        takes it to tell a standard definition."""
        ...

    def split(self, n: int, topics: Collection[str]) -> tuple[Container, ...]:
        """Up to ``n`` containers of consecutive parts of the file, to read in parallel, each
        with about an equal share of the messages of ``topics``.

        Their batches, one part after the other, are the batches of the whole; each keeps its
        own :attr:`warnings`, :attr:`size_bytes` (the bytes it covers) and counts (in
        :meth:`topics`).  ``(self,)`` where the file cannot be cut (no index to cut it by, or
        damage).
        """
        ...


def even_runs(counts: npt.NDArray[np.int64], n: int) -> list[tuple[int, int]]:
    """Up to ``n`` consecutive runs ``(start, stop)`` of the rows of ``counts`` (a file's
    chunks; a column per channel asked for) holding about equal numbers of messages: how
    :meth:`Container.split` cuts a file; none where nothing is asked for."""
    weights = np.cumsum(counts.sum(axis=1))
    if not weights.size or weights[-1] == 0:
        return []
    cuts = np.searchsorted(weights, weights[-1] * np.arange(1, n) / n, side="right")
    edges = sorted({0, *cuts.tolist(), len(weights)})
    return list(itertools.pairwise(edges))


def part_topics(
    topics: tuple[TopicInfo, ...], owners: Sequence[str], counts: npt.NDArray[np.int64]
) -> tuple[TopicInfo, ...]:
    """``topics`` with the counts of one part of the file: ``counts[j]`` messages of the
    channel whose topic is ``owners[j]``; -1 (unknown) for the topics asked for by none."""
    per_topic: dict[str, int] = {}
    for owner, k in zip(owners, counts.tolist(), strict=True):
        per_topic[owner] = per_topic.get(owner, 0) + int(k)
    return tuple(dataclasses.replace(t, count=per_topic.get(t.topic, -1)) for t in topics)
