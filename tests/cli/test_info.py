"""`imuchar info` on every sample log: topics or columns, counts, rates, timing."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from imuchar.cli.main import cli

SAMPLES = Path(__file__).resolve().parents[2] / "sample_data"
LOGS = sorted(p for p in SAMPLES.iterdir() if not p.name.endswith(".truth.json"))


@pytest.mark.parametrize("log", LOGS, ids=[p.name for p in LOGS])
def test_info_lists_what_is_in_the_log(log: Path) -> None:
    result = CliRunner().invoke(cli, ["info", str(log)])
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert str(log) in out.splitlines()[0]
    if log.suffix in (".csv", ".parquet"):
        assert "gyro columns" in out and "accel columns" in out
    else:
        assert "/imu/data" in out and "sensor_msgs/msg/Imu" in out
        assert "(header.stamp)" in out
    assert "0 out of order, 0 duplicated, 0 gap(s)" in out
    assert " 100 Hz from the median period 10 ms" in out or " 50 Hz" in out


def test_info_on_a_missing_file_is_one_line() -> None:
    result = CliRunner().invoke(cli, ["info", "no/such.mcap"])
    assert result.exit_code == 1
    assert result.stderr.strip().startswith("imuchar: error:") and "no/such.mcap" in result.stderr


def test_info_names_the_output_step_of_quantized_channels(tmp_path: Path) -> None:
    # The simulator rounds to the step (its own code); info reads it back off the samples.
    log = tmp_path / "q.mcap"
    made = CliRunner().invoke(cli, ["simulate", str(log), "--rate", "100", "--duration", "2m",
                                    "--gyro-lsb", "0.001", "--seed", "1"])  # fmt: skip
    assert made.exit_code == 0, made.output
    result = CliRunner().invoke(cli, ["info", str(log)])
    assert result.exit_code == 0, result.output
    assert "output step (LSB, SI): gyro_x 0.001, gyro_y 0.001, gyro_z 0.001" in result.stdout
    assert "accel_x" not in result.stdout.split("output step")[1]  # not quantized
