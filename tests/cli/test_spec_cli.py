"""`imuchar spec`: the figures it prints and writes, against hand computations; its messages."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from imuchar.cli.main import cli
from imuchar.io import write_log
from imuchar.simulate import CONSUMER_ACCEL, CONSUMER_GYRO, simulate

RAD = math.pi / 180.0
G = 9.80665
FLOOR = math.sqrt(2 * math.log(2) / math.pi)

_LINE = re.compile(
    r"^  (?P<q>.*?)\s*(?P<bound>< )?(?P<v>[-+]?\d[\d.]*(?:e[-+]?\d+)?) (?P<u>\S+)\s*(?P<t>.*)$"
)


def run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli, list(args))
    if result.exception and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


def figures(stdout: str) -> list[tuple[str, float, str, str]]:
    """(quantity, value, unit, convention and note) of every figure line printed."""
    out = []
    quantity = ""
    for line in stdout.splitlines():
        match = _LINE.match(line)
        if not match:
            continue
        quantity = match["q"] or quantity
        out.append((quantity, float(match["v"]), match["u"], match["t"]))
    return out


def shown(stdout: str, quantity: str, unit: str, tail: str = "") -> float:
    """The one printed value of a quantity in a unit whose tail starts with ``tail``."""
    found = [
        v for q, v, u, t in figures(stdout) if q.startswith(quantity) and u == unit
        and t.startswith(tail)
    ]  # fmt: skip
    assert len(found) == 1, (quantity, unit, tail, found)
    return found[0]


def yaml_values(path: Path) -> dict[str, str]:
    return dict(
        line.split(": ", 1)
        for line in path.read_text().splitlines()
        if line and not line.startswith("#")
    )


# --- --from-psd with a value --------------------------------------------------------------


def test_from_psd_gyro_default_two_sided() -> None:
    code, out, err = run("spec", "--from-psd", "0.0144 (deg/h)^2/Hz", "--rate", "200")
    assert code == 0, err
    assert "read as a two-sided PSD (the default): S = N^2" in " ".join(out.split())
    # By hand: N = sqrt(0.0144) deg/h/sqrt(Hz) = 0.12 deg/h/sqrt(Hz); ARW = 0.12 / 60.
    n_si = 0.12 * RAD / 3600
    assert shown(out, "angle random walk", "deg/sqrt(h)") == pytest.approx(0.002, rel=5e-4)
    assert shown(out, "noise density", "deg/h/sqrt(Hz)", "two-sided") == pytest.approx(
        0.12, rel=5e-4
    )
    assert shown(out, "noise density", "deg/h/sqrt(Hz)", "one-sided") == pytest.approx(
        0.12 * math.sqrt(2), rel=5e-4
    )
    assert shown(out, "noise density", "deg/s/sqrt(Hz)", "two-sided") == pytest.approx(
        0.12 / 3600, rel=5e-4
    )
    kalibr = shown(out, "noise density", "rad/s/sqrt(Hz)", "two-sided  Kalibr")
    assert kalibr == pytest.approx(n_si, rel=5e-4)
    assert shown(out, "PSD", "(deg/h)^2/Hz", "two-sided") == pytest.approx(0.0144, rel=5e-4)
    assert shown(out, "PSD", "(deg/h)^2/Hz", "one-sided") == pytest.approx(0.0288, rel=5e-4)
    assert shown(out, "per-sample sigma", "rad/s", "discrete at 200 Hz") == pytest.approx(
        n_si * math.sqrt(200), rel=5e-4
    )
    # Every spectral figure says its convention.
    for q, _, _, t in figures(out):
        if q in ("noise density", "PSD"):
            assert t.startswith(("two-sided", "one-sided"))


def test_from_psd_one_sided_halves_the_power() -> None:
    code, out, _ = run("spec", "--from-psd", "0.0144 (deg/h)^2/Hz", "--one-sided")
    assert code == 0
    assert "read as a one-sided PSD: S = 2 N^2" in " ".join(out.split())
    assert shown(out, "angle random walk", "deg/sqrt(h)") == pytest.approx(
        math.sqrt(0.0072) / 60, rel=5e-4
    )
    assert "--rate HZ gives the per-sample sigma" in out
    assert not [f for f in figures(out) if f[0].startswith("per-sample")]


@pytest.mark.parametrize(
    ("text", "extra", "vrw"),
    [
        ("25 ug/sqrt(Hz)", [], 25e-6 * G * 60),
        ("25 ug/sqrt(Hz)", ["--one-sided"], 25e-6 * G / math.sqrt(2) * 60),
        ("0.1 mg/sqrt(Hz)", ["--two-sided"], 0.1e-3 * G * 60),
        ("2e-6 m/s^2/sqrt(Hz)", [], 2e-6 * 60),
        ("1e-6 (m/s^2)^2/Hz", [], 1e-3 * 60),
        ("2e-6 (m/s^2)^2/Hz", ["--one-sided"], 1e-3 * 60),
    ],
)
def test_from_psd_accelerometer(text: str, extra: list[str], vrw: float) -> None:
    code, out, _ = run("spec", "--from-psd", text, "--rate", "100", *extra)
    assert code == 0 and out.startswith("accel white noise")
    assert shown(out, "velocity random walk", "m/s/sqrt(h)") == pytest.approx(vrw, rel=5e-4)
    n = vrw / 60
    assert shown(out, "per-sample sigma", "m/s^2", "discrete at 100 Hz") == pytest.approx(
        n * 10, rel=5e-4
    )
    assert shown(out, "noise density", "ug/sqrt(Hz)", "one-sided") == pytest.approx(
        n * math.sqrt(2) / G * 1e6, rel=5e-4
    )


# --- a whole datasheet --------------------------------------------------------------------

DATASHEET = [
    "--arw", "0.2 deg/sqrt(h)", "--bias-instability", "3 deg/h", "--rrw", "0.5 deg/h/sqrt(h)",
    "--vrw", "0.03 m/s/sqrt(h)", "--accel-bias-instability", "20 ug",
    "--accel-rrw", "0.01 m/s/h/sqrt(h)", "--rate", "200",
]  # fmt: skip


def test_datasheet_in_every_unit_kalibr_and_json(tmp_path: Path) -> None:
    yaml, js = tmp_path / "imu.yaml", tmp_path / "spec.json"
    code, out, err = run("spec", *DATASHEET, "--over", "100s", "--kalibr", str(yaml),
                         "--json", str(js))  # fmt: skip
    assert code == 0, err
    gyro_n = 0.2 * RAD / 60
    gyro_k = 0.5 * RAD / 3600 / 60
    accel_n = 0.03 / 60
    accel_k = 0.01 / 3600 / 60
    doc = json.loads(js.read_text())
    assert doc["schema"] == "imuchar.spec/1" and doc["rate_hz"] == 200.0
    assert doc["gyro"]["N"] == pytest.approx(gyro_n, rel=1e-12)
    assert doc["gyro"]["B"] == pytest.approx(3 * RAD / 3600 / FLOOR, rel=1e-12)
    assert doc["gyro"]["K"] == pytest.approx(gyro_k, rel=1e-12)
    assert doc["accel"]["N"] == pytest.approx(accel_n, rel=1e-12)
    assert doc["accel"]["B"] == pytest.approx(20e-6 * G / FLOOR, rel=1e-12)
    assert doc["accel"]["K"] == pytest.approx(accel_k, rel=1e-12)
    assert doc["gyro"]["Q"] is None and doc["accel"]["bias"] is None
    values = yaml_values(yaml)
    assert values["update_rate"] == "200" and values["rostopic"] == "/imu0"
    assert float(values["gyroscope_noise_density"]) == pytest.approx(gyro_n, rel=1e-6)
    assert float(values["gyroscope_random_walk"]) == pytest.approx(gyro_k, rel=1e-6)
    assert float(values["accelerometer_noise_density"]) == pytest.approx(accel_n, rel=1e-6)
    assert float(values["accelerometer_random_walk"]) == pytest.approx(accel_k, rel=1e-6)
    # Printed: the floor as given, the IEEE B = floor / 0.664, BRW = BS / sqrt(100 s).
    assert shown(out, "bias instability (Allan floor)", "deg/h") == pytest.approx(3, rel=5e-4)
    assert shown(out, "IEEE B coefficient", "deg/h") == pytest.approx(3 / FLOOR, rel=5e-4)
    # 3 deg/h / sqrt(1/36 h) = 18 deg/h/sqrt(h); 20 ug / sqrt(100 s) = 2 ug/sqrt(s).
    assert shown(out, "bias random walk", "deg/h/sqrt(h)") == pytest.approx(18, rel=5e-4)
    assert shown(out, "bias random walk", "ug/sqrt(s)") == pytest.approx(2, rel=5e-4)
    assert shown(out, "rate random walk K", "rad/s^2/sqrt(Hz)") == pytest.approx(gyro_k, rel=5e-4)
    assert shown(out, "per-sample step", "rad/s") == pytest.approx(
        gyro_k / math.sqrt(200), rel=5e-4
    )
    assert shown(out, "velocity random walk", "m/s/sqrt(h)") == pytest.approx(0.03, rel=5e-4)
    assert shown(out, "bias instability (Allan floor)", "m/s/h") == pytest.approx(
        20e-6 * G * 3600, rel=5e-4
    )


def test_spec_json_reads_back_to_the_same_kalibr(tmp_path: Path) -> None:
    first, second = tmp_path / "a.yaml", tmp_path / "b.yaml"
    js = tmp_path / "spec.json"
    assert run("spec", *DATASHEET, "--kalibr", str(first), "--json", str(js))[0] == 0
    code, out, _ = run("spec", str(js), "--kalibr", str(second))
    assert code == 0 and out.startswith(f"{js}: rate 200 Hz")
    assert yaml_values(first) == yaml_values(second)


def test_other_terms_by_hand() -> None:
    code, out, _ = run(
        "spec", "--gyro-quantization", "2 arcsec", "--rate-ramp", "1 deg/h^2",
        "--gyro-bias", "0.1 deg/s", "--accel-quantization", "1e-4 m/s",
        "--accel-ramp", "1 m/s/h^2", "--accel-bias", "5 mg",
    )  # fmt: skip
    assert code == 0
    assert shown(out, "quantization Q", "deg") == pytest.approx(2 / 3600, rel=5e-4)
    assert shown(out, "rate ramp R", "deg/s^2") == pytest.approx(1 / 3600**2, rel=5e-4)
    assert shown(out, "constant bias", "deg/h") == pytest.approx(360, rel=5e-4)
    assert shown(out, "quantization Q", "mm/s") == pytest.approx(0.1, rel=5e-4)
    assert shown(out, "accel ramp R", "m/s^3") == pytest.approx(1 / 3600**2, rel=5e-4)
    assert shown(out, "constant bias", "m/s^2") == pytest.approx(5e-3 * G, rel=5e-4)
    assert "no rate (--rate HZ gives the per-sample sigmas)" in out


# --- presets ------------------------------------------------------------------------------


def test_list_presets() -> None:
    code, out, _ = run("spec", "--list-presets")
    assert code == 0
    for name in ("GG5300", "GG1320AN", "MTx", "misprint"):
        assert name in out


def test_preset_mtx() -> None:
    code, out, _ = run("spec", "--preset", "MTx")
    assert code == 0 and out.startswith("preset MTx: rate 100 Hz")
    # 0.079 deg/sqrt(s) x 60 = 4.74 deg/sqrt(h); floor 0.012 deg/s = 43.2 deg/h.
    assert shown(out, "angle random walk", "deg/sqrt(h)") == pytest.approx(4.74, rel=5e-4)
    assert shown(out, "bias instability (Allan floor)", "deg/h") == pytest.approx(43.2, rel=5e-4)
    assert shown(out, "velocity random walk", "m/s/sqrt(h)") == pytest.approx(0.12, rel=5e-4)


def test_preset_figures_override(tmp_path: Path) -> None:
    js = tmp_path / "s.json"
    code, _, _ = run("spec", "--preset", "GG5300", "--arw", "0.1 deg/sqrt(h)", "--json",
                       str(js))  # fmt: skip
    assert code == 0
    doc = json.loads(js.read_text())
    assert doc["gyro"]["N"] == pytest.approx(0.1 * RAD / 60, rel=1e-12)
    assert doc["gyro"]["B"] == pytest.approx(70 * RAD / 3600 / FLOOR, rel=1e-12)
    assert doc["source"] == "preset GG5300 + command line"


def test_preset_without_k_cannot_make_a_kalibr_file(tmp_path: Path) -> None:
    yaml = tmp_path / "imu.yaml"
    code, out, err = run("spec", "--preset", "MTx", "--kalibr", str(yaml))
    assert code == 1 and out == "" and not yaml.exists()
    assert "has no gyro K, accel K" in err and "--rrw" in err


# --- allan JSON -> spec -> Kalibr -----------------------------------------------------------


@pytest.fixture(scope="module")
def allan_outputs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    folder = tmp_path_factory.mktemp("allan")
    log = folder / "still.parquet"
    write_log(simulate(100.0, 900.0, gyro=CONSUMER_GYRO, accel=CONSUMER_ACCEL, seed=8), log)
    js, yaml = folder / "a.json", folder / "a.yaml"
    code, _, err = run("allan", str(log), "--json", str(js), "--kalibr", str(yaml))
    assert code == 0, err
    return js, yaml, err


def test_allan_json_to_kalibr_agrees_with_allan_kalibr(
    allan_outputs: tuple[Path, Path, str], tmp_path: Path
) -> None:
    js, allan_yaml, allan_err = allan_outputs
    spec_yaml = tmp_path / "b.yaml"
    code, out, err = run("spec", str(js), "--kalibr", str(spec_yaml))
    assert code == 0
    assert yaml_values(spec_yaml) == yaml_values(allan_yaml)
    # The comments agree too (unit, axis, bound), after the two heading lines.
    assert spec_yaml.read_text().splitlines()[2:6] == allan_yaml.read_text().splitlines()[2:6]
    # A bound announced by allan is announced by spec.
    for key, sensor in (("gyroscope_random_walk", "gyro"), ("accelerometer_random_walk", "accel")):
        if f"{key} is an upper bound" in allan_err:
            assert f"the {sensor} K is an upper bound" in err
    assert "worst axis of each sensor, from imuchar allan" in out
    # The worst axis, by hand from the allan JSON.
    doc = json.loads(js.read_text())
    worst = max(c["terms"]["N"] for c in doc["channels"] if c["sensor"] == "gyro")
    assert float(yaml_values(spec_yaml)["gyroscope_noise_density"]) == pytest.approx(
        worst, rel=1e-6
    )


def test_allan_json_prints_the_measured_floor_apart_from_b(
    allan_outputs: tuple[Path, Path, str], tmp_path: Path
) -> None:
    js = allan_outputs[0]
    out_json = tmp_path / "spec.json"
    code, out, err = run("spec", str(js), "--json", str(out_json))
    assert code == 0, err
    doc = json.loads(js.read_text())
    spec = json.loads(out_json.read_text())
    for sensor, unit, per_si in (
        ("gyro", "deg/h", 3600 * 180 / math.pi),
        ("accel", "ug", 1e6 / 9.80665),
    ):
        mine = [c for c in doc["channels"] if c["sensor"] == sensor]
        worst = max(mine, key=lambda c: c["terms"]["B"] or 0.0)  # the axis the drift uses
        floor, tau = worst["terms"]["floor"], worst["terms"]["floor_tau_s"]
        assert floor is not None and tau is not None
        assert spec[sensor]["floor"] == floor and spec[sensor]["floor_tau_s"] == tau
        lines = [line for line in out.splitlines() if "Allan floor (measured)" in line]
        line = next(ln for ln in lines if f" {unit} " in ln and worst["name"] in ln)
        assert f"at {tau:.3g} s ({worst['name']})" in line
        assert float(line.split()[3]) == pytest.approx(floor * per_si, rel=1e-3)
    # 0.664 B is shown apart, as B's flicker part, not as the floor
    assert "flicker floor of B" in out and "bias instability (Allan floor)" not in out


# --- --from-psd with a log ------------------------------------------------------------------


def test_from_psd_log_gives_plateau_and_allan_n(allan_outputs: tuple[Path, Path, str]) -> None:
    log = allan_outputs[0].parent / "still.parquet"
    code, out, err = run("spec", "--from-psd", str(log))
    assert code == 0, err
    rows = [line.split() for line in out.splitlines() if line.strip().startswith("gyro_")]
    assert len(rows) == 3
    for row in rows:
        n_plateau, n_allan = float(row[-4]), float(row[-3])  # deg/sqrt(h)
        assert n_plateau == pytest.approx(0.3, rel=0.03)  # CONSUMER_GYRO: 0.3 deg/sqrt(h)
        assert n_allan == pytest.approx(0.3, rel=0.05)
        assert float(row[-1]) == pytest.approx(n_plateau / n_allan, rel=2e-3)


# --- messages -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "status", "message"),
    [
        (["--arw", "0.2 deg/h"], 2,
         "'--arw': 0.2 deg/h is a rate; an ARW needs angle/sqrt(time), e.g. 0.2 deg/sqrt(h)"),
        (["--vrw", "20 ug"], 2, "'--vrw': 20 ug is an acceleration; a VRW needs"),
        (["--bias-instability", "0.2 deg/sqrt(h)"], 2, "is an angle random walk"),
        (["--from-psd", "0.2 deg/h"], 2, "0.2 deg/h is a rate; a white-noise figure needs a PSD"),
        (["--from-psd", "nosuch.csv"], 2, "--from-psd: nosuch.csv: no such log file"),
        (["--from-psd", "0.2 deg/sqrt(h)", "--one-sided"], 2, "has no sides"),
        (["--from-psd", "0.2 deg/sqrt(h)", "--arw", "0.1 deg/sqrt(h)"], 2,
         "both give the gyro N"),
        (["--one-sided", "--arw", "0.1 deg/sqrt(h)"], 2, "give --from-psd too"),
        (["--preset", "MTx", "{tmp}/x.json"], 2, "not both"),
        (["--preset", "ADIS"], 2, "--preset ADIS: no such preset (one of GG5300"),
        (["{tmp}/missing.json"], 1, "no such file"),
        ([], 2, "nothing to show"),
        (["--arw", "0.1 deg/sqrt(h)", "--topic", "/imu"], 2, "--topic applies to a log"),
        (["--arw", "0.1 deg/sqrt(h)", "--json", "{tmp}/no/dir/s.json"], 1, "does not exist"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_exit_1_or_2_for_usage(
    args: list[str], status: int, message: str, tmp_path: Path
) -> None:
    code, out, err = run("spec", *[a.format(tmp=tmp_path) for a in args])
    assert code == status, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("imuchar: error: "), err
    assert message in lines[0]
    assert "Traceback" not in err and out == ""


def test_from_psd_log_refuses_spec_options(
    allan_outputs: tuple[Path, Path, str], tmp_path: Path
) -> None:
    log = allan_outputs[0].parent / "still.parquet"
    code, _, err = run("spec", "--from-psd", str(log), "--json", str(tmp_path / "s.json"))
    assert code == 2 and "--json does not apply to it" in err


def test_over_without_a_bias_instability_warns() -> None:
    code, _, err = run("spec", "--arw", "0.1 deg/sqrt(h)", "--over", "100s")
    assert code == 0 and "no bias instability" in err


def test_usage_errors_exit_2() -> None:
    assert run("spec", "--over", "soon")[0] == 2
    assert run("spec", "--rate", "-3")[0] == 2


def test_help_says_the_conventions_and_stays_light() -> None:
    code, out, _ = run("spec", "--help")
    text = " ".join(out.split())
    assert code == 0 and "two-sided (the default; S = N^2" in text and "--list-presets" in text
    assert "Sampling rate, Hz: for the per-sample (discrete) sigmas" in text
    probe = "import sys, imuchar.cli.main; print('numpy' in sys.modules, 'pint' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert result.stdout.split() == ["False", "False"]
