"""What is in a log: its topics (or columns) and what is wrong with their timing."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from imuchar.errors import ImucharError
from imuchar.io.messages import IMU, IMU_TYPES, Parts, TopicInfo
from imuchar.notices import Message, Notice
from imuchar.output_step import output_step
from imuchar.records import SensorSeries, Timing


@dataclass(frozen=True)
class TopicReport:
    """One topic (or sensor of a table) and, for an IMU topic, what its time stamps say.

    Attributes
    ----------
    info : TopicInfo
    timing : Timing or None
        For IMU topics: rate from the median period, gaps, duplicates, stamps out of order.
    time_source : str or None
        ``header`` or ``log``: which stamps ``timing`` describes.
    problem : Message or str or None
        Why the topic could not be read, when it could not (the error's message: the options
        it names are spelled by whoever shows it).
    steps : tuple of (str, float or None)
        For IMU topics: each channel and the output step (LSB) its samples sit on, SI, or
        None if they sit on none (:func:`imuchar.output_step.output_step`).
    """

    info: TopicInfo
    timing: Timing | None = None
    time_source: str | None = None
    problem: Message | str | None = None
    steps: tuple[tuple[str, float | None], ...] = ()


@dataclass(frozen=True)
class LogInfo:
    """The contents of a log.

    Attributes
    ----------
    path : str
    format : str
    description : str
        The format in words (``MCAP``, ``ROS 1 bag``...).
    size_bytes : int
    topics : tuple of TopicReport
    warnings : tuple of Notice
        Damage found while reading, and the readers' notes.
    """

    path: str
    format: str
    description: str
    size_bytes: int
    topics: tuple[TopicReport, ...]
    warnings: tuple[Notice, ...]


def _steps(series: SensorSeries) -> tuple[tuple[str, float | None], ...]:
    return tuple(
        (name, output_step(np.ascontiguousarray(series.data[:, i])))
        for i, name in enumerate(series.channel_names)
    )


def _size(path: Path) -> int:
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size


def describe_log(
    path: str | os.PathLike[str],
    *,
    time: Literal["header", "log"] | None = None,
    parts: Parts | None = None,
) -> LogInfo:
    """Topics, counts, rates and timing problems of a log, for ``imuchar info``.

    Parameters
    ----------
    path : str or path-like
        Any log :func:`imuchar.read_log` reads.
    time : {"header", "log"}, optional
        For message logs: which stamps to check (default header.stamp).
    parts : Parts, optional
        For message logs: read each IMU topic in parts at once (see
        :func:`imuchar.io.bags.read_container`).

    Raises
    ------
    ImucharError
        If the file cannot be opened as a log at all; a topic that cannot be read is
        reported in its :attr:`TopicReport.problem` instead.
    """
    from imuchar.io import detect_format, read_log

    fmt = detect_format(path)
    target = Path(path)
    if fmt.name in ("csv", "parquet"):
        log = read_log(path)
        reports = tuple(
            TopicReport(
                TopicInfo(
                    topic=", ".join(s.columns), msgtype=f"{s.sensor} columns",
                    encoding=fmt.name, count=s.timing.n_samples,
                ),
                s.timing,
                log.source.time_source,
                steps=_steps(s),
            )
            for s in log.sensors
        )  # fmt: skip
        return LogInfo(str(path), fmt.name, fmt.description, _size(target), reports, log.warnings)
    from imuchar.io.bags import open_container, read_container

    container = open_container(str(path), fmt.name)
    reports_list: list[TopicReport] = []
    warnings: list[Notice] = []
    for info in container.topics():
        if info.msgtype not in IMU_TYPES:
            reports_list.append(TopicReport(info))
            continue
        source: Literal["header", "log"] = time or "header"
        try:
            if info.msgtype == IMU:
                log = read_container(container, topic=info.topic, time=source, parts=parts)
            else:
                log = read_container(container, gyro_topic=info.topic, time=source, parts=parts)
        except ImucharError as exc:
            reports_list.append(TopicReport(info, problem=exc.message))
            continue
        series = log.sensors[0]
        steps = tuple(step for s in log.sensors for step in _steps(s))
        reports_list.append(TopicReport(info, series.timing, log.source.time_source, steps=steps))
        warnings.extend(w for w in log.warnings if w not in warnings)
    return LogInfo(
        str(path), fmt.name, fmt.description, _size(target), tuple(reports_list), tuple(warnings)
    )
