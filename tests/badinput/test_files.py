"""Catalogue, paths and formats: empty files, missing paths, folders that are not bags, wrong or
unknown suffixes, unreadable files, a JSON document given as a log."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.badinput.helpers import (
    FORMATS,
    assert_error,
    assert_warned,
    copy_of,
    run,
    still_log,
    storage_file,
    write_format,
)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A 60 s log in every format."""
    folder = tmp_path_factory.mktemp("logs")
    log = still_log(60.0)
    return {fmt: write_format(log, folder, fmt, name=fmt) for fmt in FORMATS}


# --- empty files: one line naming the file, for every format and both reading commands ------

EMPTY = [".csv", ".parquet", ".mcap", ".bag", ".db3"]


@pytest.mark.parametrize("command", ["allan", "info"])
@pytest.mark.parametrize("suffix", EMPTY)
def test_an_empty_file_is_one_line(tmp_path: Path, suffix: str, command: str) -> None:
    path = tmp_path / f"empty{suffix}"
    path.write_bytes(b"")
    assert_error(run(command, path), path, "the file is empty (0 bytes)", "give a log")


def test_a_ros2_bag_whose_db3_is_empty(tmp_path: Path, logs: dict[str, Path]) -> None:
    bag = copy_of(logs["ros2-sqlite3"], tmp_path)
    db3 = storage_file(bag)
    db3.write_bytes(b"")
    assert_error(run("allan", bag), db3, "the file is empty (0 bytes)")


# --- paths that do not lead to a log ---------------------------------------------------------


@pytest.mark.parametrize("command", ["allan", "info"])
def test_a_path_that_does_not_exist(tmp_path: Path, command: str) -> None:
    path = tmp_path / "nowhere" / "log.mcap"
    assert_error(run(command, path), path, "no such file", "check the path")


def test_allan_on_a_folder_without_logs(tmp_path: Path) -> None:
    (tmp_path / "notes.md").write_text("not a log\n")
    assert_error(run("allan", tmp_path), tmp_path, "is a folder with no logs in it")


@pytest.mark.parametrize("content", ["empty", "other files"])
def test_info_on_a_folder_that_is_not_a_ros2_bag(tmp_path: Path, content: str) -> None:
    folder = tmp_path / "folder"
    folder.mkdir()
    if content == "other files":
        (folder / "readme.md").write_text("# a folder\n")
        (folder / "photo.jpg").write_bytes(b"\xff\xd8\xff\xe0")
    line = assert_error(run("info", folder), folder, "not a log imuchar reads")
    assert "give a log file" in line


# --- the content decides, not the name ---------------------------------------------------------


@pytest.mark.parametrize(
    ("fmt", "name"),
    [("parquet", "mislabelled.csv"), ("mcap", "mislabelled.bag"), ("csv", "samples.dat")],
    ids=["parquet-named-csv", "mcap-named-bag", "csv-with-an-unknown-suffix"],
)
def test_a_log_under_another_or_an_unknown_suffix_is_read_by_its_content(
    tmp_path: Path, logs: dict[str, Path], fmt: str, name: str
) -> None:
    path = tmp_path / name
    path.write_bytes(logs[fmt].read_bytes())
    out = tmp_path / "a.json"
    result = run("allan", path, "--json", out)
    assert result.code == 0, result.stderr
    doc = json.loads(out.read_text())
    assert doc["source"]["format"] == fmt and doc["source"]["samples"] == 6000


@pytest.mark.parametrize(
    ("name", "content", "phrases"),
    [
        ("log.mcap", b"\x00\x01garbage" * 50, ("its name says MCAP but its content does not",)),
        ("log.bag", b"\x89PNG\r\n\x1a\n" + bytes(200), ("its name says ROS 1 bag",)),
        ("log.xyz", bytes(range(256)) * 4, ("not a log format imuchar reads", "imuchar reads")),
        ("log.bag", b"#ROSBAG V1.2\n" + bytes(100), ("version 1.2", "rosbag fix")),
    ],
    ids=["garbage-named-mcap", "png-named-bag", "binary-unknown-suffix", "rosbag-v1.2"],
)
def test_content_that_is_no_log(tmp_path: Path, name: str, content: bytes, phrases: Any) -> None:
    path = tmp_path / name
    path.write_bytes(content)
    for command in ("allan", "info"):
        assert_error(run(command, path), path, *phrases)


def test_text_that_is_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "latin1.csv"
    path.write_bytes("t,gx,gy,gz,température\n0,1,2,3,20\n0.01,1,2,3,20\n".encode("latin-1"))
    assert_error(run("allan", path), path, "not UTF-8", "byte 0xe9", "save it as UTF-8")


def test_a_json_result_given_as_a_log(tmp_path: Path, logs: dict[str, Path]) -> None:
    """A spec or result file of another schema in place of the log: say what it is."""
    out = tmp_path / "result.json"
    assert run("allan", logs["parquet"], "--json", out).code == 0
    line = assert_error(run("allan", out), out, "schema 'imuchar.allan/1'", "not a log")
    assert "give the log itself" in line


# --- files imuchar may not read ----------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["csv", "mcap", "bag"])
def test_permission_denied(
    tmp_path: Path, logs: dict[str, Path], fmt: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """As root (CI) chmod does not stop a read, so the refusal is simulated where it happens."""
    path = tmp_path / logs[fmt].name
    path.write_bytes(logs[fmt].read_bytes())
    real_open = Path.open

    def refuse(self: Path, *args: Any, **kwargs: Any) -> Any:
        if self.name == path.name:
            raise PermissionError(13, "Permission denied", str(self))
        return real_open(self, *args, **kwargs)

    monkeypatch.setattr(Path, "open", refuse)
    assert_error(run("allan", path), path, "cannot open (Permission denied)")


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads files whatever their mode")
def test_permission_denied_for_real(tmp_path: Path, logs: dict[str, Path]) -> None:
    path = tmp_path / "locked.csv"
    path.write_bytes(logs["csv"].read_bytes())
    path.chmod(0)
    assert_error(run("allan", path), path, "Permission denied")


def test_every_format_reads_its_truth(logs: dict[str, Path], tmp_path: Path) -> None:
    """The control case: the same log in every format gives the same samples."""
    from imuchar.io import read_log

    reference = still_log(60.0)
    assert reference.gyro is not None
    for fmt, path in logs.items():
        got = read_log(path)
        assert got.gyro is not None and got.warnings == (), fmt
        np.testing.assert_allclose(got.gyro.data, reference.gyro.data, rtol=1e-9, err_msg=fmt)
        assert_warned(run("info", path))


def _special_outputs(tmp_path: Path) -> list[tuple[Path, int]]:
    """A pipe, and a character device like /dev/null where this user may make one (root)."""
    import stat

    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    out = [(fifo, stat.S_IFIFO)]
    device = tmp_path / "null.json"
    try:
        os.mknod(device, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        out.append((device, stat.S_IFCHR))
    except (PermissionError, OSError):
        pass
    return out


def test_an_output_that_is_a_device_or_a_pipe_is_written_through_and_left_alone(
    tmp_path: Path, logs: dict[str, Path]
) -> None:
    """A device is written through (never replaced by a file); a pipe that no process reads
    is an error after the work (never a wait without end), and stays a pipe."""
    import stat

    from imuchar.errors import OutputError
    from imuchar.io.atomic import atomic_output

    for target, kind in _special_outputs(tmp_path):
        for option in ("--json", "--csv", "--kalibr"):
            result = run("allan", logs["csv"], option, target)
            if kind == stat.S_IFIFO:
                last = result.stderr.splitlines()[-1]
                assert result.code == 1 and "Traceback" not in result.stderr
                assert last.startswith("imuchar: error: cannot write ") and target.name in last
                assert "no process reads the pipe" in last
            else:
                assert result.code == 0, result.stderr
        if kind == stat.S_IFIFO:
            with pytest.raises(OutputError, match="no process reads"), atomic_output(target) as tmp:
                tmp.write_text("x")
        assert stat.S_IFMT(os.stat(target).st_mode) == kind  # still the pipe or the device
