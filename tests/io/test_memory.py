"""A log too large for memory is refused up front (issue 7), and --sensor halves the need."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from imuchar.cli.main import cli
from imuchar.errors import InputError
from imuchar.io import ReadOptions, memory, read_log, write_log
from imuchar.simulate import NoiseModel, simulate


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("mem")
    log = simulate(100.0, 10.0, gyro=NoiseModel(random_walk=1e-3),
                   accel=NoiseModel(random_walk=1e-3), seed=1)  # fmt: skip
    return {s: write_log(log, folder / f"log{s}") for s in (".mcap", ".bag", ".parquet")}


def test_the_estimate_is_the_arrays_it_names() -> None:
    # 1000 messages, 6 axes: stamps 3 x 8 bytes, each axis 2 x 8 bytes of samples + 8 of phase
    assert memory.needed_bytes(1000, 6) == 1000 * (24 + 6 * 24)
    assert memory.needed_bytes(1000, 3) < memory.needed_bytes(1000, 6)


@pytest.mark.parametrize("suffix", [".mcap", ".bag", ".parquet"])
def test_too_large_for_memory_is_refused_up_front_with_the_way_out(
    logs: dict[str, Path], suffix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = logs[suffix]
    both, one = memory.needed_bytes(1000, 6), memory.needed_bytes(1000, 3)
    # room for one sensor of 1000 samples but not both
    monkeypatch.setattr(memory, "available_bytes", lambda: int((both + one) / 2 / memory.HEADROOM))
    with pytest.raises(InputError) as info:
        read_log(path)
    text = str(info.value)
    assert text.startswith(f"{path}: 1,000 samples need about")
    assert "analyse one sensor at a time with sensor='gyro', then sensor='accel'" in text
    alone = read_log(path, ReadOptions(sensor="gyro"))
    assert alone.gyro is not None and alone.accel is None
    monkeypatch.setattr(memory, "available_bytes", lambda: one // 2)
    with pytest.raises(InputError, match="split the log into shorter parts"):
        read_log(path, ReadOptions(sensor="accel"))


def test_the_cli_refuses_in_one_line(
    logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(memory, "available_bytes", lambda: 1000)
    result = CliRunner().invoke(cli, ["allan", str(logs[".mcap"])])
    assert result.exit_code == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("imuchar: error: ")
    assert "GB available" in lines[0]


def test_sensor_option_reads_one_sensor(logs: dict[str, Path]) -> None:
    for path in logs.values():
        log = read_log(path, ReadOptions(sensor="accel"))
        assert log.gyro is None and log.accel is not None and log.accel.data.shape == (1000, 3)
    result = CliRunner().invoke(cli, ["allan", str(logs[".bag"]), "--sensor", "gyro"])
    assert result.exit_code == 0, result.stderr
    assert "gyro_x" in result.stdout and "accel_x" not in result.stdout


def test_available_memory_is_known_here() -> None:
    available = memory.available_bytes()
    assert available is None or available > 10_000_000
