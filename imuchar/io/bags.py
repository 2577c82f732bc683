"""From a message container (MCAP, ROS 1 bag, ROS 2 bag) to the common ImuLog.

The container yields raw batches chunk by chunk; each batch is decoded at once into arrays
sized from the file's index, so the peak memory is about the decoded arrays, not the file.
Topic choice, time stamps and the checks on them live here, shared by every container.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from imuchar.errors import ImucharError, InputError, LogError, OptionError, ReadInterrupted
from imuchar.io.columns import ABSURD_VALUE
from imuchar.io.files import watch_interrupts
from imuchar.io.memory import check_memory
from imuchar.io.messages import (
    IMU,
    IMU_TYPES,
    VECTOR3_STAMPED,
    Container,
    Parallel,
    Parts,
    Progress,
    ProgressFactory,
    TopicInfo,
)
from imuchar.io.scales import require_scale, require_sensor_unit
from imuchar.io.timing import TimeAnalysis, analyse_time_ns, timing_warnings
from imuchar.notices import Message, Notice, Option, notice, say
from imuchar.records import SENSORS, ImuLog, LogSource, Sensor, SensorSeries

TimeSource = Literal["header", "log"]


@dataclass(frozen=True)
class _Wanted:
    """Which topic gives which sensor, and from which field."""

    topic: TopicInfo
    sensors: tuple[Sensor, ...]


def _describe(t: TopicInfo) -> str:
    count = f"{t.count} msgs" if t.count >= 0 else "count unknown"
    rate = f", {t.rate_hz:.4g} Hz" if t.rate_hz else ""
    return f"{t.topic} ({t.msgtype}, {count}{rate})"


def choose_topics(
    path: str,
    topics: Iterable[TopicInfo],
    *,
    topic: str | None = None,
    gyro_topic: str | None = None,
    accel_topic: str | None = None,
) -> tuple[_Wanted, ...]:
    """The topics to read: the one IMU topic, or the ones the options name.

    Raises
    ------
    InputError
        A named topic that is missing or of a type imuchar does not read, conflicting options,
        or several IMU topics and none chosen (the message lists each with type, count, rate).
    LogError
        No IMU topic in the log.
    """
    by_name = {t.topic: t for t in topics}
    imu_like = [t for t in by_name.values() if t.msgtype in IMU_TYPES]

    def named(name: str, option: str, allowed: tuple[str, ...]) -> TopicInfo:
        found = by_name.get(name)
        if found is None:
            listing = ", ".join(_describe(t) for t in imu_like) or "no IMU topic"
            raise InputError(
                say("{path}: no topic {name!r}; {option} takes one of: {listing}", path=path,
                    name=name, option=Option(option), listing=listing)
            )  # fmt: skip
        if found.msgtype not in allowed:
            raise InputError(
                say("{path}: {name} is {msgtype}; {option} needs {allowed}", path=path,
                    name=name, msgtype=found.msgtype, option=Option(option),
                    allowed=" or ".join(allowed))
            )  # fmt: skip
        return found

    if topic is not None and (gyro_topic or accel_topic):
        raise InputError(
            say("{topic} reads one sensor_msgs/Imu topic; with {gyro_topic} or {accel_topic}, "
                "leave {topic} out", topic=Option("topic"), gyro_topic=Option("gyro_topic"),
                accel_topic=Option("accel_topic"))
        )  # fmt: skip
    if gyro_topic or accel_topic:
        wanted: list[_Wanted] = []
        if gyro_topic:
            wanted.append(_Wanted(named(gyro_topic, "gyro_topic", IMU_TYPES), ("gyro",)))
        if accel_topic:
            info = named(accel_topic, "accel_topic", IMU_TYPES)
            if wanted and wanted[0].topic.topic == info.topic:
                return (_Wanted(info, ("gyro", "accel")),)
            wanted.append(_Wanted(info, ("accel",)))
        return tuple(wanted)
    if topic is not None:
        return (_Wanted(named(topic, "topic", (IMU,)), ("gyro", "accel")),)
    imus = [t for t in imu_like if t.msgtype == IMU]
    if len(imus) == 1:
        return (_Wanted(imus[0], ("gyro", "accel")),)
    if len(imus) > 1:
        listing = "; ".join(_describe(t) for t in imus)
        raise InputError(
            say("{path} has {n} sensor_msgs/Imu topics: {listing}; pass {topic} (or another of "
                "them)", path=path, n=len(imus), listing=listing,
                topic=Option("topic", imus[0].topic))
        )  # fmt: skip
    vectors = [t for t in imu_like if t.msgtype == VECTOR3_STAMPED]
    if vectors:
        listing = "; ".join(_describe(t) for t in vectors)
        raise InputError(
            say("{path} has no sensor_msgs/Imu topic but geometry_msgs/Vector3Stamped ones: "
                "{listing}; pass {gyro_topic} and/or {accel_topic}", path=path, listing=listing,
                gyro_topic=Option("gyro_topic", "NAME", placeholder=True),
                accel_topic=Option("accel_topic", "NAME", placeholder=True))
        )  # fmt: skip
    listing = "; ".join(_describe(t) for t in by_name.values()) or "no topics at all"
    raise LogError(
        f"{path}: no sensor_msgs/Imu or geometry_msgs/Vector3Stamped topic (found {listing}); "
        "record the IMU's topic, or export it to CSV"
    )


class _Growing:
    """Arrays filled batch by batch; preallocated from the index count, grown if it was off.

    With ``header`` stamps the log times are kept only until a non-zero header stamp is seen
    (they are the fallback of a log whose header stamps are all zero); with log time the
    header stamps are not kept at all.  At a day at 1 kHz either array is 0.7 GB.
    """

    def __init__(
        self, expected: int, n_sensors: int, time: TimeSource, *, shared: Parallel | None = None
    ) -> None:
        # shared: exactly ``expected`` rows in memory shared with the parts' runner (each part
        # fills its share of the file into a slot of them); else at least 1024, grown as needed
        n = max(expected, 1) if shared else max(expected, 1024)
        empty: Any = shared.shared_empty if shared is not None else np.empty
        self.stamp: npt.NDArray[np.int64] | None = empty(n, np.int64) if time == "header" else None
        self.log: npt.NDArray[np.int64] | None = empty(n, np.int64)
        # one (n, 3) array per sensor: the series take them as they are, without a copy
        self.vectors = [empty((n, 3), np.float64) for _ in range(n_sensors)]
        self.size = 0
        self.grown = False  # whether the arrays had to be replaced by larger ones

    def slot(self, start: int, stop: int) -> _Growing:
        """A store of rows ``start:stop`` of these arrays (views): what one part fills."""
        out = _Growing.__new__(_Growing)
        out.stamp = None if self.stamp is None else self.stamp[start:stop]
        out.log = None if self.log is None else self.log[start:stop]
        out.vectors = [v[start:stop] for v in self.vectors]
        out.size, out.grown = 0, False
        return out

    def extend(self, stamp: npt.NDArray[np.int64], log: npt.NDArray[np.int64],
               vectors: list[npt.NDArray[np.float64]]) -> None:  # fmt: skip
        end = self.size + stamp.size
        capacity = self.vectors[0].shape[0]
        if end > capacity:
            grow = max(end, int(capacity * 1.5))
            self.stamp = None if self.stamp is None else np.resize(self.stamp, grow)
            self.log = None if self.log is None else np.resize(self.log, grow)
            self.vectors = [np.resize(v, (grow, 3)) for v in self.vectors]
            self.grown = True
        if self.stamp is not None:
            self.stamp[self.size : end] = stamp
            if self.log is not None and stamp.size and stamp.any():
                self.log = None  # the header stamps are not all zero: no fallback needed
        if self.log is not None:
            self.log[self.size : end] = log
        for mine, given in zip(self.vectors, vectors, strict=True):
            mine[self.size : end] = given
        self.size = end


class _Progress:
    """Where a read is (bytes read so far, ``position``), shown by the display ``factory``
    makes, if any."""

    def __init__(self, container: Container, factory: ProgressFactory | None) -> None:
        self.position = 0
        self.total = container.size_bytes
        self._shown: Progress | None = None
        if factory is not None:
            self._shown = factory(container.path, self.total)

    def __call__(self, position: int) -> None:
        if position <= self.position:
            return
        if self._shown is not None:
            self._shown(position)
            if position >= self.total:
                self._shown.close()
                self._shown = None
        self.position = position


def _fill(
    container: Container,
    infos: dict[str, _Wanted],
    store: dict[str, _Growing],
    log_times: bool,
    advance: Callable[[int], None],
) -> None:
    """Decode every batch of ``container`` into ``store``."""
    from imuchar.io.decode import decode

    for batch in container.batches(list(infos), log_times=log_times):
        w = infos[batch.topic]
        decoded = decode(
            batch,
            w.topic.msgtype,
            w.topic.encoding,
            w.topic.definition,
            md5=container.md5(batch.topic),
            start_index=store[batch.topic].size,
            source=container.path,
        )
        if w.topic.msgtype == VECTOR3_STAMPED:
            assert decoded.vector is not None
            vectors = [decoded.vector]
        else:
            parts = {"gyro": decoded.angular_velocity, "accel": decoded.linear_acceleration}
            vectors = [parts[s] for s in w.sensors]  # type: ignore[misc]
        store[batch.topic].extend(decoded.stamp_ns, decoded.log_time_ns, vectors)
        advance(batch.position)


def _parts(
    container: Container, parts: Parts | None, wanted: tuple[_Wanted, ...]
) -> tuple[Container, ...]:
    """The parts to read at once: as many as ``parts.count`` allows, each of at least the
    runner's ``MIN_SAMPLES`` messages (with about equal shares of the messages asked for:
    :meth:`~imuchar.io.messages.Container.split`).

    No memory budget: every part is decoded into its slot of the same arrays, in memory shared
    with the copies, so a copy holds only its chunk buffers.
    """
    if parts is None:
        return (container,)
    count = parts.count
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise OptionError("parts", count, "give a whole number of parts, at least 1")
    fewest = min(w.topic.count for w in wanted)  # -1 where the index does not say
    n = min(count, fewest // max(1, parts.runner.MIN_SAMPLES))
    if n < 2:
        return (container,)
    return container.split(n, [w.topic.topic for w in wanted])


_Filled = dict[str, tuple[int, bool, bool]]  # topic: messages, grown, log times let go


def _filled(store: dict[str, _Growing]) -> _Filled:
    return {name: (g.size, g.grown, g.log is None) for name, g in store.items()}


def _fill_in_parts(
    container: Container,
    parts: tuple[Container, ...],
    infos: dict[str, _Wanted],
    store: dict[str, _Growing],
    time: TimeSource,
    log_times: bool,
    advance: _Progress,
    interrupted: Callable[[], bool],
    runner: Parallel,
) -> None:
    """:func:`_fill`, the first part here and the others by ``runner`` at the same time.

    Every part is decoded into its slot of one set of arrays in shared memory (its place from
    the counts the index gives each part), so nothing comes back but how many messages went
    in.  The first part's bar moves for the whole file.  Where a part meets damage (a
    warning), an error, or another count than its index says, the parts are put aside and the
    whole file is read here, in one piece: its warnings then say what was lost since the last
    message read before, and its errors name a message by its place in the file, as always.
    """
    counts = [{t.topic: t.count for t in part.topics()} for part in parts]
    if all(c.get(name, -1) >= 0 for c in counts for name in infos):
        whole = {
            name: _Growing(sum(c[name] for c in counts), len(w.sensors), time, shared=runner)
            for name, w in infos.items()
        }
        starts = {name: np.cumsum([0] + [c[name] for c in counts]).tolist() for name in infos}
        slots = [
            {name: whole[name].slot(starts[name][k], starts[name][k + 1]) for name in infos}
            for k in range(len(parts))
        ]
        scale = container.size_bytes / max(1, parts[0].size_bytes)
        last = container.size_bytes - 1  # the bar closes at the end, when every part is in

        def first() -> tuple[_Filled, list[Notice]]:
            bar = lambda at: advance(min(int(at * scale), last))  # noqa: E731
            _fill(parts[0], infos, slots[0], log_times, bar)
            return _filled(slots[0]), parts[0].warnings

        def later(k: int) -> Callable[[], tuple[_Filled, list[Notice]]]:
            def read() -> tuple[_Filled, list[Notice]]:
                _fill(parts[k], infos, slots[k], log_times, lambda at: None)
                return _filled(slots[k]), parts[k].warnings

            return read

        try:
            done = runner.in_parallel([first, *(later(k) for k in range(1, len(parts)))])
        except ImucharError:
            if interrupted():
                raise
            done = []
        whole_read = bool(done) and all(
            not warned and got[name][:2] == (counts[k][name], False)
            for k, (got, warned) in enumerate(done)
            for name in infos
        )
        if whole_read:
            for name, g in whole.items():
                g.size = g.vectors[0].shape[0] if sum(c[name] for c in counts) else 0
                if any(got[name][2] for got, _ in done):
                    g.log = None  # a part met a non-zero header stamp: no fallback needed
                store[name] = g
            return
        del whole, slots, done  # let the shared arrays go before the read in one piece
    for part in parts:
        part.warnings.clear()
    for name, w in infos.items():
        store[name] = _Growing(w.topic.count, len(w.sensors), time)
    _fill(container, infos, store, log_times, advance)


def read_container(
    container: Container,
    *,
    topic: str | None = None,
    gyro_topic: str | None = None,
    accel_topic: str | None = None,
    time: TimeSource = "header",
    progress: ProgressFactory | None = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    sensor: Sensor | None = None,
    parts: Parts | None = None,
    gyro_scale: float | None = None,
    accel_scale: float | None = None,
) -> ImuLog:
    """The ImuLog of the IMU topic(s) of a container.

    Parameters
    ----------
    container : Container
        An opened MCAP file, ROS 1 bag or ROS 2 bag.
    topic : str, optional
        The sensor_msgs/Imu topic, when the log has several.
    gyro_topic, accel_topic : str, optional
        Separate topics for the two sensors (sensor_msgs/Imu or geometry_msgs/Vector3Stamped,
        as RealSense cameras publish them), possibly at different rates.
    time : {"header", "log"}
        Time stamps from ``header.stamp`` (default) or the log (receive) time.  Header stamps
        that are all zero fall back to log time, with a warning.
    progress : callable, optional
        What shows the read's progress (:data:`imuchar.io.messages.ProgressFactory`;
        :func:`imuchar.app.progress.bar` draws a bar on a terminal).
    gyro_unit, accel_unit : str, optional
        What the messages really hold, when a driver breaks the ROS convention (rad/s,
        m/s^2): ``"deg/s"``, ``"g"``, or any unit of the sensor's dimension that pint reads
        (``"mrad/s"``, ``"mg"``); the samples are converted to SI.
    gyro_scale, accel_scale : float, optional
        Factor applied to the raw values before the unit (raw counts times the unit per count).
    sensor : {"gyro", "accel"}, optional
        Read only this sensor (half the memory of a long log).
    parts : Parts, optional
        Read the file in up to ``parts.count`` parts at once, each but the first run by
        ``parts.runner`` (:func:`imuchar.app.read.read_log` passes the forked copies of
        :mod:`imuchar.app.forked`), where the container can be cut
        (:meth:`~imuchar.io.messages.Container.split`: an MCAP file with its summary).  The log
        is the same whatever it is; without it the file is read here in one piece.

    Raises
    ------
    OptionError
        A ``time`` or ``sensor`` that is not a choice.
    InputError, LogError
        See :func:`choose_topics`; undecodable messages; no messages on a topic; time that
        never advances; NaN or Inf samples.
    """
    scales = _scales(container.path, gyro_unit, accel_unit, gyro_scale, accel_scale)
    wanted = _wanted(container, topic, gyro_topic, accel_topic, time, sensor)
    # A container whose log times cost a read of their own (skips_log_times) is read without
    # them: only a topic whose header stamps are all zero needs them, and then the file is
    # read a second time, with them.
    log_times = not (time == "header" and container.skips_log_times)
    before = len(container.warnings)  # what opening the container and its topics said
    store = _read(container, wanted, time, log_times, progress, parts)
    if not log_times and _needs_log_times(wanted, store):
        del store  # its arrays go before the second read makes its own
        del container.warnings[before:]  # the second read says again what the first did
        store = _read(container, wanted, time, True, progress, parts)
    return _log(container, wanted, store, time, scales)


def _wanted(
    container: Container,
    topic: str | None,
    gyro_topic: str | None,
    accel_topic: str | None,
    time: TimeSource,
    sensor: Sensor | None,
) -> tuple[_Wanted, ...]:
    """The topics to read and the sensors each gives (:func:`choose_topics`, narrowed to
    ``sensor``), once the options are checked and the memory is known to suffice."""
    path = container.path
    if time not in ("header", "log"):
        raise OptionError("time", time, "not a choice", ("header", "log"))
    wanted = choose_topics(
        path, container.topics(), topic=topic, gyro_topic=gyro_topic, accel_topic=accel_topic
    )
    if sensor is not None:
        if sensor not in SENSORS:
            raise OptionError("sensor", sensor, "not a choice", SENSORS)
        wanted = tuple(_Wanted(w.topic, (sensor,)) for w in wanted if sensor in w.sensors)
        if not wanted:
            raise InputError(f"{path}: the chosen topics give no {sensor} samples")
    counts = [w.topic.count for w in wanted]
    if min(counts) >= 0:  # the index gives every count
        axes = sum(3 * len(w.sensors) for w in wanted)
        check_memory(path, max(counts), axes, one_sensor=sensor is not None)
    return wanted


def _read(
    container: Container,
    wanted: tuple[_Wanted, ...],
    time: TimeSource,
    log_times: bool,
    progress: ProgressFactory | None,
    parts: Parts | None,
) -> dict[str, _Growing]:
    """The messages of the ``wanted`` topics, decoded into one store each (in parts at once
    where ``parts`` and the container allow); ``log_times=False`` asks the container to leave
    them out.  Ctrl-C, or an error that a library made of it, is a :class:`ReadInterrupted`."""
    infos = {w.topic.topic: w for w in wanted}
    store = {name: _Growing(w.topic.count, len(w.sensors), time) for name, w in infos.items()}
    cut = _parts(container, parts, wanted)
    advance = _Progress(container, progress)
    with watch_interrupts() as interrupted:
        try:
            if len(cut) == 1 or parts is None:
                _fill(container, infos, store, log_times, advance)
            else:
                _fill_in_parts(
                    container, cut, infos, store, time, log_times, advance, interrupted,
                    parts.runner,
                )  # fmt: skip
            if interrupted():  # a library turned Ctrl-C into an error of its own, then a warning
                raise KeyboardInterrupt
        except (KeyboardInterrupt, Exception) as exc:
            if isinstance(exc, ReadInterrupted) or not (
                isinstance(exc, KeyboardInterrupt) or interrupted()
            ):
                raise
            raise _how_far(container, wanted, store, advance) from exc
    advance(container.size_bytes)
    return store


def _how_far(
    container: Container,
    wanted: tuple[_Wanted, ...],
    store: dict[str, _Growing],
    advance: _Progress,
) -> ReadInterrupted:
    """The interruption of a read: messages read of those the index counts, else bytes."""
    counts = [w.topic.count for w in wanted]
    if min(counts) > 0:
        done = sum(g.size for g in store.values())
        return ReadInterrupted(container.path, done, sum(counts), "messages")
    return ReadInterrupted(container.path, advance.position, container.size_bytes, "bytes")


def _needs_log_times(wanted: tuple[_Wanted, ...], store: dict[str, _Growing]) -> bool:
    """Whether a topic's stamps are to be its log times (its header stamps are all zero), so
    that a read that left the log times out is to be done again; a topic with fewer than two
    messages, met first, is refused before its stamps count."""
    for w in wanted:
        got = store[w.topic.topic]
        if got.size < 2:
            return False
        if not _header_usable(got):
            return True
    return False


def _log(
    container: Container,
    wanted: tuple[_Wanted, ...],
    store: dict[str, _Growing],
    time: TimeSource,
    scales: dict[Sensor, float],
) -> ImuLog:
    """The ImuLog of the stores of a read: each topic's samples checked, their time analysed,
    and the readers' warnings with those of the checks."""
    path = container.path
    warnings: list[Notice] = list(container.warnings)  # the parts' are empty: _fill_in_parts
    series: dict[Sensor, SensorSeries] = {}
    time_source: TimeSource = time
    for w in wanted:
        name = w.topic.topic
        stamps, time_source = _stamps(path, name, store[name], time_source, warnings)
        vectors = [v[: store[name].size] for v in store[name].vectors]
        stamps, vectors = _drop_bad(path, name, stamps, vectors, warnings)
        analysis = analyse_time_ns(stamps, label=f"{path}: {name}", hint=_hint(time, time_source))
        warnings.extend(_on_topic(name, line) for line in analysis.notes)
        warnings.extend(_on_topic(name, line) for line in timing_warnings(analysis.timing))
        series.update(_series(w, analysis, vectors, scales))
    topic_text = ", ".join(f"{s}={w.topic.topic}" for w in wanted for s in w.sensors)
    if len(wanted) == 1:
        topic_text = wanted[0].topic.topic
    source = LogSource(path, container.format, topic_text, time_source)
    return ImuLog(source, series.get("gyro"), series.get("accel"), tuple(warnings))


def _header_usable(got: _Growing) -> bool:
    """Whether a topic's stamps are its header stamps: asked for, and not all zero."""
    return got.stamp is not None and (got.log is None or bool(np.any(got.stamp[: got.size])))


def _stamps(
    path: str, name: str, got: _Growing, time_source: TimeSource, warnings: list[Notice]
) -> tuple[npt.NDArray[np.int64], TimeSource]:
    """The stamps of topic ``name``: its header stamps, or its log times where the header
    stamps are all zero (a warning, and ``time_source`` becomes ``log``) or were not asked
    for.  The store lets both arrays go."""
    if got.size == 0:
        raise LogError(
            say("{path}: topic {name} has no messages; record the IMU, or choose another topic "
                "with {topic}", path=path, name=name, topic=Option("topic"))
        )  # fmt: skip
    if got.size == 1:
        raise LogError(f"{path}: topic {name} has a single message; an analysis needs many "
                       "(minutes of them): record for longer")  # fmt: skip
    usable, header, log = _header_usable(got), got.stamp, got.log
    got.stamp = got.log = None  # the arrays not used below are let go
    if usable:
        assert header is not None
        return header[: got.size], time_source
    assert log is not None  # kept until a non-zero header stamp, or for time="log"
    if header is not None:
        warnings.append(
            notice("read.stamps_zero", "{topic}: every header.stamp is zero; using the log time "
                   "instead", topic=name)
        )  # fmt: skip
        time_source = "log"
    return log[: got.size], time_source


def _drop_bad(
    path: str,
    name: str,
    stamps: npt.NDArray[np.int64],
    vectors: list[npt.NDArray[np.float64]],
    warnings: list[Notice],
) -> tuple[npt.NDArray[np.int64], list[npt.NDArray[np.float64]]]:
    """The messages of topic ``name`` without those whose values are NaN, Inf or absurd
    (each kind a warning); a LogError if nothing, or a single message, is left."""
    # Two plain reductions tell a clean log (NaN fails both comparisons); only a log
    # that is not clean pays for the per-message masks.
    clean = all(bool(v.max() <= ABSURD_VALUE) and bool(v.min() >= -ABSURD_VALUE) for v in vectors)
    if clean:
        return stamps, vectors
    values = np.hstack(vectors)
    bad = np.asarray(~np.isfinite(values).all(axis=1))
    with np.errstate(invalid="ignore"):
        absurd = (np.abs(values) > ABSURD_VALUE).any(axis=1) & ~bad
    if not (bad.any() or absurd.any()):
        return stamps, vectors
    n_bad = int(bad.sum()) + int(absurd.sum())
    if n_bad >= bad.size - 1:
        raise LogError(
            f"{path}: {n_bad} of {bad.size} messages on {name} have NaN, Inf or absurd "
            f"(beyond {ABSURD_VALUE:g}) values; nothing is left to analyse: the driver "
            "or the log is broken"
        )
    if bad.any():
        warnings.append(
            notice("read.nonfinite_dropped", "{topic}: dropped {count} messages with NaN or Inf "
                   "values (the first is message {first}); they count as missing samples (gaps)",
                   topic=name, count=int(bad.sum()), first=int(np.argmax(bad)))
        )  # fmt: skip
    if absurd.any():
        k = int(np.argmax(absurd))
        worst = float(values[k][np.argmax(np.abs(values[k]))])
        warnings.append(
            notice("read.absurd_dropped", "{topic}: dropped {count} messages with values beyond "
                   "{limit:g} in size (the first is message {first}, {worst:.3g}): damaged data, "
                   "no IMU measures that; they count as missing samples (gaps)", topic=name,
                   count=int(absurd.sum()), limit=ABSURD_VALUE, first=k, worst=worst)
        )  # fmt: skip
    keep = ~(bad | absurd)
    return stamps[keep], [v[keep] for v in vectors]


def _hint(time: TimeSource, time_source: TimeSource) -> Message:
    """What to try when the stamps of a topic cannot be analysed."""
    if time == "header" and time_source == "header":
        return say("try {time} (the receive time)", time=Option("time", "log"))
    if time == "header":  # fell back to the log time
        return say("and every header.stamp is zero: the log holds no usable time")
    return say("try {time} (the sensor's stamps)", time=Option("time", "header"))


def _on_topic(topic: str, line: Notice) -> Notice:
    """A notice of the time analysis (``time.*``) said of ``topic``: ``/imu: ...``, the topic
    in its ``topic`` field."""
    return Notice("{topic}: " + line.template, {**line.fields, "topic": topic}, line.code,
                  line.channel)  # fmt: skip


def _series(
    w: _Wanted,
    analysis: TimeAnalysis,
    vectors: list[npt.NDArray[np.float64]],
    scales: dict[Sensor, float],
) -> dict[Sensor, SensorSeries]:
    """The sensors of one topic, on the time axis of ``analysis``, scaled to SI."""
    name = w.topic.topic
    series: dict[Sensor, SensorSeries] = {}
    for k, sensor in enumerate(w.sensors):
        data = analysis.take(vectors[k])
        base = data.base
        if isinstance(base, np.ndarray) and base.nbytes > data.nbytes:
            data = data.copy()  # a view of a larger growing array: keep only the samples
        scale = scales.get(sensor, 1.0)
        if scale != 1.0:
            data *= scale
        series[sensor] = SensorSeries(
            sensor=sensor,
            time_s=analysis.time_s,
            data=data,
            timing=analysis.timing,
            columns=tuple(f"{name}:{f}" for f in _fields(w.topic.msgtype, sensor)),
        )
    return series


def open_container(path: str, format: str) -> Container:
    """The container reader of ``format`` (``mcap``, ``ros1``, ``ros2``) on ``path``."""
    if format == "mcap":
        from imuchar.io.mcap import McapContainer

        return McapContainer(path)
    if format == "ros1":
        from imuchar.io.ros1 import Ros1BagContainer

        return Ros1BagContainer(path)
    if format == "ros2":
        from imuchar.io.ros2 import Ros2BagContainer

        return Ros2BagContainer(path)
    raise OptionError("format", format, "not a message container format", ("mcap", "ros1", "ros2"))


def _scales(
    label: str,
    gyro_unit: str | None,
    accel_unit: str | None,
    gyro_scale: float | None,
    accel_scale: float | None,
) -> dict[Sensor, float]:
    """Each sensor's factor from the values in the messages to SI (the unit and the raw
    scale options), checked before the read."""
    out: dict[Sensor, float] = {}
    given: tuple[tuple[Sensor, str | None, float | None], ...] = (
        ("gyro", gyro_unit, gyro_scale),
        ("accel", accel_unit, accel_scale),
    )
    for sensor, unit, raw in given:
        factor = 1.0 if unit is None else require_sensor_unit(unit, sensor, label)
        if raw is not None:
            factor *= require_scale(raw, sensor, label)
        out[sensor] = factor
    return out


def _fields(msgtype: str, sensor: Sensor) -> tuple[str, ...]:
    if msgtype == VECTOR3_STAMPED:
        return ("vector.x", "vector.y", "vector.z")
    field = "angular_velocity" if sensor == "gyro" else "linear_acceleration"
    return (f"{field}.x", f"{field}.y", f"{field}.z")
