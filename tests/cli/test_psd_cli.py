"""`imuchar psd LOG`: the table, JSON, CSV and plot, against scipy and the simulated truth."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.signal
from click.testing import CliRunner

from imuchar.cli.main import cli
from imuchar.io import read_log, write_log
from imuchar.simulate import NoiseModel, simulate

GYRO = NoiseModel(random_walk=2e-4, bias_instability=2e-5)
ACCEL = NoiseModel(random_walk=1e-3)
RATE = 100.0
DEG_H = 3600 * 180 / math.pi  # 1 rad/s in deg/h


def run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli, list(args))
    if result.exception and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture(scope="module")
def log_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("psd") / "still.parquet"
    write_log(simulate(RATE, 600.0, gyro=GYRO, accel=ACCEL, seed=9), path)
    return path


def test_json_csv_plot_and_table(log_path: Path, tmp_path: Path) -> None:
    out = {k: tmp_path / f"p.{k}" for k in ("json", "csv", "png")}
    code, stdout, err = run(
        "psd", str(log_path), "--json", str(out["json"]), "--csv", str(out["csv"]),
        "--plot", str(out["png"]),
    )  # fmt: skip
    assert code == 0, err
    assert stdout.startswith(f"{log_path}: parquet, 60000 samples at 100 Hz (")
    doc = json.loads(out["json"].read_text())
    assert doc["schema"] == "imuchar.psd/1" and doc["convention"] == "one-sided"
    # Oracle: scipy.signal.welch on the samples read back, with the documented settings.
    data = read_log(log_path)
    assert data.gyro is not None
    gyro = doc["sensors"][0]
    assert gyro["sensor"] == "gyro" and gyro["segment_length"] == 4096  # 60000 / 16 -> 4096
    f, p = scipy.signal.welch(data.gyro.data.T, fs=RATE, window="hann", nperseg=4096)
    np.testing.assert_allclose(gyro["frequency_hz"], f, rtol=1e-12)
    np.testing.assert_allclose([c["psd"] for c in gyro["channels"]], p, rtol=1e-10)
    table = {line.split()[0]: line.split() for line in stdout.splitlines() if "_" in line[:10]}
    for sensor_doc, truth in zip(doc["sensors"], (GYRO, ACCEL), strict=True):
        for ch in sensor_doc["channels"]:
            plateau = ch["plateau"]
            assert plateau["found"]
            assert plateau["N"] == pytest.approx(truth.random_walk, rel=0.02)
            assert plateau["N"] == pytest.approx(math.sqrt(plateau["psd_one_sided"] / 2))
            assert plateau["psd_two_sided"] == pytest.approx(plateau["psd_one_sided"] / 2)
            assert ch["allan_N"] == pytest.approx(truth.random_walk, rel=0.05)
            # The table shows the same numbers in datasheet units.
            row = table[ch["name"]]
            if sensor_doc["sensor"] == "gyro":
                psd_factor, n_factor = DEG_H**2, 60 * 180 / math.pi
            else:
                psd_factor, n_factor = (1e6 / 9.80665) ** 2, 60.0
            assert float(row[2]) == pytest.approx(plateau["psd_one_sided"] * psd_factor, rel=5e-4)
            assert float(row[3]) == pytest.approx(plateau["psd_two_sided"] * psd_factor, rel=5e-4)
            assert float(row[5]) == pytest.approx(plateau["N"] * n_factor, rel=5e-4)
            assert float(row[6]) == pytest.approx(ch["allan_N"] * n_factor, rel=5e-4)
            assert float(row[8]) == pytest.approx(plateau["N"] / ch["allan_N"], rel=5e-4)
            low, high = (float(x) for x in row[1].split("-"))
            assert low == pytest.approx(plateau["f_low_hz"], rel=5e-3)
            assert high == pytest.approx(plateau["f_high_hz"], rel=5e-3)
    lines = out["csv"].read_text().splitlines()
    assert lines[0] == "sensor,channel,frequency_hz,psd_one_sided"
    assert len(lines) == 1 + 6 * len(f)
    sensor, name, freq, value = lines[2].split(",")
    assert (sensor, name) == ("gyro", "gyro_x")
    assert float(freq) == pytest.approx(f[1]) and float(value) == pytest.approx(p[0, 1])
    assert out["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_segment_and_no_allan(log_path: Path, tmp_path: Path) -> None:
    js = tmp_path / "p.json"
    code, stdout, _ = run("psd", str(log_path), "--segment", "1024", "--no-allan",
                          "--json", str(js))  # fmt: skip
    assert code == 0
    doc = json.loads(js.read_text())
    assert doc["sensors"][0]["segment_length"] == 1024
    assert all(c["allan_N"] is None for s in doc["sensors"] for c in s["channels"])
    row = next(line.split() for line in stdout.splitlines() if line.strip().startswith("gyro_x"))
    assert row[6] == "-" and row[8] == "-"


def test_svg_plot(log_path: Path, tmp_path: Path) -> None:
    svg = tmp_path / "p.svg"
    assert run("psd", str(log_path), "--no-allan", "--plot", str(svg))[0] == 0
    assert svg.read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["psd", "missing.csv"], "missing.csv"),
        (["psd", "{log}", "--plot", "{tmp}/a.jpg"], "unknown format .jpg"),
        (["psd", "{log}", "--json", "{tmp}/no/dir/a.json"], "does not exist"),
        (["psd", "{short}"], "a noise spectrum needs at least 256"),
        (["psd", "{log}", "--segment", "100000"], "fewer than one Welch segment"),
    ],
)
def test_bad_input_is_one_line_and_exit_1(
    args: list[str], message: str, log_path: Path, tmp_path: Path
) -> None:
    short = tmp_path / "short.parquet"
    write_log(simulate(RATE, 1.5, gyro=GYRO, accel=None, seed=1), short)
    args = [a.format(log=log_path, tmp=tmp_path, short=short) for a in args]
    code, stdout, stderr = run(*args)
    assert code == 1
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("imuchar: error:"), stderr
    assert message in lines[0]
    assert stdout == ""


def test_usage_errors_exit_2(log_path: Path) -> None:
    assert run("psd", str(log_path), "--flatness", "1")[0] == 2
    assert run("psd", str(log_path), "--segment", "8")[0] == 2
