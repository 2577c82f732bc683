"""Which messages go on which topic when a log is written as messages: :func:`plan_streams`."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import numpy.typing as npt

from imuchar.errors import InputError
from imuchar.io.messages import IMU, VECTOR3_STAMPED
from imuchar.notices import Option, say
from imuchar.records import ImuLog

__all__ = ["Clock", "MessageStream", "cdr_payload", "plan_streams", "ros1_rows", "stamps_ns"]

_I64 = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Clock:
    """The header stamps a format can hold: from the epoch (1970) up to ``end_ns`` (excluded)."""

    name: str
    end_ns: int


@dataclass(frozen=True)
class MessageStream:
    """The messages of one topic: their header stamps and the vectors each carries.

    Attributes
    ----------
    topic : str
    msgtype : str
        ``sensor_msgs/msg/Imu`` or ``geometry_msgs/msg/Vector3Stamped``.
    stamp_ns : ndarray of int64, shape (n,)
        Header stamps, ns since the epoch.
    vectors : dict
        Message field (``angular_velocity``, ``linear_acceleration`` or ``vector``) -> its
        values, shape (n, 3), in SI units; None for a sensor the log lacks.
    """

    topic: str
    msgtype: str
    stamp_ns: _I64
    vectors: dict[str, npt.NDArray[np.float64] | None]


def stamps_ns(time_s: npt.NDArray[np.float64], target: Path, clock: Clock) -> _I64:
    """Sample times as header stamps, int64 ns rounded to the nearest.

    Parameters
    ----------
    time_s : ndarray of float64, shape (n,)
        Sample times, s since the epoch.
    target : Path
        The file being written, for the message.
    clock : Clock
        The stamps the format can hold.

    Returns
    -------
    ndarray of int64, shape (n,)

    Raises
    ------
    InputError
        If a time is not finite, before the epoch, or at or past ``clock.end_ns``.
    """
    times = np.asarray(time_s, np.float64)
    stamp_ns = np.round(times * 1e9)
    if stamp_ns.size and not (
        np.isfinite(stamp_ns).all() and stamp_ns.min() >= 0 and stamp_ns.max() < clock.end_ns
    ):
        year = datetime.fromtimestamp(clock.end_ns // 1_000_000_000, UTC).year
        raise InputError(
            f"cannot write {target}: times from {times.min():.3f} s to {times.max():.3f} s do"
            f" not fit {clock.name} (finite seconds since the epoch, 1970, before {year});"
            " shift the time axis"
        )
    return stamp_ns.astype(np.int64)


def plan_streams(
    log: ImuLog,
    target: Path,
    *,
    topic: str,
    gyro_topic: str | None,
    accel_topic: str | None,
    clock: Clock,
    allow_empty: bool = False,
) -> list[MessageStream]:
    """The topics to write a log on: one ``sensor_msgs/msg/Imu`` or one Vector3Stamped each.

    Parameters
    ----------
    log : ImuLog
    target : Path
        The file being written, for the messages.
    topic : str
        The Imu topic, used when neither ``gyro_topic`` nor ``accel_topic`` is given.
    gyro_topic, accel_topic : str or None
        Topics of ``geometry_msgs/msg/Vector3Stamped``, one per sensor the log has, each on
        its own time axis.
    clock : Clock
        The stamps the format can hold.
    allow_empty : bool
        Whether a log without sensors gives an Imu topic without messages (else an error).

    Returns
    -------
    list of MessageStream
        The Imu topic, or a Vector3Stamped topic for each sensor the log has (gyro first).

    Raises
    ------
    InputError
        If the log has no sensor (and ``allow_empty`` is false), gyro and accelerometer have
        different time axes for one Imu topic, a sensor has no topic, the two topics are the
        same, or a time does not fit ``clock``.
    """
    gyro, accel = log.gyro, log.accel
    if gyro_topic is None and accel_topic is None:
        first = gyro if gyro is not None else accel
        if first is None and not allow_empty:
            raise InputError(f"cannot write {target}: the log has no sensor")
        if gyro is not None and accel is not None and not np.array_equal(gyro.time_s, accel.time_s):
            raise InputError(
                say("cannot write {target}: gyro and accelerometer have different time axes, so "
                    "they do not fit one sensor_msgs/Imu topic; pass {gyro_topic} and "
                    "{accel_topic}", target=str(target),
                    gyro_topic=Option("gyro_topic", "NAME", placeholder=True),
                    accel_topic=Option("accel_topic", "NAME", placeholder=True))
            )  # fmt: skip
        time_s = first.time_s if first is not None else np.zeros(0)
        vectors = {
            "angular_velocity": gyro.data if gyro is not None else None,
            "linear_acceleration": accel.data if accel is not None else None,
        }
        return [MessageStream(topic, IMU, stamps_ns(time_s, target, clock), vectors)]
    streams = []
    for series, name, option in ((gyro, gyro_topic, "gyro"), (accel, accel_topic, "accel")):
        if series is None:
            continue
        if name is None:
            raise InputError(
                say("cannot write {target}: the log has {sensor} samples but no {option} was "
                    "given; pass {named} as well", target=str(target), sensor=option,
                    option=Option(f"{option}_topic"),
                    named=Option(f"{option}_topic", "NAME", placeholder=True))
            )  # fmt: skip
        stamp_ns = stamps_ns(series.time_s, target, clock)
        streams.append(MessageStream(name, VECTOR3_STAMPED, stamp_ns, {"vector": series.data}))
    if len({s.topic for s in streams}) < len(streams):
        raise InputError(
            say("cannot write {target}: {gyro_topic} and {accel_topic} are the same; give two "
                "topics", target=str(target), gyro_topic=Option("gyro_topic"),
                accel_topic=Option("accel_topic"))
        )  # fmt: skip
    return streams


# --------------------------------------------------------------------------------------------
# Message layouts, built with numpy for every message at once (each writer checks its first
# message against rosbags' serializer).

#: The frame_id every writer puts in the headers.
FRAME_ID = "imu"
#: The log (receive) time every writer records after each header stamp, ns.
LOG_DELAY_NS = 1_000_000

_ROS1_HEADER = [
    ("seq", "<u4"),
    ("sec", "<u4"),
    ("nsec", "<u4"),
    ("frame_len", "<u4"),
    ("frame", f"S{len(FRAME_ID)}"),
]
ROS1_IMU = np.dtype(
    [
        *_ROS1_HEADER,
        ("orientation", "<f8", (4,)),
        ("orientation_covariance", "<f8", (9,)),
        ("angular_velocity", "<f8", (3,)),
        ("angular_velocity_covariance", "<f8", (9,)),
        ("linear_acceleration", "<f8", (3,)),
        ("linear_acceleration_covariance", "<f8", (9,)),
    ]
)
"""A ROS 1 ``sensor_msgs/Imu`` message as a structured row (no padding in ROS 1)."""
ROS1_VECTOR3 = np.dtype([*_ROS1_HEADER, ("vector", "<f8", (3,))])
"""A ROS 1 ``geometry_msgs/Vector3Stamped`` message as a structured row."""


def ros1_rows(stream: MessageStream) -> npt.NDArray[np.void]:
    """The stream's messages as ROS 1 rows (:data:`ROS1_IMU` or :data:`ROS1_VECTOR3`).

    An Imu message has the identity orientation with covariance[0] = -1 (unknown), and a
    sensor the log lacks gets covariance[0] = -1 too, as the message definition says.
    """
    ns = stream.stamp_ns
    rows = np.zeros(ns.size, ROS1_IMU if stream.msgtype == IMU else ROS1_VECTOR3)
    rows["seq"] = np.arange(ns.size) % 2**32
    rows["sec"], rows["nsec"] = np.divmod(ns, 1_000_000_000)
    rows["frame_len"], rows["frame"] = len(FRAME_ID), FRAME_ID.encode()
    if stream.msgtype == IMU:
        rows["orientation"][:, 3] = 1.0
        rows["orientation_covariance"][:, 0] = -1.0
        for field, data in stream.vectors.items():
            if data is None:
                rows[f"{field}_covariance"][:, 0] = -1.0
            else:
                rows[field] = data
    else:
        rows["vector"] = stream.vectors["vector"]
    return rows


def _imu_values(
    vectors: dict[str, npt.NDArray[np.float64] | None], n: int
) -> npt.NDArray[np.float64]:
    """The 37 float64 fields of sensor_msgs/Imu after its header, shape (n, 37)."""
    values = np.zeros((n, 37))
    values[:, 3] = 1.0  # orientation: identity quaternion, and unknown:
    values[:, 4] = -1.0  # orientation_covariance[0] = -1
    for field, at in (("angular_velocity", 13), ("linear_acceleration", 25)):
        data = vectors[field]
        if data is None:
            values[:, at + 3] = -1.0  # this sensor is absent: its covariance[0] = -1
        else:
            values[:, at : at + 3] = data
    return values


def cdr_payload(stream: MessageStream) -> tuple[bytes, int]:
    """The stream's messages in ROS 2 CDR (little-endian), back to back, and their size.

    A header (stamp, frame_id) followed by the float64 fields; alignment counts from after
    the 4-byte encapsulation header.  The content is that of :func:`ros1_rows`.
    """
    if stream.msgtype == IMU:
        values = _imu_values(stream.vectors, stream.stamp_ns.size)
    else:
        values = np.asarray(stream.vectors["vector"], dtype=np.float64)
    frame = FRAME_ID.encode() + b"\x00"
    start = 4 + -(-(12 + len(frame)) // 8) * 8
    k = values.shape[1]
    layout = np.dtype(
        {
            "names": ["encapsulation", "sec", "nanosec", "length", "frame_id", "values"],
            "formats": ["<u4", "<i4", "<u4", "<u4", f"S{len(frame)}", ("<f8", (k,))],
            "offsets": [0, 4, 8, 12, 16, start],
            "itemsize": start + 8 * k,
        }
    )
    records = np.zeros(stream.stamp_ns.size, dtype=layout)
    records["encapsulation"] = 0x0100  # bytes 00 01 00 00: CDR, little-endian
    records["sec"], records["nanosec"] = np.divmod(stream.stamp_ns, 1_000_000_000)
    records["length"] = len(frame)
    records["frame_id"] = frame
    records["values"] = values
    return records.tobytes(), layout.itemsize
