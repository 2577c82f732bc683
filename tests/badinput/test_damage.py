"""Catalogue, damaged files: cut short at many points, flipped bytes in chunk headers and in
message data, an MCAP without its summary, a ROS 1 bag without its index, a ROS 2 bag without
its metadata.  What can be read is read, exactly, with a warning that says what was lost."""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from imuchar.errors import ImucharError
from imuchar.io import read_log, write_log
from imuchar.records import ImuLog
from tests.badinput.helpers import (
    FORMATS,
    MESSAGE_FORMATS,
    assert_error,
    assert_warned,
    copy_of,
    run,
    still_log,
    storage_file,
    write_format,
)

MCAP_MAGIC = b"\x89MCAP0\r\n"


@pytest.fixture(scope="module")
def truth() -> ImuLog:
    return still_log(60.0)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory, truth: ImuLog) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("logs")
    return {fmt: write_format(truth, folder, fmt, name=fmt) for fmt in FORMATS}


def gyro(log: ImuLog) -> np.ndarray:
    assert log.gyro is not None
    return log.gyro.data


def cut(src: Path, folder: Path, fraction: float) -> Path:
    """A copy of the log whose file (or storage file) ends at ``fraction`` of its bytes."""
    path = copy_of(src, folder)
    f = storage_file(path)
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * fraction)])
    return path


# --- cut short (the laptop died) -----------------------------------------------------------

#: What a file cut short gives: the readable prefix and a warning with one of these phrases,
#: or (None) a one-line error: a Parquet file keeps its schema and row index at the end.
CUT_WARNING: dict[str, tuple[str, ...] | None] = {
    "csv": ("dropped the incomplete last line",),
    "parquet": None,
    "mcap": ("the file ends inside", "no footer (cut short"),
    "mcap-ros1": ("the file ends inside", "no footer (cut short"),
    "bag": ("cut short", "index is damaged or cut"),
    "ros2-sqlite3": ("cut short",),
    "ros2-mcap": ("lost",),
}


@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.9, 0.999])
@pytest.mark.parametrize("fmt", FORMATS)
def test_a_file_cut_short_gives_its_intact_prefix(
    tmp_path: Path, logs: dict[str, Path], truth: ImuLog, fmt: str, fraction: float
) -> None:
    path = cut(logs[fmt], tmp_path, fraction)
    phrase = CUT_WARNING[fmt]
    if phrase is None:
        with pytest.raises(ImucharError, match="check that the file is complete"):
            read_log(path)
        return
    got = read_log(path)
    k = gyro(got).shape[0]
    assert 0.05 * 6000 < k <= 6000
    # The samples read are the first k of the truth: nothing invented, nothing reordered.
    np.testing.assert_allclose(gyro(got), gyro(truth)[:k], rtol=1e-9, atol=0)
    assert any(p in str(w) for p in phrase for w in got.warnings), got.warnings


@pytest.mark.parametrize("fmt", FORMATS)
def test_allan_on_a_file_cut_at_half(tmp_path: Path, logs: dict[str, Path], fmt: str) -> None:
    path = cut(logs[fmt], tmp_path, 0.5)
    result = run("allan", path)
    phrase = CUT_WARNING[fmt]
    if phrase is None:
        assert_error(result, path, "not a readable Parquet file", "check that the file is complete")
    else:
        assert_warned(result, phrase[0])
        assert "gyro_x" in result.stdout


# --- flipped bytes -------------------------------------------------------------------------


def _mcap_chunks(data: bytes) -> list[int]:
    """Offsets of the Chunk records (opcode 0x06) of an MCAP file, walking its records."""
    pos, found = len(MCAP_MAGIC), []
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if opcode == 0x06:
            found.append(pos)
        if opcode == 0x0F:  # data end
            break
        pos += 9 + length
    return found


def test_flipped_bytes_inside_an_mcap_chunk_skip_that_chunk(tmp_path: Path, truth: ImuLog) -> None:
    path = write_log(truth, tmp_path / "log.mcap", compression="zstd", chunk_size=32_000)
    data = bytearray(path.read_bytes())
    chunks = _mcap_chunks(bytes(data))
    assert len(chunks) >= 4
    at = chunks[2] + 200  # inside the compressed records of the third chunk
    data[at : at + 16] = bytes(b ^ 0x5A for b in data[at : at + 16])
    path.write_bytes(bytes(data))
    result = run("allan", path)
    assert_warned(result, f"the chunk at byte {chunks[2]}", "skipped")
    got = read_log(path)
    n = gyro(got).shape[0]
    assert 6000 - 1000 < n < 6000
    # Every sample read is one of the truth, in order: the damaged chunk is left out whole.
    rows = {row.tobytes(): i for i, row in enumerate(gyro(truth))}
    index = [rows[row.tobytes()] for row in gyro(got)]
    assert index == sorted(index)


def test_a_flipped_mcap_chunk_header(tmp_path: Path, truth: ImuLog) -> None:
    path = write_log(truth, tmp_path / "log.mcap", compression="lz4", chunk_size=32_000)
    data = bytearray(path.read_bytes())
    chunk = _mcap_chunks(bytes(data))[1]
    # Chunk: opcode, length, start/end time, uncompressed size and CRC, then the compression.
    data[chunk + 9 + 24 : chunk + 9 + 28] = b"\xff\xff\xff\x7f"  # uncompressed size: absurd
    path.write_bytes(bytes(data))
    result = run("allan", path)
    assert_warned(result, f"the chunk at byte {chunk}")
    assert 4000 < gyro(read_log(path)).shape[0] < 6000


def test_a_flipped_ros1_chunk_header(tmp_path: Path, truth: ImuLog) -> None:
    path = write_log(truth, tmp_path / "log.bag", compression="lz4", chunk_bytes=64_000)
    data = bytearray(path.read_bytes())
    at = data.index(b"compression=lz4", 4096)  # the header of the first chunk after the first
    data[at : at + 15] = b"compression=xyz"
    path.write_bytes(bytes(data))
    result = run("allan", path)
    assert_warned(result, "damaged", "lost")
    assert 4000 < gyro(read_log(path)).shape[0] < 6000


def _flip_in_bag(truth: ImuLog, path: Path, change: Callable[[bytearray, int], None]) -> Path:
    """A ROS 1 bag of ``truth`` with the bytes of gyro_y at 30 s changed in place."""
    write_log(truth, path, compression="none")
    data = bytearray(path.read_bytes())
    change(data, data.index(struct.pack("<d", gyro(truth)[3000, 1])))
    path.write_bytes(bytes(data))
    return path


def _n(path: Path, *options: str) -> float:
    out = path.with_suffix(".json")
    assert run("allan", path, "--json", out, *options).code == 0
    value = json.loads(out.read_text())["channels"][1]["terms"]["N"]
    assert isinstance(value, float)
    return value


def test_changed_bytes_in_ros1_message_data_are_a_spike_that_can_be_removed(
    tmp_path: Path, truth: ImuLog
) -> None:
    """ROS 1 has no checksums: the value is read as written, and the spike check names it;
    --outliers remove gives back the curve of the clean log."""

    def times_256(data: bytearray, at: int) -> None:
        (value,) = struct.unpack_from("<d", data, at)
        data[at : at + 8] = struct.pack("<d", value * 256)

    path = _flip_in_bag(truth, tmp_path / "spike.bag", times_256)
    assert_warned(run("allan", path), "gyro_y: 1 single-sample spike", "at 30 s after")
    clean = _n(write_log(truth, tmp_path / "clean.bag"))
    assert _n(path, "--outliers", "remove") == pytest.approx(clean, rel=1e-3)
    assert _n(path) > 1.05 * clean  # kept, it inflates the short-tau deviation


def test_a_flipped_exponent_bit_in_ros1_message_data_is_dropped(
    tmp_path: Path, truth: ImuLog
) -> None:
    """The top exponent bit makes 0.02 rad/s into 1e306, whose square overflows: a value no
    IMU measures is dropped as a missing sample, named in a warning (it was a traceback)."""

    def flip(data: bytearray, at: int) -> None:
        data[at + 7] ^= 0x40

    path = _flip_in_bag(truth, tmp_path / "flipped.bag", flip)
    result = run("allan", path)
    assert_warned(result, "/imu/data: dropped 1 messages with values beyond 1e+09", "message 3000")
    clean = _n(write_log(truth, tmp_path / "clean.bag"))
    assert _n(path) == pytest.approx(clean, rel=1e-2)


# --- missing summaries and indexes ---------------------------------------------------------


def test_an_mcap_without_its_summary_section_reads_whole(tmp_path: Path, truth: ImuLog) -> None:
    full = write_log(truth, tmp_path / "full.mcap", chunk_size=32_000)
    data = full.read_bytes()
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - len(MCAP_MAGIC) - 20)
    footer = struct.pack("<BQQQI", 0x02, 20, 0, 0, 0)
    bare = tmp_path / "bare.mcap"
    bare.write_bytes(data[:summary_start] + footer + MCAP_MAGIC)
    got = read_log(bare)
    assert got.warnings == ()
    np.testing.assert_array_equal(gyro(got), gyro(truth))
    assert_warned(run("info", bare))


def test_an_mcap_without_summary_and_footer(tmp_path: Path, truth: ImuLog) -> None:
    full = write_log(truth, tmp_path / "full.mcap", chunk_size=32_000)
    data = full.read_bytes()
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - len(MCAP_MAGIC) - 20)
    bare = tmp_path / "nofooter.mcap"
    bare.write_bytes(data[:summary_start])
    result = run("allan", bare)
    assert_warned(result, "no footer", "all messages read")
    np.testing.assert_array_equal(gyro(read_log(bare)), gyro(truth))


def test_a_ros1_bag_without_its_index(tmp_path: Path, truth: ImuLog) -> None:
    path = write_log(truth, tmp_path / "noindex.bag", compression="lz4", chunk_bytes=64_000)
    data = bytearray(path.read_bytes())
    at = data.index(b"index_pos=") + len(b"index_pos=")
    data[at : at + 8] = bytes(8)  # what a recorder that never closed the bag leaves
    path.write_bytes(bytes(data))
    result = run("allan", path)
    assert_warned(result, "it has no index", "rosbag reindex", "one by one")
    got = read_log(path)
    np.testing.assert_array_equal(gyro(got), gyro(truth))


@pytest.mark.parametrize("metadata", ["missing", "not yaml"])
@pytest.mark.parametrize("fmt", ["ros2-sqlite3", "ros2-mcap"])
def test_a_ros2_bag_without_usable_metadata(
    tmp_path: Path, logs: dict[str, Path], truth: ImuLog, fmt: str, metadata: str
) -> None:
    bag = copy_of(logs[fmt], tmp_path)
    if metadata == "missing":
        (bag / "metadata.yaml").unlink()
        phrase = "no metadata.yaml"
    else:
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
        phrase = "not valid YAML"
    result = run("allan", bag)
    assert_warned(result, phrase)
    np.testing.assert_array_equal(gyro(read_log(bag)), gyro(truth))


@pytest.mark.parametrize("fmt", MESSAGE_FORMATS)
def test_a_file_of_zeros_after_its_magic(tmp_path: Path, logs: dict[str, Path], fmt: str) -> None:
    """All but the first bytes zeroed (a disk that lost the file): one line, no traceback."""
    path = copy_of(logs[fmt], tmp_path)
    f = storage_file(path)
    data = f.read_bytes()
    f.write_bytes(data[:16] + bytes(len(data) - 16))
    result = run("allan", path)
    line = assert_error(result, f)
    assert any(w in line for w in ("damaged", "not", "no ", "malformed")), line
