"""The options that every command reading a log shares."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import click

from imuchar.errors import InputError

F = TypeVar("F", bound=Callable[..., Any])


def _columns(text: str | None, option: str) -> tuple[str, ...] | None:
    if text is None:
        return None
    names = tuple(c.strip() for c in text.split(","))
    if len(names) != 3 or not all(names):
        raise InputError(f"{option} {text!r}: give three column names, such as gx,gy,gz")
    return names


def reader_options(func: F) -> F:
    """Add the options that say where the samples are in a log and in which units."""
    options = [
        click.option("--time-column", help="Column of time stamps (default: auto-detect)."),
        click.option("--gyro-columns", help="Gyro columns X,Y,Z (default: auto-detect)."),
        click.option("--accel-columns", help="Accelerometer columns X,Y,Z (default: auto)."),
        click.option(
            "--gyro-unit",
            type=click.Choice(["rad/s", "deg/s"]),
            default=None,
            help="Unit of the gyro samples (default: from the column names, else rad/s; for a "
            "ROS or MCAP log, what a driver that breaks the rad/s convention wrote).",
        ),
        click.option(
            "--accel-unit",
            type=click.Choice(["m/s^2", "g"]),
            default=None,
            help="Unit of the accelerometer samples (default: from the column names, else "
            "m/s^2; for a ROS or MCAP log, what the driver wrote).",
        ),
        click.option(
            "--time-unit",
            type=click.Choice(["s", "ms", "us", "ns"]),
            default=None,
            help="Unit of the time column (default: from its name, else s or integer ns).",
        ),
        click.option(
            "--sensor",
            type=click.Choice(["gyro", "accel"]),
            default=None,
            help="Analyse only this sensor (half the memory of a very long log).",
        ),
        click.option("--topic", help="The sensor_msgs/Imu topic of a ROS or MCAP log."),
        click.option(
            "--gyro-topic",
            help="Gyro topic, when the sensors publish apart (Imu or Vector3Stamped).",
        ),
        click.option("--accel-topic", help="Accelerometer topic, when apart from the gyro's."),
        click.option(
            "--time",
            "time_source",
            type=click.Choice(["header", "log"]),
            default=None,
            help="ROS and MCAP: time from header.stamp (default) or the log (receive) time.",
        ),
        click.option(
            "--rate",
            "rate_hz",
            type=click.FloatRange(0.0, min_open=True),
            help="Sample rate in Hz, for files without time stamps.",
        ),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def reader_kwargs(values: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments of :func:`imuchar.read_log` from the parsed options."""
    return {
        "time_column": values["time_column"],
        "gyro_columns": _columns(values["gyro_columns"], "--gyro-columns"),
        "accel_columns": _columns(values["accel_columns"], "--accel-columns"),
        "gyro_unit": values["gyro_unit"],
        "accel_unit": values["accel_unit"],
        "rate_hz": values["rate_hz"],
        "time_unit": values["time_unit"],
        "topic": values["topic"],
        "gyro_topic": values["gyro_topic"],
        "accel_topic": values["accel_topic"],
        "time": values["time_source"],
        "sensor": values.get("sensor"),
        "progress": True,
    }
