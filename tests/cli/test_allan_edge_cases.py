"""`imuchar allan` on awkward inputs: dead channels, short records, dense grids, one tau."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from imuchar import allan_deviation, fit_noise
from imuchar.cli.main import cli
from imuchar.io import write_log
from imuchar.simulate import NoiseModel, simulate


def run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli, list(args))
    if result.exception and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> Path:
    names = list(columns)
    rows = np.column_stack([columns[n] for n in names])
    np.savetxt(path, rows, delimiter=",", header=",".join(names), comments="", fmt="%.12g")
    return path


def test_a_stuck_channel_is_named_and_its_terms_not_invented(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    n = 20_000
    path = write_csv(tmp_path / "stuck.csv", {
        "t": np.arange(n) / 100.0, "gx": rng.normal(0, 1e-3, n), "gy": rng.normal(0, 1e-3, n),
        "gz": np.full(n, 0.25),
    })  # fmt: skip
    out = tmp_path / "a.json"
    code, _, stderr = run("allan", str(path), "--json", str(out))
    assert code == 0, stderr
    assert "gyro_z is constant (0.25 rad/s throughout)" in stderr
    ch = json.loads(out.read_text())["channels"][2]
    assert all(ch["terms"][k] is None for k in "QNBKR") and ch["terms"]["floor"] is None
    assert "constant" in ch["not_resolved"]["N"]["reason"]


def test_a_short_record_has_no_floor_and_says_so(tmp_path: Path) -> None:
    log = simulate(100.0, 20.0, gyro=NoiseModel(random_walk=1e-3, bias_instability=1e-5),
                   accel=None, seed=1)  # fmt: skip
    path = write_log(log, tmp_path / "short.parquet")
    code, stdout, _ = run("allan", str(path))
    assert code == 0
    assert stdout.count("no floor within the curve") == 3


def test_one_tau_gives_unresolved_terms_and_the_curve(tmp_path: Path) -> None:
    log = simulate(100.0, 60.0, gyro=NoiseModel(random_walk=1e-3), accel=None, seed=2)
    path = write_log(log, tmp_path / "one.parquet")
    out = tmp_path / "one.json"
    code, _, stderr = run("allan", str(path), "--taus", "1,1.0001,1e6", "--json", str(out))
    assert code == 0, stderr
    ch = json.loads(out.read_text())["channels"][0]
    assert ch["tau_s"] == [1.0] and ch["terms"]["N"] is None
    assert "single tau" in ch["not_resolved"]["N"]["reason"]
    assert "1e+06 s do not fit the record" in stderr


def test_dense_grid_fits_like_the_octave_grid() -> None:
    y = np.random.default_rng(5).normal(0.0, 1e-3, 8_000)
    octave = fit_noise(allan_deviation(y, 100.0))
    dense = fit_noise(allan_deviation(y, 100.0, taus="all"))
    n_oct, n_all = octave["N"], dense["N"]
    assert n_oct.value is not None and n_all.value is not None and n_oct.sigma is not None
    assert abs(n_all.value - n_oct.value) < n_oct.sigma
    assert n_all.sigma == pytest.approx(n_oct.sigma, rel=0.3)


def test_kalibr_needs_both_sensors_and_says_so_before_the_work(tmp_path: Path) -> None:
    log = simulate(100.0, 60.0, gyro=NoiseModel(random_walk=1e-3), accel=None, seed=3)
    path = write_log(log, tmp_path / "gyro_only.parquet")
    code, stdout, stderr = run("allan", str(path), "--kalibr", str(tmp_path / "imu.yaml"))
    assert code == 1 and stdout == ""
    assert "has no accel samples" in stderr and "--kalibr" in stderr
    assert not (tmp_path / "imu.yaml").exists()


def test_kalibr_bounds_are_announced(tmp_path: Path) -> None:
    log = simulate(100.0, 120.0, gyro=NoiseModel(random_walk=1e-3),
                   accel=NoiseModel(random_walk=1e-2), seed=4)  # fmt: skip
    path = write_log(log, tmp_path / "a.parquet")
    code, _, stderr = run("allan", str(path), "--kalibr", str(tmp_path / "imu.yaml"))
    assert code == 0
    assert "gyroscope_random_walk is an upper bound" in stderr
    text = (tmp_path / "imu.yaml").read_text()
    assert "# gyroscope_random_walk: rad/s^2/sqrt(Hz), from" in text
    assert "not resolved on any axis" in text


def test_outputs_get_the_usual_file_mode(tmp_path: Path) -> None:
    log = simulate(100.0, 60.0, gyro=NoiseModel(random_walk=1e-3), accel=None, seed=6)
    path = write_log(log, tmp_path / "a.parquet")
    out = tmp_path / "a.json"
    assert run("allan", str(path), "--json", str(out))[0] == 0
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def test_the_table_prints_datasheet_units(tmp_path: Path) -> None:
    # 0.3 deg/sqrt(h) and 0.05 m/s/sqrt(h), the simulator's defaults, in SI.
    gyro = NoiseModel(random_walk=0.3 * np.pi / 180 / 60)
    accel = NoiseModel(random_walk=0.05 / 60)
    path = write_log(simulate(100.0, 600.0, gyro=gyro, accel=accel, seed=7), tmp_path / "a.pq")
    code, stdout, _ = run("allan", str(path))
    assert code == 0
    arw = [
        float(v)
        for v in re.findall(r"angle random walk\s+N\s+([0-9.]+) ± \S+ deg/sqrt\(h\)", stdout)
    ]
    vrw = [
        float(v)
        for v in re.findall(r"velocity random walk\s+N\s+([0-9.]+) ± \S+ m/s/sqrt\(h\)", stdout)
    ]
    assert len(arw) == 3 and len(vrw) == 3
    assert all(abs(v / 0.3 - 1) < 0.03 for v in arw), arw
    assert all(abs(v / 0.05 - 1) < 0.03 for v in vrw), vrw


@pytest.mark.parametrize("policy", ["segments", "longest", "join"])
def test_a_gapped_log_is_handled_as_asked_and_says_how(tmp_path: Path, policy: str) -> None:
    rng = np.random.default_rng(4)
    n = 30_000
    t = np.arange(n) / 100.0
    keep = (t < 100.0) | (t >= 140.0)  # a 40 s hole: segments of 10,000 and 16,000 samples
    path = write_csv(tmp_path / "gapped.csv", {
        "t": t[keep], "gx": rng.normal(0, 1e-3, n)[keep], "gy": rng.normal(0, 1e-3, n)[keep],
        "gz": rng.normal(0, 1e-3, n)[keep],
    })  # fmt: skip
    out = tmp_path / "a.json"
    code, _, stderr = run("allan", str(path), "--gaps", policy, "--json", str(out))
    assert code == 0, stderr
    doc = json.loads(out.read_text())
    assert doc["gaps"] == policy
    assert doc["source"]["sensors"]["gyro"]["gaps"][0]["index"] == 10_000
    segments = {"segments": 2, "longest": 1, "join": 1}[policy]
    assert all(ch["segments"] == segments for ch in doc["channels"])
    message = {
        "segments": "pool the 2 contiguous segments between the 1 gap",
        "longest": "use the longest of the 2 contiguous segments alone (16000 of 26000 samples)",
        "join": "join the samples across the 1 gap as if contiguous",
    }[policy]
    assert message in " ".join(stderr.split())
    # white noise of 1e-3 per sample: N = 1e-3 / sqrt(100 Hz) whichever way
    n_fit = doc["channels"][0]["terms"]["N"]
    assert n_fit == pytest.approx(1e-4, rel=0.1)
