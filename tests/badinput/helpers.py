"""Inputs and checks shared by the catalogue of bad inputs.

Every input is made in ``tmp_path`` from :func:`imuchar.simulate.simulate` (known noise terms)
and byte surgery; nothing binary is committed.
"""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from imuchar.cli.main import cli
from imuchar.io import write_log
from imuchar.records import ImuLog, SensorSeries
from imuchar.simulate import NoiseModel, simulate

#: White noise only, so that N is known exactly: rad/s/sqrt(Hz) and m/s^2/sqrt(Hz).
GYRO = NoiseModel(random_walk=2e-3, bias=(1e-3, -2e-3, 5e-4))
ACCEL = NoiseModel(random_walk=2e-2, bias=(0.05, -0.08, 0.03))
#: A time in 2023, so that message formats (stamps since 1970) hold it.
EPOCH_S = 1.7e9

#: Every format imuchar reads, as ``imuchar simulate`` writes it.
FORMATS = ("csv", "parquet", "mcap", "mcap-ros1", "bag", "ros2-sqlite3", "ros2-mcap")
MESSAGE_FORMATS = FORMATS[2:]


@dataclass(frozen=True)
class Result:
    """What a command did."""

    code: int
    stdout: str
    stderr: str


def run(*args: str) -> Result:
    """``imuchar ARGS`` through click's CliRunner; a Python exception that escapes is raised."""
    result = CliRunner().invoke(cli, [str(a) for a in args])
    if result.exception and not isinstance(result.exception, SystemExit):
        raise result.exception
    return Result(result.exit_code, result.stdout, result.stderr)


def assert_error(result: Result, path: Path | str, *phrases: str) -> str:
    """Exit 1, nothing on stdout, and stderr exactly one line ``imuchar: error: ...`` that
    names ``path`` (its file name) and holds every phrase.  Returns the line."""
    assert result.code == 1, (result.code, result.stderr)
    assert "Traceback" not in result.stderr + result.stdout
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    line = lines[0]
    assert line.startswith("imuchar: error: "), line
    assert Path(path).name in line, line
    for phrase in phrases:
        assert phrase in line, (phrase, line)
    return line


def assert_usage(result: Result, option: str, *phrases: str) -> str:
    """Exit 2 (a usage error, click's message), nothing on stdout, no traceback; stderr names
    ``option`` and holds every phrase.  Returns stderr."""
    assert result.code == 2, (result.code, result.stderr)
    assert "Traceback" not in result.stderr + result.stdout and result.stdout == ""
    assert option in result.stderr, result.stderr
    for phrase in phrases:
        assert phrase in result.stderr, (phrase, result.stderr)
    return result.stderr


def assert_warned(result: Result, *phrases: str) -> list[str]:
    """Exit 0, no traceback, and a warning line holding each phrase.  Returns the warnings."""
    assert result.code == 0, (result.code, result.stderr)
    assert "Traceback" not in result.stderr
    warnings = [w for w in result.stderr.splitlines() if w.startswith("imuchar: warning: ")]
    assert all(w.startswith("imuchar: warning: ") for w in result.stderr.splitlines())
    for phrase in phrases:
        assert any(phrase in w for w in warnings), (phrase, result.stderr)
    return warnings


def still_log(
    seconds: float = 60.0, rate_hz: float = 100.0, seed: int = 1, accel: bool = True
) -> ImuLog:
    """A still IMU with white noise only (:data:`GYRO`, :data:`ACCEL`), starting at 2023."""
    return simulate(
        rate_hz, seconds, gyro=GYRO, accel=ACCEL if accel else None, seed=seed, t0_s=EPOCH_S
    )


def write_format(log: ImuLog, folder: Path, fmt: str, name: str = "log") -> Path:
    """``log`` written in one of :data:`FORMATS`; returns the file (the folder of a ROS 2 bag)."""
    suffix = {"csv": ".csv", "parquet": ".parquet", "bag": ".bag"}.get(fmt, ".mcap")
    if fmt.startswith("ros2"):
        target = folder / name
        return write_log(log, target, format="ros2", storage=fmt.split("-")[1])
    target = folder / f"{name}{suffix}"
    if fmt == "mcap-ros1":
        return write_log(log, target, encoding="ros1")
    if fmt in ("mcap", "bag"):
        return write_log(log, target, compression="lz4")
    return write_log(log, target)


def storage_file(path: Path) -> Path:
    """The file that holds the messages: ``path`` itself, or the storage file of a ROS 2 bag."""
    if path.is_dir():
        return next(p for p in sorted(path.iterdir()) if p.suffix in (".db3", ".mcap"))
    return path


def with_series(log: ImuLog, change: Callable[[SensorSeries], SensorSeries]) -> ImuLog:
    """``log`` with ``change`` applied to each of its sensors."""
    return dataclasses.replace(
        log,
        gyro=change(log.gyro) if log.gyro is not None else None,
        accel=change(log.accel) if log.accel is not None else None,
    )


def table(path: Path, header: str, rows: np.ndarray, fmt: str = "%.12g", sep: str = ",") -> Path:
    """A text table: the header line, then ``rows`` with ``fmt``, each line ending in \\n."""
    lines = [header] + [sep.join(fmt % v for v in row) for row in np.atleast_2d(rows)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def copy_of(path: Path, folder: Path) -> Path:
    """A copy of a log (file or ROS 2 bag folder) in ``folder``."""
    target = folder / path.name
    if path.is_dir():
        shutil.copytree(path, target)
    else:
        shutil.copy(path, target)
    return target


def white_n(data: np.ndarray, rate_hz: float) -> float:
    """The white-noise density of samples by its definition: sigma / sqrt(rate) (per sqrt Hz).

    An oracle that shares no code with imuchar: for white noise of standard deviation sigma
    sampled at f, N = sigma * sqrt(tau0) = sigma / sqrt(f) (IEEE Std 952 annex C).
    """
    return float(np.std(data, ddof=1)) / float(np.sqrt(rate_hz))
