"""Catalogue, the command line: conflicting options, tau grids outside the data, outputs that
cannot be written (or would overwrite the log), and simulate's refusals."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from tests.badinput.helpers import (
    assert_error,
    assert_usage,
    assert_warned,
    run,
    still_log,
    write_format,
)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("logs")
    log = still_log(60.0)
    gyro_only = still_log(60.0, accel=False)
    return {
        "csv": write_format(log, folder, "csv"),
        "mcap": write_format(log, folder, "mcap"),
        "gyro": write_format(gyro_only, folder, "parquet", name="gyro_only"),
    }


# --- options that do not go together ---------------------------------------------------------

CONFLICTS = [
    ("mcap", ["--topic", "/imu/data", "--gyro-topic", "/imu/data"], "--topic", "leave --topic out"),
    ("mcap", ["--topic", "/nope"], "log.mcap", "--topic takes one of: /imu/data"),
    ("csv", ["--topic", "/imu/data"], "log.csv", "--topic applies to ROS and MCAP logs"),
    ("mcap", ["--time-column", "t"], "log.mcap", "--time-column applies to CSV and Parquet"),
    ("mcap", ["--rate", "100"], "log.mcap", "--rate applies to CSV and Parquet logs"),
    ("csv", ["--time", "log"], "log.csv", "--time applies to ROS and MCAP logs"),
    ("gyro", ["--kalibr", "{tmp}/imu.yaml"], "gyro_only", "has no accel samples"),
    ("gyro", ["--sensor", "accel"], "gyro_only", "has no accel samples"),
]


@pytest.mark.parametrize(("log", "options", "named", "phrase"), CONFLICTS,
                         ids=[" ".join(c[1][:1] + c[1][2:3]) for c in CONFLICTS])  # fmt: skip
def test_conflicting_options(
    tmp_path: Path, logs: dict[str, Path], log: str, options: list[str], named: str, phrase: str
) -> None:
    args = [o.format(tmp=tmp_path) for o in options]
    assert_error(run("allan", logs[log], *args), named, phrase)
    assert list(tmp_path.iterdir()) == []  # refused before any output


USAGE = [
    (["--gyro-columns", "gx,gy,gz,gx"], "--gyro-columns", "give one to three column names"),
    (
        ["--gyro-columns", "gyro_x,gyro_x,gyro_x"],
        "--gyro-columns",
        "names the column 'gyro_x' more than once; give each axis its own column",
    ),
    (["--taus", "0"], "--taus", "needs at least 1 point per decade"),
    (["--taus", "-1,2"], "--taus", "taus must be positive"),
    (["--taus", "fast"], "--taus", "is not a grid", "octave, decade, all"),
]


@pytest.mark.parametrize(("options", "option", "phrases"),
                         [(u[0], u[1], u[2:]) for u in USAGE],
                         ids=[" ".join(u[0]) for u in USAGE])  # fmt: skip
def test_option_text_that_cannot_be_read_is_a_usage_error(
    tmp_path: Path, logs: dict[str, Path], options: list[str], option: str, phrases: tuple[str, ...]
) -> None:
    assert_usage(run("allan", logs["csv"], *options), option, *phrases)


# --- tau grids ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("taus", "phrases"),
    [
        ("1000,2000", ("none of the taus 1000, 2000 s fits", "0.01..30 s")),
        ("0.0001", ("none of the taus 0.0001 s fits",)),
    ],
    ids=["beyond-the-record", "below-one-sample"],
)
def test_a_tau_grid_outside_the_data(
    logs: dict[str, Path], taus: str, phrases: tuple[str, ...]
) -> None:
    line = assert_error(run("allan", logs["csv"], "--taus", taus), "taus", *phrases)
    assert "Traceback" not in line


def test_taus_partly_outside_the_data_are_dropped_with_a_warning(logs: dict[str, Path]) -> None:
    result = run("allan", logs["csv"], "--taus", "0.1,1,10,1000")
    assert_warned(result, "taus 1000 s do not fit the record and were dropped")


# --- outputs ------------------------------------------------------------------------------------


@pytest.mark.parametrize("option", ["--json", "--csv", "--plot", "--kalibr"])
def test_an_output_in_a_missing_folder(tmp_path: Path, logs: dict[str, Path], option: str) -> None:
    target = tmp_path / "missing" / ("out.png" if option == "--plot" else "out.txt")
    result = run("allan", logs["csv"], option, target)
    assert_error(result, target, "folder", "does not exist; create it first")
    assert result.stdout == ""  # refused before the work, not after it


def test_an_output_in_a_folder_not_writable(
    tmp_path: Path, logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """As root (CI) a mode does not stop a write, so the check's answer is simulated."""
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access

    def access(path: Any, mode: int, **kwargs: Any) -> bool:
        return False if Path(path) == locked else real_access(path, mode, **kwargs)

    monkeypatch.setattr(os, "access", access)
    target = locked / "out.json"
    result = run("allan", logs["csv"], "--json", target)
    assert_error(result, target, "is not writable (permission denied)")
    assert result.stdout == ""


def test_an_output_that_is_the_log_itself(tmp_path: Path, logs: dict[str, Path]) -> None:
    log = tmp_path / "log.csv"
    log.write_bytes(logs["csv"].read_bytes())
    before = log.read_bytes()
    assert_error(run("allan", log, "--csv", log), log, "names the log being read",
                 "give the output another name")  # fmt: skip
    assert log.read_bytes() == before


def test_two_outputs_that_are_one_file(tmp_path: Path, logs: dict[str, Path]) -> None:
    target = tmp_path / "out.json"
    result = run("allan", logs["csv"], "--json", target, "--csv", tmp_path / "." / "out.json")
    assert_error(result, target, "both --json and --csv name it")
    assert not target.exists()


@pytest.mark.parametrize(("name", "phrase"), [("plot.gif", "unknown format .gif"),
                                              ("folder", "it is a folder")])  # fmt: skip
def test_a_plot_that_cannot_be(
    tmp_path: Path, logs: dict[str, Path], name: str, phrase: str
) -> None:
    target = tmp_path / name
    if name == "folder":
        target.mkdir()
        result = run("allan", logs["csv"], "--json", target)
    else:
        result = run("allan", logs["csv"], "--plot", target)
    assert_error(result, target, phrase)


# --- simulate -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("out", "options", "phrases"),
    [
        ("missing/x.csv", [], ("folder", "does not exist")),
        ("x.txt", [], ("unknown format .txt", "--format csv")),
        ("x.csv", ["--compression", "lz4"], ("apply to mcap, bag and ros2 output",)),
        ("x.mcap", ["--compression", "bz2"], ("does not apply to --format mcap",)),
        ("x.csv", ["--truth", "{tmp}/x.csv"], ("is OUT itself",)),
        ("x.csv", ["--rate", "1e12", "--duration", "1h"], ("need about", "lower --rate")),
        ("x.csv", ["--duration", "0.001"], ("at least 2",)),
    ],
    ids=[
        "missing-folder",
        "unknown-suffix",
        "compression-for-csv",
        "bz2-for-mcap",
        "truth-is-out",
        "too-large-for-memory",
        "one-sample",
    ],
)
def test_simulate_refuses(
    tmp_path: Path, out: str, options: list[str], phrases: tuple[str, ...]
) -> None:
    args = [o.format(tmp=tmp_path) for o in options]
    result = run("simulate", tmp_path / out, *args)
    named = "--compression" if "--compression" in options else Path(out).name
    assert_error(result, "" if "--duration" in options else named, *phrases)
    assert list(tmp_path.iterdir()) == [] or out.startswith("missing")
