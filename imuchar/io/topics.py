"""Which topics of a message container to read: :func:`choose_topics`.

The one sensor_msgs/Imu topic of a log, or the topics the options name (``topic``, or
``gyro_topic`` and ``accel_topic``), each with the sensors it gives (:class:`Wanted`); where the
choice is not clear, the message lists the candidates with their type, count and rate.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from imuchar.errors import InputError, LogError
from imuchar.io.messages import IMU, IMU_TYPES, VECTOR3_STAMPED, TopicInfo
from imuchar.notices import Option, say
from imuchar.records import Sensor


@dataclass(frozen=True)
class Wanted:
    """Which topic gives which sensor, and from which field."""

    topic: TopicInfo
    sensors: tuple[Sensor, ...]


def _describe(t: TopicInfo) -> str:
    count = f"{t.count} msgs" if t.count >= 0 else "count unknown"
    rate = f", {t.rate_hz:.4g} Hz" if t.rate_hz else ""
    return f"{t.topic} ({t.msgtype}, {count}{rate})"


def _named(
    path: str, by_name: dict[str, TopicInfo], name: str, option: str, allowed: tuple[str, ...]
) -> TopicInfo:
    """The topic ``name`` that ``option`` names, if the log has it and it is of an ``allowed``
    type."""
    found = by_name.get(name)
    if found is None:
        imu_like = [t for t in by_name.values() if t.msgtype in IMU_TYPES]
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


def choose_topics(
    path: str,
    topics: Iterable[TopicInfo],
    *,
    topic: str | None = None,
    gyro_topic: str | None = None,
    accel_topic: str | None = None,
) -> tuple[Wanted, ...]:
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
    if topic is not None and (gyro_topic or accel_topic):
        raise InputError(
            say("{topic} reads one sensor_msgs/Imu topic; with {gyro_topic} or {accel_topic}, "
                "leave {topic} out", topic=Option("topic"), gyro_topic=Option("gyro_topic"),
                accel_topic=Option("accel_topic"))
        )  # fmt: skip
    if gyro_topic or accel_topic:
        wanted: list[Wanted] = []
        if gyro_topic:
            gyro = _named(path, by_name, gyro_topic, "gyro_topic", IMU_TYPES)
            wanted.append(Wanted(gyro, ("gyro",)))
        if accel_topic:
            info = _named(path, by_name, accel_topic, "accel_topic", IMU_TYPES)
            if wanted and wanted[0].topic.topic == info.topic:
                return (Wanted(info, ("gyro", "accel")),)
            wanted.append(Wanted(info, ("accel",)))
        return tuple(wanted)
    if topic is not None:
        return (Wanted(_named(path, by_name, topic, "topic", (IMU,)), ("gyro", "accel")),)
    imus = [t for t in imu_like if t.msgtype == IMU]
    if len(imus) == 1:
        return (Wanted(imus[0], ("gyro", "accel")),)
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
